"""The install is reproducible: .ci/run's constraints pin every direct dependency inside pyproject's ranges."""

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def _pinned_versions() -> dict[str, Version]:
    pins = {}
    for line in (ROOT / ".ci" / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[name.lower().replace("_", "-")] = Version(version)
    return pins


def _requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [Requirement(text) for text in project["dependencies"]]


def test_constraints_pin_every_dependency_within_its_range():
    pins = _pinned_versions()
    for requirement in _requirements():
        name = requirement.name.lower().replace("_", "-")
        assert name in pins, f"{name} is a dependency but .ci/constraints.txt does not pin it"
        assert requirement.specifier.contains(pins[name], prereleases=True), (
            f"{name}=={pins[name]} in .ci/constraints.txt is outside pyproject's {requirement.specifier}")


def test_test_tools_have_an_upper_bound():
    # pytest 9.2.0 broke a test on a fresh install (nested pytest.approx) because the range was open above; a new
    # ruff minor release adds rules, a new import-linter major may read the contracts differently.
    requirements = {r.name: r for r in _requirements()}
    for tool in ("pytest", "import-linter", "ruff"):
        assert tool in requirements, f"{tool} is not a dependency (the suite runs it)"
        assert any(spec.operator in ("<", "<=", "==", "~=") for spec in requirements[tool].specifier), tool


def _package_dirs() -> set[str]:
    """Every package of the source tree, as the installed import path (kernels/ installs as newton_skate.kernels)."""
    packages = {"newton_skate.kernels"}
    for init in (ROOT / "newton_skate").rglob("__init__.py"):
        packages.add(".".join(init.parent.relative_to(ROOT).parts))
    return packages


def test_built_wheel_holds_every_subpackage(tmp_path):
    # newton_skate.relay was missing from pyproject's explicit list: a non-editable install could not import it
    import shutil
    import subprocess
    import sys
    import zipfile

    source = tmp_path / "source"  # a copy, so the build's build/ and egg-info folders stay out of the checkout
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    for folder in ("newton_skate", "kernels"):
        shutil.copytree(ROOT / folder, source / folder, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path / "dist")], check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp_path / "dist").glob("newton_skate-*.whl")
    files = zipfile.ZipFile(wheel).namelist()
    in_wheel = {".".join(Path(f).parent.parts) for f in files if f.endswith("/__init__.py")}
    missing = _package_dirs() - in_wheel
    assert not missing, f"the wheel lacks {sorted(missing)}: add them to [tool.setuptools] packages in pyproject.toml"
    assert "newton_skate/kernels/rewards.py" in files

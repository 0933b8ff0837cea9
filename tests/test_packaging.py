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
    # pytest 9.2.0 broke a test on a fresh install (nested pytest.approx) because the range was open above.
    pytest_requirement = next(r for r in _requirements() if r.name == "pytest")
    assert any(spec.operator in ("<", "<=", "==", "~=") for spec in pytest_requirement.specifier)

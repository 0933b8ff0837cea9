"""The package's floors hold: the import-linter contracts of pyproject.toml (``[tool.importlinter]``) are kept.

docs/architecture.md draws the floors. ``kernels/`` is installed as ``newton_skate.kernels`` through a package-dir
mapping, which import-linter's graph builder (grimp) cannot follow in an editable install, so the contracts are
checked on a copy of the sources laid out as the installed package (``newton_skate/kernels/`` inside
``newton_skate/``), in a fresh interpreter whose path starts at that copy.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_SOURCES = shutil.ignore_patterns("__pycache__", "*.pyc", "kernels")  # kernels/ is copied from the repository root


def installed_layout(root: Path, out: Path) -> Path:
    """Copy ``newton_skate/`` (with ``kernels/`` inside it) and ``benchmarks/`` of ``root`` into ``out``."""
    shutil.copytree(root / "newton_skate", out / "newton_skate", ignore=_SOURCES)
    shutil.copytree(root / "kernels", out / "newton_skate" / "kernels", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(root / "benchmarks", out / "benchmarks", ignore=_SOURCES)
    return out


def lint_imports(tree: Path, config: Path) -> subprocess.CompletedProcess:
    """Run ``lint-imports`` with ``config`` on the sources under ``tree`` (no cache); return the finished process."""
    code = ("import sys; from importlinter.cli import lint_imports; "
            f"sys.exit(lint_imports(config_filename={str(config)!r}, no_cache=True, no_logo=True))")
    return subprocess.run([sys.executable, "-c", code], cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)},
                          capture_output=True, text=True, timeout=300)


def test_import_contracts_are_kept(tmp_path):
    result = lint_imports(installed_layout(ROOT, tmp_path), ROOT / "pyproject.toml")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_the_learner_and_the_gait_configs_run_without_warp():
    """At run time too (function-level imports included): building every gait's config and learner config, and the
    learner's per-block AMP settings, loads neither Warp nor Newton (contract ``learner-and-configs-without-warp``)."""
    code = (
        "import dataclasses, sys\n"
        "import newton_skate.amp.amp_ppo, newton_skate.amp.export, newton_skate.amp.runner\n"
        "from newton_skate.amp.amp_ppo import per_feature\n"
        "from newton_skate.amp.runner_cfg import amp_runner_cfg, build_train_cfg\n"
        "from newton_skate.tasks import GAITS\n"
        "for gait in GAITS:\n"
        "    cfg = amp_runner_cfg(GAITS[gait]())\n"
        "    cfg.amp = dataclasses.replace(cfg.amp, normalizer_std_floor=(0.0, 0.0, 0.0, 0.0, 0.1))\n"
        "    build_train_cfg(cfg, GAITS[gait]().actions.action_scale)\n"
        "assert per_feature((1.0, 2.0, 3.0, 4.0, 5.0), 300).shape == (300,)\n"
        "print(sorted(name for name in ('warp', 'newton') if name in sys.modules))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"

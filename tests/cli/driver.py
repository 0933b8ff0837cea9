"""Run several newton-skate command lines, each exactly as its ``__main__`` runs, in one fresh interpreter.

Usage: ``python tests/cli/driver.py CASES.json`` where the file holds a list of ``{"run": "train.py" or
"newton_skate.sim", "args": [...]}``. Prints one JSON line: per case the exit code, stdout, stderr, whether an
exception escaped the entry point (a traceback), and which heavy modules the case imported (an environment,
the simulator or the learner: a case that imports none of them failed before building anything). One process
for many cases keeps the import cost (torch, Warp) to once per test session.
"""

from __future__ import annotations

import contextlib
import io
import json
import runpy
import sys
import time
import traceback
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT))  # the checkout beside these tests, not another one pip installed editable
HEAVY_MODULES = ("newton_skate.env.skate_env", "newton_skate.sim.simulator", "newton_skate.amp.runner",
                 "newton_skate.eval.newton_engine", "rsl_rl.runners")
"""Imported only when an environment, simulator or runner is about to be built."""


def run_case(case: dict) -> dict:
    """Run one command line in this interpreter; return what a user would see."""
    target = case["run"]
    script = target.endswith(".py")
    sys.argv = [str(REPO_ROOT / target) if script else target, *case["args"]]
    before = set(sys.modules)
    out, err = io.StringIO(), io.StringIO()
    code, escaped = 0, None
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            if script:
                runpy.run_path(sys.argv[0], run_name="__main__")
            else:
                runpy.run_module(target, run_name="__main__", alter_sys=True)
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
        except BaseException:  # an exception escaping the entry point: the user would see a traceback
            escaped = traceback.format_exc()
            code = 1
    imported = sorted(m for m in set(sys.modules) - before if m in HEAVY_MODULES)
    return {"code": code, "stdout": out.getvalue(), "stderr": err.getvalue(), "traceback": escaped,
            "heavy_imports": imported, "seconds": time.perf_counter() - start}


def main() -> None:
    """Run the cases of the JSON file named on the command line and print the results as one JSON line."""
    cases = json.loads(Path(sys.argv[1]).read_text())
    results = [run_case(case) for case in cases]
    sys.stdout.write(json.dumps(results) + "\n")


if __name__ == "__main__":
    main()

"""The analysis probes' commands report a user's mistake (a missing checkpoint or dataset) as one ``error:`` line
and exit 1, as the other CLIs do (newton_skate.cli.run_main), not as a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from newton_skate import REPO_ROOT


@pytest.mark.slow
@pytest.mark.parametrize("module, args, named", [
    ("style", ["--gait", "push", "--policies", "/nonexistent/relay"], "/nonexistent/relay"),
    ("propulsion", ["--gait", "push", "--num-envs", "1", "--motion-file", "/nonexistent/push.npz"],
     "/nonexistent/push.npz"),
])
def test_a_missing_input_is_one_error_line_naming_it(module, args, named):
    result = subprocess.run([sys.executable, "-m", f"newton_skate.analysis.{module}", *args],
                            capture_output=True, text=True, timeout=600, cwd=REPO_ROOT)
    assert result.returncode == 1, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], result.stderr[-2000:]

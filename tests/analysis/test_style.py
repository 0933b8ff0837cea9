"""The style probe scores rollouts with every relay's discriminator: a trained discriminator rates its reference
above its own policy's motion (the relay's D(ref) - D(pi) is ~6), and bad input is refused with a clear error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from newton_skate import REPO_ROOT
from newton_skate.analysis.style import format_scores, format_terms, probe_style

PUMP = REPO_ROOT / "policies" / "pump"


@pytest.mark.slow
def test_the_reference_scores_above_the_policy_and_the_table_has_a_row_per_policy():
    result = probe_style("pump", [PUMP, PUMP], command=0.3, seconds=0.3, num_envs=4, names=["a", "b"])
    assert result.style.shape == (2, 2) and np.isfinite(result.style).all()
    assert np.all((result.style >= 0.0) & (result.style <= 4.0))  # r_amp = 2 (1 + tanh(.)) per step
    # the same folder twice: the same policy, discriminator and seed score alike
    np.testing.assert_allclose(result.style[0], result.style[1], rtol=1e-5)
    assert np.all(result.reference_style > result.style[0])
    table = format_scores(result)
    assert table.count("\n") == 4 and "| reference windows |" in table
    # the terms add up to the task reward before the clip; survival pays every living step
    assert result.term_keys[0] == "survival" and result.task_terms.shape == (2, len(result.term_keys))
    assert result.task_terms[0, 0] > 0.0
    np.testing.assert_allclose(result.task_terms.sum(axis=1), result.task_reward, atol=0.02)
    assert "| survival |" in format_terms(result)


def test_a_missing_policy_is_named(tmp_path: Path):
    with pytest.raises(Exception, match="nowhere does not exist"):
        probe_style("pump", [tmp_path / "nowhere"], seconds=0.1, num_envs=1)


def test_no_policy_is_refused():
    with pytest.raises(ValueError, match="at least one policy"):
        probe_style("pump", [])


@pytest.mark.slow
def test_the_command_prints_its_tables_without_warps_start_up_and_module_lines():
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "newton_skate.analysis.style", "--gait", "pump", "--policies",
                             str(PUMP), "--seconds", "0.1", "--num-envs", "1", "--terms"],
                            capture_output=True, text=True, timeout=600, cwd=REPO_ROOT)
    assert result.returncode == 0, result.stderr[-2000:]
    output = result.stdout + result.stderr
    assert "| reference windows |" in result.stdout and "| survival |" in result.stdout
    assert "Module " not in output and "initialized" not in output, output[:500]

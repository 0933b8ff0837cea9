"""Every folder under ``policies/`` is usable by the code beside it: the README promises that the shipped policies
evaluate (``python evaluate.py --gait <gait> --checkpoint policies/<gait>``) and that the relay resumes from them.

Generic over whatever folders are there (the relay replaces them); a relay this code cannot use belongs in
``policies_stale/`` with a README saying why (issue 30: the 2026-12-15 Push relay's layout went stale).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from newton_skate.checkpoints.files import expected_layout
from newton_skate.checkpoints.relay_state import read_state
from newton_skate.eval.evaluation import EvalArgs, run_evaluation
from newton_skate.relay.__main__ import main as relay_main
from newton_skate.tasks import GAITS

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p for p in (REPO / "policies").iterdir() if p.is_dir()) if (REPO / "policies").is_dir() else []
IDS = [p.name for p in SHIPPED]
SMOKE = {"trials": 1, "time_scale": 0.02, "device": "cpu", "progress": False, "record_worlds": 0}
"""1 trial per command, the 20 s protocols as 0.4 s: the pipeline, not the policy's skill."""


def test_policies_folder_ships_something():
    assert SHIPPED, "policies/ holds no relay folder"


@pytest.mark.parametrize("folder", SHIPPED, ids=IDS)
def test_shipped_policy_fits_this_code(folder, capsys):
    """State, ONNX contract and this code's gait config agree on the gait and the observation/action layout."""
    state = read_state(folder)
    gait = state["gait"]
    assert relay_main(["check", str(folder), "--gait", gait]) == 0, capsys.readouterr().out
    contract = json.loads((folder / "policy_contract.json").read_text())
    assert (contract["gait"], contract["layout_signature"]) == (gait, expected_layout(gait))
    assert state["layout_signature"] == contract["layout_signature"]
    assert (folder / "policy.onnx").stat().st_size > 0


@pytest.mark.parametrize("folder", SHIPPED, ids=IDS)
def test_shipped_policy_evaluates(folder, tmp_path):
    """``evaluate.py --gait <gait> --checkpoint policies/<gait>`` (the gait's default engines, MuJoCo sim2sim for
    Push) at smoke size, its first protocol: writes finite metrics for every engine (6 s for pump on 2 loaded
    cores: not slow)."""
    gait = read_state(folder)["gait"]
    protocol = GAITS[gait].protocols[0]
    out = run_evaluation(EvalArgs(gait=gait, checkpoint=str(folder), protocols=(protocol,), out_root=tmp_path,
                                  **SMOKE))
    text = (out / "metrics.json").read_text()
    assert "NaN" not in text
    results = json.loads(text)
    assert results["meta"]["checkpoint"] == str(folder)
    for engine, metrics in results["engines"].items():
        assert list(metrics) == [protocol], engine
        for command in metrics[protocol]["per_command"].values():
            assert 0.0 <= command["completion_rate"] <= 1.0

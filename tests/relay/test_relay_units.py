"""Relay pieces without an env: progress columns, the CSV append, Warp cache packing, CLI and script errors."""

from __future__ import annotations

import csv
import math
import os
import re
import subprocess
from pathlib import Path

import pytest

from newton_skate.checkpoints.relay_state import RelayStateError, read_state
from newton_skate.relay import warp_cache
from newton_skate.relay.__main__ import main as relay_main
from newton_skate.relay.handover import append_progress, training_columns

REPO = Path(__file__).resolve().parents[2]


def _iteration(i: int, *, d_ref: float, d_pi: float, length: float, tilt: float) -> dict:
    return {"iteration": i, "collect_s": 1.0, "learn_s": 1.0, "env_steps": 100, "learning_rate": 1e-3 / (i + 1),
            "action_std": 1.0, "mean_episode_length_steps": length, "losses": {},
            "episode": {"AMP/D_ref": d_ref, "AMP/D_policy": d_pi, "AMP/style_reward_per_step": 0.5,
                        "Reward/task_per_step": 0.1, "Episode_Termination/tilt": tilt,
                        "Episode_Termination/base_too_low": 1.0 - tilt, "Motion/move_speed_command_slope": 0.1 * i}}


def test_training_columns_average_the_last_iterations():
    its = [_iteration(i, d_ref=1.0, d_pi=-float(i), length=10.0 * i, tilt=0.1 * (i % 2)) for i in range(20)]
    row = training_columns(its, control_dt=0.02, last=10)
    # iterations 10..19
    assert row["d_ref_minus_d_pi"] == pytest.approx(1.0 + 14.5)
    assert row["mean_episode_length_s"] == pytest.approx(0.02 * 10.0 * 14.5)
    assert row["term_tilt"] == pytest.approx(0.05) and row["term_base_too_low"] == pytest.approx(0.95)
    assert row["learning_rate"] == pytest.approx(1e-3 / 20)
    assert row["env_steps_per_s"] == pytest.approx(50.0)
    assert row["mean_task_reward"] == pytest.approx(0.1) and row["mean_style_reward"] == pytest.approx(0.5)
    assert row["move_speed_command_slope"] == pytest.approx(1.45)  # does the speed follow the command?
    assert math.isnan(row["low_command_speed_ratio"])  # not logged
    # older runs logged the AMP numbers in PPO's loss dict
    old = [{**its[0], "episode": {}, "losses": {"amp_d_ref": 2.0, "amp_d_pi": -3.0, "amp_reward": 0.7,
                                                 "task_reward": 0.2}}]
    row = training_columns(old, control_dt=0.02)
    assert row["d_ref_minus_d_pi"] == pytest.approx(5.0) and row["mean_style_reward"] == pytest.approx(0.7)
    assert math.isnan(row["style_share"])
    assert training_columns([], control_dt=0.02) == {}


def test_append_progress_merges_new_columns(tmp_path):
    path = tmp_path / "progress.csv"
    append_progress(path, {"date_utc": "a", "iterations": 1, "x": 0.5})
    append_progress(path, {"date_utc": "b", "iterations": 2, "eval_e_v_0.10": 0.25})
    rows = list(csv.DictReader(path.open()))
    assert [r["iterations"] for r in rows] == ["1", "2"]
    assert rows[0]["eval_e_v_0.10"] == "" and rows[1]["eval_e_v_0.10"] == "0.25" and rows[1]["x"] == ""


def test_warp_cache_pack_unpack_round_trip(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    (cache / "wp_mod_abc").mkdir(parents=True)
    binary = os.urandom(300_000)  # incompressible: needs several 100 kB parts
    (cache / "wp_mod_abc" / "wp_mod_abc.sm90.cubin").write_bytes(binary)
    (cache / "wp_mod_abc" / "wp_mod_abc.meta").write_text('{"a": 1}')
    (cache / "wp_mod_abc" / "wp_mod_abc.cu").write_text("// generated source, not needed to load")
    monkeypatch.setattr(warp_cache, "PART_BYTES", 100_000)
    parts = warp_cache.pack(cache, tmp_path / "out", max_parts=8)
    assert len(parts) >= 3 and all(p.stat().st_size <= 100_000 for p in parts)
    with pytest.raises(ValueError, match="more than max_parts=2"):
        warp_cache.pack(cache, tmp_path / "out2", max_parts=2)
    restored = tmp_path / "restored"
    assert warp_cache.unpack(tmp_path / "out", restored) == 2
    assert (restored / "wp_mod_abc" / "wp_mod_abc.sm90.cubin").read_bytes() == binary
    assert not (restored / "wp_mod_abc" / "wp_mod_abc.cu").exists()
    parts[-1].unlink()  # a part that did not come back
    with pytest.raises(ValueError, match="incomplete or corrupted"):
        warp_cache.unpack(tmp_path / "out", tmp_path / "again")


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert relay_main(["show", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "does not exist" in err and "\n" not in err
    (tmp_path / "state.pt").write_bytes(b"not a torch file")
    assert relay_main(["show", str(tmp_path)]) == 2
    assert "truncated or corrupted" in capsys.readouterr().err
    with pytest.raises(RelayStateError, match="truncated or corrupted"):
        read_state(tmp_path / "state.pt")
    assert relay_main(["handover", "--run", str(tmp_path), "--out", str(tmp_path / "p")]) == 2
    assert "is not a train.py run folder" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [([], "name at least one gait"),
                                           (["--pack", "flat", "pump", "push"], "use --pack tar"),
                                           (["--mode", "both", "pump"], "--mode must be"),
                                           (["walk"], "unknown argument 'walk'")])
def test_gpu_relay_script_rejects_bad_arguments(args, message, tmp_path):
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_relay.sh"), *args], capture_output=True,
                            text=True, env={"PATH": "/usr/bin:/bin", "OUT": str(tmp_path)}, timeout=30)
    assert result.returncode == 2 and message in result.stderr


def test_apply_unpacks_gpu_results(tmp_path, capsys):
    import tarfile

    src = tmp_path / "src"
    (src / "policies" / "pump").mkdir(parents=True)
    (src / "policies" / "pump" / "progress.csv").write_text("a\n1\n")
    files_at = tmp_path / "files_at"
    files_at.mkdir()
    with tarfile.open(files_at / "relay_pump.tar", "w") as tar:
        tar.add(src / "policies", arcname="policies")
    (files_at / "warp_cache.tgz.part00").write_bytes(b"x")
    repo = tmp_path / "repo"
    repo.mkdir()
    assert relay_main(["apply", str(files_at), "--repo", str(repo)]) == 0
    assert (repo / "policies" / "pump" / "progress.csv").read_text() == "a\n1\n"
    assert (repo / ".warp_cache_parts" / "warp_cache.tgz.part00").read_bytes() == b"x"
    # a tar with anything outside policies/ and logs/relay/ is refused
    with tarfile.open(files_at / "relay_evil.tar", "w") as tar:
        tar.add(src / "policies" / "pump" / "progress.csv", arcname="newton_skate/evil.py")
    capsys.readouterr()
    assert relay_main(["apply", str(files_at), "--repo", str(repo)]) == 2
    assert "unexpected paths" in capsys.readouterr().err
    assert not (repo / "newton_skate").exists()


def test_check_tells_whether_this_code_can_resume_a_state(tmp_path, capsys):
    import types

    from newton_skate.checkpoints.relay_state import build_state, write_state
    from newton_skate.env.contract import layout_signature
    from newton_skate.tasks import GAITS

    def state(signature: str) -> dict:
        contract = {"gait": "pump", "wheel_model": "slices:9", "layout_signature": signature}
        return build_state(actor={}, critic={}, discriminator={}, iteration=3, sim_step_counter=72,
                           learning_rate=1e-4, contract=contract, config=None, relay={"hand_overs": 1})

    current = layout_signature(types.SimpleNamespace(cfg=GAITS["pump"]()))
    write_state(tmp_path / "ok", state(current))
    write_state(tmp_path / "old", state("0123456789abcdef"))
    assert relay_main(["check", str(tmp_path / "ok"), "--gait", "pump"]) == 0
    assert relay_main(["check", str(tmp_path / "ok"), "--gait", "push"]) == 3
    assert relay_main(["check", str(tmp_path / "old"), "--gait", "pump"]) == 3
    assert "action scales changed" in capsys.readouterr().out
    assert relay_main(["check", str(tmp_path / "none"), "--gait", "pump"]) == 2


def test_show_prints_a_short_table_and_json_for_scripts(capsys):
    """`relay show`: a few lines and one row per hand-over for a person; --json one strict JSON document."""
    import json

    folder = Path(__file__).resolve().parents[2] / "policies" / "pump"  # the shipped relay (several hand-overs)
    rows = list(csv.DictReader((folder / "progress.csv").open()))
    assert len(rows) >= 2
    last_iteration, last_steps = int(rows[-1]["iterations"]), int(rows[-1]["total_env_steps"])
    assert relay_main(["show", str(folder)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{folder}: pump relay ") and f"iteration {last_iteration}," in lines[1]
    # the first column is as wide as the largest hand-over number (10 and up: "#   date")
    header = next(i for i, line in enumerate(lines) if re.match(r"#\s+date \(UTC\)", line))
    assert "completion (0.10/0.30/0.50)" in lines[header] and "e_v m/s" in lines[header]  # Pump: completion
    table = lines[header + 1:header + 1 + len(rows)]
    assert [line.split()[0] for line in table] == [row["hand_over"] for row in rows]
    assert f"{last_steps / 1e6:.1f}M" in table[-1]  # env steps in millions
    assert max(len(line) for line in lines) <= 120 and "," not in "".join(table)  # no CSV rows
    assert relay_main(["show", str(folder), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)  # strict: NaN cells are null
    assert summary["state"]["gait"] == "pump" and summary["state"]["iteration"] == last_iteration
    assert len(summary["progress"]) == len(rows) and set(summary["progress"][0]) == set(rows[0])
    assert summary["progress"][-1]["total_env_steps"] == int(rows[-1]["total_env_steps"])
    push = folder.parent / "push"  # Push's protocol reads survival, not completion
    assert relay_main(["show", str(push)]) == 0
    assert "survival (0.10/0.30/0.50)" in capsys.readouterr().out

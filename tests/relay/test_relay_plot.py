"""``relay plot``: the learning-curve figure from real progress.csv files and chunk logs written to tmp_path."""

from __future__ import annotations

import csv
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from newton_skate.amp.iteration_log import ITERATIONS_FILENAME
from newton_skate.relay.__main__ import main as relay_main
from newton_skate.relay.plot import PROGRESS_FILENAME, plot_relay

REPO = Path(__file__).resolve().parents[2]
NOTE = "trained with the observation bug (stored observations were the next step's)"
OLD_FORMAT = ("date_utc", "gait", "relay_id", "hand_over", "run", "iterations", "total_env_steps", "gpu_minutes",
              "chunk_env_steps", "chunk_gpu_minutes", "chunk_startup_s", "mean_episode_length_s", "mean_task_reward",
              "mean_style_reward", "d_ref_minus_d_pi", "action_std", "learning_rate", "eval_completion_0.10",
              "eval_tilt_rms_rad_0.10", "eval_trials", "eval_wall_s", "note")


def _write_csv(path: Path, rows: list[dict]) -> None:
    header = list(dict.fromkeys(k for row in rows for k in row))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=header, restval="")
        writer.writeheader()
        writer.writerows(rows)


def _write_log(folder: Path, iterations: list[dict], *, control_dt: float = 0.02) -> None:
    folder.mkdir(parents=True)
    lines = [json.dumps(it) for it in iterations] + ['{"iteration": 99, "env_st']  # a line cut off by a kill
    (folder / ITERATIONS_FILENAME).write_text("\n".join(lines) + "\n")
    config = {"contract": {"control_dt": control_dt}, "learner": {"algorithm": {"desired_kl": 0.01}}}
    (folder / "config.json").write_text(json.dumps(config))


def _iteration(i: int, *, kl: bool) -> dict:
    episode = {"Reward/task_per_step": 0.1 * i, "AMP/style_reward_per_step": 1.0 - 0.1 * i, "AMP/D_gap": 2.0 + i}
    if kl:
        episode |= {"PPO/kl_first": 1e-5 * (i + 1), "PPO/kl_last": 0.01 + 0.001 * i, "PPO/lr_min": 1e-4,
                    "PPO/lr_max": 3e-4}
    return {"iteration": i, "env_steps": 100, "collect_s": 10.0, "learn_s": 5.0, "learning_rate": 1e-4,
            "action_std": 0.5 - 0.01 * i, "mean_episode_length_steps": 20.0 + 10 * i, "episode": episode}


def _row(relay_id: str, hand_over: int, run: str, total: int, minutes: float, chunk_steps: int, chunk_minutes: float,
         iterations: int, **values) -> dict:
    return {"date_utc": "2026-12-16T00:00:00Z", "gait": "pump", "relay_id": relay_id, "hand_over": hand_over,
            "run": run, "iterations": iterations, "total_env_steps": total, "gpu_minutes": minutes,
            "chunk_env_steps": chunk_steps, "chunk_gpu_minutes": chunk_minutes, "chunk_startup_s": 30.0,
            "mean_episode_length_s": 0.5, "mean_task_reward": 0.1, "mean_style_reward": 0.8,
            "d_ref_minus_d_pi": 4.0, "action_std": 0.5, "learning_rate": 1e-5, "eval_completion_0.10": 0.0,
            "eval_tilt_rms_rad_0.10": "nan", "eval_trials": 16, "eval_wall_s": 9.5, "note": ""} | values


@pytest.fixture
def relay(tmp_path) -> Path:
    """A checkout with policies/pump: one old relay's row (with the bug note) and a fresh relay's two rows, logs
    for the old chunk (logs/relay/) and the fresh relay's first chunk (benchmarks/results/<window>/), none for its
    second."""
    rows = [
        _row("old000", 1, "run_a1", 300, 2.0, 300, 2.0, 3, note=NOTE),
        _row("new111", 1, "run_b1", 400, 3.0, 400, 3.0, 4, mean_episode_length_s=1.5,
             **{"eval_completion_0.10": 0.25, "eval_tilt_rms_rad_0.10": 0.1,
                "kl_first": 1e-4, "kl_last": 0.012, "lr_min": 1e-4, "lr_max": 3e-4}),
        _row("new111", 2, "run_b2", 900, 5.5, 500, 2.5, 9, mean_episode_length_s="nan",
             **{"eval_completion_0.10": 0.5, "eval_tilt_rms_rad_0.10": 0.08,
                "kl_first": 2e-4, "kl_last": 0.009, "lr_min": 2e-4, "lr_max": 5e-4}),
    ]
    _write_csv(tmp_path / "policies" / "pump" / PROGRESS_FILENAME, rows)
    # iteration 3 is past run_a1's checkpoint (iterations=3): logged by a chunk that crashed after its last save
    _write_log(tmp_path / "logs" / "relay" / "run_a1", [_iteration(i, kl=False) for i in range(4)])
    _write_log(tmp_path / "benchmarks" / "results" / "window" / "run_b1", [_iteration(i, kl=True) for i in range(4)])
    return tmp_path / "policies" / "pump"


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def _csv_column(path: Path, column: str) -> list[float]:
    with path.open(newline="") as file:
        return [float(r[column]) if r.get(column) not in (None, "") else math.nan for r in csv.DictReader(file)]


def test_plot_relay_draws_the_csv_and_the_chunk_logs(relay):
    drawn = plot_relay(relay)  # default: docs/figures/relay_<gait>.png of the checkout
    assert drawn.path == relay.parents[1] / "docs" / "figures" / "relay_pump.png"
    width, height = _png_size(drawn.path)
    assert width >= 800 and height >= 800 and drawn.path.stat().st_size > 20_000
    assert set(drawn.iteration_logs) == {"run_a1", "run_b1"}

    # hand-over rows: the fresh relay's two rows in the new series, NaN kept; the noted row only in the old one
    (length,) = drawn.find("episode_length", "mean_episode_length_s")
    np.testing.assert_array_equal(length.env_steps, [400, 900])
    np.testing.assert_array_equal(length.gpu_minutes, [3.0, 5.5])
    np.testing.assert_array_equal(length.values, [1.5, math.nan])
    assert not length.old and length.relay_id == "new111"
    (old,) = drawn.find("episode_length", "mean_episode_length_s", old=True)
    assert old.relay_id == "old000" and list(old.env_steps) == [300] and list(old.values) == [0.5]
    assert old.note == NOTE and old.label == "mean_episode_length_s (old)"
    (kl_last,) = drawn.find("kl", "kl_last")
    np.testing.assert_array_equal(kl_last.values, [0.012, 0.009])
    assert drawn.find("kl", "kl_last", old=True) == []  # the old row has no KL (empty cells)
    (completion,) = drawn.find("eval_rate", "eval_completion_0.10")
    np.testing.assert_array_equal(completion.values, [0.25, 0.5])
    assert drawn.find("eval_error", "eval_tilt_rms_rad_0.10", old=True) == []  # all NaN: nothing to draw
    assert not {s.name for s in drawn.series} & {"eval_trials", "eval_wall_s"}  # how it was measured, not a result

    # the old chunk's iterations: env steps from the row's start, minutes = start-up + collect + learn, 3 of 4 lines
    (its,) = drawn.find("episode_length", "mean_episode_length_s", source="iterations", old=True)
    np.testing.assert_allclose(its.env_steps, [100, 200, 300])
    np.testing.assert_allclose(its.gpu_minutes, [(30 + 15) / 60, (30 + 30) / 60, (30 + 45) / 60])
    np.testing.assert_allclose(its.values, [0.02 * 20, 0.02 * 30, 0.02 * 40])
    (gap,) = drawn.find("d_gap", "d_ref_minus_d_pi", source="iterations", old=True)
    np.testing.assert_allclose(gap.values, [2.0, 3.0, 4.0])
    # the fresh chunk's KL from its log; the old log has none
    (kl_its,) = drawn.find("kl", "kl_last", source="iterations")
    np.testing.assert_allclose(kl_its.values, [0.01, 0.011, 0.012, 0.013])
    np.testing.assert_allclose(kl_its.env_steps, [100, 200, 300, 400])
    assert drawn.find("kl", "kl_first", source="iterations", old=True) == []


def test_plot_relay_old_format_single_row_without_logs(tmp_path):
    row = dict.fromkeys(OLD_FORMAT, "nan") | {"gait": "push", "relay_id": "r", "hand_over": 1, "run": "gone",
                                               "total_env_steps": 1000, "gpu_minutes": 1.0, "action_std": 0.5,
                                               "note": NOTE}
    _write_csv(tmp_path / "push" / PROGRESS_FILENAME, [row])
    drawn = plot_relay(tmp_path / "push", tmp_path / "out" / "curves.png")
    _png_size(drawn.path)
    assert drawn.iteration_logs == {}
    assert [(s.name, s.source, s.old) for s in drawn.series] == [("action_std", "progress", True)]
    assert list(drawn.series[0].values) == [0.5]
    # a log elsewhere, named with --logs: found; the row's NaN chunk numbers leave its x from the log alone
    _write_log(tmp_path / "elsewhere" / "gone", [_iteration(i, kl=False) for i in range(2)])
    row |= {"iterations": 2, "chunk_env_steps": 200}
    _write_csv(tmp_path / "push" / PROGRESS_FILENAME, [row])
    drawn = plot_relay(tmp_path / "push", tmp_path / "out" / "curves.png", log_roots=[tmp_path / "elsewhere"])
    assert drawn.iteration_logs == {"gone": tmp_path / "elsewhere" / "gone" / ITERATIONS_FILENAME}
    (std,) = drawn.find("action_std", "action_std", source="iterations", old=True)
    np.testing.assert_allclose(std.env_steps, [900, 1000])
    np.testing.assert_allclose(std.values, [0.5, 0.49])


def test_relay_plot_cli_errors_name_the_missing_file(tmp_path, capsys):
    assert relay_main(["plot", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and str(tmp_path / "nowhere") in err
    (tmp_path / "empty").mkdir()
    assert relay_main(["plot", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(tmp_path / "empty" / PROGRESS_FILENAME) in err
    (tmp_path / "empty" / PROGRESS_FILENAME).write_text("date_utc,gait\n")
    assert relay_main(["plot", str(tmp_path / "empty")]) == 2
    assert "holds no hand-over rows" in capsys.readouterr().err


def test_relay_plot_cli_on_the_committed_relays(tmp_path, capsys):
    """policies/pump and policies_stale/push (2026-12-15, all rows noted) with their logs under benchmarks/results/."""
    for folder in (REPO / "policies" / "pump", REPO / "policies_stale" / "push"):
        out = tmp_path / f"relay_{folder.name}.png"
        assert relay_main(["plot", str(folder), "--out", str(out)]) == 0
        assert str(out) in capsys.readouterr().out
        _png_size(out)
    # policies/pump: the 2026-12-15 relay (noted: the observation bug) and the fresh relay of 2026-12-23 after it
    drawn = plot_relay(REPO / "policies" / "pump", tmp_path / "pump.png")
    progress = REPO / "policies" / "pump" / PROGRESS_FILENAME
    with progress.open(newline="") as file:
        noted = [bool(r.get("note")) for r in csv.DictReader(file)]
    assert len(drawn.iteration_logs) == len(noted) and any(noted) and not all(noted)
    for old in (True, False):
        (length,) = drawn.find("episode_length", "mean_episode_length_s", old=old)
        rows = [i for i, n in enumerate(noted) if n == old]
        np.testing.assert_array_equal(length.values, np.array(_csv_column(progress, "mean_episode_length_s"))[rows])
        np.testing.assert_array_equal(length.env_steps, np.array(_csv_column(progress, "total_env_steps"))[rows])

"""benchmarks.ab_report: one row per arm from its iterations.jsonl, settled window vs the last 10."""

from __future__ import annotations

import json

import pytest

from benchmarks.ab_report import load_arms, main, summary_rows


def _arm(folder, name, spec, lengths, speed):
    arm = folder / name
    arm.mkdir(parents=True)
    (arm / "arm.txt").write_text(f"{spec} rc=0\n")
    with open(arm / "iterations.jsonl", "w") as file:
        for it, steps in enumerate(lengths):
            line = {"iteration": it, "env_steps": 1000, "mean_episode_length_steps": steps,
                    "losses": {"value": 10.0 - it * 0.1},
                    "episode": {"Motion/move_forward_speed": speed, "Motion/move_tracking": 0.5}}
            file.write(json.dumps(line) + "\n")
        file.write('{"iteration": 99, "env_ste')  # a line torn by a killed process is skipped


def test_rows_per_arm_read_the_settled_and_the_last_window(tmp_path):
    _arm(tmp_path, "pump_new", "pump_new:pump", [100 + 5 * i for i in range(40)], 0.3)
    _arm(tmp_path, "pump_old", "pump_old:pump:ppo.learning_rate=1e-3;normalizer_warmup=false", [100] * 40, 0.0)
    arms = load_arms(tmp_path)
    assert arms["pump_old"]["gait"] == "pump" and len(arms["pump_new"]["rows"]) == 40
    rows = {r["arm"]: r for r in summary_rows(arms)}
    new, old = rows["pump_new"], rows["pump_old"]
    # iterations 15-24 and the last 10, in seconds (50 Hz): (100 + 5 * 19.5) * 0.02 and (100 + 5 * 34.5) * 0.02
    assert new["settled_episode_length_s"] == pytest.approx(3.95)
    assert new["last_episode_length_s"] == pytest.approx(5.45)
    assert old["settled_episode_length_s"] == pytest.approx(2.0) == old["last_episode_length_s"]
    assert new["last_move_forward_speed"] == pytest.approx(0.3) and old["last_move_forward_speed"] == 0.0
    assert new["env_steps"] == 40_000


def test_main_writes_the_table_csv_and_figure(tmp_path, capsys):
    _arm(tmp_path, "push_new", "push_new:push", [50] * 30, 0.5)
    main([str(tmp_path)])
    assert (tmp_path / "ab_summary.csv").is_file() and (tmp_path / "ab_curves.png").stat().st_size > 0
    assert "| push_new | push | 30 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main([str(tmp_path / "push_new")])  # a folder without arm folders

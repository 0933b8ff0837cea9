"""benchmarks.ab_report: one row per arm from its iterations.jsonl, settled window vs the last 10."""

from __future__ import annotations

import json

import pytest

from benchmarks.ab_report import handover_rows, load_arms, main, summary_rows


def _arm(folder, name, spec, lengths, speed):
    arm = folder / name
    arm.mkdir(parents=True)
    (arm / "arm.txt").write_text(f"{spec} rc=0\n")
    with open(arm / "iterations.jsonl", "w") as file:
        for it, steps in enumerate(lengths):
            line = {"iteration": it, "env_steps": 1000, "mean_episode_length_steps": steps,
                    "losses": {"value": 10.0 - it * 0.1},
                    "episode": {"Motion/move_forward_speed": speed, "Motion/move_tracking": 0.5,
                                "Motion/move_speed_command_slope": 2 * speed}}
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
    # whether the speed follows the command (a command-blind skater reads ~0 here whatever its speed ratio)
    assert new["last_move_speed_command_slope"] == pytest.approx(0.6) and old["last_move_speed_command_slope"] == 0.0
    assert new["env_steps"] == 40_000


def test_main_writes_the_table_csv_and_figure(tmp_path, capsys):
    _arm(tmp_path, "push_new", "push_new:push", [50] * 30, 0.5)
    main([str(tmp_path)])
    assert (tmp_path / "ab_summary.csv").is_file() and (tmp_path / "ab_curves.png").stat().st_size > 0
    assert "| push_new | push | 30 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main([str(tmp_path / "push_new")])  # a folder without arm folders


def test_arms_that_handed_over_get_their_per_command_reading(tmp_path, capsys):
    _arm(tmp_path, "push_a", "push_a:push", [50] * 30, 0.5)
    _arm(tmp_path, "push_plain", "push_plain:push", [50] * 30, 0.5)  # no relay folder: no hand-over line
    relay = tmp_path / "push_a" / "relay"
    relay.mkdir()
    columns = {"hand_over": ["1", "2"], "eval_speed_rises": ["1", "0"]}
    for command, speed in (("0.10", 0.12), ("0.20", 0.09), ("0.30", 0.47)):
        columns |= {f"eval_survival_{command}": ["1.0", "1.0"], f"eval_speed_{command}": ["0.0", str(speed)],
                    f"eval_e_v_{command}": ["0.1", "0.05"], f"eval_single_support_{command}": ["0", "0.3"]}
    header = list(columns)
    lines = [",".join(header)] + [",".join(columns[k][i] for k in header) for i in range(2)]
    (relay / "progress.csv").write_text("\n".join(lines) + "\n")

    (row,) = handover_rows(tmp_path)
    assert row["arm"] == "push_a" and row["hand_over"] == "2" and row["headline"] == "survival"  # the last row
    assert row["commands"] == ["0.10", "0.20", "0.30"] and row["speed_0.20"] == "0.09"
    assert row["speed_rises"] == "0" and row["single_support"] == pytest.approx(0.3)
    main([str(tmp_path)])
    assert "| push_a | 2 | 0.10: 0.12 / 0.05 / 1.00, 0.20: 0.09 / 0.05 / 1.00" in capsys.readouterr().out
    assert (tmp_path / "ab_handover.csv").read_text().splitlines()[1].startswith("push_a,2,survival")

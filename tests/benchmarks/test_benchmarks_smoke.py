"""CPU smoke run of the throughput sweep and the env-only benchmark: CSV columns, positive finite rates, the PNG."""

from __future__ import annotations

import csv
import math

import pytest
import torch
import warp as wp

from benchmarks.common import COLUMNS, BenchmarkRow, failure_status
from benchmarks.env_step import EnvStepArgs, run_env_step
from benchmarks.report import PAPER_STEPS_PER_S, check_targets, format_verdict, read_csv
from benchmarks.throughput import ThroughputArgs, run_throughput

RATE_COLUMNS = ("env_steps_per_s", "train_env_steps_per_s")


def assert_rate(value: float, name: str) -> None:
    """Assert a measured rate is positive and finite."""
    assert math.isfinite(value) and value > 0.0, f"{name} = {value}"


@pytest.mark.slow
def test_throughput_sweep_cpu_smoke(tmp_path):
    args = ThroughputArgs(
        device="cpu", wheel_models=("sphere", "slices:1"), worlds=(2,), env_steps=3, warmup=1, stats_steps=2,
        train_iterations=1, train_warmup=0, num_steps_per_env=2, out_dir=tmp_path, tag="smoke", figure_worlds=2,
    )
    rows, csv_path, png_path = run_throughput(args)

    assert csv_path == tmp_path / "smoke_throughput.csv"
    with csv_path.open(newline="") as handle:
        records = list(csv.DictReader(handle))
    assert tuple(records[0].keys()) == COLUMNS
    assert [(r["wheel_model"], r["num_worlds"]) for r in records] == [("sphere", "2"), ("slices:1", "2")]
    for record in records:
        assert record["status"] == "ok", record["status"]
        assert record["device_name"] == "cpu" and record["tag"] == "smoke"
        for name in RATE_COLUMNS:
            assert_rate(float(record[name]), name)
        # the wheels carry the robot, so there are contacts every step; a pyramidal-cone contact is 4 constraint
        # rows (condim 3), and the only other rows are joint limits (at most one per side of the 23 joints)
        contacts, constraint_rows = float(record["contacts_mean"]), float(record["constraint_rows_mean"])
        assert contacts >= 1.0
        assert 4.0 * contacts <= constraint_rows <= 4.0 * contacts + 2 * 23
        assert math.isnan(float(record["gpu_mem_gib"]))  # CPU: no GPU memory
        assert int(record["num_steps_per_env"]) == 2 and int(record["train_iterations"]) == 1
        # the iteration splits into rollout + update, and the discriminator's epochs are part of the update
        assert 0.0 < float(record["train_disc_update_s"]) < float(record["train_update_s"])
        assert float(record["train_update_s"]) < float(record["train_iteration_s"])
    assert png_path is not None and png_path.is_file() and png_path.stat().st_size > 10_000

    # the CSV reads back into the same rows, and the verdict (no slices:9 here) says "n/a", not PASS/FAIL
    for read, written in zip(read_csv(csv_path), rows, strict=True):
        for name in COLUMNS:
            a, b = getattr(read, name), getattr(written, name)
            assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), name
    checks = check_targets(rows, num_worlds=2)
    assert all(c.passed is None for c in checks)
    assert "n/a" in format_verdict(checks)


@pytest.mark.slow
def test_env_step_cpu_smoke(tmp_path):
    args = EnvStepArgs(device="cpu", wheel_model="sphere", worlds=(2,), env_steps=3, warmup=1, stats_steps=1,
                       out_dir=tmp_path, tag="smoke")
    rows, csv_path = run_env_step(args)
    assert csv_path.is_file()
    (row,) = rows
    assert row.status == "ok", row.status
    assert_rate(row.env_steps_per_s, "env_steps_per_s")
    assert math.isnan(row.train_env_steps_per_s)


@pytest.mark.slow
def test_failed_configuration_is_recorded_and_sweep_continues(tmp_path):
    args = ThroughputArgs(device="cpu", wheel_models=("slices:0", "sphere"), worlds=(2,), env_steps=2, warmup=0,
                          stats_steps=0, train_iterations=0, out_dir=tmp_path, tag="fail")
    rows, csv_path, _ = run_throughput(args)
    assert rows[0].wheel_model == "slices:0" and rows[0].status.startswith("error: ValueError")
    assert rows[1].status == "ok"
    assert [r.wheel_model for r in read_csv(csv_path)] == ["slices:0", "sphere"]


def test_verdict_against_hand_made_rows():
    def row(wheel: str, slices: float, env: float, train: float, *, kind: str = "env", worlds: int = 4096
            ) -> BenchmarkRow:
        return BenchmarkRow(tag="t", device_name="gpu", date="d", wheel_model=wheel, slices=slices, num_worlds=worlds,
                            env_steps_per_s=env, train_env_steps_per_s=train, kind=kind)

    rows = [row("slices:1", 1, 600_000.0, 300_000.0), row("slices:9", 9, 550_000.0, 240_000.0),
            row("slices:15", 15, 300_000.0, 200_000.0), row("slices:9", 9, 600_000.0, float("nan"), kind="bare"),
            row("slices:9", 9, 700_000.0, 520_000.0, worlds=16384),
            row("slices:9", 9, 950_000.0, float("nan"), kind="bare", worlds=16384)]
    checks = {c.target.split(" >=")[0].split(" <=")[0]: c for c in check_targets(rows, num_worlds=4096)}
    assert checks["training env-steps/s at 9 slices"].passed is True  # 520k >= 500k at 16384 worlds
    assert checks["training env-steps/s at 9 slices"].where == "16384 worlds"
    assert checks["bare physics env-steps/s at 9 slices"].passed is True  # 950k >= 900k
    only_4096 = {c.target.split(" >=")[0]: c for c in check_targets(rows[:4], num_worlds=4096)}
    assert only_4096["training env-steps/s at 9 slices"].passed is False  # 240k < 500k
    assert only_4096["bare physics env-steps/s at 9 slices"].passed is False  # 600k < 900k
    # env / bare: 550k / 600k = 0.917 at 4096 beats 700k / 950k = 0.737 at 16384
    assert checks["env-only / bare physics at 9 slices"].value == pytest.approx(550 / 600)
    assert checks["env-only / bare physics at 9 slices"].passed is True
    assert checks["cost(15)/cost(1), env only"].value == pytest.approx(2.0)  # 600k / 300k
    assert checks["cost(15)/cost(1), env only"].passed is False
    assert checks["cost(15)/cost(1), training"].value == pytest.approx(1.5)  # 300k / 200k, at the bound
    assert checks["cost(15)/cost(1), training"].passed is True
    assert sorted(PAPER_STEPS_PER_S) == [1, 3, 9, 15]


def test_allocation_failures_are_classified_as_oom():
    statuses = []
    for allocate in (lambda: wp.empty((1 << 30, 1 << 20), dtype=wp.float32, device="cpu"),  # 4 PiB
                     lambda: torch.empty((1 << 30, 1 << 20), dtype=torch.float32)):
        with pytest.raises(RuntimeError) as caught:
            allocate()
        statuses.append(failure_status(caught.value))
    assert all(s.startswith("oom: RuntimeError: ") for s in statuses), statuses
    assert failure_status(ValueError("wheel model 'x'\nunknown")) == "error: ValueError: wheel model 'x' unknown"

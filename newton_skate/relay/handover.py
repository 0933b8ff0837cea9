"""The hand-over: turn a finished (or budget-stopped) training chunk into the relay's next state.

``handover(run_dir=logs/<gait>/<run>, out_dir=policies/<gait>)``:

1. picks the chunk's last checkpoint (``model_<it>.pt``), checks that the chunk continued the relay already in
   ``out_dir`` (same relay id; a fresh run may only start a new relay in an empty folder, or with ``force``);
2. runs the hand-over evaluation (``relay/evaluation.py``) on it;
3. writes ``state.pt`` (``checkpoints/relay_state.py``), ``policy.onnx`` + ``policy_contract.json``
   (``amp/export.py``, checked against torch with onnxruntime);
4. appends one row to ``progress.csv`` (``PROGRESS_COLUMNS``; training numbers are means over the chunk's last
   ``STATS_ITERATIONS`` iterations from ``iterations.jsonl``) and returns it.

GPU minutes: the chunk's share is ``gpu_minutes`` when given (the GPU script passes its measured wall clock,
start-up and compile included), otherwise the train process's wall clock (``relay_chunk.json``) plus the
hand-over's own time.
"""

from __future__ import annotations

import csv
import datetime
import json
import math
import os
import re
import shutil
import time
import uuid
from pathlib import Path

import numpy as np

from newton_skate.amp.iteration_log import read_iterations
from newton_skate.checkpoints.relay_state import (
    STATE_FILENAME,
    RelayStateError,
    read_state,
    state_from_checkpoint,
    write_state,
)

PROGRESS_FILENAME = "progress.csv"
CHUNK_FILENAME = "relay_chunk.json"
STATS_ITERATIONS = 10
"""Training numbers in progress.csv are means over this many last iterations of the chunk."""
PROGRESS_COLUMNS = (
    "date_utc", "gait", "gpu", "relay_id", "hand_over", "run", "iterations", "total_env_steps", "gpu_minutes",
    "chunk_iterations", "chunk_env_steps", "chunk_gpu_minutes", "chunk_startup_s", "num_envs", "env_steps_per_s",
    "sim_step_counter",
    "mean_episode_length_s", "mean_task_reward", "mean_style_reward", "d_ref_minus_d_pi", "style_share",
    "action_std", "learning_rate", "kl_first", "kl_last", "lr_min", "lr_max",
    "move_forward_speed", "move_speed_ratio", "move_tracking", "episode_forward_distance",
    "rest_start_fraction", "rest_start_move_forward_speed", "rest_start_move_speed_ratio",
    "rest_start_episode_forward_distance", "move_speed_command_slope", "low_command_speed_ratio", "value_loss",
    "overrides",
)
"""Fixed leading columns; ``term_<reason>`` (termination shares) and ``eval_*`` columns follow."""


def latest_checkpoint(run_dir: Path) -> Path:
    """The ``model_<it>.pt`` with the highest ``it`` in ``run_dir``."""
    found = [(int(m.group(1)), p) for p in Path(run_dir).glob("model_*.pt")
             if (m := re.fullmatch(r"model_(\d+)\.pt", p.name))]
    if not found:
        raise FileNotFoundError(f"{run_dir} holds no model_<it>.pt checkpoint (did the training chunk save one?)")
    return max(found)[1]


def training_columns(iterations: list[dict], control_dt: float, last: int = STATS_ITERATIONS) -> dict:
    """Means over the last ``last`` iterations: episode length [s], termination shares, rewards, D gap, std, lr."""
    tail = iterations[-last:]
    if not tail:
        return {}

    def mean(get):
        values = [v for it in tail if (v := get(it)) is not None and math.isfinite(v)]
        return float(np.mean(values)) if values else float("nan")

    def first(it: dict, *candidates):
        """The first present of (``"episode"``|``"losses"``, key) pairs; None if none is logged."""
        for group, key in candidates:
            value = it.get(group, {}).get(key)
            if value is not None:
                return value
        return None

    def gap(it: dict):
        if (value := first(it, ("episode", "AMP/D_gap"))) is not None:
            return value
        ref, pi = first(it, ("episode", "AMP/D_ref"), ("losses", "amp_d_ref")), \
            first(it, ("episode", "AMP/D_policy"), ("losses", "amp_d_pi"))
        return None if ref is None or pi is None else ref - pi

    row = {
        "mean_episode_length_s": mean(lambda it: it.get("mean_episode_length_steps")) * control_dt,
        # per-step means of living worlds (the learner's AMP/Reward log entries; older runs: PPO loss dict)
        "mean_task_reward": mean(lambda it: first(it, ("episode", "Reward/task_per_step"), ("losses", "task_reward"))),
        "mean_style_reward": mean(lambda it: first(it, ("episode", "AMP/style_reward_per_step"),
                                                   ("losses", "amp_reward"))),
        "d_ref_minus_d_pi": mean(gap),
        "style_share": mean(lambda it: first(it, ("episode", "Reward/style_share"))),
        "action_std": mean(lambda it: it.get("action_std")),
        "learning_rate": tail[-1].get("learning_rate", math.nan),
        # PPO's health: the KL before the first gradient step (~0) and at the end of the update (near desired_kl),
        # and the learning-rate range within an update (the logged rate is only where the last mini-batch left it)
        "kl_first": mean(lambda it: first(it, ("episode", "PPO/kl_first"))),
        "kl_last": mean(lambda it: first(it, ("episode", "PPO/kl_last"))),
        "lr_min": mean(lambda it: first(it, ("episode", "PPO/lr_min"))),
        "lr_max": mean(lambda it: first(it, ("episode", "PPO/lr_max"))),
        "env_steps_per_s": mean(lambda it: it["env_steps"] / max(it["collect_s"] + it["learn_s"], 1e-9)),
        # is it skating? (kernels/motion_log.py): a standing robot lives long but reads ~0 here
        "move_forward_speed": mean(lambda it: first(it, ("episode", "Motion/move_forward_speed"))),
        "move_speed_ratio": mean(lambda it: first(it, ("episode", "Motion/move_speed_ratio"))),
        "move_tracking": mean(lambda it: first(it, ("episode", "Motion/move_tracking"))),
        "episode_forward_distance": mean(lambda it: first(it, ("episode", "Motion/episode_forward_distance"))),
        # the same from rest only (moving starts coast on passive wheels, so only these show speed being made);
        # then whether the speed follows the command, and at the evaluations' commands (at most 0.5 m/s)
        **{key: mean(lambda it, key=key: first(it, ("episode", f"Motion/{key}")))
           for key in ("rest_start_fraction", "rest_start_move_forward_speed", "rest_start_move_speed_ratio",
                       "rest_start_episode_forward_distance", "move_speed_command_slope", "low_command_speed_ratio")},
        "value_loss": mean(lambda it: first(it, ("losses", "value"), ("losses", "value_function"))),
    }
    names = dict.fromkeys(k for it in tail for k in it.get("episode", {}) if k.startswith("Episode_Termination/"))
    for key in names:
        row["term_" + key.split("/", 1)[1]] = mean(lambda it, key=key: it.get("episode", {}).get(key))
    return row


def append_progress(path: Path, row: dict) -> None:
    """Append ``row`` to the CSV at ``path``; if it brings new columns, rewrite the file with the union header."""
    path = Path(path)
    rows = []
    header: list[str] = []
    if path.is_file():
        with path.open(newline="") as file:
            reader = csv.DictReader(file)
            header = list(reader.fieldnames or [])
            rows = list(reader)
    for key in row:
        if key not in header:
            header.append(key)
    rows.append({k: _csv_value(v) for k, v in row.items()})
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=header, restval="")
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def _csv_value(value):
    if isinstance(value, float):
        return f"{value:.6g}"
    return value


def gpu_name(device: str) -> str:
    """The accelerator's model name (``cpu`` on CPU)."""
    if not str(device).startswith("cuda"):
        return "cpu"
    import torch

    return torch.cuda.get_device_name(torch.device(device))


def handover(*, run_dir: str | Path, out_dir: str | Path, gpu_minutes: float | None = None,
             checkpoint: str | Path | None = None, device: str | None = None, trials: int = 16,
             time_scale: float = 1.0, with_optimizer: bool = False, force: bool = False,
             evaluate: bool = True, quiet: bool = False) -> dict:
    """Hand the chunk in ``run_dir`` over to ``out_dir`` (module docstring); return the progress row."""
    started = time.perf_counter()
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    config_path = run_dir / "config.json"
    if not config_path.is_file():
        raise FileNotFoundError(f"{config_path} does not exist: {run_dir} is not a train.py run folder")
    if gpu_minutes is not None and not (math.isfinite(gpu_minutes) and gpu_minutes >= 0):
        raise ValueError(f"gpu_minutes must be finite and >= 0, got {gpu_minutes}")
    config = json.loads(config_path.read_text())
    contract = config["contract"]
    gait = contract["gait"]
    checkpoint = Path(checkpoint) if checkpoint is not None else latest_checkpoint(run_dir)
    chunk_path = run_dir / CHUNK_FILENAME
    chunk = json.loads(chunk_path.read_text()) if chunk_path.is_file() else {}
    resumed = chunk.get("resumed_from") or {}
    previous = resumed.get("relay")

    # the chunk must continue the relay that is in out_dir (or start one in an empty folder)
    check_can_hand_over(out_dir, resumed, force)

    # read (and check) the checkpoint before the evaluation spends time on it; the relay totals come at the end
    state, optimizers = state_from_checkpoint(checkpoint, contract=contract, config=config.get("learner"), relay={})
    # only the iterations the checkpoint contains (a crashed chunk may have logged a few past its last save)
    iterations = [it for it in read_iterations(run_dir) if it.get("iteration", -1) < state["iteration"]]
    device = device or config.get("device") or "cpu"
    evaluation = None
    if evaluate:
        from newton_skate.eval.evaluation import trained_sim_options
        from newton_skate.relay.evaluation import handover_evaluation

        # under the simulator the chunk trained in (its --set sim. overrides), like the env it trained in
        evaluation = handover_evaluation(gait, checkpoint, device=device, trials=trials, time_scale=time_scale,
                                         wheel_model=contract["wheel_model"],
                                         sim_options=trained_sim_options(Path(checkpoint)))

    engine = evaluation["engine"] if evaluation is not None else None
    if engine is None or engine.runner is None:  # no evaluation: a one-world env only to load the policy
        from newton_skate.eval.newton_engine import NewtonEngine

        engine = NewtonEngine(gait, checkpoint=checkpoint, wheel_model=contract["wheel_model"], device=device,
                              record_dir=None, progress=False)
        engine.load_policy(engine.make_env(1, 1.0))

    chunk_env_steps = int(sum(it.get("env_steps", 0) for it in iterations))
    if gpu_minutes is None:
        gpu_minutes = (chunk.get("train_wall_s", 0.0) + (time.perf_counter() - started)) / 60.0
    prev = previous or {}
    relay = {
        "id": prev.get("id") or uuid.uuid4().hex[:12],
        "hand_overs": int(prev.get("hand_overs", 0)) + 1,
        "total_env_steps": int(prev.get("total_env_steps", 0)) + chunk_env_steps,
        "gpu_minutes": float(prev.get("gpu_minutes", 0.0)) + float(gpu_minutes),
        "last_run": run_dir.name,
        "last_checkpoint": checkpoint.name,
        "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    state["relay"] = relay
    from newton_skate.amp.export import check_onnx_matches_torch, export_policy

    # export and check first, beside the folder: a failed check leaves the relay as it was, not a new ONNX and
    # state without their progress row
    staging = out_dir / ".handover_staging"
    shutil.rmtree(staging, ignore_errors=True)
    try:
        exported = export_policy(engine.runner, staging, contract)
        onnx_error = check_onnx_matches_torch(exported.onnx_path, engine.runner)
        write_state(out_dir, state, optimizers if with_optimizer else None)
        for path in (exported.onnx_path, exported.contract_path):
            os.replace(path, out_dir / path.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)

    row = {
        "date_utc": relay["date_utc"],
        "gait": gait,
        "gpu": chunk.get("gpu") or gpu_name(device),
        "relay_id": relay["id"],
        "hand_over": relay["hand_overs"],
        "run": run_dir.name,
        "iterations": state["iteration"],
        "total_env_steps": relay["total_env_steps"],
        "gpu_minutes": relay["gpu_minutes"],
        "chunk_iterations": len(iterations),
        "chunk_env_steps": chunk_env_steps,
        "chunk_gpu_minutes": float(gpu_minutes),
        "num_envs": config.get("num_envs"),
        "chunk_startup_s": chunk.get("startup_s", math.nan),
        "sim_step_counter": state["sim_step_counter"],
        "overrides": " ".join(state.get("overrides") or []),
    }
    row.update(training_columns(iterations, contract["control_dt"]))
    if evaluation is not None:
        from newton_skate.relay.evaluation import evaluation_columns

        row.update(evaluation_columns(gait, evaluation))
    row["onnx_max_abs_error"] = onnx_error
    row["handover_s"] = time.perf_counter() - started
    ordered = {k: row[k] for k in PROGRESS_COLUMNS if k in row} | {k: v for k, v in row.items()
                                                                   if k not in PROGRESS_COLUMNS}
    append_progress(out_dir / PROGRESS_FILENAME, ordered)
    if not quiet:
        print(format_row(ordered), flush=True)
    return ordered


def format_row(row: dict) -> str:
    """The progress row as aligned ``key: value`` lines (what the hand-over prints)."""
    width = max(len(k) for k in row)
    lines = [f"[newton-skate] hand-over {row.get('gait')} #{row.get('hand_over')} -> progress.csv"]
    lines += [f"  {k:<{width}}  {_csv_value(v)}" for k, v in row.items()]
    return "\n".join(lines)


def process_wall_s() -> float:
    """Seconds since this process started (Linux ``/proc``; elsewhere since ``newton_skate.cli`` was
    imported): interpreter start-up, imports and Warp's compile are part of a chunk's GPU time."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        boot = next(int(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime"))
        import os

        return time.time() - (boot + ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, StopIteration):
        from newton_skate.cli import PROCESS_START

        return time.time() - PROCESS_START


def check_can_hand_over(out_dir: str | Path, resumed: dict | None, force: bool = False) -> None:
    """Before training: raise if the chunk could not be handed over to ``out_dir`` (another relay lives there)."""
    out_dir = Path(out_dir)
    if force or not (out_dir / STATE_FILENAME).is_file():
        return
    existing = read_state(out_dir)["relay"]
    previous = (resumed or {}).get("relay")
    if previous is None or previous.get("id") != existing.get("id"):
        raise RelayStateError(
            f"{out_dir} holds relay {existing.get('id')} (hand-over {existing.get('hand_overs')}); this run "
            f"{'starts fresh' if previous is None else 'continues relay ' + str(previous.get('id'))}: pass "
            f"--resume {out_dir} to continue it, hand over to an empty folder, or replace it (relay handover --force)"
        )


def start_chunk(log_dir: str | Path, runner, env, resumed: dict | None) -> dict:
    """Write ``relay_chunk.json`` before training: what the chunk resumed from, its device and size."""
    chunk = {
        "started_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "resumed_from": resumed,
        "start_iteration": int(runner.iterations_done),
        "start_sim_step_counter": int(runner.sim_step_counter),
        "device": str(env.device),
        "gpu": gpu_name(str(env.device)),
        "num_envs": int(env.num_envs),
        "startup_s": process_wall_s(),
    }
    _write_json(Path(log_dir) / CHUNK_FILENAME, chunk)
    return chunk


def finish_chunk(log_dir: str | Path, chunk: dict, runner, *, train_wall_s: float) -> dict:
    """Add the chunk's end (iterations, counter, wall clock since process start) to ``relay_chunk.json``."""
    chunk = dict(chunk, end_iteration=int(runner.iterations_done), end_sim_step_counter=int(runner.sim_step_counter),
                 train_wall_s=float(train_wall_s))
    _write_json(Path(log_dir) / CHUNK_FILENAME, chunk)
    return chunk


def _write_json(path: Path, value: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=2, default=str) + "\n")
    tmp.replace(path)

"""The hand-over evaluation: a fast subset of the paper's velocity protocols, all trials in one batched Newton env.

- Pump Glide (``pump``): v_cmd = 0.10, 0.30, 0.50 m/s, 16 trials each by default; 3 s at zero, then the command,
  20 s horizon (the paper's sweep protocol, ``eval/protocols.py: pump-sweep``); per command the completion rate
  (trials that reach 20 s), tilt RMS [rad] and e_v = mean |v - v_cmd| of the filtered forward speed over the
  moving part (after the 3 s hold), beside the mean forward speed reached and the distance travelled.
- Push Glide (``push``): v_cmd = 0.1, 0.2, 0.3, 0.4, 0.5 m/s (the paper's Push table), same trials and horizon (each
  gait's ``GaitEntry.handover_commands``); survival (trials that reach 20 s) and
  e_v over the paper's stable window (8 s after the command onset, 11-20 s), tilt RMS as well. The paper's Push
  table is a MuJoCo test; the hand-over runs Newton only (fast); ``evaluate.py --gait push`` is the full one.

Every command is flagged ``moving`` when the mean speed reaches half of it (``eval/protocols.py: is_moving``), and
the whole evaluation ``not_moving`` when none is: a standing robot scores Pump completion ~1 and a Push e_v below
the paper's, so a hand-over row is never read by completion and e_v alone. A moved-at command is also flagged
``coasting`` when its speed falls through the window faster than the glide loss allows (``is_coasting``: one push
and a glide, as the Push policy of 2026-12-24 did), with the window's speed trend beside it; and the row says
whether the mean speed rises from each command to the next (``eval_speed_rises``, ``speed_order_breaks``).

48 (Pump) or 80 (Push) worlds x 1000 control steps; ``time_scale`` < 1 shortens every duration (CPU tests). The
reductions are ``eval/protocols.py``'s, so the numbers equal those of the full evaluation's rows for the same commands.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from newton_skate.eval.protocols import (
    PUSH_STABLE_DELAY,
    STABILISE_TIME,
    ProtocolOptions,
    _velocity_protocol,
    speed_step_plan,
)

HANDOVER_TRIALS = 16


def handover_evaluation(gait: str, policy: str | Path | None, *, device: str = "cpu", trials: int = HANDOVER_TRIALS,
                        time_scale: float = 1.0, wheel_model: str = "slices:9", seed: int = 0,
                        engine=None, stochastic: bool = False, sim_options: dict | None = None) -> dict:
    """Run the hand-over protocol on ``policy`` (relay folder, ``state.pt`` or rsl-rl checkpoint; None: untrained).

    Returns ``{"per_command": {"0.10": {"completion_rate", "tilt_rms_rad", "e_v", "mean_survival_s"}, ...},
    "trials", "time_scale", "wall_s", "engine"}`` (``engine`` is the ``NewtonEngine`` itself, for the export).
    ``sim_options``: ``SimConfig`` fields of the evaluation's simulator (the ``sim.`` overrides the policy trained
    with; none: the defaults).
    """
    from newton_skate.eval.newton_engine import NewtonEngine
    from newton_skate.tasks import GAITS

    if gait not in GAITS:
        raise ValueError(f"unknown gait {gait!r}; choose one of {', '.join(GAITS)}")
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    if not (math.isfinite(time_scale) and time_scale > 0):
        raise ValueError(f"time_scale must be > 0, got {time_scale}")
    start = time.perf_counter()
    if engine is None:
        engine = NewtonEngine(gait, checkpoint=None if policy is None else Path(policy), wheel_model=wheel_model,
                              device=device, seed=seed, record_dir=None, progress=False, stochastic=stochastic,
                              sim_options=sim_options)
    options = ProtocolOptions(trials=trials, time_scale=time_scale, seed=seed, record_worlds=0)
    commands = GAITS[gait].handover_commands
    plan = speed_step_plan(f"{gait}-handover", commands, trials, options)
    delay = STABILISE_TIME + (PUSH_STABLE_DELAY if GAITS[gait].handover_steady_delay else 0.0)
    result = _velocity_protocol(engine, plan, commands, trials, delay * time_scale, options)
    per_command = {}
    for key, stats in result["per_command"].items():
        per_command[key] = {
            "completion_rate": stats["completion_rate"],
            "tilt_rms_rad": math.radians(stats["tilt_rms_deg"]),
            "e_v": stats["e_v"],
            "mean_survival_s": stats["duration"]["mean"],
            "mean_speed": stats["speed"]["mean"],
            "travel_distance_m": stats["travel_distance"]["mean"],
            "moving": stats["moving"],
            "speed_trend": stats["speed_trend"]["mean"],
            "coasting": stats["coasting"],
            "single_support_fraction": stats["single_support_fraction"]["mean"],
            "double_support_fraction": stats["double_support_fraction"]["mean"],
        }
    return {"per_command": per_command, "trials": trials, "time_scale": time_scale, "horizon_s": plan.duration,
            "not_moving": result["not_moving"], "speed_order_breaks": result["speed_order_breaks"],
            "wall_s": time.perf_counter() - start, "engine": engine}


def evaluation_columns(gait: str, evaluation: dict) -> dict[str, float]:
    """Flatten a hand-over evaluation into progress.csv columns (``eval_<GaitEntry.handover_headline>_<command>``:
    Pump's completion, Push's survival)."""
    from newton_skate.tasks import GAITS

    first = GAITS[gait].handover_headline
    row = {}
    for key, stats in evaluation["per_command"].items():
        row[f"eval_{first}_{key}"] = stats["completion_rate"]
        row[f"eval_tilt_rms_rad_{key}"] = stats["tilt_rms_rad"]
        row[f"eval_e_v_{key}"] = stats["e_v"]
        row[f"eval_speed_{key}"] = stats["mean_speed"] if stats["mean_speed"] is not None else math.nan
        row[f"eval_distance_m_{key}"] = stats["travel_distance_m"]
        row[f"eval_speed_trend_{key}"] = stats["speed_trend"]
        # Push Glide alternates single supports; a pump or a glide keeps both skates down (double support ~1)
        row[f"eval_single_support_{key}"] = stats["single_support_fraction"]
        row[f"eval_double_support_{key}"] = stats["double_support_fraction"]
    # a standing robot completes Pump trials and has e_v = v_cmd: the flag says whether it moved at all
    row["eval_moving_commands"] = sum(bool(stats["moving"]) for stats in evaluation["per_command"].values())
    row["eval_not_moving"] = int(evaluation["not_moving"])
    # one push and a glide also moves at a command: the window's speed trend says whether it kept propelling
    row["eval_coasting_commands"] = sum(bool(stats["coasting"]) for stats in evaluation["per_command"].values())
    # the paper's Push claim: the speed reached rises with the command (1), or stalls or falls somewhere (0)
    row["eval_speed_rises"] = int(not evaluation["speed_order_breaks"])
    row["eval_trials"] = evaluation["trials"]
    row["eval_time_scale"] = evaluation["time_scale"]
    row["eval_wall_s"] = evaluation["wall_s"]
    return row

"""``python -m newton_skate.relay show policies/<gait> [--json]``: a relay folder's state and progress.

A person gets a few lines and one short table (one row per hand-over: iterations, env steps, GPU minutes,
episode length, the hand-over evaluation's speed error and completion per command); ``--json`` prints one JSON
document with the state's summary and every progress.csv column, for scripts.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

STATE_KEYS = ("gait", "wheel_model", "iteration", "sim_step_counter", "learning_rate")
"""The relay state's scalar fields shown (the networks are not)."""


def read_progress(folder: Path) -> list[dict]:
    """progress.csv's rows with numbers as numbers (empty and ``nan`` cells as None); [] without the file."""
    path = folder / "progress.csv"
    if not path.is_file():
        return []
    with path.open(newline="") as file:
        return [{key: _number(value) for key, value in row.items()} for row in csv.DictReader(file)]


def _number(text: str | None):
    if text is None or text == "":
        return None
    for kind in (int, float):
        try:
            value = kind(text)
        except ValueError:
            continue
        return None if isinstance(value, float) and not math.isfinite(value) else value
    return text


def relay_summary(path: Path) -> dict:
    """``{"state": {...}, "progress": [row, ...]}`` of a relay folder or its ``state.pt``."""
    from newton_skate.checkpoints.relay_state import read_state

    state = read_state(path)
    folder = path if path.is_dir() else path.parent
    return {"state": {k: state[k] for k in STATE_KEYS} | {"relay": dict(state["relay"])},
            "progress": read_progress(folder)}


def format_json(summary: dict) -> str:
    """The summary as strict JSON (missing numbers are null)."""
    return json.dumps(summary, indent=2)


def row_commands(row: dict) -> tuple[str, list[str]]:
    """A progress.csv row's hand-over headline (``completion`` for Pump, ``survival`` for Push) and its commands as
    written in the column names ("0.10", ...), in column order."""
    first = "completion" if any(k.startswith("eval_completion_") for k in row) else "survival"
    return first, [k.removeprefix(f"eval_{first}_") for k in row if k.startswith(f"eval_{first}_")]


def format_table(path: Path, summary: dict) -> str:
    """A few lines about the state, then one row per hand-over."""
    state, relay, rows = summary["state"], summary["state"]["relay"], summary["progress"]
    gpu_minutes = relay.get("gpu_minutes")
    lines = [
        f"{path}: {state['gait']} relay {relay.get('id')}, wheel model {state['wheel_model']}",
        f"  iteration {state['iteration']}, {relay.get('hand_overs')} hand-over(s), "
        f"{_millions(relay.get('total_env_steps'))} env steps, "
        f"{'?' if gpu_minutes is None else f'{gpu_minutes:.1f}'} GPU minutes, curriculum step "
        f"{state['sim_step_counter']:,}, learning rate {state['learning_rate']:.2e}",
        f"  last run {relay.get('last_run')} ({relay.get('date_utc')})",
    ]
    if not rows:
        return "\n".join([*lines, "  no progress.csv rows"])
    first, commands = row_commands(rows[0])
    at = "/".join(commands)  # the commanded forward speeds [m/s]
    header = ["#", "date (UTC)", "iteration", "env steps", "GPU min", "episode s", f"e_v m/s ({at})",
              f"{first} ({at})"]
    table = [header]
    for row in rows:
        table.append([
            str(row.get("hand_over")), str(row.get("date_utc", ""))[:16].replace("T", " "), str(row.get("iterations")),
            _millions(row.get("total_env_steps")), _fixed(row.get("gpu_minutes"), 1),
            _fixed(row.get("mean_episode_length_s"), 2),
            "/".join(_fixed(row.get(f"eval_e_v_{c}"), 2) for c in commands),
            "/".join(_fixed(row.get(f"eval_{first}_{c}"), 2) for c in commands),
        ])
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines.append("")
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in table]
    notes = sorted({row["note"] for row in rows if row.get("note")})
    lines += [f"note: {note}" for note in notes]
    lines.append("(every column: --json, or progress.csv beside the state)")
    return "\n".join(lines)


def _millions(value) -> str:
    return "?" if value is None else f"{value / 1e6:.1f}M"


def _fixed(value, digits: int) -> str:
    return "–" if value is None else f"{value:.{digits}f}"

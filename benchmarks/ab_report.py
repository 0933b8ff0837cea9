"""Report of a side-by-side A/B (``benchmarks/gpu_ab.sh``): one row per arm, curves per gait.

    python -m benchmarks.ab_report benchmarks/results/<stamp>_ab

Reads ``<dir>/<arm>/iterations.jsonl`` (+ ``arm.txt``: the spec) and writes ``<dir>/ab_summary.csv`` and
``<dir>/ab_curves.png``; prints a Markdown table. Arms that handed over (``<arm>/relay/progress.csv``) get a second
table and ``<dir>/ab_handover.csv``: the last hand-over's speed, e_v and completion or survival per command, and
whether the speed rises with the command (the paper's Push claim). Per arm: iterations, env steps, the settled
window (iterations 15-24, past the episode-length fill) and the last 10 iterations of episode length, move-phase
forward speed, speed ratio and tracking, the slope of speed on command and the speed ratio at the evaluations'
commands (at most 0.5 m/s; ``kernels/motion_log.py``), forward distance per episode, value loss, KL and the style
reward: a standing robot lives long but reads ~0 in the motion columns, so episode length is never read alone.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from benchmarks.learning_smoke import PANELS, SIGNALS, rows_from_iterations, window_means
from benchmarks.learning_smoke import write_figure as draw

SETTLE, WINDOW = 15, 10


def load_arms(folder: Path) -> dict[str, dict]:
    """Arm name -> {"spec", "gait", "rows"} for every arm folder with an ``iterations.jsonl``."""
    from newton_skate.amp.iteration_log import read_iterations
    from newton_skate.sim.config import SimConfig

    control_dt = SimConfig(num_worlds=1).control_dt
    arms = {}
    for arm_dir in sorted(p for p in folder.iterdir() if p.is_dir()):
        rows = rows_from_iterations(read_iterations(arm_dir), control_dt)
        spec_file = arm_dir / "arm.txt"
        text = spec_file.read_text().strip() if spec_file.is_file() else arm_dir.name
        spec = text.split()[0]  # "name:gait[:KEY=VALUE,...] rc=N"
        gait = spec.split(":")[1] if ":" in spec else "?"
        arms[arm_dir.name] = {"spec": spec, "gait": gait, "rows": rows}
    return arms


def summary_rows(arms: dict[str, dict]) -> list[dict]:
    out = []
    for name, arm in arms.items():
        rows = arm["rows"]
        row = {"arm": name, "gait": arm["gait"], "spec": arm["spec"], "iterations": len(rows),
               "env_steps": rows[-1]["env_steps"] if rows else 0}
        if len(rows) >= SETTLE + WINDOW:
            for label, means in (("settled", window_means(rows, SETTLE, SETTLE + WINDOW)),
                                 ("last", window_means(rows, -WINDOW, None))):
                row.update({f"{label}_{k}": v for k, v in means.items()})
        out.append(row)
    return out


def markdown(rows: list[dict]) -> str:
    keys = ("episode_length_s", "move_forward_speed", "move_speed_ratio", "rest_start_move_speed_ratio",
            "move_tracking", "move_speed_command_slope", "low_command_speed_ratio", "episode_forward_distance",
            "rest_start_episode_forward_distance", "value_loss", "kl_last", "style_reward_per_step")
    head = "| arm | gait | it | " + " | ".join(f"{k} (15-24 → last 10)" for k in keys) + " |"
    lines = [head, "|" + "---|" * (3 + len(keys))]
    for row in rows:
        cells = [f"{row.get('settled_' + k, float('nan')):.3g} → {row.get('last_' + k, float('nan')):.3g}"
                 for k in keys]
        lines.append(f"| {row['arm']} | {row['gait']} | {row['iterations']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def handover_rows(folder: Path) -> list[dict]:
    """Per arm with a relay folder: its last hand-over row's per-command speed, e_v and headline (completion or
    survival), plus ``speed_rises`` and ``single_support`` (mean over the commands)."""
    from newton_skate.relay.show import row_commands

    out = []
    for progress in sorted(folder.glob("*/relay/progress.csv")):
        with progress.open(newline="") as file:
            rows = list(csv.DictReader(file))
        if not rows:
            continue
        last = rows[-1]
        headline, commands = row_commands(last)
        commands = [c for c in commands if last[f"eval_{headline}_{c}"] != ""]  # a union header's empty cells
        supports = [float(last[f"eval_single_support_{c}"]) for c in commands if last.get(f"eval_single_support_{c}")]
        out.append({"arm": progress.parent.parent.name, "hand_over": last.get("hand_over", ""), "headline": headline,
                    "commands": commands, "speed_rises": last.get("eval_speed_rises", ""),
                    "single_support": sum(supports) / len(supports) if supports else float("nan"),
                    **{f"{field}_{c}": last.get(f"eval_{column}_{c}", "") for c in commands
                       for field, column in (("speed", "speed"), ("e_v", "e_v"), (headline, headline))}})
    return out


def handover_markdown(rows: list[dict]) -> str:
    """The hand-over table: one line per arm, each cell speed / e_v / headline at one command."""
    lines = ["| arm | hand-over | per command: speed m/s / e_v m/s / completion or survival | speed rises | "
             "single support |", "|---|---|---|---|---|"]
    for row in rows:
        headline = row["headline"]
        cells = ", ".join(f"{c}: {_short(row[f'speed_{c}'])} / {_short(row[f'e_v_{c}'])} / "
                          f"{_short(row[f'{headline}_{c}'])}" for c in row["commands"])
        lines.append(f"| {row['arm']} | {row['hand_over']} | {cells} | {row['speed_rises'] or '?'} | "
                     f"{row['single_support']:.2f} |")
    return "\n".join(lines)


def _short(value) -> str:
    try:
        return f"{float(value):.2f}"
    except (TypeError, ValueError):
        return "?"


def write_figure(arms: dict[str, dict], path: Path) -> None:
    """The learning gate's figure (``learning_smoke.write_figure``) with one line per arm and the value loss."""
    results: dict[str, dict[str, list[dict]]] = {}
    for name, arm in arms.items():
        results.setdefault(arm["gait"], {})[name] = arm["rows"]
    panels = (*PANELS[:4], ("value_loss", "value loss"), PANELS[4])
    draw(dict(sorted(results.items())), path, panels=panels)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0] in ("-h", "--help"):
        print(__doc__.split("\n\n")[1] if argv and argv[0] in ("-h", "--help") else
              "usage: python -m benchmarks.ab_report DIR", file=sys.stderr if len(argv) != 1 else sys.stdout)
        raise SystemExit(0 if argv and argv[0] in ("-h", "--help") else 2)
    folder = Path(argv[0])
    arms = load_arms(folder)
    if not arms:
        raise SystemExit(f"error: {folder} holds no arm folders with iterations.jsonl")
    rows = summary_rows(arms)
    fields = list(dict.fromkeys(k for row in rows for k in row))
    with open(folder / "ab_summary.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    write_figure(arms, folder / "ab_curves.png")
    print(markdown(rows))
    handovers = handover_rows(folder)
    if handovers:
        fields = list(dict.fromkeys(k for row in handovers for k in row if k != "commands"))
        with open(folder / "ab_handover.csv", "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=fields, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(handovers)
        print()
        print(handover_markdown(handovers))


if __name__ == "__main__":
    main()


__all__ = ["SIGNALS", "load_arms", "main", "summary_rows"]

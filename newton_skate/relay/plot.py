"""Learning curves of a relay: ``progress.csv`` (one point per hand-over) and the chunks' ``iterations.jsonl``.

``plot_relay(policies/<gait>)`` draws one figure per gait: one row per quantity (episode length, task/style reward,
PPO's KL, the discriminator gap, action std, learning rate, the hand-over evaluation), against the relay's env steps
(left column) and its GPU minutes (right column). Hand-over rows are markers; a chunk's iterations, when its log is
found, are a thin line under them. Rows with a ``note`` (e.g. trained with the observation bug) and their chunks are
drawn faded and dashed, labelled with the note, in series of their own (``Series.old``).

Where the iteration logs are: ``benchmarks/gpu_relay.sh`` returns each chunk's log as ``logs/relay/<run>/`` (the
``run`` column), and committed windows keep them as ``benchmarks/results/<window>/<run>/``; both are searched below
the checkout that holds ``policies/<gait>``, then any ``log_roots`` given. Each relay (``relay_id``) counts its env
steps and GPU minutes from zero, so a fresh relay starts again at the left edge, over the old one.

Per-iteration GPU minutes: the chunk's start (the row's ``gpu_minutes - chunk_gpu_minutes``) plus its start-up
(``chunk_startup_s``) plus the iterations' ``collect_s + learn_s``, clipped at the row's total (hand-over included).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np

from newton_skate.amp.iteration_log import find_iterations_file, read_iterations
from newton_skate.cli import CliError, MissingInputError

PROGRESS_FILENAME = "progress.csv"
"""Same names as ``relay.handover`` / ``amp.runner`` use; not imported from there, since those pull in torch and
Warp, and plotting needs neither."""
DESIRED_KL = 0.01
"""PPO's adaptive-schedule target (``runner_cfg``'s ``desired_kl``), drawn on the KL panel unless a chunk's
``config.json`` says otherwise."""
EVAL_META_COLUMNS = ("eval_trials", "eval_time_scale", "eval_wall_s")
"""``eval_*`` columns that say how the evaluation was measured, not what it found."""

PANELS = (
    ("episode_length", "episode length [s]", "linear"),
    ("reward", "reward per step", "linear"),
    ("kl", "KL (first / last mini-batch)", "log"),
    ("d_gap", "D(ref) - D(policy)", "linear"),
    ("action_std", "action std", "linear"),
    ("learning_rate", "learning rate", "log"),
    ("eval_rate", "hand-over eval:\ncompletion / survival", "linear"),
    ("eval_error", "hand-over eval:\ntilt RMS [rad], e_v [m/s]", "linear"),
)
"""(key, y label, y scale) of each row of the figure, top to bottom."""

# (panel, progress.csv column, iteration-log getter) of the training quantities; getters return None when absent
_TRAINING = (
    ("episode_length", "mean_episode_length_s", None),  # the iteration value needs control_dt (below)
    ("reward", "mean_task_reward", lambda it: _episode(it, "Reward/task_per_step")),
    ("reward", "mean_style_reward", lambda it: _episode(it, "AMP/style_reward_per_step")),
    ("kl", "kl_first", lambda it: _episode(it, "PPO/kl_first")),
    ("kl", "kl_last", lambda it: _episode(it, "PPO/kl_last")),
    ("d_gap", "d_ref_minus_d_pi", lambda it: _d_gap(it)),
    ("action_std", "action_std", lambda it: it.get("action_std")),
    ("learning_rate", "learning_rate", lambda it: it.get("learning_rate")),
    ("learning_rate", "lr_min", lambda it: _episode(it, "PPO/lr_min")),
    ("learning_rate", "lr_max", lambda it: _episode(it, "PPO/lr_max")),
)


@dataclasses.dataclass
class Series:
    """One line of the figure: a quantity of one relay, from its hand-over rows or its chunks' iteration logs."""

    panel: str
    """Row of the figure (``PANELS`` key)."""
    name: str
    """The ``progress.csv`` column (iteration series: the column they feed)."""
    source: str
    """``"progress"`` (one point per hand-over row) or ``"iterations"`` (one per logged iteration)."""
    relay_id: str
    old: bool
    """The rows carry a ``note`` (trained with a known bug): drawn faded and dashed."""
    note: str
    """The rows' note (old series), else empty."""
    label: str
    env_steps: np.ndarray
    """Relay env steps at each point, shape ``[n]``."""
    gpu_minutes: np.ndarray
    """Relay GPU minutes at each point [min], shape ``[n]``."""
    values: np.ndarray
    """Shape ``[n]``; NaN where a row has no value."""


@dataclasses.dataclass
class RelayPlot:
    """What ``plot_relay`` drew: the figure's path and every series in it."""

    path: Path
    series: list[Series]
    iteration_logs: dict[str, Path]
    """Run name -> the ``iterations.jsonl`` found for it."""

    def find(self, panel: str, name: str, *, source: str = "progress", old: bool = False) -> list[Series]:
        """The series of ``panel``/``name`` from ``source``, new (or ``old``) rows: one per relay (hand-over rows) or
        one per chunk (iterations), in file order."""
        return [s for s in self.series if (s.panel, s.name, s.source, s.old) == (panel, name, source, old)]


def read_progress(relay_dir: Path) -> list[dict]:
    """The rows of ``relay_dir/progress.csv`` as dicts of strings; a one-line error if it is missing or empty."""
    relay_dir = Path(relay_dir)
    if not relay_dir.is_dir():
        raise MissingInputError(f"{relay_dir} does not exist (expected a relay folder, policies/<gait>)")
    path = relay_dir / PROGRESS_FILENAME
    if not path.is_file():
        raise MissingInputError(f"{path} does not exist: {relay_dir} has no hand-over yet")
    with path.open(newline="") as file:
        rows = list(csv.DictReader(file))
    if not rows:
        raise CliError(f"{path} holds no hand-over rows")
    return rows


def find_iteration_logs(relay_dir: Path, runs: list[str], log_roots: list[Path] | None = None) -> dict[str, Path]:
    """Each run's ``iterations.jsonl`` (module docstring: where they are searched); runs without one are left out."""
    repo = Path(relay_dir).resolve().parent.parent  # policies/<gait> -> the checkout
    roots = [Path(r) for r in (log_roots or [])] + [repo / "logs" / "relay"]
    roots += sorted(p for p in (repo / "benchmarks" / "results").glob("*") if p.is_dir())
    found = {}
    for run in runs:
        for root in roots:
            if (path := find_iterations_file(root / run)) is not None:
                found[run] = path
                break
    return found


def relay_series(relay_dir: Path, *, log_roots: list[Path] | None = None) -> tuple[list[Series], dict[str, Path]]:
    """Every series of the figure from ``relay_dir``'s progress.csv and the chunk logs found; columns and log keys
    that are absent (old-format rows, older learners) give no series."""
    rows = read_progress(relay_dir)
    logs = find_iteration_logs(relay_dir, [r.get("run", "") for r in rows], log_roots)
    series: list[Series] = []
    for (relay_id, old), group in _groups(rows).items():
        series += _group_series(group, relay_id, old, logs, relay_dir)
    return series, logs


def plot_relay(relay_dir: Path, out: Path | None = None, *, log_roots: list[Path] | None = None) -> RelayPlot:
    """Draw ``relay_dir``'s learning curves into ``out`` (default ``docs/figures/relay_<gait>.png`` of the
    checkout) and return what was drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    relay_dir = Path(relay_dir)
    series, logs = relay_series(relay_dir, log_roots=log_roots)
    rows = read_progress(relay_dir)
    gait = rows[-1].get("gait") or relay_dir.name
    if out is None:
        out = relay_dir.resolve().parent.parent / "docs" / "figures" / f"relay_{gait}.png"
    out = Path(out)

    fig, axes = plt.subplots(len(PANELS), 2, figsize=(15, 2.3 * len(PANELS)), sharex="col", squeeze=False)
    colors: dict[tuple[str, str], str] = {}
    for s in series:
        row = [p[0] for p in PANELS].index(s.panel)
        in_panel = sum(key[0] == s.panel for key in colors)
        color = colors.setdefault((s.panel, s.name), f"C{in_panel % 10}")
        # old rows (a note: trained with a bug) keep their colour, faded and dashed, with hollow markers
        style = {"color": color, "ls": "--" if s.old else "-", "alpha": 0.5 if s.old else 1.0}
        for col, x in enumerate((s.env_steps, s.gpu_minutes)):
            ax = axes[row, col]
            if s.source == "iterations":
                ax.plot(x, s.values, lw=0.7, **(style | {"alpha": style["alpha"] * 0.7}))
            else:
                ax.plot(x, s.values, marker="o", ms=4, mfc="none" if s.old else color,
                        label=s.label if col == 0 else None, **style)
    desired = _desired_kl(logs)
    for (key, ylabel, scale), row_axes in zip(PANELS, axes, strict=True):
        for ax in row_axes:
            if key == "kl":
                ax.axhline(desired, color="k", lw=0.8, ls=":", label=f"desired KL {desired:g}" if ax is row_axes[0]
                           else None)
            if ax.has_data() and scale == "log" and _positive(ax):
                ax.set_yscale("log")
            if not ax.has_data() or (key == "kl" and len(ax.lines) == 1):
                ax.text(0.5, 0.5, "no finite values in these rows / logs", transform=ax.transAxes, ha="center",
                        va="center", color="0.5")
            ax.grid(alpha=0.3)
        row_axes[0].set_ylabel(ylabel, fontsize=9)
        handles, labels = row_axes[0].get_legend_handles_labels()
        if handles:  # beside the right column, where it hides no data
            row_axes[1].legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[-1, 0].set_xlabel("env steps (relay total)")
    axes[-1, 1].set_xlabel("GPU minutes (relay total)")
    found = f"{len(logs)} of {len(rows)} chunk logs" if logs else "no chunk iteration logs found"
    notes = sorted({_short_note(r["note"]) for r in rows if r.get("note")})
    fig.suptitle(f"{relay_dir} ({gait}): {len(rows)} hand-over(s), {found}. Markers: hand-overs; thin lines: "
                 f"iterations" + (f"; faded dashed (old): {'; '.join(notes)}" if notes else ""), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return RelayPlot(out, series, logs)


def _group_series(group: list[dict], relay_id: str, old: bool, logs: dict[str, Path], relay_dir: Path) -> list[Series]:
    """The series of one relay's new (or noted, ``old``) rows and their chunks' logs."""
    note = next((r["note"] for r in group if r.get("note")), "")
    series = []

    def add(panel, name, values, source, env_steps, gpu_minutes):
        if np.isfinite(values).any():
            label = f"{name} (old)" if old else name  # the figure's title says what "old" means (the note)
            series.append(Series(panel, name, source, relay_id, old, note, label, env_steps, gpu_minutes,
                                 values))

    steps, minutes = _number(group, "total_env_steps"), _number(group, "gpu_minutes")
    columns = set(group[0])
    for panel, column, _ in _TRAINING:
        if column in columns:
            add(panel, column, _number(group, column), "progress", steps, minutes)
    for column in sorted(c for c in columns if c.startswith("eval_") and c not in EVAL_META_COLUMNS):
        panel = "eval_rate" if re.search(r"completion|survival|rate", column) else "eval_error"
        add(panel, column, _number(group, column), "progress", steps, minutes)
    chunks = [_chunk_points(row, logs[row["run"]], relay_dir) for row in group if row.get("run") in logs]
    for chunk in (c for c in chunks if c is not None):  # one series per chunk: no line joins two chunks
        for panel, column, _ in _TRAINING:
            add(panel, column, chunk[2][column], "iterations", chunk[0], chunk[1])
    return series


def _groups(rows: list[dict]) -> dict[tuple[str, bool], list[dict]]:
    """Rows by (relay id, has a note), in file order."""
    groups: dict[tuple[str, bool], list[dict]] = {}
    for row in rows:
        groups.setdefault((row.get("relay_id", ""), bool(row.get("note"))), []).append(row)
    return groups


def _number(rows: list[dict], column: str) -> np.ndarray:
    return np.array([_float(r.get(column)) for r in rows])


def _float(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _short_note(note: str) -> str:
    return note.split(" (")[0][:60]


def _episode(it: dict, key: str):
    return it.get("episode", {}).get(key)


def _d_gap(it: dict):
    if (gap := _episode(it, "AMP/D_gap")) is not None:
        return gap
    ref, pi = _episode(it, "AMP/D_ref"), _episode(it, "AMP/D_policy")
    return None if ref is None or pi is None else ref - pi


def _chunk_points(row: dict, log: Path, relay_dir: Path):
    """(env steps, GPU minutes, {column: values}) of one chunk's logged iterations, or None if none fits the row."""
    iterations = [it for it in read_iterations(log) if it.get("iteration", -1) < _float(row.get("iterations"))]
    if not iterations:
        return None
    total, minutes = _float(row.get("total_env_steps")), _float(row.get("gpu_minutes"))
    chunk_steps = _float(row.get("chunk_env_steps"))
    steps = np.cumsum([_float(it.get("env_steps")) for it in iterations])
    start = total - (chunk_steps if math.isfinite(chunk_steps) else steps[-1])
    startup = _float(row.get("chunk_startup_s"))
    wall = np.cumsum([_float(it.get("collect_s", 0.0)) + _float(it.get("learn_s", 0.0)) for it in iterations])
    begin = minutes - _float(row.get("chunk_gpu_minutes"))
    gpu = np.minimum(begin + ((startup if math.isfinite(startup) else 0.0) + wall) / 60.0, minutes)
    dt = _control_dt(log, relay_dir)
    values = {column: np.array([_float(get(it)) for it in iterations]) for _, column, get in _TRAINING if get}
    values["mean_episode_length_s"] = np.array([_float(it.get("mean_episode_length_steps")) * dt for it in iterations])
    return start + steps, gpu, values


def _control_dt(log: Path, relay_dir: Path) -> float:
    """The policy step [s]: the chunk's ``config.json`` contract, else the relay's ``policy_contract.json``."""
    for path, keys in ((log.parent / "config.json", ("contract", "control_dt")),
                       (Path(relay_dir) / "policy_contract.json", ("control_dt",))):
        try:
            value = json.loads(path.read_text())
            for key in keys:
                value = value[key]
            return float(value)
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return math.nan


def _desired_kl(logs: dict[str, Path]) -> float:
    for log in logs.values():
        try:
            return float(json.loads((log.parent / "config.json").read_text())["learner"]["algorithm"]["desired_kl"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return DESIRED_KL


def _positive(ax) -> bool:
    """Whether every line of ``ax`` has a point with finite x and positive finite y (a log axis needs one)."""

    def drawable(line) -> bool:
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        return bool(np.any(np.isfinite(x) & np.isfinite(y) & (y > 0)))

    return all(drawable(line) for line in ax.lines)

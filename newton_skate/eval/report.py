"""Write an evaluation's outputs: ``metrics.json``, ``report.md`` (the paper's tables and ours) and PNG figures.

Everything is drawn from the metrics dict (``{"meta": ..., "engines": {engine: {protocol: metrics}}}``), so a
report can be rebuilt from a saved ``metrics.json`` (``write_outputs(json.load(...), out_dir)``). With two
engines (``--engine mujoco`` adds the sim2sim run) each table gets one row per engine and a sim2sim table lists
the headline numbers side by side. matplotlib is imported inside the figure functions (Agg backend).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from newton_skate.eval.protocols import COASTING_DECELERATION, speed_order_breaks

FIGURES = ("speed_vs_command", "completion_vs_command", "tilt", "foot_separation", "support_phases",
           "long_horizon", "robustness")
"""Figure names (``<name>.png``); each is written when its protocol ran."""


def _clean(value):
    """JSON-safe copy: NaN/inf → None, NumPy scalars → Python."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_metrics_json(results: dict, path: Path) -> Path:
    """Write ``results`` as strict JSON (no NaN tokens) and return the path."""
    path.write_text(json.dumps(_clean(results), indent=1, allow_nan=False) + "\n")
    return path


def _f(value, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}f}"


def _tilt(stats: dict) -> str:
    """Torso tilt RMS in radians as the paper reports it, degrees in brackets ("0.132 (7.6°)")."""
    deg = stats.get("tilt_rms_deg")
    if deg is None or not math.isfinite(deg):
        return "–"
    return f"{math.radians(deg):.3f} ({deg:.1f}°)"


def _pm(stats: dict, digits: int = 3) -> str:
    if stats.get("mean") is None:
        return "–"
    return f"{_f(stats.get('mean'), digits)} ± {_f(stats.get('std'), digits)}"


def _trials(count: int) -> str:
    """``1 trial`` / ``16 trials`` (the CPU smoke size runs one trial per command)."""
    return f"{count} trial{'' if count == 1 else 's'}"


def _num(value) -> float:
    """A metric as a float for plotting: None (a NaN in metrics.json, e.g. no trial reached the window) → NaN."""
    return float("nan") if value is None else float(value)


def _fell(stats: dict) -> str:
    """Trials that fell before the statistics window ("–" in a metrics.json written before it was counted)."""
    return "–" if stats.get("fell_before_window") is None else f"{stats['fell_before_window']}"


def _fell_note(runs: list[tuple[str, dict]]) -> list[str]:
    """One sentence per engine saying how many trials fell before the window (nothing when none did)."""
    lines = []
    for engine, m in runs:
        groups = list(m["per_command"].values()) if "per_command" in m else [m]
        fell = sum(g.get("fell_before_window") or 0 for g in groups)
        total = sum(g["trials"] for g in groups)
        if fell:
            lines.append(f"{engine}: {fell} of {_trials(total)} fell before the window; "
                         "the window statistics use the trials that reached it (– where none did).")
    return lines + [""] if lines else []


def _engines_with(results: dict, protocol: str) -> list[tuple[str, dict]]:
    return [(name, runs[protocol]) for name, runs in results["engines"].items() if protocol in runs]


# --------------------------------------------------------------------------- Markdown tables


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def _moves(stats: dict) -> str:
    """The ``moving`` flag of one command (eval/protocols.py ``is_moving``): a standing policy reads "no", one that
    moves but loses speed through the window (``is_coasting``) "coasts"."""
    if "moving" not in stats:
        return "–"
    if not stats["moving"]:
        return "**no**"
    return "**coasts**" if stats.get("coasting") else "yes"


def _trend(stats: dict) -> str:
    """Mean speed trend over the window [m/s²] (``speed_trend``), – for results written before it existed."""
    return _f(stats["speed_trend"]["mean"], 4) if "speed_trend" in stats else "–"


def _coasting_note(runs) -> list[str]:
    coasted = [(engine, [k for k, c in m["per_command"].items() if c.get("coasting")]) for engine, m in runs]
    coasted = [(engine, keys) for engine, keys in coasted if keys]
    if not coasted:
        return []
    which = "; ".join(f"{engine} at {', '.join(keys)} m/s" for engine, keys in coasted)
    return [f"**The policy coasts** ({which}): its speed falls through the window faster than "
            f"{COASTING_DECELERATION} m/s² (the speed trend column; the passive wheels' glide loss is ~0.013 m/s²), so "
            "it pushed off and stopped propelling, and survival and e_v here are those of a glide.", ""]


def _speed_order_note(runs) -> list[str]:
    """Whether each engine's mean speed rises through the commands (``speed_order_breaks``; the paper's Push claim),
    naming every command where it does not. A metrics.json written before the check has the per-command speeds it
    reads, so the report redrawn from it says the same."""
    lines = []
    for engine, m in runs:
        breaks = m["speed_order_breaks"] if "speed_order_breaks" in m else speed_order_breaks(m["per_command"])
        if not breaks:
            lines.append(f"Speed against the command ({engine}): rises through every command.")
            continue
        where = "; ".join(f"{b['command']:.2f} m/s: {_f(b['speed'])} ≤ {_f(b['lower_speed'])} "
                          f"at {b['lower_command']:.2f}" for b in breaks)
        lines.append(f"**The speed does not rise with the command** ({engine}; {where}).")
    return [line for item in lines for line in (item, "")]


def _not_moving_note(runs) -> list[str]:
    stood = [engine for engine, m in runs if m.get("not_moving")]
    if not stood:
        return []
    return [f"**The policy does not move** ({', '.join(stood)}): at no command does its mean forward speed reach "
            "half of the command, so completion and e_v here are those of a robot standing still.", ""]


def _sweep_section(results: dict) -> list[str]:
    runs = _engines_with(results, "pump-sweep")
    if not runs:
        return []
    m0 = runs[0][1]
    out = ["## Pump Glide velocity sweep", "",
           f"{m0['stabilise_s']:.1f} s at zero, then a constant v_x; {_trials(m0['trials_per_command'])} per command, "
           f"horizon {m0['horizon_s']:.1f} s. Errors over the moving part (after {m0['window_start_s']:.1f} s); "
           "foot separation = lateral left − right foot offset in the yaw frame.", ""]
    header = ["engine", "v_cmd [m/s]", "completion", "duration [s]", "speed [m/s]", "moves", "speed trend [m/s²]",
              "distance mean / max [m]", "tilt RMS [rad] (°)",
              "e_v [m/s]", "e_ω [rad/s]", "foot sep. period [s]", "foot sep. amplitude [m]",
              f"fell before the window (of {m0['trials_per_command']})"]
    rows = []
    for engine, m in runs:
        for key, c in m["per_command"].items():
            rows.append([engine, key, _f(c["completion_rate"], 2), _f(c["duration"]["mean"], 1),
                         _pm(c["speed"]), _moves(c), _trend(c),
                         f"{_f(c['travel_distance']['mean'], 2)} / {_f(c['travel_distance']['max'], 2)}",
                         _tilt(c), _f(c["e_v"]), _f(c["e_omega"]),
                         _f(c["foot_separation"]["period"]["mean"], 2),
                         _f(c["foot_separation"]["amplitude"]["mean"], 3), _fell(c)])
    return (out + _not_moving_note(runs) + _coasting_note(runs) + _speed_order_note(runs) + _table(header, rows)
            + _fell_note(runs))


def _push_velocity_section(results: dict) -> list[str]:
    runs = _engines_with(results, "push-velocity")
    if not runs:
        return []
    m0 = runs[0][1]
    out = ["## Push Glide forward velocity response", "",
           f"Paper's table layout. {_trials(m0['trials_per_command'])} per command, {m0['horizon_s']:.1f} s each; "
           f"statistics from {m0['window_start_s']:.1f} s (8 s after command onset) to the end, on the filtered "
           "forward speed v^f = 0.9 v^f + 0.1 v^yaw.", ""]
    header = ["engine", "v_cmd [m/s]", "actual speed [m/s]", "moves", "speed trend [m/s²]", "distance [m]",
              "e_v [m/s]", "e_ω [rad/s]", "survival time [s]", "completion",
              f"fell before the window (of {m0['trials_per_command']})"]
    rows = [[engine, key, _pm(c["speed"]), _moves(c), _trend(c), _pm(c["travel_distance"], 2), _f(c["e_v"]),
             _f(c["e_omega"]), _pm(c["duration"], 2), _f(c["completion_rate"], 2), _fell(c)]
            for engine, m in runs for key, c in m["per_command"].items()]
    return (out + _not_moving_note(runs) + _coasting_note(runs) + _speed_order_note(runs) + _table(header, rows)
            + _fell_note(runs))


def _long_horizon_section(results: dict) -> list[str]:
    runs = _engines_with(results, "pump-long-horizon")
    if not runs:
        return []
    out = ["## Pump Glide long horizon", "",
           f"{runs[0][1]['horizon_s']:.0f} s profile: 0.1 → 0.4 m/s, hold, back to zero; "
           f"{_trials(runs[0][1]['trials'])}.", ""]
    header = ["engine", "completion", "duration [s]", "travel distance [m]", "tilt RMS [rad] (°)", "e_v [m/s]",
              "foot sep. period [s]", "foot sep. amplitude [m]"]
    rows = [[engine, _f(m["completion_rate"], 2), _pm(m["duration"], 1), _pm(m["travel_distance"], 2),
             _tilt(m), _f(m["e_v"]), _f(m["foot_separation"]["period"], 2),
             _f(m["foot_separation"]["amplitude"])] for engine, m in runs]
    return out + _table(header, rows)


def _support_section(results: dict) -> list[str]:
    runs = _engines_with(results, "push-support")
    if not runs:
        return []
    out = ["## Push Glide support-phase timing", "",
           f"v_x = {runs[0][1]['command']} m/s, {_trials(runs[0][1]['trials'])}, window from "
           f"{runs[0][1]['window_start_s']:.1f} s. A skate is in contact when any of its wheels is.", ""]
    header = ["engine", "single-support duration [s]", "single-support share", "double-support share",
              "alternation", "fore-aft period [s]", "fore-aft amplitude [m]", "left foot ahead", "roll RMS [°]",
              "pitch RMS [°]", f"fell before the window (of {runs[0][1]['trials']})"]
    rows = [[engine, _pm(m["single_support_duration"], 2), _pm(m["single_support_fraction"], 2),
             _pm(m["double_support_fraction"], 2), _pm(m["alternation"], 2), _pm(m["fore_aft_period"], 2),
             _pm(m["fore_aft_amplitude"]), _pm(m["left_ahead_fraction"], 2), _f(m["roll_rms_deg"], 2),
             _f(m["pitch_rms_deg"], 2), _fell(m)]
            for engine, m in runs]
    return out + _table(header, rows) + _fell_note(runs)


def _robustness_section(results: dict) -> list[str]:
    runs = _engines_with(results, "robustness")
    if not runs:
        return []
    m0 = runs[0][1]
    out = ["## Robustness (beyond the paper)", "",
           f"Completion rate at v_x = {m0['command']} m/s over wheel–ground friction × push level (uniform random "
           f"xy trunk velocity kick in ±level at {', '.join(f'{t:.1f}' for t in m0['push_times_s'])} s); "
           f"{_trials(m0['trials_per_cell'])} per cell, {m0['horizon_s']:.1f} s.", ""]
    header = ["engine", "friction", *[f"push ±{lv} m/s" for lv in m0["push_levels"]]]
    rows = []
    for engine, m in runs:
        for mu in m["frictions"]:
            cells = {c["push_level"]: c for c in m["cells"] if c["friction"] == mu}
            rows.append([engine, f"{mu}", *[_f(cells[lv]["completion_rate"], 2) for lv in m["push_levels"]]])
    return out + _table(header, rows)


def _sim2sim_section(results: dict) -> list[str]:
    engines = results["engines"]
    if "mujoco" not in engines or "newton" not in engines:
        return []
    rows = []
    for protocol, m in engines["mujoco"].items():
        n = engines["newton"].get(protocol)
        if n is None:
            continue
        if "per_command" in m:
            for key, c in m["per_command"].items():
                cn = n["per_command"][key]
                rows.append([protocol, key, f"{_f(cn['completion_rate'], 2)} / {_f(c['completion_rate'], 2)}",
                             f"{_f(cn['speed']['mean'])} / {_f(c['speed']['mean'])}",
                             f"{_f(cn['e_v'])} / {_f(c['e_v'])}", f"{_tilt(cn)} / {_tilt(c)}"])
        elif "completion_rate" in m:
            rows.append([protocol, "–", f"{_f(n['completion_rate'], 2)} / {_f(m['completion_rate'], 2)}", "–",
                         f"{_f(n.get('e_v'))} / {_f(m.get('e_v'))}",
                         f"{_tilt(n)} / {_tilt(m)}"])
    out = ["## Sim2sim: Newton / MuJoCo", "",
           "Same policy and protocol; MuJoCo runs the exported ONNX with observations rebuilt from MuJoCo state "
           "following policy_contract.json only (newton_skate/eval/mujoco_runner.py). Cells: Newton / MuJoCo.", ""]
    header = ["protocol", "v_cmd [m/s]", "completion", "speed [m/s]", "e_v [m/s]", "tilt RMS [rad] (°)"]
    return out + _table(header, rows)


def write_report(results: dict, out_dir: Path, figures: list[Path]) -> Path:
    """Write ``report.md`` with every table of the protocols that ran and links to the figures."""
    meta = results["meta"]
    lines = [f"# Evaluation: {meta['gait']} glide", "",
             f"- checkpoint: `{meta['checkpoint']}`", f"- engines: {', '.join(results['engines'])}",
             f"- wheel model: `{meta['wheel_model']}`, device `{meta['device']}`, seed {meta['seed']}, "
             f"time scale {meta['time_scale']}", f"- control rate: {1.0 / meta['dt']:.0f} Hz"]
    if meta.get("sim_options"):
        options = " ".join(f"{k}={v}" for k, v in meta["sim_options"].items())
        lines.append(f"- simulator options (Newton; the MuJoCo twin keeps its own): `{options}`")
    lines.append("")
    for section in (_sweep_section, _push_velocity_section, _long_horizon_section, _support_section,
                    _robustness_section, _sim2sim_section):
        lines += section(results)
    if figures:
        lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    if meta.get("recordings"):
        lines += ["## Recordings", "", "Open with `rerun <file>` (bodies, spinning wheels, ground contacts, command vs "
                  "speed plots):", ""] + [f"- `{r}`" for r in meta["recordings"]] + [""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path


# --------------------------------------------------------------------------- figures


def _velocity_runs(results: dict) -> list[tuple[str, str, dict]]:
    return [(engine, protocol, m) for engine, runs in results["engines"].items() for protocol, m in runs.items()
            if "per_command" in m]


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def figure_speed_vs_command(results: dict, path: Path) -> Path | None:
    """Filtered forward speed (mean ± std over the window) against the command, one line per engine/protocol."""
    import matplotlib.pyplot as plt

    runs = _velocity_runs(results)
    if not runs:
        return None
    fig, ax = plt.subplots(figsize=(5, 4))
    lo, hi = 0.0, 0.0
    for engine, protocol, m in runs:
        cmd = np.array([c["command"] for c in m["per_command"].values()])
        speeds = [c["speed"] for c in m["per_command"].values()]
        mean = np.array([np.nan if s["mean"] is None else s["mean"] for s in speeds], dtype=float)
        std = np.array([np.nan if s["std"] is None else s["std"] for s in speeds], dtype=float)
        ax.errorbar(cmd, mean, yerr=std, marker="o", capsize=3, label=f"{protocol} ({engine})")
        hi = max(hi, float(cmd.max()))
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="ideal")
    ax.set_xlabel("commanded v_x [m/s]")
    ax.set_ylabel("filtered forward speed v^f [m/s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def figure_completion_vs_command(results: dict, path: Path) -> Path | None:
    """Completion rate per command."""
    import matplotlib.pyplot as plt

    runs = _velocity_runs(results)
    if not runs:
        return None
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for engine, protocol, m in runs:
        cmd = [c["command"] for c in m["per_command"].values()]
        ax.plot(cmd, [c["completion_rate"] for c in m["per_command"].values()], marker="o",
                label=f"{protocol} ({engine})")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("commanded v_x [m/s]")
    ax.set_ylabel(f"completion (no termination in {runs[0][2]['horizon_s']:.0f} s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def figure_tilt(results: dict, path: Path) -> Path | None:
    """Torso tilt RMS per command and the tilt series of each command's example trial."""
    import matplotlib.pyplot as plt

    runs = _velocity_runs(results)
    if not runs:
        return None
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    for engine, protocol, m in runs:
        cmd = [c["command"] for c in m["per_command"].values()]
        # NaN (no point) for a command whose trials all fell before the window
        a.plot(cmd, [np.radians(_num(c["tilt_rms_deg"])) for c in m["per_command"].values()], marker="o",
               label=f"{protocol} ({engine})")
    engine, protocol, m = runs[0]
    for key, c in m["per_command"].items():
        b.plot(c["example"]["time"], c["example"]["tilt_deg"], lw=1, label=f"{key} m/s")
    a.set_xlabel("commanded v_x [m/s]")
    a.set_ylabel("torso tilt RMS [rad]")
    a.legend(fontsize=8)
    b.set_xlabel("time [s]")
    b.set_ylabel(f"tilt [°] ({protocol}, {engine})")
    b.legend(fontsize=6, ncol=2)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    return _save(fig, path)


def figure_foot_separation(results: dict, path: Path) -> Path | None:
    """Lateral foot separation over time for the example trial of each command (the Pump Glide's oscillation)."""
    import matplotlib.pyplot as plt

    runs = _velocity_runs(results)
    if not runs:
        return None
    engine, protocol, m = runs[0]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for key, c in m["per_command"].items():
        ax.plot(c["example"]["time"], c["example"]["foot_lateral"], lw=1, label=f"{key} m/s")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("lateral foot separation [m]")
    ax.set_title(f"{protocol} ({engine})", fontsize=9)
    ax.legend(fontsize=6, ncol=3)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def figure_support_phases(results: dict, path: Path) -> Path | None:
    """Left/right skate contact over time, fore-aft foot offset and trunk roll/pitch of the example trial."""
    import matplotlib.pyplot as plt

    runs = _engines_with(results, "push-support")
    if not runs:
        return None
    engine, m = runs[0]
    ex = m["example"]
    t = (np.arange(len(ex["left_contact"])) + 1) * ex["contact_dt"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    axes[0].fill_between(t, 1.1, 1.1 + 0.8 * np.asarray(ex["left_contact"]), step="pre", label="left", color="C0")
    axes[0].fill_between(t, 0.0, 0.8 * np.asarray(ex["right_contact"]), step="pre", label="right", color="C1")
    axes[0].set_yticks([0.4, 1.5], ["right", "left"])
    axes[0].set_title(f"support phases ({engine}, v_x = {m['command']} m/s)", fontsize=9)
    axes[0].axvline(m["window_start_s"], color="k", ls=":", lw=1)
    axes[1].plot(ex["time"], ex["foot_fore_aft"], label="fore-aft (L − R)")
    axes[1].plot(ex["time"], ex["foot_lateral"], label="lateral (L − R)")
    axes[1].set_ylabel("foot offset [m]")
    axes[1].legend(fontsize=7)
    axes[2].plot(ex["time"], ex["roll_deg"], label="roll")
    axes[2].plot(ex["time"], ex["pitch_deg"], label="pitch")
    axes[2].set_ylabel("trunk [°]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, path)


def figure_long_horizon(results: dict, path: Path) -> Path | None:
    """Long-horizon command vs filtered speed, foot separation and tilt over time."""
    import matplotlib.pyplot as plt

    runs = _engines_with(results, "pump-long-horizon")
    if not runs:
        return None
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for engine, m in runs:
        ex = m["example"]
        axes[0].plot(ex["time"], ex["v_filtered"], label=f"v^f ({engine})")
        axes[1].plot(ex["time"], ex["foot_lateral"], lw=0.8, label=engine)
        axes[2].plot(ex["time"], ex["tilt_deg"], lw=0.8, label=engine)
    ex = runs[0][1]["example"]
    axes[0].plot(ex["time"], ex["command_v_x"], "k--", label="command")
    axes[0].set_ylabel("v_x [m/s]")
    axes[1].set_ylabel("lateral foot sep. [m]")
    axes[2].set_ylabel("tilt [°]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    return _save(fig, path)


def label_colour(rgba: tuple[float, ...]) -> str:
    """Black on a light cell, white on a dark one (white on viridis' yellow end is unreadable).

    Relative luminance of the sRGB colour (WCAG 2.x): 0.2126 R + 0.7152 G + 0.0722 B of the linearised channels;
    above 0.179 black has the higher contrast ratio.
    """
    linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgba[:3]]
    luminance = 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]
    return "black" if luminance > 0.179 else "white"


def figure_robustness(results: dict, path: Path) -> Path | None:
    """Completion heat map over friction × push level (one panel per engine)."""
    import matplotlib.pyplot as plt

    runs = _engines_with(results, "robustness")
    if not runs:
        return None
    fig, axes = plt.subplots(1, len(runs), figsize=(4.5 * len(runs), 3.5), squeeze=False)
    for ax, (engine, m) in zip(axes[0], runs, strict=True):
        rate = {(c["friction"], c["push_level"]): c["completion_rate"] for c in m["cells"]}
        grid = np.array([[rate[(mu, lv)] for lv in m["push_levels"]] for mu in m["frictions"]])
        image = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="viridis", origin="lower", aspect="auto")
        ax.set_xticks(range(len(m["push_levels"])), [f"±{lv}" for lv in m["push_levels"]])
        ax.set_yticks(range(len(m["frictions"])), [str(mu) for mu in m["frictions"]])
        ax.set_xlabel("push level [m/s]")
        ax.set_ylabel("wheel friction")
        ax.set_title(f"completion ({engine})", fontsize=9)
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=8,
                        color=label_colour(image.cmap(image.norm(grid[i, j]))))
        fig.colorbar(image, ax=ax)
    return _save(fig, path)


def write_figures(results: dict, out_dir: Path) -> list[Path]:
    """Draw every figure whose protocol ran; return the written paths."""
    import matplotlib

    matplotlib.use("Agg")
    makers = {"speed_vs_command": figure_speed_vs_command, "completion_vs_command": figure_completion_vs_command,
              "tilt": figure_tilt, "foot_separation": figure_foot_separation,
              "support_phases": figure_support_phases, "long_horizon": figure_long_horizon,
              "robustness": figure_robustness}
    written = []
    for name in FIGURES:
        path = makers[name](results, out_dir / f"{name}.png")
        if path is not None:
            written.append(path)
    return written


def write_outputs(results: dict, out_dir: Path) -> dict[str, object]:
    """Write metrics.json, the figures and report.md into ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = _clean(results)
    metrics_path = write_metrics_json(results, out_dir / "metrics.json")
    figures = write_figures(results, out_dir)
    report = write_report(results, out_dir, figures)
    return {"metrics": metrics_path, "report": report, "figures": figures}

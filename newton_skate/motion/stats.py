"""What a reference dataset contains, measured: speed coverage, AMP feature statistics, separability.

``python -m newton_skate.motion stats --gait pump|push`` (CPU) writes ``docs/motion_stats_<gait>.{json,md}``
and ``docs/figures/motion_speed_<gait>.png``:

- **Speed coverage**: the heading-frame forward speed of every frame (``dataset.forward_speed``) as a histogram
  against the training command distribution of the gait (``tasks/``, ``kernels/commands.py``): Pump Glide's
  12 s profile is 0 for ``start_hold + stop_hold`` = 5 s and ``U[0.2, 0.7]`` m/s for 7 s; Push Glide's command
  is ``U[0, 2]`` m/s. Also the fraction of standing frames and the widest gap between covered speeds.
- **Stance**: single support (one foot key point more than ``FOOT_CLEARANCE`` above its lowest height), both
  feet down, both lifted, and support-leg switches per minute (``foot_support``): what a policy imitating the
  reference would show in the evaluation's stance shares.
- **Feature statistics**: mean and standard deviation of each of the 60 AMP frame values (``kernels/amp.py``).
- **Separability**: a small MLP classifier (300 → 128 → 128 → 1, ELU, inputs z-scored with the training
  statistics, Adam, binary cross-entropy) is trained on windows of two sets and scored on held-out windows
  (accuracy and ROC AUC; 0.5 is chance). *Self*: the dataset's frames are cut into 1 s blocks, each block is
  given to half A or half B at random (4 independent halvings, mean ± std reported), and the blocks are
  scored in 4 folds (each block held out once, the
  classifier trained on the other folds minus the held-out blocks' neighbours); a dataset without trivially
  identifiable stretches stays near chance. *Crouch*: the dataset against
  windows of a zero-action ``SkateEnv`` rollout from the default crouch (``crouch_windows``), which must be
  clearly separable (a policy that stands still in the default pose should not look like the reference).

Our choices (the paper reports none of this): 2 s blocks, classifier size, 600 Adam steps at lr 1e-3,
batch 256 (balanced), 25 % held out in the crouch probe, a rollout of 16 worlds × 150 steps with the first
5 steps of each world dropped (the window is still filling).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from newton_skate import REPO_ROOT
from newton_skate.motion.dataset import default_dataset_path, forward_speed
from newton_skate.robot import t1

STANDING_SPEED = 0.05
"""Frames slower than this count as standing [m/s]."""
FOOT_CLEARANCE = 0.01
"""A foot key point this far above its lowest height in the dataset counts as lifted [m]: 1 cm clears the wheels
of the ground, so the share is comparable with the env's contact-force stance shares (``eval_single_support_<v>``)."""
LEFT_FOOT, RIGHT_FOOT = 2, 3
"""Rows of the feet in ``key_points_w`` (L hand, R hand, L foot, R foot: ``kernels/amp.py``)."""


def amp_feature_names() -> list[str]:
    """Names of the 60 AMP frame values, in ``kernels/amp.py`` layout order."""
    points = ("left_hand", "right_hand", "left_foot", "right_foot")
    return ([f"pos/{j}" for j in t1.CONTROLLED_JOINTS] + [f"vel/{j}" for j in t1.CONTROLLED_JOINTS]
            + [f"key/{p}_{a}" for p in points for a in "xyz"]
            + [f"root_lin_vel_base_{a}" for a in "xyz"] + [f"root_ang_vel_base_{a}" for a in "xyz"])


def command_speed_distribution(gait: str, edges: np.ndarray) -> np.ndarray:
    """Fraction of training time the forward-speed command spends in each bin ``[edges[i], edges[i+1])``."""
    from newton_skate.kernels.commands import CommandMode
    from newton_skate.tasks import GAITS

    cmd = GAITS[gait]().commands
    low, high = cmd.lin_vel_x
    if cmd.mode == CommandMode.PUMP_PROFILE:
        zero = (cmd.start_hold + cmd.stop_hold) / cmd.period
    else:
        zero = 0.0
    overlap = np.clip(np.minimum(edges[1:], high) - np.maximum(edges[:-1], low), 0.0, None)
    moving = overlap / (high - low) if high > low else ((edges[:-1] <= low) & (low < edges[1:])).astype(float)
    out = (1.0 - zero) * moving
    out[(edges[:-1] <= 0.0) & (0.0 < edges[1:])] += zero
    return out


def largest_speed_gap(speed: np.ndarray, low: float, high: float) -> tuple[float, float]:
    """Widest interval of [low, high] that no frame's speed falls in: (width [m/s], where it starts [m/s])."""
    points = np.concatenate([[low], np.sort(speed[(speed >= low) & (speed <= high)]), [high]])
    gaps = np.diff(points)
    k = int(np.argmax(gaps))
    return float(gaps[k]), float(points[k])


@dataclass(kw_only=True)
class ProbeSettings:
    """Separability probe (module docstring)."""

    hidden: int = 128
    steps: int = 600
    batch: int = 256
    lr: float = 1e-3
    block_frames: int = 100
    """Frames per block of the self split (2 s)."""
    folds: int = 4
    """Self split: every block is held out once, in one of this many folds."""
    repeats: int = 4
    """Self split: random halvings averaged (one halving's AUC varies by about ±0.1 with ~40 blocks)."""
    test_fraction: float = 0.25
    """Crouch probe: held-out fraction of each set."""
    seed: int = 0


def _train_and_score(a_train: np.ndarray, b_train: np.ndarray, test: np.ndarray, s: ProbeSettings) -> np.ndarray:
    """Train ``a`` (label 1) against ``b`` (label 0); return the logits of ``test`` windows."""
    if min(len(a_train), len(b_train), len(test)) == 0:
        raise ValueError("separability probe: a train or test set is empty; use a longer dataset or rollout")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a tiny MLP: more threads only contend (10-40x slower on a shared 2-core machine)
    try:
        gen = torch.Generator().manual_seed(s.seed)
        torch.manual_seed(s.seed)
        x_train = torch.as_tensor(np.concatenate([a_train, b_train]), dtype=torch.float32)
        mean, std = x_train.mean(0), x_train.std(0).clamp_min(1e-3)
        dim = x_train.shape[1]
        net = torch.nn.Sequential(torch.nn.Linear(dim, s.hidden), torch.nn.ELU(),
                                  torch.nn.Linear(s.hidden, s.hidden), torch.nn.ELU(), torch.nn.Linear(s.hidden, 1))
        optimizer = torch.optim.Adam(net.parameters(), lr=s.lr)
        a_t = (torch.as_tensor(a_train, dtype=torch.float32) - mean) / std
        b_t = (torch.as_tensor(b_train, dtype=torch.float32) - mean) / std
        half = s.batch // 2
        target = torch.cat([torch.ones(half), torch.zeros(half)])
        for _ in range(s.steps):  # balanced batches, whatever the set sizes
            ia = torch.randint(0, len(a_t), (half,), generator=gen)
            ib = torch.randint(0, len(b_t), (half,), generator=gen)
            logits = net(torch.cat([a_t[ia], b_t[ib]])).squeeze(-1)
            loss = torch.nn.functional.binary_cross_entropy_with_logits(logits, target)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            return net((torch.as_tensor(test, dtype=torch.float32) - mean) / std).squeeze(-1).numpy()
    finally:
        torch.set_num_threads(threads)


def separation_scores(score_a: np.ndarray, score_b: np.ndarray) -> dict[str, float]:
    """Balanced accuracy (threshold 0) and ROC AUC = P(score_a > score_b) of held-out logits."""
    accuracy = 0.5 * ((score_a > 0).mean() + (score_b <= 0).mean())
    # Mann-Whitney U from ranks
    ranks = np.argsort(np.argsort(np.concatenate([score_a, score_b]), kind="stable"), kind="stable") + 1.0
    auc = (ranks[: len(score_a)].sum() - len(score_a) * (len(score_a) + 1) / 2) / (len(score_a) * len(score_b))
    return {"accuracy": float(accuracy), "auc": float(auc), "test_windows": [len(score_a), len(score_b)]}


def _self_split_scores(windows: np.ndarray, window_end: np.ndarray, segment_ids: np.ndarray,
                       s: ProbeSettings, seed: int) -> dict[str, float]:
    """One random half/half assignment of the blocks, scored by k-fold over blocks."""
    rng = np.random.default_rng(seed)
    segment = segment_ids[window_end]
    first_frame = {g: int(np.nonzero(segment_ids == g)[0][0]) for g in np.unique(segment_ids)}
    block = segment.astype(np.int64) * 100_000 + (window_end - np.array([first_frame[g] for g in segment])) \
        // s.block_frames
    blocks, block_of_window = np.unique(block, return_inverse=True)
    in_a = (rng.random(len(blocks)) < 0.5)[block_of_window]
    block_fold = rng.integers(0, s.folds, len(blocks))
    fold = block_fold[block_of_window]
    scores_a, scores_b = [], []
    for f in range(s.folds):
        held = fold == f
        # Buffer: blocks next to a held-out block (same segment) are not trained on either, so the classifier
        # cannot score a held-out block by its neighbour's label (that drives the score *below* chance).
        held_blocks = blocks[block_fold == f]
        buffer = np.isin(block, np.concatenate([held_blocks - 1, held_blocks + 1])) & ~held
        train = ~held & ~buffer
        logits = _train_and_score(windows[in_a & train], windows[~in_a & train], windows[held], s)
        scores_a.append(logits[in_a[held]])
        scores_b.append(logits[~in_a[held]])
    return {**separation_scores(np.concatenate(scores_a), np.concatenate(scores_b)), "blocks": int(len(blocks)),
            "folds": s.folds}


def self_separability(windows: np.ndarray, window_end: np.ndarray, segment_ids: np.ndarray,
                      s: ProbeSettings) -> dict[str, float]:
    """Half against half of one dataset (module docstring), mean and spread over ``s.repeats`` random halvings."""
    runs = [_self_split_scores(windows, window_end, segment_ids, s, s.seed + k) for k in range(s.repeats)]
    auc = np.array([r["auc"] for r in runs])
    accuracy = np.array([r["accuracy"] for r in runs])
    return {"accuracy": float(accuracy.mean()), "accuracy_std": float(accuracy.std()), "auc": float(auc.mean()),
            "auc_std": float(auc.std()), "auc_runs": auc.round(4).tolist(), "test_windows": runs[0]["test_windows"],
            "blocks": runs[0]["blocks"], "folds": s.folds, "repeats": s.repeats}


def crouch_windows(gait: str, *, num_worlds: int = 16, steps: int = 150, seed: int = 0) -> np.ndarray:
    """AMP windows [W, 300] of a zero-action ``SkateEnv`` rollout from the default crouch (CPU)."""
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.tasks import GAITS

    if steps <= 5:
        raise ValueError(f"rollout needs more than 5 steps to fill the AMP window, got {steps}")
    env = SkateEnv(GAITS[gait](evaluation=True), num_envs=num_worlds, device="cpu", seed=seed)
    actions = torch.zeros(num_worlds, env.num_actions)
    out = []
    for k in range(steps):
        obs, _, _, _ = env.step(actions)
        if k >= 5:
            out.append(obs["amp"].clone().numpy())
    env.close()
    windows = np.concatenate(out)
    if not np.isfinite(windows).all():
        raise ValueError("crouch rollout produced non-finite AMP windows")
    return windows


def crouch_separability(windows: np.ndarray, crouch: np.ndarray, s: ProbeSettings) -> dict[str, float]:
    """Dataset windows against crouch-rollout windows, each split at random (``test_fraction`` held out)."""
    rng = np.random.default_rng(s.seed)
    held_ref = rng.random(len(windows)) < s.test_fraction
    held_crouch = rng.random(len(crouch)) < s.test_fraction
    logits = _train_and_score(windows[~held_ref], crouch[~held_crouch],
                              np.concatenate([windows[held_ref], crouch[held_crouch]]), s)
    return separation_scores(logits[: held_ref.sum()], logits[held_ref.sum():])


def foot_support(key_points_w: np.ndarray, speed: np.ndarray, segment_ids: np.ndarray, fps: float,
                 clearance: float = FOOT_CLEARANCE) -> dict[str, float]:
    """Stance of the reference from its foot heights: the share of frames with one foot lifted (single support),
    both down, both lifted, the single-support share of moving frames (``|speed| >= STANDING_SPEED``), and the
    support-leg switches (the lifted foot changing sides, within a segment) per minute."""
    feet_z = key_points_w[:, [LEFT_FOOT, RIGHT_FOOT], 2]
    lifted = feet_z - feet_z.min(axis=0) > clearance
    single = lifted[:, 0] ^ lifted[:, 1]
    moving = np.abs(speed) >= STANDING_SPEED
    switches = 0
    for g in np.unique(segment_ids):
        rows = (segment_ids == g) & single
        lifted_side = lifted[rows, 1].astype(int)
        switches += int(np.count_nonzero(np.diff(lifted_side)))
    return {
        "clearance_m": clearance,
        "single_support_fraction": float(single.mean()),
        "double_support_fraction": float((~lifted).all(axis=1).mean()),
        "flight_fraction": float(lifted.all(axis=1).mean()),
        "single_support_fraction_moving": float(single[moving].mean()) if moving.any() else 0.0,
        "switches_per_minute": switches / (len(single) / fps / 60.0),
    }


def dataset_stats(gait: str, path: str | Path | None = None, *, crouch: np.ndarray | None = None,
                  probe: ProbeSettings | None = None) -> dict:
    """Measure one dataset file (module docstring); ``crouch`` are rollout windows (None: skip that probe)."""
    from newton_skate.tasks import GAITS

    probe = probe or ProbeSettings()
    path = Path(path) if path is not None else default_dataset_path(gait)
    with np.load(path, allow_pickle=False) as data:
        speed = forward_speed(data["root_quat_xyzw"].astype(np.float64), data["root_lin_vel_w"].astype(np.float64))
        frames, windows = data["amp_frames"], data["amp_windows"]
        window_end, segment_ids = data["window_end"], data["segment_ids"]
        fps = float(data["fps"])
        support = foot_support(data["key_points_w"].astype(np.float64), speed, segment_ids, fps)
    low, high = GAITS[gait]().commands.lin_vel_x
    width = GAITS[gait].speed_bin_width
    edges = np.round(np.arange(-width, high + 2.0 * width - 1e-9, width) - 0.5 * width, 6)
    counts, _ = np.histogram(np.clip(speed, edges[0], edges[-1] - 1e-9), bins=edges)
    gap, gap_at = largest_speed_gap(speed, 0.0, high)
    names = amp_feature_names()
    report = {
        "gait": gait, "dataset": str(path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path),
        "frames": int(len(speed)), "windows": int(len(windows)), "segments": int(segment_ids.max()) + 1,
        "seconds": round(len(speed) / fps, 2), "size_mb": round(path.stat().st_size / 1e6, 2),
        "speed": {
            "min": float(speed.min()), "max": float(speed.max()), "mean": float(speed.mean()),
            "standing_fraction": float((np.abs(speed) < STANDING_SPEED).mean()),
            "standing_threshold": STANDING_SPEED, "command_range": [0.0, high],
            "largest_gap": gap, "largest_gap_from": gap_at,
            "bin_edges": edges.tolist(), "dataset_fraction": (counts / counts.sum()).tolist(),
            "command_fraction": command_speed_distribution(gait, edges).tolist(),
        },
        "support": support,
        "features": {n: {"mean": float(m), "std": float(s)}
                     for n, m, s in zip(names, frames.mean(0), frames.std(0), strict=True)},
        "probe": asdict(probe),
        "self_separability": self_separability(windows, window_end, segment_ids, probe),
    }
    if crouch is not None:
        report["crouch_separability"] = {**crouch_separability(windows, crouch, probe),
                                         "crouch_windows": int(len(crouch))}
    return report


def format_stats(report: dict) -> str:
    """Render a stats report as Markdown."""
    sp = report["speed"]
    lines = [
        f"# Reference-motion statistics: {report['gait']}",
        "",
        f"Generated by `python -m newton_skate.motion stats --gait {report['gait']}` from `{report['dataset']}` "
        f"({report['frames']} frames = {report['seconds']} s in {report['segments']} segments, "
        f"{report['windows']} windows, {report['size_mb']} MB). See `docs/motion.md`.",
        "",
        "## Forward speed (heading frame) against the training command",
        "",
        f"- range {sp['min']:.3f} – {sp['max']:.3f} m/s, mean {sp['mean']:.3f} m/s; standing (|v| < "
        f"{sp['standing_threshold']} m/s): {100 * sp['standing_fraction']:.1f} % of frames",
        f"- widest uncovered interval in [0, {sp['command_range'][1]:g}] m/s: {sp['largest_gap'] * 1000:.1f} mm/s "
        f"(from {sp['largest_gap_from']:.3f} m/s)",
        "",
        "| speed bin [m/s] | dataset % | command % |",
        "|---|---|---|",
    ]
    edges = sp["bin_edges"]
    for k, (d, c) in enumerate(zip(sp["dataset_fraction"], sp["command_fraction"], strict=True)):
        lines.append(f"| {edges[k]:.3f} – {edges[k + 1]:.3f} | {100 * d:.1f} | {100 * c:.1f} |")
    st = report["support"]
    lines += ["", f"## Stance (a foot more than {100 * st['clearance_m']:g} cm above its lowest height is lifted)", "",
              f"- single support {100 * st['single_support_fraction']:.1f} % of frames "
              f"({100 * st['single_support_fraction_moving']:.1f} % of moving frames), both feet down "
              f"{100 * st['double_support_fraction']:.1f} %, both lifted {100 * st['flight_fraction']:.1f} %",
              f"- support-leg switches: {st['switches_per_minute']:.1f} per minute"]
    lines += ["", "## Separability (held-out accuracy / ROC AUC of a small classifier; 0.5 = chance)", ""]
    blocks = f"{report['probe']['block_frames']}-frame blocks, {report['probe']['folds']} folds"
    for key, label in (("self_separability", f"half A vs half B of the dataset ({blocks})"),
                       ("crouch_separability", "dataset vs zero-action default-crouch rollout")):
        if key in report:
            r = report[key]
            spread = f" ± {r['auc_std']:.3f} over {r['repeats']} random halvings" if "auc_std" in r else ""
            lines.append(f"- {label}: accuracy {r['accuracy']:.3f}, AUC {r['auc']:.3f}{spread} "
                         f"(held-out windows {r['test_windows']})")
    lines += ["", "## AMP frame features (60 values, `kernels/amp.py` layout)", "",
              "| feature | mean | std |", "|---|---|---|"]
    for name, f in report["features"].items():
        lines.append(f"| {name} | {f['mean']:.4f} | {f['std']:.4f} |")
    return "\n".join(lines) + "\n"


def speed_figure(report: dict, path: str | Path, *, dataset: str | Path | None = None) -> Path:
    """Plot forward speed over each session and its histogram against the command distribution."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gait = report["gait"]
    source = Path(dataset) if dataset is not None else REPO_ROOT / report["dataset"]
    with np.load(source, allow_pickle=False) as data:
        speed = forward_speed(data["root_quat_xyzw"].astype(np.float64), data["root_lin_vel_w"].astype(np.float64))
        segments, fps = data["segment_ids"], float(data["fps"])
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.6), gridspec_kw={"width_ratios": [1.4, 1]})
    for g in np.unique(segments):
        rows = segments == g
        left.plot(np.arange(rows.sum()) / fps, speed[rows], lw=0.8, label=f"segment {g}")
    left.set_xlabel("time in segment [s]")
    left.set_ylabel("forward speed [m/s]")
    left.set_title(f"{gait}: sessions (stand, start, glide, stop)")
    left.legend(fontsize=7, ncol=2, loc="upper left")
    sp = report["speed"]
    edges = np.array(sp["bin_edges"])
    centres, width = 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)
    right.bar(centres, np.array(sp["dataset_fraction"]) * 100, width=width * 0.9, label="dataset frames",
              color="tab:blue", alpha=0.7)
    right.step(edges, np.append(sp["command_fraction"], 0.0) * 100, where="post", color="k", label="training command")
    right.set_xlabel("forward speed [m/s]")
    right.set_ylabel("% of frames / of command time")
    right.set_title(f"coverage: widest gap {sp['largest_gap'] * 1000:.0f} mm/s, "
                    f"standing {100 * sp['standing_fraction']:.0f} %")
    right.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_stats(gait: str, *, dataset: str | Path | None = None, out_dir: str | Path | None = None,
                rollout_worlds: int = 16, rollout_steps: int = 150, probe: ProbeSettings | None = None) -> list[Path]:
    """Measure a dataset and write ``motion_stats_<gait>.{json,md}`` and ``figures/motion_speed_<gait>.png``.

    ``rollout_steps = 0`` skips the crouch rollout (and its probe). Return the written paths.
    """
    out_dir = Path(out_dir) if out_dir is not None else REPO_ROOT / "docs"
    crouch = crouch_windows(gait, num_worlds=rollout_worlds, steps=rollout_steps) if rollout_steps > 0 else None
    report = dataset_stats(gait, dataset, crouch=crouch, probe=probe)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / f"motion_stats_{gait}.json"
    json_path.write_text(json.dumps(report, indent=1) + "\n")
    md_path = out_dir / f"motion_stats_{gait}.md"
    md_path.write_text(format_stats(report))
    figure = speed_figure(report, out_dir / "figures" / f"motion_speed_{gait}.png",
                          dataset=dataset if dataset is not None else default_dataset_path(gait))
    return [json_path, md_path, figure]

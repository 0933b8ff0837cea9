"""Discriminator saturation under a fixed policy: D's own training, one setting per run (issue 14, docs/amp.md).

    python -m benchmarks.disc_saturation --gait pump --num-envs 64 --rollouts 4 --iterations 25 \
        --settings old default --out DIR [--save-windows | --windows DIR/windows_pump.pt]

First it collects ``rollouts`` rollouts of ``num_steps_per_env`` steps from the real ``SkateEnv`` under the
initial policy (or ``--checkpoint``), scoring the windows exactly as ``AMPPPO.process_env_step`` does (terminal
windows for worlds that reset, non-finite ones dropped), and saves them (``--windows`` reuses them). Then, per
setting, it builds a fresh D from the gait's learner config with the setting's ``DiscriminatorTrainingCfg`` overrides
and runs
``iterations`` learning iterations of ``AMPPPO.update_discriminator`` alone, the code ``update()`` runs: each
iteration puts the next rollout's windows into the replay buffer (cycling through the collected ones), updates the
normalizer and trains D; then it scores that rollout's windows and fresh reference windows. The policy does not
learn, the worst case that issue 14's run came close to (its policy learned nothing): what is measured is how fast
and how far D separates a fixed policy from the reference, and whether r_amp then still varies across policy
windows (a policy gradient needs that spread) or is pinned at 0.

Writes ``<out>/disc_saturation_<gait>.csv`` (one row per setting and iteration) and prints one line per iteration.
Settings: the names of :data:`PRESETS`, or ``name:field=value,field=value`` with ``DiscriminatorTrainingCfg`` fields
(on top of the
preset ``name``, or of ``base=<preset>``, else of today's defaults).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import torch
import tyro

from newton_skate.tasks import Gait, pump_glide

OLD_BATCH = -1
"""Sentinel ``batch_size`` of the "old" preset, resolved at run time to the rollout size // 4 (how D's mini-batches
were sized before: PPO's 4 mini-batches)."""

PRESETS: dict[str, dict] = {
    "old": {"optimizer": "adam", "num_updates_per_iteration": 20, "batch_size": OLD_BATCH, "learning_rate": 1e-4,
            "logit_reg_weight": 0.0, "weight_decay": 0.0, "output_weight_decay": 0.0},
    "default": {},
    "lr_1e-4": {"learning_rate": 1e-4},
    "updates_20": {"num_updates_per_iteration": 20},
    "updates_1": {"num_updates_per_iteration": 1},
    "logit_reg": {"logit_reg_weight": 0.01},
    "weight_decay": {"weight_decay": 1e-3, "output_weight_decay": 1e-1},
    "no_velocities": {"zero_blocks": ("joint_vel", "root_ang_vel_base")},
}
"""Named settings: ``DiscriminatorTrainingCfg`` overrides of the gait's learner config (``default``: none, today's
defaults;
``old``: the learner as it was before the saturation controls)."""

FIELDS = ("setting", "iteration", "d_updates", "batch_size", "learning_rate", "optimizer", "logit_reg_weight",
          "weight_decay", "output_weight_decay", "d_ref", "d_policy", "d_gap", "grad_penalty",
          "r_amp_policy_mean", "r_amp_policy_std", "r_amp_policy_p90", "r_amp_reference_mean", "output_weight_norm",
          "wall_s")


@dataclass(kw_only=True)
class Args:
    """Options of ``python -m benchmarks.disc_saturation``."""

    gait: Gait = pump_glide.NAME
    """Gait (env, reference data, AMP constants)."""
    out: Path
    """Output folder (CSV, collected windows)."""
    settings: tuple[str, ...] = ("old", "default", "lr_1e-4", "updates_20", "logit_reg", "weight_decay")
    """Preset names or ``name:field=value,...`` (DiscriminatorTrainingCfg fields)."""
    num_envs: int = 64
    """Worlds of the collecting env."""
    rollouts: int = 4
    """Rollouts (of the learner's num_steps_per_env steps) to collect; the iterations cycle through them."""
    iterations: int = 25
    """Learning iterations of D per setting."""
    windows: Path | None = None
    """Reuse windows saved by an earlier run (``--save-windows``; skips the rollouts)."""
    save_windows: bool = False
    """Save the collected windows to ``<out>/windows_<gait>.pt`` (4 rollouts of 4096 envs: ~470 MB)."""
    checkpoint: Path | None = None
    """Policy to collect with (default: the initial policy)."""
    device: str = "cpu"
    """Torch/Warp device."""
    seed: int = 0
    """Seed of D's initialization and batches (the same for every setting)."""
    max_minutes: float | None = None
    """Stop a setting after the iteration that ends past this budget (CPU: keep each run short)."""
    threads: int = 1
    """torch CPU threads (1 is fastest on a shared machine)."""
    set: tuple[str, ...] = ()
    """train.py ``--set KEY=VALUE`` overrides of the collecting run (e.g. the policy's initial std)."""
    report: bool = False
    """Only print the Markdown table of the CSV already in ``out`` (D_gap, r_amp at a few iterations per setting)."""
    feature_shift: bool = False
    """Also write ``<out>/feature_shift_<gait>.csv``: per AMP feature of the newest frame, the policy windows' mean
    shift from the reference's in reference standard deviations, and their std ratio (what tells them apart), and
    print the largest shifts."""


def parse_setting(text: str) -> tuple[str, dict]:
    """Return (name, DiscriminatorTrainingCfg overrides) of a preset name or ``name:field=value,...``."""
    if ":" not in text:
        if text not in PRESETS:
            raise ValueError(f"unknown setting {text!r}: use one of {sorted(PRESETS)} or name:field=value,...")
        return text, dict(PRESETS[text])
    name, _, body = text.partition(":")
    overrides = dict(PRESETS.get(name, {}))
    for item in filter(None, body.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"setting {text!r}: {item!r} is not field=value")
        if key == "base":  # start from a preset: old_logit:base=old,logit_reg_weight=0.05
            if value not in PRESETS:
                raise ValueError(f"setting {text!r}: unknown base {value!r}; presets are {sorted(PRESETS)}")
            overrides = {**PRESETS[value], **overrides}
            continue
        if key == "optimizer":
            overrides[key] = value
        elif key == "zero_blocks":  # benchmark-only: blocks zeroed in policy and reference windows alike
            overrides[key] = tuple(filter(None, value.split("+")))
        elif "/" in value:  # one value per AMP frame block: normalizer_std_floor=0/0.5/0/0/0.3
            overrides[key] = tuple(float(v) for v in value.split("/"))
        else:
            overrides[key] = int(value) if value.lstrip("-").isdigit() else float(value)
    return name, overrides


def block_mask(blocks: tuple[str, ...], dim: int) -> torch.Tensor:
    """``[dim]`` ones with the features of the named AMP frame blocks (``AMP_FRAME_TERMS`` names) zeroed."""
    from newton_skate.kernels.amp import AMP_FRAME_SIZE, AMP_FRAME_TERMS

    names = [n for n, _ in AMP_FRAME_TERMS]
    unknown = sorted(set(blocks) - set(names))
    if unknown:
        raise ValueError(f"zero_blocks: unknown blocks {unknown}; the blocks are {names}")
    frame = torch.cat([torch.full((size,), 0.0 if n in blocks else 1.0) for n, size in AMP_FRAME_TERMS])
    return frame.repeat(dim // AMP_FRAME_SIZE)


def collect_windows(args: Args) -> tuple[torch.Tensor, object]:
    """Build the env and learner as train.py does; return (windows ``[rollouts, num_envs * steps, dim]``, runner)."""
    from newton_skate.training.train import TrainArgs, build_run

    log_root = Path(tempfile.mkdtemp(prefix="disc_saturation_"))
    train_args = TrainArgs(gait=args.gait, num_envs=args.num_envs, max_iterations=1, device=args.device,
                           seed=args.seed, log_root=log_root, run_name="collect",
                           resume=args.checkpoint, overrides=tuple(args.set))
    env, runner, _, _, learner = build_run(train_args)
    alg = runner.alg
    rollouts = []
    with torch.inference_mode():
        obs = env.get_observations().to(runner.device)
        for _ in range(args.rollouts):
            rows = []
            for _ in range(learner.num_steps_per_env):
                actions = alg.act(obs)
                obs, _, _, extras = env.step(actions.to(env.device))
                obs = obs.to(runner.device)
                windows = alg.scored_amp_windows(obs, extras)
                rows.append(windows[torch.isfinite(windows).all(dim=-1)].clone())
            rollouts.append(torch.cat(rows))
    size = min(r.shape[0] for r in rollouts)
    return torch.stack([r[:size] for r in rollouts]), runner


def run_setting(alg, name: str, overrides: dict, windows: torch.Tensor, args: Args) -> list[dict]:
    """Train a fresh D with ``overrides`` on the collected rollouts; return one row per iteration."""
    from newton_skate.amp.discriminator import amp_reward
    from newton_skate.amp.replay_buffer import AMPReplayBuffer

    rollout_size = windows.shape[1]
    overrides = dict(overrides)
    mask = block_mask(overrides.pop("zero_blocks", ()), windows.shape[-1]).to(windows.device)
    windows = windows * mask
    sample_reference = alg.base_sample_reference
    alg._sample_reference = lambda n: sample_reference(n) * mask.to(alg.device)
    if overrides.get("batch_size") == OLD_BATCH:
        overrides["batch_size"] = max(1, rollout_size // 4)
    alg.amp_cfg = dataclasses.replace(alg.base_amp_cfg, **overrides)
    torch.manual_seed(args.seed)
    alg.build_discriminator(windows.shape[-1])
    alg.amp_replay_buffer = AMPReplayBuffer(alg.amp_cfg.replay_buffer_size, windows.shape[-1], device=alg.device)
    disc = alg.discriminator
    rows, start = [], time.monotonic()
    for it in range(args.iterations):
        rollout = windows[it % windows.shape[0]].to(alg.device)
        alg.amp_replay_buffer.insert(rollout)
        loss, d_ref, d_pi, gp, w_norm = alg.update_discriminator(rollout.shape[0]).tolist()
        with torch.no_grad():
            r_pi = disc.reward(rollout)
            r_ref = amp_reward(disc(alg._sample_reference(rollout.shape[0])), eta=disc.eta, c_amp=disc.c_amp)
        row = {"setting": name, "iteration": it, "d_updates": alg.discriminator_update_count,
               "batch_size": alg.amp_cfg.batch_size, "learning_rate": alg.amp_cfg.learning_rate,
               "optimizer": alg.amp_cfg.optimizer, "logit_reg_weight": alg.amp_cfg.logit_reg_weight,
               "weight_decay": alg.amp_cfg.weight_decay, "output_weight_decay": alg.amp_cfg.output_weight_decay,
               "d_ref": d_ref, "d_policy": d_pi, "d_gap": d_ref - d_pi,
               "grad_penalty": gp, "r_amp_policy_mean": r_pi.mean().item(), "r_amp_policy_std": r_pi.std().item(),
               "r_amp_policy_p90": r_pi.quantile(0.9).item(), "r_amp_reference_mean": r_ref.mean().item(),
               "output_weight_norm": w_norm, "wall_s": time.monotonic() - start}
        if not all(math.isfinite(v) for v in row.values() if isinstance(v, float)):
            raise FloatingPointError(f"setting {name}: non-finite D statistics at iteration {it}: {row}")
        rows.append(row)
        print(f"[disc_saturation] {name:>14} it {it:3d}  D_gap {row['d_gap']:7.3f}  r_amp(pi) "
              f"{row['r_amp_policy_mean']:.3f}±{row['r_amp_policy_std']:.3f}  r_amp(ref) "
              f"{row['r_amp_reference_mean']:.3f}  |W_out| {w_norm:.3f}  {row['wall_s']:.0f} s", flush=True)
        if args.max_minutes is not None and time.monotonic() - start > 60.0 * args.max_minutes:
            break
    return rows


def feature_shift(policy: torch.Tensor, reference: torch.Tensor) -> list[dict]:
    """Per feature of the newest frame of ``[N, 5 * 60]`` windows: ``shift`` = (policy mean − reference mean) /
    reference std and ``std_ratio`` = policy std / reference std (a floor of 1e-6 under the reference std), sorted
    by |shift|, largest first."""
    from newton_skate.kernels.amp import AMP_FRAME_SIZE
    from newton_skate.motion.stats import amp_feature_names

    if policy.shape[-1] != reference.shape[-1] or policy.shape[-1] % AMP_FRAME_SIZE:
        raise ValueError(f"feature_shift: windows of {policy.shape[-1]} and {reference.shape[-1]} values; both must "
                         f"be whole frames of {AMP_FRAME_SIZE}")
    newest_pi = policy[:, -AMP_FRAME_SIZE:].double()
    newest_ref = reference[:, -AMP_FRAME_SIZE:].double()
    ref_std = newest_ref.std(0).clamp_min(1e-6)
    shift = (newest_pi.mean(0) - newest_ref.mean(0)) / ref_std
    ratio = newest_pi.std(0) / ref_std
    rows = [{"feature": name, "shift": float(d), "std_ratio": float(r), "policy_mean": float(mp),
             "reference_mean": float(mr), "reference_std": float(sd)}
            for name, d, r, mp, mr, sd in zip(amp_feature_names(), shift, ratio, newest_pi.mean(0),
                                              newest_ref.mean(0), ref_std, strict=True)]
    return sorted(rows, key=lambda row: -abs(row["shift"]))


def write_feature_shift(alg, windows: torch.Tensor, args: Args, *, shown: int = 12) -> Path:
    """``feature_shift`` of every collected window against as many reference windows, as a CSV; print the top."""
    policy = windows.reshape(-1, windows.shape[-1]).cpu()
    with torch.no_grad():
        reference = alg.base_sample_reference(policy.shape[0]).cpu()
    rows = feature_shift(policy, reference)
    path = args.out / f"feature_shift_{args.gait}.csv"
    with open(path, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for row in rows[:shown]:
        print(f"[disc_saturation] {row['feature']:>24}  shift {row['shift']:+7.2f} ref std  std ratio "
              f"{row['std_ratio']:6.2f}  (policy {row['policy_mean']:+.3f}, reference {row['reference_mean']:+.3f})",
              flush=True)
    print(f"[disc_saturation] wrote {path}", flush=True)
    return path


def markdown_table(rows: list[dict], *, iterations: tuple[int, ...] = (0, 4, 9, 14, 19, 24)) -> str:
    """Markdown table of D_gap and r_amp (policy mean ± std / reference) per setting at the given iterations (the
    last one a setting reached when it stopped earlier)."""
    settings = list(dict.fromkeys(row["setting"] for row in rows))
    header = ("| setting | D steps x batch | it | D updates | D_gap | r_amp(pi) mean ± std | r_amp(pi) p90 "
              "| r_amp(ref) |")
    lines = [header, "|---|---|---|---|---|---|---|---|"]
    for name in settings:
        mine = {int(row["iteration"]): row for row in rows if row["setting"] == name}
        shown = [it for it in iterations if it in mine] or [max(mine)]
        if max(mine) not in shown:
            shown.append(max(mine))
        for it in shown:
            row = mine[it]
            per_it = int(row["d_updates"]) // (it + 1)
            lines.append(f"| {name} | {per_it} x {row['batch_size']} | {it} | {row['d_updates']} | "
                         f"{float(row['d_gap']):.2f} | {float(row['r_amp_policy_mean']):.2f} ± "
                         f"{float(row['r_amp_policy_std']):.2f} | {float(row['r_amp_policy_p90']):.2f} | "
                         f"{float(row['r_amp_reference_mean']):.2f} |")
    return "\n".join(lines)


def main(args: Args) -> Path:
    """Collect (or load) windows, run every setting, write the CSV; return its path."""
    torch.set_num_threads(args.threads)
    if args.report:
        path = args.out / f"disc_saturation_{args.gait}.csv"
        with open(path) as file:
            print(markdown_table(list(csv.DictReader(file))))
        return path
    settings = [parse_setting(text) for text in args.settings]  # bad names fail before anything is built
    args.out.mkdir(parents=True, exist_ok=True)
    windows_path = args.out / f"windows_{args.gait}.pt"
    if args.windows is not None:
        windows = torch.load(args.windows, map_location="cpu")
        from newton_skate.training.train import TrainArgs, build_run

        # a 1-world run for the learner, its reference data and the gait's config (no rollouts needed)
        # with the checkpoint and --set of the collecting run, so that D's reference is the one the windows met
        train_args = TrainArgs(gait=args.gait, num_envs=1, max_iterations=1, device=args.device, seed=args.seed,
                               log_root=Path(tempfile.mkdtemp(prefix="disc_saturation_")), run_name="d_only",
                               resume=args.checkpoint, overrides=tuple(args.set))
        _, runner, _, _, _ = build_run(train_args)
    else:
        windows, runner = collect_windows(args)
        print(f"[disc_saturation] collected {tuple(windows.shape)} windows", flush=True)
        if args.save_windows:
            torch.save(windows.cpu(), windows_path)
            print(f"[disc_saturation] saved them to {windows_path}", flush=True)
    alg = runner.alg
    alg.base_amp_cfg = alg.amp_cfg
    alg.base_sample_reference = alg._sample_reference
    if args.feature_shift:
        write_feature_shift(alg, windows, args)
    path = args.out / f"disc_saturation_{args.gait}.csv"
    new_file = not path.exists()
    with open(path, "a", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS)
        if new_file:
            writer.writeheader()
        for name, overrides in settings:
            for row in run_setting(alg, name, overrides, windows, args):
                writer.writerow(row)
            file.flush()
    print(f"[disc_saturation] wrote {path}", flush=True)
    return path


if __name__ == "__main__":
    from newton_skate.cli import configure_output

    configure_output(verbose=False)
    main(tyro.cli(Args, prog="python -m benchmarks.disc_saturation"))

"""Can the policy read its own forward speed? ``python -m newton_skate.analysis.speed_readout --gait push``.

The paper's policy observes base angular velocity, projected gravity, the command, the non-wheel joint states and
its previous actions. It sees no linear velocity and no wheel state. On passive wheels a glide looks nearly the
same at every speed, so tracking a speed command needs whatever the observation still carries about speed.

The probe kicks worlds to forward speeds uniform in [0, ``max_speed``] under zero actions (the PD crouch). It lets
them glide and collects, every ``sample_every`` control steps after ``settle_steps``, the policy input beside the
true heading-frame forward speed. A ridge regression of speed on the input is fitted on one seed's worlds and
scored on another's (``held_out_r2``, ``held_out_mean_abs_error``). The input is the newest frame beside the
history's mean per value (2 × 72 features whatever the history length, so longer histories are not penalised by
more features than worlds). Under the training config the observation noise and the domain randomization (wheel
damping, PD gains, masses) are on; ``--evaluation`` turns them off.

Measured on the CPU (160 worlds, 2026-12-25, docs/dev/notes_issue27.md): Push under the training config, history 5:
R² 0.79, mean error 0.13 m/s; history 50: 0.86, 0.10 m/s. Evaluation config, history 5: R² 0.94, 0.025 m/s.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedReadout:
    """How well a linear read of the policy input predicts the forward speed (module docstring)."""

    gait: str
    history_length: int
    evaluation: bool
    samples: int
    speed_min: float
    speed_max: float
    held_out_r2: float
    held_out_mean_abs_error: float


def glide_samples(gait: str, *, history_length: int, evaluation: bool, num_envs: int, seed: int,
                  observation_noise: bool | None = None, max_speed: float = 1.5, settle_steps: int = 80,
                  steps: int = 140, sample_every: int = 5,
                  device: str = "cpu") -> tuple[np.ndarray, np.ndarray]:
    """(features [N, 144], forward speed [N]) of gliding worlds kicked to speeds uniform in [0, ``max_speed``];
    ``observation_noise`` overrides the config's (None: keep it)."""
    import torch

    from newton_skate.analysis.propulsion import forward_speed_w
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.kernels.observations import POLICY_FRAME_SIZE
    from newton_skate.tasks import GAITS

    if not 0 <= settle_steps < steps:
        raise ValueError(f"settle_steps must be in [0, steps), got {settle_steps} of {steps}")
    cfg = GAITS[gait](evaluation=evaluation)
    cfg.observations.history_length = history_length
    if observation_noise is not None:
        cfg.observations.noise.enabled = observation_noise
    env = SkateEnv(cfg, num_envs=num_envs, device=device, seed=seed)  # its 20 s episodes outlast the probe's steps
    speeds = np.random.default_rng(seed).uniform(0.0, max_speed, num_envs)
    zeros = torch.zeros(num_envs, env.num_actions, device=env.device)
    env.set_command((0.0, 0.0, 0.0))
    for _ in range(10):  # settle into the crouch before the kick
        env.step(zeros)
    env.kick_base(np.stack([speeds, np.zeros(num_envs), np.zeros(num_envs)], axis=1))
    features, targets = [], []
    for step in range(steps):
        obs, _, done, _ = env.step(zeros)
        if step >= settle_steps and (step - settle_steps) % sample_every == 0:
            living = ~done.bool().cpu().numpy()  # a world reset this step restarts at rest: not a glide sample
            frames = obs["policy"].cpu().numpy().reshape(num_envs, history_length, POLICY_FRAME_SIZE)
            forward = forward_speed_w(env)
            features.append(np.hstack([frames[:, -1], frames.mean(axis=1)])[living])
            targets.append(forward[living])
    env.close()
    return np.concatenate(features), np.concatenate(targets)


def ridge_readout(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray, test_y: np.ndarray,
                  *, ridge: float = 1e-2) -> tuple[float, float]:
    """(R², mean |error|) on the test set of a ridge regression fitted on standardised training features."""
    mean, scale = train_x.mean(axis=0), train_x.std(axis=0) + 1e-6

    def design(x):
        return np.hstack([(x - mean) / scale, np.ones((len(x), 1))])

    a = design(train_x)
    weights = np.linalg.solve(a.T @ a + ridge * len(a) * np.eye(a.shape[1]), a.T @ train_y)
    predicted = design(test_x) @ weights
    r2 = 1.0 - float(((predicted - test_y) ** 2).sum() / ((test_y - test_y.mean()) ** 2).sum())
    return r2, float(np.abs(predicted - test_y).mean())


def probe_speed_readout(gait: str, *, history_lengths: tuple[int, ...], evaluation: bool, num_envs: int,
                        observation_noise: bool | None = None, device: str = "cpu") -> list[SpeedReadout]:
    """One readout per history length: fitted on seed 1's worlds, scored on seed 2's."""
    results = []
    for history in history_lengths:
        options = dict(history_length=history, evaluation=evaluation, num_envs=num_envs,
                       observation_noise=observation_noise, device=device)
        train_x, train_y = glide_samples(gait, seed=1, **options)
        test_x, test_y = glide_samples(gait, seed=2, **options)
        r2, error = ridge_readout(train_x, train_y, test_x, test_y)
        results.append(SpeedReadout(gait=gait, history_length=history, evaluation=evaluation, samples=len(train_y),
                                    speed_min=float(train_y.min()), speed_max=float(train_y.max()),
                                    held_out_r2=r2, held_out_mean_abs_error=error))
    return results


def main(argv: list[str] | None = None) -> None:
    """Print one line per history length."""
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.analysis.speed_readout",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=tuple(GAITS), required=True)
    parser.add_argument("--num-envs", type=int, default=160)
    parser.add_argument("--history-lengths", type=int, nargs="+", default=[5, 50])
    parser.add_argument("--evaluation", action="store_true",
                        help="the evaluation config: no observation noise, no domain randomization")
    parser.add_argument("--no-observation-noise", action="store_true",
                        help="turn the observation noise off, keep the config's domain randomization")
    args = parser.parse_args(argv)
    if args.num_envs < 2 or min(args.history_lengths) < 1:
        parser.error("--num-envs must be >= 2 and every history length >= 1")
    for result in probe_speed_readout(args.gait, history_lengths=tuple(args.history_lengths),
                                      evaluation=args.evaluation, num_envs=args.num_envs,
                                      observation_noise=False if args.no_observation_noise else None):
        print(f"{result.gait} history {result.history_length} ({'evaluation' if result.evaluation else 'training'}"
              f" config): {result.samples} samples, speed {result.speed_min:.2f}-{result.speed_max:.2f} m/s, "
              f"held-out R² {result.held_out_r2:.3f}, mean |error| {result.held_out_mean_abs_error:.3f} m/s",
              flush=True)


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)  # quiet Warp start-up (Warp 1.19 logs its module loads at INFO), one-line errors

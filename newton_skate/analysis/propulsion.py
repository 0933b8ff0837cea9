"""Does the reference propel? ``python -m newton_skate.analysis.propulsion --gait push``.

A reference motion shows a speed profile and the strokes meant to drive it, but it is kinematics: the synthesis
(``motion/sessions.py``) draws the root's speed from a profile, whatever work the strokes could do. This probe asks
the simulator. From reference starts drawn uniformly over the dataset's windows (any speed, nominal physics), two
runs of the same starts:

- ``track``: every step commands the next reference frame's joint positions (open loop, as ``start_probes``);
- ``hold``: every step commands the start frame's joint positions (the same posture, no stroke): it coasts.

Over ``seconds`` (or until a world falls) each world reports its heading-frame forward-speed change in both runs
and the reference's own change over the same frames. The strokes' thrust is ``track - hold``; the windows that
matter are those where the reference speeds up (``ref_gain > ACCELERATING``). Holding a posture with yawed skates
also scrubs, so ``track - hold`` is an upper bound on the thrust; a straight glide loses ~0.03 m/s² to the
bearings. A reference whose strokes cannot produce its own acceleration gives the style reward (AMP) no
propulsion to imitate: the policy has to find it from the task reward alone.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import asdict, dataclass

import numpy as np
import torch

from newton_skate.analysis.start_probes import action_for_targets, make_probe_env, reference_start_frames

ACCELERATING = 0.1
"""[m/s] A window "speeds up" when its reference gains more than this over the probe."""


@dataclass(frozen=True)
class PropulsionProbe:
    """The probe's means over the windows where the reference speeds up (module docstring)."""

    gait: str
    worlds: int
    seconds: float
    accelerating_windows: int
    """Worlds whose reference gains > ``ACCELERATING`` m/s over the probe."""
    ref_gain: float
    """Mean forward-speed change of the reference over the frames the world stayed up [m/s]."""
    track_gain: float
    """Mean forward-speed change of the world tracking the reference open loop [m/s]."""
    hold_gain: float
    """Mean forward-speed change of the world holding its start posture (coasting) [m/s]."""
    track_up_seconds: float
    """Mean time up while tracking, capped at ``seconds`` [s]."""

    @property
    def thrust_gain(self) -> float:
        """What the strokes add to coasting [m/s] (``track_gain - hold_gain``)."""
        return self.track_gain - self.hold_gain


def forward_speed_w(env) -> np.ndarray:
    """Each world's root forward velocity in its heading frame [m/s], shape [W]."""
    from newton_skate.motion.dataset import forward_speed

    s = env.sim.buffers
    return forward_speed(s.root_quat_w.numpy().astype(np.float64), s.root_lin_vel_w.numpy().astype(np.float64))


def _run(gait: str, *, num_envs: int, seconds: float, seed: int, hold: bool, motion_file: str | None):
    """One run of the probe: start frame [W], last frame of the start's segment [W], steps up [W], forward speed
    after k steps [W, steps + 1] (k = 0: at reset; frozen once a world fell), the reference's speed per frame [T],
    the control step [s]."""
    from newton_skate.tasks import GAITS

    cfg = GAITS[gait](evaluation=True)
    if motion_file is not None:
        cfg.amp.motion_file = motion_file
    env = make_probe_env(gait, num_envs=num_envs, seed=seed, reference_fraction=1.0, cfg=cfg, all_windows=True)
    start, last, joint_pos = reference_start_frames(env)
    steps = int(round(seconds / env.dt))
    speed = np.zeros((num_envs, steps + 1))
    speed[:, 0] = forward_speed_w(env)
    up = np.full(num_envs, steps, dtype=np.int64)
    alive = np.ones(num_envs, dtype=bool)
    for k in range(steps):
        frames = start if hold else torch.minimum(start + k + 1, last)
        _, _, done, _ = env.step(action_for_targets(env, joint_pos[frames]))
        ended = done.cpu().numpy().astype(bool) & alive
        up[ended] = k  # the step that ended the episode reset the world: its speed is the one before
        alive &= ~ended
        speed[:, k + 1] = np.where(alive, forward_speed_w(env), speed[:, k])
    frame_speed, dt = env.motion.frame_forward_speed.cpu().numpy(), env.dt
    env.close()
    return start.numpy(), last.numpy(), up, speed, frame_speed, dt


def probe_propulsion(gait: str, *, num_envs: int = 32, seconds: float = 1.5, seed: int = 1,
                     motion_file: str | None = None) -> PropulsionProbe:
    """Open-loop strokes against coasting from the same reference starts (module docstring); ``motion_file``: a
    dataset other than the gait's own (e.g. a new reference before it is committed)."""
    runs = [_run(gait, num_envs=num_envs, seconds=seconds, seed=seed, hold=hold, motion_file=motion_file)
            for hold in (False, True)]
    (start, last, up, tracked, frame_speed, dt), (start_hold, _, up_hold, held, _, _) = runs
    if not np.array_equal(start, start_hold) or not np.allclose(tracked[:, 0], held[:, 0], atol=1e-5):
        raise RuntimeError("the track and hold runs did not start from the same reference frames")
    # both runs compared over the same time: the whole probe, or until the first of the two falls
    steps_up = np.minimum(up, up_hold)
    rows = np.arange(num_envs)
    track_gain = tracked[rows, steps_up] - tracked[:, 0]
    hold_gain = held[rows, steps_up] - held[:, 0]
    ref_gain = frame_speed[np.minimum(start + steps_up, last)] - frame_speed[start]
    accelerating = (ref_gain > ACCELERATING) & (steps_up > 0)
    count = int(accelerating.sum())

    def mean(values: np.ndarray) -> float:
        return float(values[accelerating].mean()) if count else math.nan

    return PropulsionProbe(gait, num_envs, seconds, count, ref_gain=mean(ref_gain), track_gain=mean(track_gain),
                           hold_gain=mean(hold_gain), track_up_seconds=float(np.mean(up * dt)))


def main(argv: list[str] | None = None) -> None:
    """Print the probe of one or more gaits, one line each."""
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.analysis.propulsion",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=tuple(GAITS), nargs="+", default=list(GAITS))
    parser.add_argument("--num-envs", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=1.5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--motion-file", default=None, help="a dataset .npz other than the gait's own")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    for gait in args.gait:
        result = probe_propulsion(gait, num_envs=args.num_envs, seconds=args.seconds, seed=args.seed,
                                  motion_file=args.motion_file)
        fields = asdict(result) | {"thrust_gain": result.thrust_gain}
        print(" ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in fields.items()),
              flush=True)


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)  # quiet Warp start-up (Warp 1.19 logs its module loads at INFO), one-line errors

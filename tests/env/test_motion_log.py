"""The motion log tells a skater from a stander (kernels/motion_log.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from newton_skate.env.skate_env import SkateEnv
from newton_skate.eval.metrics import to_yaw_frame
from newton_skate.kernels.motion_log import MOTION_LOG_KEYS
from newton_skate.motion.dataset import MotionDataset, default_dataset_path
from newton_skate.tasks import GAITS


def _log(extras: dict) -> dict[str, float]:
    return {k: float(extras["log"][k]) for k in MOTION_LOG_KEYS}


def test_a_standing_robot_reads_as_not_moving_and_a_pushed_one_as_moving():
    cfg = GAITS["pump"](evaluation=True)
    cfg.episode_length = 0.6  # time-outs after 30 steps: the episode distance is logged
    env = SkateEnv(cfg, num_envs=2, device="cpu", seed=1)
    env.set_command((0.4, 0.0, 0.0))
    zeros = torch.zeros(2, env.num_actions)
    env.step(zeros)  # the override is the command of the next step
    _, _, _, extras = env.step(zeros)
    standing = _log(extras)
    assert standing["Motion/move_fraction"] == pytest.approx(1.0)
    assert standing["Motion/move_command_speed"] == pytest.approx(0.4, abs=1e-5)
    assert abs(standing["Motion/move_forward_speed"]) < 0.05
    assert standing["Motion/move_speed_ratio"] < 0.15
    assert standing["Motion/move_tracking"] < 0.3  # phi of a 0.4 m/s error

    env.kick_base(np.tile([0.4, 0.0, 0.0], (2, 1)))
    seen, ended = [], None
    for _ in range(32):
        _, _, done, extras = env.step(zeros)
        if bool(done.any()) and ended is None:
            ended = _log(extras)["Motion/episode_forward_distance"]
        seen.append(_log(extras))
    assert seen[0]["Motion/move_forward_speed"] > 0.3
    assert seen[0]["Motion/move_speed_ratio"] > 0.75
    # the evaluation's starts are at rest: the rest-start entries are the same worlds, kicked mid-episode
    assert seen[0]["Motion/rest_start_fraction"] == pytest.approx(1.0)
    assert seen[0]["Motion/rest_start_move_speed_ratio"] == pytest.approx(seen[0]["Motion/move_speed_ratio"])
    assert seen[25]["Motion/move_tracking"] > 0.7  # phi reads the filtered velocity (alpha 0.1): it lags the kick
    # gliding ~0.38 m/s for the rest of the 0.6 s episode: ~0.21 m forward
    assert ended is not None and 0.16 < ended < 0.25, ended
    assert _log(extras)["Motion/rest_start_episode_forward_distance"] == pytest.approx(ended)
    env.close()


def _start_forward_speed(env: SkateEnv) -> np.ndarray:
    """Heading-frame forward speed of each world's reset state (the first step's carries a settling transient)."""
    s = env.sim.buffers
    return to_yaw_frame(s.reset_root_lin_vel.numpy(), s.reset_root_quat.numpy())[:, 0]


def test_random_frame_starts_in_motion_are_not_counted_as_rest_starts():
    cfg = GAITS["push"]()
    cfg.reset.reference_fraction = 0.5  # half default starts (at rest), half the paper's random frames (moving)
    env = SkateEnv(cfg, num_envs=24, device="cpu", seed=3,
                   motion=MotionDataset(default_dataset_path("push"), device="cpu"))
    zeros = torch.zeros(24, env.num_actions)
    at_rest = np.abs(_start_forward_speed(env)) < cfg.reward_params.moving_command_threshold
    _, _, done, extras = env.step(zeros)
    assert not bool(done.any())
    log = _log(extras)
    assert 4 < at_rest.sum() < 20, at_rest.sum()
    assert log["Motion/rest_start_fraction"] == pytest.approx(at_rest.mean())
    # the moving starts carry the overall speed up; the rest starts have made none (their first step settles back)
    assert log["Motion/move_forward_speed"] > log["Motion/rest_start_move_forward_speed"] + 0.2
    env.close()


def test_an_explicit_reset_starts_every_episode_afresh():
    cfg = GAITS["pump"](evaluation=True)
    cfg.episode_length = 0.3
    env = SkateEnv(cfg, num_envs=2, device="cpu", seed=1)
    zeros = torch.zeros(2, env.num_actions)
    env.kick_base(np.tile([0.5, 0.0, 0.0], (2, 1)))
    for _ in range(5):
        env.step(zeros)
    env.reset()  # the kicked distance (~0.1 m) must not be carried into the standing episode that follows
    for _ in range(40):
        _, _, done, extras = env.step(zeros)
        if bool(done.any()):
            break
    assert bool(done.any())
    assert abs(_log(extras)["Motion/episode_forward_distance"]) < 0.02
    env.close()


def test_a_zero_command_is_not_the_move_phase():
    env = SkateEnv(GAITS["push"](evaluation=True), num_envs=2, device="cpu", seed=1)
    env.set_command((0.0, 0.0, 0.0))
    env.step(torch.zeros(2, env.num_actions))
    _, _, _, extras = env.step(torch.zeros(2, env.num_actions))
    assert _log(extras)["Motion/move_fraction"] == 0.0
    env.close()


def _command_response(commands: np.ndarray, speeds: np.ndarray) -> dict[str, float]:
    """The motion log one step after worlds commanded ``commands`` are kicked to ``speeds`` (heading frame)."""
    # Pump's evaluation stance holds a kick from the first step (Push's lags it by a few)
    env = SkateEnv(GAITS["pump"](evaluation=True), num_envs=len(commands), device="cpu", seed=1)
    zeros = torch.zeros(len(commands), env.num_actions)
    env.set_command(np.stack([commands, np.zeros_like(commands), np.zeros_like(commands)], axis=1))
    env.step(zeros)
    env.kick_base(np.stack([speeds, np.zeros_like(speeds), np.zeros_like(speeds)], axis=1))
    _, _, _, extras = env.step(zeros)
    log = _log(extras)
    env.close()
    return log


def test_the_speed_command_slope_tells_a_command_follower_from_a_command_blind_skater():
    commands = np.array([0.2, 0.4, 0.8, 1.2, 1.6, 2.0])
    follower = _command_response(commands, commands)
    blind = _command_response(commands, np.full(6, commands.mean()))
    # both skate at about the mean command: the mean speed ratio reads them alike
    assert follower["Motion/move_speed_ratio"] == pytest.approx(blind["Motion/move_speed_ratio"], abs=0.12)
    assert 0.85 < follower["Motion/move_speed_command_slope"] < 1.1
    assert abs(blind["Motion/move_speed_command_slope"]) < 0.1
    # the evaluations' commands (at most 0.5 m/s): the follower meets them, the blind skater overshoots 2-5x
    assert 0.85 < follower["Motion/low_command_speed_ratio"] < 1.15
    assert follower["Motion/low_command_forward_speed"] == pytest.approx(0.3, abs=0.05)
    assert blind["Motion/low_command_speed_ratio"] > 2.0


def test_one_command_for_every_world_leaves_the_slope_unset():
    log = _command_response(np.full(3, 0.4), np.array([0.2, 0.4, 0.6]))
    assert log["Motion/move_speed_command_slope"] == 0.0  # undefined: no spread of commands; the log's zero start

"""Pump profile phases and ranges, Push resampling period, reset, overrides (kernels/commands.py)."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import commands as cmd
from newton_skate.tasks import GAITS


def _params(gait: str) -> cmd.CommandParams:
    c = GAITS[gait]().commands
    return cmd.make_command_params(mode=c.mode, period=c.period, start_hold=c.start_hold, stop_hold=c.stop_hold,
                                   lin_vel_x=c.lin_vel_x, lin_vel_y=c.lin_vel_y, ang_vel_z=c.ang_vel_z)


class _Runner:
    def __init__(self, gait: str, num_worlds: int, device: str):
        self.params, self.device, self.num_worlds = _params(gait), device, num_worlds
        self.state = cmd.CommandState.allocate(num_worlds, device=device)
        self.counter = wp.zeros(1, dtype=wp.int32, device=device)
        self.command = wp.zeros(num_worlds, dtype=wp.vec3, device=device)

    def at(self, t: float | np.ndarray) -> np.ndarray:
        times = np.broadcast_to(np.asarray(t, dtype=np.float32), (self.num_worlds,)).copy()
        cmd.launch_update_commands(self.params, self.state, wp.array(times, device=self.device), 11, self.counter,
                                   self.command, device=self.device)
        return self.command.numpy().copy()  # on CPU, numpy() is a view of the device array


def test_pump_profile_phases_and_range(device):
    run = _Runner("pump", 256, device)
    for t in np.arange(0.0, 2.0, 0.02):  # standing start
        np.testing.assert_array_equal(run.at(t), 0.0)
    moving = run.at(2.0)
    assert np.all((moving[:, 0] >= 0.2) & (moving[:, 0] <= 0.7))
    assert moving[:, 0].max() - moving[:, 0].min() > 0.4  # spread over the range
    np.testing.assert_array_equal(moving[:, 1:], 0.0)
    for t in np.arange(2.0, 9.0, 0.5):  # one speed for the whole motion phase
        np.testing.assert_array_equal(run.at(t), moving)
    for t in (9.0, 10.5, 11.98):  # the stop
        np.testing.assert_array_equal(run.at(t), 0.0)


def test_push_resamples_every_period(device):
    run = _Runner("push", 256, device)
    first = run.at(0.0)
    assert np.all((first[:, 0] >= 0.0) & (first[:, 0] <= 2.0))
    assert np.all(np.abs(first[:, 2]) <= 0.2) and np.abs(first[:, 2]).max() > 0.15
    np.testing.assert_array_equal(first[:, 1], 0.0)
    for t in np.arange(0.02, 12.0, 0.5):
        np.testing.assert_array_equal(run.at(t), first)
    second = run.at(12.0)
    assert np.all(second[:, 0] != first[:, 0])
    np.testing.assert_array_equal(run.at(23.9), second)
    assert np.all(run.at(24.0)[:, 0] != second[:, 0])


def test_reset_draws_a_new_sample(device):
    run = _Runner("push", 8, device)
    first = run.at(5.0)
    mask = np.array([1, 0, 0, 0, 0, 0, 0, 1], dtype=np.int32)
    cmd.launch_reset_commands(run.state, wp.array(mask, device=device), device=device)
    after = run.at(0.0)
    assert np.all(after[mask == 1, 0] != first[mask == 1, 0])
    np.testing.assert_array_equal(after[mask == 0], first[mask == 0])


def test_overrides(device):
    run = _Runner("pump", 4, device)
    run.state.set_fixed_override((0.5, 0.1, -0.2))
    np.testing.assert_allclose(run.at(0.3), [[0.5, 0.1, -0.2]] * 4, atol=1e-7)
    times = np.array([1.0, 3.0, 4.0])
    values = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.2], [0.4, 0.0, 0.0]])
    run.state.set_profile_override(times, values)
    t = np.array([0.0, 2.0, 3.5, 9.0], dtype=np.float32)
    expected = np.stack([cmd.command_profile_value(times, values, ti) for ti in t])
    np.testing.assert_allclose(run.at(t), expected, atol=1e-6)
    run.state.clear_override()
    np.testing.assert_array_equal(run.at(0.5), 0.0)  # back to the pump profile: standing start
    with pytest.raises(ValueError, match="strictly increasing"):
        run.state.set_profile_override([0.0, 0.0], [[0, 0, 0], [1, 0, 0]])


def test_pump_profile_needs_a_motion_phase():
    with pytest.raises(ValueError, match="no motion phase"):
        cmd.make_command_params(mode=cmd.CommandMode.PUMP_PROFILE, period=4.0, start_hold=2.0, stop_hold=2.0,
                                lin_vel_x=(0.2, 0.7), lin_vel_y=(0, 0), ang_vel_z=(0, 0))


def test_fixed_override_per_world(device):
    state = cmd.CommandState.allocate(3, device=device)
    per_world = np.array([[0.1, 0.0, 0.0], [0.3, 0.0, 0.1], [0.5, 0.0, -0.1]], dtype=np.float32)
    state.set_fixed_override(per_world)
    params = cmd.make_command_params(mode=cmd.CommandMode.PUMP_PROFILE, period=12.0, start_hold=2.0,
                                          stop_hold=3.0, lin_vel_x=(0.2, 0.7), lin_vel_y=(0.0, 0.0),
                                          ang_vel_z=(0.0, 0.0))
    command = wp.zeros(3, dtype=wp.vec3, device=device)
    counter = wp.zeros(1, dtype=wp.int32, device=device)
    episode_time = wp.array(np.array([0.5, 5.0, 11.0], dtype=np.float32), device=device)
    cmd.launch_update_commands(params, state, episode_time, 0, counter, command, device=device)
    np.testing.assert_allclose(command.numpy(), per_world)
    with pytest.raises(ValueError, match=r"need 3 or \[3, 3\] finite values"):
        state.set_fixed_override(np.zeros((2, 3)))


def test_draw_at_reset_gives_the_new_episodes_first_command(device):
    run = _Runner("push", 8, device)
    first = run.at(5.0)
    mask = np.array([1, 0, 0, 1, 0, 0, 0, 1], dtype=np.int32)
    cmd.launch_draw_reset_commands(run.params, run.state, wp.array(mask, device=device), 11, run.counter,
                                   run.command, device=device)
    drawn = run.command.numpy().copy()
    reset = mask == 1
    assert np.all(drawn[reset, 0] != first[reset, 0]) and np.all((drawn[reset, 0] >= 0) & (drawn[reset, 0] <= 2))
    np.testing.assert_array_equal(drawn[~reset], first[~reset])  # other worlds untouched
    # the next update at t = 0 keeps the drawn sample (it is period 0's), the others keep theirs at t = 5
    times = np.where(reset, 0.0, 5.0).astype(np.float32)
    cmd.launch_update_commands(run.params, run.state, wp.array(times, device=device), 11, run.counter, run.command,
                               device=device)
    np.testing.assert_array_equal(run.command.numpy(), drawn)
    pump = _Runner("pump", 8, device)
    pump.at(5.0)
    cmd.launch_draw_reset_commands(pump.params, pump.state, wp.array(mask, device=device), 11, pump.counter,
                                   pump.command, device=device)
    np.testing.assert_array_equal(pump.command.numpy()[reset], 0.0)  # every Pump episode starts standing

"""Each termination reason, its priority, and the terminated / time_out / done split (kernels/terminations.py)."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp
from scipy.spatial.transform import Rotation

from newton_skate.kernels import terminations as term
from newton_skate.kernels.terminations import TerminationReason as R

from .reference import frame_from_arrays, random_frame_arrays

PARAMS = dict(min_base_height=0.45, max_tilt=1.0, episode_length=12.0, terminate_on_contact=True, control_dt=0.02)


def _healthy(rng: np.random.Generator, num_worlds: int) -> dict[str, np.ndarray]:
    a = random_frame_arrays(rng, num_worlds)
    a["root_pos_w"][:, 2] = 0.7
    a["root_quat_w"][:] = Rotation.from_euler("xyz", [0.2, -0.3, 1.0]).as_quat()  # tilt < 1 rad
    a["fall_contact"][:] = 0.0
    a["episode_time"][:] = 3.0
    return a


def _run(a: dict, device: str, **overrides) -> tuple[np.ndarray, ...]:
    n = a["root_pos_w"].shape[0]
    outs = [wp.zeros(n, dtype=wp.int32, device=device) for _ in range(4)]
    params = term.make_termination_params(**{**PARAMS, **overrides})
    term.launch_check_terminations(frame_from_arrays(a, device), params, *outs, device=device)
    return tuple(o.numpy() for o in outs)


def test_each_reason(device, rng):
    a = _healthy(rng, 9)
    a["joint_vel"][1, 4] = np.nan
    a["root_quat_w"][2, 0] = np.inf
    a["actions"][3, 20] = -np.inf
    a["root_pos_w"][4, 2] = 0.3
    a["root_quat_w"][5] = Rotation.from_euler("y", 1.2).as_quat()
    a["fall_contact"][6] = 1.0
    a["episode_time"][7] = 12.0 - 0.02 * 0.4  # within dt/2 of the end: time-out
    a["episode_time"][8] = 12.0 - 0.02 * 0.6  # one more step to go
    terminated, time_out, done, reason = _run(a, device)
    expected = [R.NONE, R.NON_FINITE, R.NON_FINITE, R.NON_FINITE, R.BASE_TOO_LOW, R.TILT, R.FALL_CONTACT,
                R.TIME_OUT, R.NONE]
    np.testing.assert_array_equal(reason, expected)
    np.testing.assert_array_equal(terminated, [0, 1, 1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(time_out, [0, 0, 0, 0, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(done, terminated | time_out)


def test_priority_and_contact_switch(device, rng):
    a = _healthy(rng, 3)
    a["root_pos_w"][0, 2] = np.nan  # NaN height: non-finite, not "too low"
    a["root_pos_w"][1, 2] = 0.2
    a["episode_time"][1] = 20.0  # a fall at the time limit is a fall
    a["fall_contact"][2] = 2.0
    _, time_out, _, reason = _run(a, device)
    np.testing.assert_array_equal(reason, [R.NON_FINITE, R.BASE_TOO_LOW, R.FALL_CONTACT])
    assert time_out.sum() == 0
    _, _, _, reason = _run(a, device, terminate_on_contact=False)
    assert reason[2] == R.NONE


def test_undesired_contacts_do_not_terminate(device, rng):
    a = _healthy(rng, 3)
    a["undesired_contact"][:] = [0.0, 2.0, 5.0]  # shins, feet, hands on the floor: penalized, not a fall
    a["fall_contact"][2] = 1.0
    terminated, _, done, reason = _run(a, device)
    np.testing.assert_array_equal(reason, [R.NONE, R.NONE, R.FALL_CONTACT])
    np.testing.assert_array_equal(terminated, [0, 0, 1])
    np.testing.assert_array_equal(done, [0, 0, 1])


@pytest.mark.parametrize("tilt, reason", [(0.95, R.NONE), (1.05, R.TILT), (3.0, R.TILT)])
def test_tilt_threshold(device, rng, tilt, reason):
    a = _healthy(rng, 1)
    a["root_quat_w"][0] = Rotation.from_rotvec([tilt / np.sqrt(2), tilt / np.sqrt(2), 0.0]).as_quat()
    assert _run(a, device)[3][0] == reason

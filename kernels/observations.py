"""Policy and critic observations (paper: proprioceptive policy with history; privileged critic).

Policy frame (72 values, ``POLICY_OBS_TERMS``), unscaled: the policy normalizes its inputs empirically
(rsl-rl ``obs_normalization``), so there are no hand-tuned per-term scales.

| slice  | size | term               | content                                                       | unit  |
|--------|------|--------------------|---------------------------------------------------------------|-------|
| 0:3    | 3    | base_ang_vel       | root angular velocity in the base frame                        | rad/s |
| 3:6    | 3    | projected_gravity  | gravity direction (0, 0, -1) in the base frame                 | -     |
| 6:9    | 3    | command            | (v_x, v_y, omega_z)                                            | m/s, rad/s |
| 9:30   | 21   | joint_pos          | controlled joint positions minus the default pose               | rad   |
| 30:51  | 21   | joint_vel          | controlled joint velocities                                      | rad/s |
| 51:72  | 21   | last_action        | the action applied this step (= the previous action the policy sees next) | - |

Policy history: ``HISTORY_LENGTH = 5`` frames (0.1 s at 50 Hz, the usual T1 choice), **oldest first, newest
last** (the same order as the AMP window), stored as ``[W, K, 72]`` and viewed as ``[W, 72 K]``; feature
``k * 72 + i`` is frame ``k``'s value ``i``. Each step shifts the history one frame older in place; a world in
``reset_mask`` is refilled with K copies of the current frame.

Noise: uniform, ``obs_i += scale_i * U(-1, 1)`` on the policy frame only, with per-value scales in a device
array ``[72]`` (``noise_scales_from_terms``); the random stream is ``world_rng(seed, counter[0], world)`` and the
wrapper advances ``counter [1]`` on the device after each launch, so a captured CUDA graph draws fresh noise.

Critic frame (101 values, ``CRITIC_OBS_TERMS``), noise-free, current step only:

| slice   | size | term                | content                                                     | unit  |
|---------|------|---------------------|-------------------------------------------------------------|-------|
| 0:72    | 72   | (policy terms)      | the current policy frame without noise                       |       |
| 72:75   | 3    | base_lin_vel        | root linear velocity in the base frame                        | m/s   |
| 75:77   | 2    | foot_contact        | 1 if any wheel of that foot (L, R) touches, else 0            | -     |
| 77:85   | 8    | wheel_speed         | wheel rim speed omega * wheel_radius (wheel order: math.py)   | m/s   |
| 85:93   | 8    | wheel_normal_force  | wheel normal force times ``NORMAL_FORCE_SCALE`` (0.01 / N)    | -     |
| 93:94   | 1    | friction            | the world's wheel-ground friction coefficient                | -     |
| 94:95   | 1    | base_height         | root z in the world frame                                     | m     |
| 95:98   | 3    | filtered_lin_vel    | filter state v_f, yaw-aligned base frame (kernels/filters.py) | m/s   |
| 98:101  | 3    | filtered_ang_vel    | filter state w_f, world frame                                  | rad/s |

Public API: ``POLICY_OBS_TERMS``, ``CRITIC_OBS_TERMS``, ``POLICY_FRAME_SIZE`` (72), ``CRITIC_OBS_SIZE`` (101),
``HISTORY_LENGTH``, ``noise_scales_from_terms(scales: dict[str, float]) -> np.ndarray [72]``,
``launch_compute_observations(frame, constants, filters, noise_scale, seed, counter, reset_mask, policy_history,
critic_obs, device)``.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from newton_skate.kernels.filters import VelocityFilterState
from newton_skate.kernels.frame import RobotConstants, RobotFrame
from newton_skate.kernels.layout import CRITIC_OBS_SIZE as CRITIC_OBS_SIZE
from newton_skate.kernels.layout import CRITIC_OBS_TERMS as CRITIC_OBS_TERMS
from newton_skate.kernels.layout import HISTORY_LENGTH as HISTORY_LENGTH
from newton_skate.kernels.layout import POLICY_FRAME_SIZE as POLICY_FRAME_SIZE
from newton_skate.kernels.layout import POLICY_OBS_TERMS as POLICY_OBS_TERMS
from newton_skate.kernels.math import (
    NUM_CONTROLLED_JOINTS,
    NUM_WHEELS,
    WHEELS_PER_FOOT,
    launch_advance_counter,
    projected_gravity,
    rotate_into_base,
    world_rng,
)

NORMAL_FORCE_SCALE = 0.01
"""Critic scaling of wheel normal forces [1/N] (one wheel carries ~40 N standing)."""
assert POLICY_FRAME_SIZE == 72 and CRITIC_OBS_SIZE == 101

PolicyFrame = wp.types.vector(length=POLICY_FRAME_SIZE, dtype=wp.float32)
_J = NUM_CONTROLLED_JOINTS


def noise_scales_from_terms(scales: dict[str, float]) -> np.ndarray:
    """Expand per-term noise amplitudes (keys of ``POLICY_OBS_TERMS``) into a per-value array ``[72]``.

    Raises:
        KeyError: a key is not a policy observation term.
    """
    names = [name for name, _ in POLICY_OBS_TERMS]
    unknown = [k for k in scales if k not in names]
    if unknown:
        raise KeyError(f"unknown policy observation term(s) {unknown}; known: {names}")
    return np.concatenate([np.full(size, scales.get(name, 0.0), dtype=np.float32) for name, size in POLICY_OBS_TERMS])


@wp.func
def policy_frame(frame: RobotFrame, constants: RobotConstants, world: int) -> PolicyFrame:
    """Build the noise-free 72-value policy frame of ``world`` (module docstring layout)."""
    f = PolicyFrame()
    q = frame.root_quat_w[world]
    w = rotate_into_base(q, frame.root_ang_vel_w[world])
    g = projected_gravity(q)
    c = frame.command[world]
    for i in range(3):
        f[i] = w[i]
        f[3 + i] = g[i]
        f[6 + i] = c[i]
    for j in range(wp.static(_J)):
        f[9 + j] = frame.joint_pos[world, j] - constants.default_joint_pos[j]
        f[wp.static(9 + _J) + j] = frame.joint_vel[world, j]
        f[wp.static(9 + 2 * _J) + j] = frame.actions[world, j]
    return f


@wp.func
def write_critic_extras(
    frame: RobotFrame,
    constants: RobotConstants,
    lin_vel_filtered: wp.vec3,
    ang_vel_filtered: wp.vec3,
    world: int,
    critic_obs: wp.array2d[float],
):
    """Write the privileged critic values after the policy frame (module docstring layout)."""
    o = wp.static(POLICY_FRAME_SIZE)
    v = rotate_into_base(frame.root_quat_w[world], frame.root_lin_vel_w[world])
    for i in range(3):
        critic_obs[world, o + i] = v[i]
        critic_obs[world, o + 23 + i] = lin_vel_filtered[i]
        critic_obs[world, o + 26 + i] = ang_vel_filtered[i]
    for foot in range(2):
        touching = float(0.0)
        for k in range(wp.static(WHEELS_PER_FOOT)):
            touching = wp.max(touching, wp.where(frame.wheel_contact[world, foot * 4 + k] > 0.5, 1.0, 0.0))
        critic_obs[world, o + 3 + foot] = touching
    for k in range(wp.static(NUM_WHEELS)):
        critic_obs[world, o + 5 + k] = frame.wheel_vel[world, k] * constants.wheel_radius
        critic_obs[world, o + 13 + k] = frame.wheel_normal_force[world, k] * wp.static(NORMAL_FORCE_SCALE)
    critic_obs[world, o + 21] = constants.friction[world]
    critic_obs[world, o + 22] = frame.root_pos_w[world][2]


@wp.kernel
def compute_observations_kernel(
    frame: RobotFrame,
    constants: RobotConstants,
    lin_vel_filtered: wp.array[wp.vec3],
    ang_vel_filtered: wp.array[wp.vec3],
    noise_scale: wp.array[float],
    seed: int,
    counter: wp.array[wp.int32],
    reset_mask: wp.array[wp.int32],
    # outputs
    policy_history: wp.array3d[float],
    critic_obs: wp.array2d[float],
):
    """Shift the policy history, append the (noisy) current frame, write the critic observation."""
    world = wp.tid()
    clean = policy_frame(frame, constants, world)
    rng = world_rng(seed, counter[0], world)
    length = policy_history.shape[1]
    for i in range(wp.static(POLICY_FRAME_SIZE)):
        critic_obs[world, i] = clean[i]
        noisy = clean[i] + noise_scale[i] * (2.0 * wp.randf(rng) - 1.0)
        if reset_mask[world] != 0:
            for k in range(length):
                policy_history[world, k, i] = noisy
        else:
            for k in range(length - 1):
                policy_history[world, k, i] = policy_history[world, k + 1, i]
            policy_history[world, length - 1, i] = noisy
    write_critic_extras(frame, constants, lin_vel_filtered[world], ang_vel_filtered[world], world, critic_obs)


def launch_compute_observations(
    frame: RobotFrame,
    constants: RobotConstants,
    filters: VelocityFilterState,
    noise_scale: wp.array,
    seed: int,
    counter: wp.array,
    reset_mask: wp.array,
    policy_history: wp.array,
    critic_obs: wp.array,
    device: wp.context.Devicelike = None,
) -> None:
    """Update ``policy_history [W, K, 72]`` and ``critic_obs [W, 101]``, then advance the noise ``counter``."""
    if policy_history.shape[2] != POLICY_FRAME_SIZE or critic_obs.shape[1] != CRITIC_OBS_SIZE:
        raise ValueError(
            f"launch_compute_observations: policy_history must be [W, K, {POLICY_FRAME_SIZE}] and critic_obs "
            f"[W, {CRITIC_OBS_SIZE}], got {list(policy_history.shape)} and {list(critic_obs.shape)}"
        )
    wp.launch(
        compute_observations_kernel,
        dim=policy_history.shape[0],
        inputs=[frame, constants, filters.lin_vel_yaw, filters.ang_vel_world, noise_scale, int(seed), counter,
                reset_mask],
        outputs=[policy_history, critic_obs],
        device=device,
    )
    launch_advance_counter(counter, device=device)

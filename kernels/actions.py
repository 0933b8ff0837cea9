"""Actions → PD targets, and the simulator's 23-joint state → the 21 controlled joints the task kernels use.

Action convention (docs/rewards.md, gait configs): ``target_j = centre_j + scale_j · clip(a_j, ±clip)`` for the
21 controlled joints (``t1.CONTROLLED_JOINTS``), ``centre = default + ActionCfg.offset``; the two head joints are
held at their centre (= default). A world whose action row contains NaN or ±inf gets a zero action (its centre
pose) this step and is flagged in
``nonfinite_action [W]``; the env terminates it with reason NON_FINITE, so it never poisons other worlds.
"""

from __future__ import annotations

import warp as wp

from newton_skate.kernels.math import NUM_CONTROLLED_JOINTS

NUM_BODY_JOINTS = 23


@wp.kernel
def apply_actions_kernel(
    raw_actions: wp.array2d[float],
    action_scale: wp.array[float],
    action_centre: wp.array[float],
    controlled_index: wp.array[wp.int32],
    clip: float,
    # outputs
    actions: wp.array2d[float],
    prev_actions: wp.array2d[float],
    joint_target: wp.array2d[float],
    nonfinite_action: wp.array[wp.int32],
):
    world = wp.tid()
    finite = bool(True)
    for j in range(NUM_CONTROLLED_JOINTS):
        if not wp.isfinite(raw_actions[world, j]):
            finite = False
    for i in range(NUM_BODY_JOINTS):
        joint_target[world, i] = action_centre[i]
    for j in range(NUM_CONTROLLED_JOINTS):
        prev_actions[world, j] = actions[world, j]
        a = float(0.0)
        if finite:
            a = wp.clamp(raw_actions[world, j], -clip, clip)
        actions[world, j] = a
        i = controlled_index[j]
        joint_target[world, i] = action_centre[i] + action_scale[j] * a
    nonfinite_action[world] = wp.where(finite, 0, 1)


@wp.kernel
def gather_controlled_joints_kernel(
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    joint_torque: wp.array2d[float],
    controlled_index: wp.array[wp.int32],
    # outputs
    controlled_pos: wp.array2d[float],
    controlled_vel: wp.array2d[float],
    controlled_torque: wp.array2d[float],
    prev_controlled_vel: wp.array2d[float],
):
    world, j = wp.tid()
    i = controlled_index[j]
    prev_controlled_vel[world, j] = controlled_vel[world, j]  # one control step old, for dof_acc_l2
    controlled_pos[world, j] = joint_pos[world, i]
    controlled_vel[world, j] = joint_vel[world, i]
    controlled_torque[world, j] = joint_torque[world, i]


@wp.kernel
def advance_episode_clock_kernel(
    dt: float,
    # outputs
    episode_time: wp.array[float],
    episode_steps: wp.array[wp.int32],
):
    world = wp.tid()
    episode_time[world] = episode_time[world] + dt
    episode_steps[world] = episode_steps[world] + 1


@wp.kernel
def flag_nonfinite_actions_kernel(
    nonfinite_action: wp.array[wp.int32],
    non_finite_reason: wp.int32,
    # outputs
    terminated: wp.array[wp.int32],
    done: wp.array[wp.int32],
    reason: wp.array[wp.int32],
):
    world = wp.tid()
    if nonfinite_action[world] != 0:
        terminated[world] = 1
        done[world] = 1
        reason[world] = non_finite_reason


@wp.kernel
def clear_reset_worlds_kernel(
    done: wp.array[wp.int32],
    controlled_vel: wp.array2d[float],
    start_time: wp.array[float],
    dt: float,
    # outputs
    actions: wp.array2d[float],
    prev_actions: wp.array2d[float],
    prev_controlled_vel: wp.array2d[float],
    episode_time: wp.array[float],
    episode_steps: wp.array[wp.int32],
):
    world, j = wp.tid()
    if done[world] == 0:
        return
    actions[world, j] = 0.0  # the policy's "previous action" slot starts at zero in a new episode
    prev_actions[world, j] = 0.0
    prev_controlled_vel[world, j] = controlled_vel[world, j]  # no acceleration spike across the reset
    if j == 0:  # the episode clock starts where the reset put it (kernels/resets.py: start_time)
        episode_time[world] = start_time[world]
        episode_steps[world] = int(wp.round(start_time[world] / dt))


# ------------------------------------------------------------------ launches (the env's step calls these)


def launch_apply_actions(raw_actions: wp.array, action_scale: wp.array, action_centre: wp.array,
                         controlled_index: wp.array, clip: float, *, actions: wp.array, prev_actions: wp.array,
                         joint_target: wp.array, nonfinite_action: wp.array, device) -> None:
    """Clip and scale ``raw_actions [W, 21]`` into the PD targets ``joint_target [W, 23]`` (module docstring); keep
    the applied action in ``actions`` (the previous one in ``prev_actions``) and flag non-finite rows."""
    wp.launch(apply_actions_kernel, dim=raw_actions.shape[0],
              inputs=[raw_actions, action_scale, action_centre, controlled_index, float(clip)],
              outputs=[actions, prev_actions, joint_target, nonfinite_action], device=device)


def launch_gather_controlled_joints(joint_pos: wp.array, joint_vel: wp.array, joint_torque: wp.array,
                                    controlled_index: wp.array, *, controlled_pos: wp.array, controlled_vel: wp.array,
                                    controlled_torque: wp.array, prev_controlled_vel: wp.array, device) -> None:
    """Copy the 21 controlled joints out of the simulator's ``[W, 23]`` state (the old velocity into
    ``prev_controlled_vel``)."""
    wp.launch(gather_controlled_joints_kernel, dim=(joint_pos.shape[0], controlled_index.shape[0]),
              inputs=[joint_pos, joint_vel, joint_torque, controlled_index],
              outputs=[controlled_pos, controlled_vel, controlled_torque, prev_controlled_vel], device=device)


def launch_advance_episode_clock(dt: float, *, episode_time: wp.array, episode_steps: wp.array, device) -> None:
    """Advance every world's episode clock by one control step of ``dt`` seconds."""
    wp.launch(advance_episode_clock_kernel, dim=episode_time.shape[0], inputs=[float(dt)],
              outputs=[episode_time, episode_steps], device=device)


def launch_flag_nonfinite_actions(nonfinite_action: wp.array, non_finite_reason: int, *, terminated: wp.array,
                                  done: wp.array, reason: wp.array, device) -> None:
    """Terminate the worlds whose action was non-finite this step, with reason ``non_finite_reason``."""
    wp.launch(flag_nonfinite_actions_kernel, dim=nonfinite_action.shape[0],
              inputs=[nonfinite_action, int(non_finite_reason)], outputs=[terminated, done, reason], device=device)


def launch_clear_reset_worlds(done: wp.array, controlled_vel: wp.array, start_time: wp.array, dt: float, *,
                              actions: wp.array, prev_actions: wp.array, prev_controlled_vel: wp.array,
                              episode_time: wp.array, episode_steps: wp.array, device) -> None:
    """Zero the actions of the worlds in ``done`` and start their episode clock at ``start_time``."""
    wp.launch(clear_reset_worlds_kernel, dim=actions.shape, inputs=[done, controlled_vel, start_time, float(dt)],
              outputs=[actions, prev_actions, prev_controlled_vel, episode_time, episode_steps], device=device)

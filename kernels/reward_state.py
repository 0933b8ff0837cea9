"""Per-world state the Push Glide reward terms need: foot air times, stance timer, support leg, wheel torques.

Updated once per control step by ``launch_update_reward_state`` *before* the reward launch (so a term sees the
events of the step just simulated), reset per world by ``launch_reset_reward_state`` after the env resets.
Definitions (docs/rewards.md, section "Reward state"):

- foot contact c_f: any of the foot's 4 wheels has ``wheel_contact > 0.5`` (foot 0 = wheels 0..3, 1 = 4..7).
- ``air_time [W, 2]`` [s]: time since the foot's wheels last touched; 0 while in contact, += dt otherwise.
- ``touchdown_air_time [W, 2]`` [s]: the air time that ended this step (the foot touched down this step after
  being in the air), else 0.
- ``support_leg [W]`` int32: the foot in contact while the other has none (0 left, 1 right), -1 when both or
  neither touch.
- ``last_support_leg [W]`` int32: the most recent valid support leg (-1 until the first single stance).
- ``support_switched [W]`` float: 1 on the step the support leg becomes the other foot than
  ``last_support_leg`` (double stance or flight in between is allowed), else 0.
- ``single_stance_time [W]`` [s]: time the current support leg has been the sole support (dt on its first
  step), 0 outside single stance.
- ``wheel_torque [W, 8]`` [N·m]: torque the ground applies to spin each passive wheel,
  tau = I_w (omega - omega_prev) / dt + d_w omega, with ``prev_wheel_vel [W, 8]`` kept here.

Reset values: timers 0, support legs -1, ``prev_wheel_vel`` = the wheel speeds of the reset state (so the first
step after a reset does not see a fake wheel acceleration), ``wheel_torque`` 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import warp as wp

from newton_skate.kernels.frame import RobotConstants, RobotFrame
from newton_skate.kernels.math import NUM_FEET, NUM_WHEELS, WHEELS_PER_FOOT


@wp.struct
class RewardStateArrays:
    """The reward state's arrays as one kernel argument (``RewardState.bundle``)."""

    air_time: wp.array2d[float]
    touchdown_air_time: wp.array2d[float]
    support_leg: wp.array[wp.int32]
    last_support_leg: wp.array[wp.int32]
    support_switched: wp.array[float]
    single_stance_time: wp.array[float]
    prev_wheel_vel: wp.array2d[float]
    wheel_torque: wp.array2d[float]


@dataclass
class RewardState:
    """Per-world reward state arrays (module docstring)."""

    air_time: wp.array
    touchdown_air_time: wp.array
    support_leg: wp.array
    last_support_leg: wp.array
    support_switched: wp.array
    single_stance_time: wp.array
    prev_wheel_vel: wp.array
    wheel_torque: wp.array

    @staticmethod
    def allocate(num_worlds: int, device: wp.context.Devicelike = None) -> RewardState:
        """Allocate the state of ``num_worlds`` worlds in its reset values (wheel speeds 0)."""
        return RewardState(
            air_time=wp.zeros((num_worlds, NUM_FEET), dtype=float, device=device),
            touchdown_air_time=wp.zeros((num_worlds, NUM_FEET), dtype=float, device=device),
            support_leg=wp.full(num_worlds, -1, dtype=wp.int32, device=device),
            last_support_leg=wp.full(num_worlds, -1, dtype=wp.int32, device=device),
            support_switched=wp.zeros(num_worlds, dtype=float, device=device),
            single_stance_time=wp.zeros(num_worlds, dtype=float, device=device),
            prev_wheel_vel=wp.zeros((num_worlds, NUM_WHEELS), dtype=float, device=device),
            wheel_torque=wp.zeros((num_worlds, NUM_WHEELS), dtype=float, device=device),
        )

    def arrays(self) -> list[wp.array]:
        """Return the arrays in ``RewardStateArrays`` field order."""
        return [self.air_time, self.touchdown_air_time, self.support_leg, self.last_support_leg,
                self.support_switched, self.single_stance_time, self.prev_wheel_vel, self.wheel_torque]

    @cached_property
    def bundle(self) -> RewardStateArrays:
        """The arrays as one ``wp.struct``, built once (it references them: the arrays are only written in place)."""
        bundle = RewardStateArrays()
        for name in _STATE_FIELDS:
            setattr(bundle, name, getattr(self, name))
        return bundle


_STATE_FIELDS = ("air_time", "touchdown_air_time", "support_leg", "last_support_leg", "support_switched",
                 "single_stance_time", "prev_wheel_vel", "wheel_torque")


@wp.func
def foot_in_contact(frame: RobotFrame, world: int, foot: int) -> bool:
    """True when any wheel of ``foot`` touches the ground."""
    touching = False
    for k in range(wp.static(WHEELS_PER_FOOT)):
        if frame.wheel_contact[world, foot * wp.static(WHEELS_PER_FOOT) + k] > 0.5:
            touching = True
    return touching


@wp.kernel
def update_reward_state_kernel(
    frame: RobotFrame,
    constants: RobotConstants,
    # read-modify-write
    state: RewardStateArrays,
):
    """Advance the reward state of one world by one control step (module docstring definitions)."""
    world = wp.tid()
    dt = constants.control_dt
    left = foot_in_contact(frame, world, 0)
    right = foot_in_contact(frame, world, 1)
    for foot in range(2):
        touching = wp.where(foot == 0, left, right)
        if touching:
            state.touchdown_air_time[world, foot] = state.air_time[world, foot]
            state.air_time[world, foot] = 0.0
        else:
            state.touchdown_air_time[world, foot] = 0.0
            state.air_time[world, foot] = state.air_time[world, foot] + dt
    support = int(-1)
    if left and not right:
        support = 0
    if right and not left:
        support = 1
    switched = float(0.0)
    if support >= 0:
        if state.last_support_leg[world] >= 0 and support != state.last_support_leg[world]:
            switched = 1.0
        state.last_support_leg[world] = support
        if support == state.support_leg[world]:
            state.single_stance_time[world] = state.single_stance_time[world] + dt
        else:
            state.single_stance_time[world] = dt
    else:
        state.single_stance_time[world] = 0.0
    state.support_leg[world] = support
    state.support_switched[world] = switched
    damping = constants.wheel_damping[world]
    for i in range(wp.static(NUM_WHEELS)):
        omega = frame.wheel_vel[world, i]
        spin_up = (omega - state.prev_wheel_vel[world, i]) / dt
        state.wheel_torque[world, i] = constants.wheel_inertia * spin_up + damping * omega
        state.prev_wheel_vel[world, i] = omega


@wp.kernel
def reset_reward_state_kernel(
    frame: RobotFrame,
    reset_mask: wp.array[wp.int32],
    # output
    state: RewardStateArrays,
):
    """Put the state of worlds in ``reset_mask`` back to its reset values."""
    world = wp.tid()
    if reset_mask[world] == 0:
        return
    for foot in range(wp.static(NUM_FEET)):
        state.air_time[world, foot] = 0.0
        state.touchdown_air_time[world, foot] = 0.0
    state.support_leg[world] = -1
    state.last_support_leg[world] = -1
    state.support_switched[world] = 0.0
    state.single_stance_time[world] = 0.0
    for i in range(wp.static(NUM_WHEELS)):
        state.prev_wheel_vel[world, i] = frame.wheel_vel[world, i]
        state.wheel_torque[world, i] = 0.0


def launch_update_reward_state(
    frame: RobotFrame, constants: RobotConstants, state: RewardState, device: wp.context.Devicelike = None
) -> None:
    """Advance the reward state by one control step (call before the reward launch)."""
    wp.launch(update_reward_state_kernel, dim=state.support_leg.shape[0], inputs=[frame, constants],
              outputs=[state.bundle], device=device)


def launch_reset_reward_state(
    frame: RobotFrame, state: RewardState, reset_mask: wp.array, device: wp.context.Devicelike = None
) -> None:
    """Reset the state of the masked worlds (``reset_mask [W]`` int32, nonzero = reset) from ``frame``."""
    wp.launch(reset_reward_state_kernel, dim=state.support_leg.shape[0], inputs=[frame, reset_mask],
              outputs=[state.bundle], device=device)

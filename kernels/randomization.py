"""Per-world domain randomization at reset, written into Newton's per-world model arrays.

For each world in ``mask`` (``wp.randf`` on ``world_rng(seed, counter, world)``, called inline: a ``wp.func``
wrapper would copy the RNG state and repeat its first draw;, so a CUDA graph replays fresh
values):

| quantity              | model array(s)                                   | law                                  |
|-----------------------|--------------------------------------------------|--------------------------------------|
| wheel–ground friction | ``shape_material_mu`` of the world's wheel shapes | U(friction range), one value/world   |
| link masses           | ``body_mass``, ``body_inertia`` (+ inverses)      | nominal × U(scale) per link; inertia too |
| trunk COM             | ``body_com`` of the trunk                        | nominal + U(±offset) per axis [m]     |
| PD gains              | ``joint_target_ke``/``kd`` of the 23 body joints | nominal × U(scale range) per joint    |
| wheel bearing damping | ``joint_damping`` of the 8 wheel joints          | nominal × U(scale range), one/world   |

The caller then tells the solver (``notify_model_changed``) which arrays changed. Nominal values are copies
taken once at start-up (one world's worth, ``[per_world]``).
"""

from __future__ import annotations

import warp as wp

from newton_skate.kernels.math import world_rng


@wp.struct
class RandomizationRanges:
    """Sampling ranges (lower, upper) of each randomized quantity."""

    friction: wp.vec2
    link_mass_scale: wp.vec2
    com_offset: wp.vec2
    pd_gain_scale: wp.vec2
    wheel_damping_scale: wp.vec2


@wp.kernel
def randomize_bodies_kernel(
    mask: wp.array[wp.int32],
    ranges: RandomizationRanges,
    seed: int,
    counter: wp.array[wp.int32],
    nominal_mass: wp.array[float],
    nominal_inertia: wp.array[wp.mat33],
    nominal_com: wp.array[wp.vec3],
    trunk_body: int,
    bodies_per_world: int,
    # outputs
    body_mass: wp.array[float],
    body_inv_mass: wp.array[float],
    body_inertia: wp.array[wp.mat33],
    body_inv_inertia: wp.array[wp.mat33],
    body_com: wp.array[wp.vec3],
):
    world, body = wp.tid()
    if mask[world] == 0:
        return
    rng = world_rng(seed, counter[0], world * bodies_per_world + body)
    scale = wp.randf(rng, ranges.link_mass_scale[0], ranges.link_mass_scale[1])
    index = world * bodies_per_world + body
    mass = nominal_mass[body] * scale
    inertia = nominal_inertia[body] * scale
    body_mass[index] = mass
    body_inv_mass[index] = 1.0 / mass
    body_inertia[index] = inertia
    body_inv_inertia[index] = wp.inverse(inertia)
    com = nominal_com[body]
    if body == trunk_body:
        low, high = ranges.com_offset[0], ranges.com_offset[1]
        com = com + wp.vec3(wp.randf(rng, low, high), wp.randf(rng, low, high), wp.randf(rng, low, high))
    body_com[index] = com


@wp.kernel
def randomize_joints_kernel(
    mask: wp.array[wp.int32],
    ranges: RandomizationRanges,
    seed: int,
    counter: wp.array[wp.int32],
    nominal_ke: wp.array[float],
    nominal_kd: wp.array[float],
    nominal_damping: wp.array[float],
    body_joint_dof: wp.array[wp.int32],
    wheel_dof: wp.array[wp.int32],
    dofs_per_world: int,
    # outputs
    joint_target_ke: wp.array[float],
    joint_target_kd: wp.array[float],
    joint_damping: wp.array[float],
    world_wheel_damping: wp.array[float],
):
    world, j = wp.tid()
    if mask[world] == 0:
        return
    # stream offset 1<<20 keeps joint draws independent of the body draws of the same world
    rng = world_rng(seed, counter[0], (1 << 20) + world * 64 + j)
    if j < body_joint_dof.shape[0]:
        local = body_joint_dof[j]
        index = world * dofs_per_world + local
        low, high = ranges.pd_gain_scale[0], ranges.pd_gain_scale[1]
        joint_target_ke[index] = nominal_ke[local] * wp.randf(rng, low, high)
        joint_target_kd[index] = nominal_kd[local] * wp.randf(rng, low, high)
    elif j == body_joint_dof.shape[0]:
        # one bearing condition per world
        scale = wp.randf(rng, ranges.wheel_damping_scale[0], ranges.wheel_damping_scale[1])
        for k in range(wheel_dof.shape[0]):
            local = wheel_dof[k]
            joint_damping[world * dofs_per_world + local] = nominal_damping[local] * scale
        world_wheel_damping[world] = nominal_damping[wheel_dof[0]] * scale


@wp.kernel
def randomize_friction_kernel(
    mask: wp.array[wp.int32],
    ranges: RandomizationRanges,
    seed: int,
    counter: wp.array[wp.int32],
    wheel_shapes: wp.array[wp.int32],
    shapes_per_world: int,
    # outputs
    shape_material_mu: wp.array[float],
    world_friction: wp.array[float],
):
    world = wp.tid()
    if mask[world] == 0:
        return
    rng = world_rng(seed, counter[0], (1 << 21) + world)
    mu = wp.randf(rng, ranges.friction[0], ranges.friction[1])
    for k in range(wheel_shapes.shape[0]):
        shape_material_mu[world * shapes_per_world + wheel_shapes[k]] = mu
    world_friction[world] = mu


def make_randomization_ranges(
    *,
    friction: tuple[float, float],
    link_mass_scale: tuple[float, float],
    com_offset: tuple[float, float],
    pd_gain_scale: tuple[float, float],
    wheel_damping_scale: tuple[float, float],
) -> RandomizationRanges:
    """Fill the ranges struct; raise ``ValueError`` naming a range whose lower bound exceeds its upper."""
    ranges = RandomizationRanges()
    for name, value in (
        ("friction", friction),
        ("link_mass_scale", link_mass_scale),
        ("com_offset", com_offset),
        ("pd_gain_scale", pd_gain_scale),
        ("wheel_damping_scale", wheel_damping_scale),
    ):
        low, high = float(value[0]), float(value[1])
        if low > high:
            raise ValueError(f"domain randomization range {name}={value}: lower bound above upper bound")
        setattr(ranges, name, wp.vec2(low, high))
    return ranges


# ------------------------------------------------------------------ launches (the env's randomization calls these)


def launch_randomize_bodies(
    mask: wp.array,
    ranges: RandomizationRanges,
    seed: int,
    counter: wp.array,
    nominal_mass: wp.array,
    nominal_inertia: wp.array,
    nominal_com: wp.array,
    trunk_body: int,
    bodies_per_world: int,
    *,
    body_mass: wp.array,
    body_inv_mass: wp.array,
    body_inertia: wp.array,
    body_inv_inertia: wp.array,
    body_com: wp.array,
    device=None,
) -> None:
    """Scale the link masses/inertias and offset the trunk COM of the worlds in ``mask [W]`` (nominal values:
    one world's worth, ``[bodies_per_world]``)."""
    wp.launch(
        randomize_bodies_kernel,
        dim=(mask.shape[0], int(bodies_per_world)),
        inputs=[mask, ranges, int(seed), counter, nominal_mass, nominal_inertia, nominal_com, int(trunk_body),
                int(bodies_per_world)],
        outputs=[body_mass, body_inv_mass, body_inertia, body_inv_inertia, body_com],
        device=device,
    )


def launch_randomize_joints(
    mask: wp.array,
    ranges: RandomizationRanges,
    seed: int,
    counter: wp.array,
    nominal_ke: wp.array,
    nominal_kd: wp.array,
    nominal_damping: wp.array,
    body_joint_dof: wp.array,
    wheel_dof: wp.array,
    dofs_per_world: int,
    *,
    joint_target_ke: wp.array,
    joint_target_kd: wp.array,
    joint_damping: wp.array,
    world_wheel_damping: wp.array,
    device=None,
) -> None:
    """Scale the PD gains of the body joints (``body_joint_dof``) and, once per world, the wheel bearing damping
    (``wheel_dof``) of the worlds in ``mask [W]``."""
    wp.launch(
        randomize_joints_kernel,
        dim=(mask.shape[0], body_joint_dof.shape[0] + 1),
        inputs=[mask, ranges, int(seed), counter, nominal_ke, nominal_kd, nominal_damping, body_joint_dof, wheel_dof,
                int(dofs_per_world)],
        outputs=[joint_target_ke, joint_target_kd, joint_damping, world_wheel_damping],
        device=device,
    )


def launch_randomize_friction(
    mask: wp.array,
    ranges: RandomizationRanges,
    seed: int,
    counter: wp.array,
    wheel_shapes: wp.array,
    shapes_per_world: int,
    *,
    shape_material_mu: wp.array,
    world_friction: wp.array,
    device=None,
) -> None:
    """Draw one wheel–ground friction per world in ``mask [W]`` into its wheel shapes (``wheel_shapes``)."""
    wp.launch(
        randomize_friction_kernel,
        dim=mask.shape[0],
        inputs=[mask, ranges, int(seed), counter, wheel_shapes, int(shapes_per_world)],
        outputs=[shape_material_mu, world_friction],
        device=device,
    )

"""Warp kernels of the simulator: scatter PD targets, gather robot state and body frames in our joint order, ground
contact sums and probes, wheel-contact thresholds, the reset write into Newton's joint coordinates, overflow flags.

Launched by ``sim/simulator.py`` (``SkateSimulator``); their inputs and outputs are ``SimBuffers`` arrays.
"""

from __future__ import annotations

import newton
import warp as wp

from newton_skate.sim.config import NUM_BODY_JOINTS, NUM_WHEELS


@wp.kernel
def scatter_joint_targets_kernel(
    joint_target: wp.array2d[float],
    body_joint_coord: wp.array[wp.int32],
    coords_per_world: int,
    # output
    joint_target_q: wp.array[float],
):
    world, j = wp.tid()
    # Newton's joint_target_q follows the coordinate layout of joint_q (the free joint has 7 coordinates).
    joint_target_q[world * coords_per_world + body_joint_coord[j]] = joint_target[world, j]


@wp.kernel
def gather_robot_state_kernel(
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    body_com: wp.array[wp.vec3],
    joint_target_q: wp.array[float],
    joint_target_ke: wp.array[float],
    joint_target_kd: wp.array[float],
    joint_effort_limit: wp.array[float],
    body_joint_coord: wp.array[wp.int32],
    body_joint_dof: wp.array[wp.int32],
    wheel_dof: wp.array[wp.int32],
    trunk_body: int,
    coords_per_world: int,
    dofs_per_world: int,
    bodies_per_world: int,
    # outputs
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    joint_torque: wp.array2d[float],
    wheel_vel: wp.array2d[float],
    root_pos_w: wp.array[wp.vec3],
    root_quat_w: wp.array[wp.quat],
    root_lin_vel_w: wp.array[wp.vec3],
    root_ang_vel_w: wp.array[wp.vec3],
):
    world = wp.tid()
    for j in range(NUM_BODY_JOINTS):
        coord = world * coords_per_world + body_joint_coord[j]
        q = joint_q[coord]
        dof = world * dofs_per_world + body_joint_dof[j]
        qd = joint_qd[dof]
        joint_pos[world, j] = q
        joint_vel[world, j] = qd
        # The PD law MuJoCo's position actuator applies, clipped to the actuator force range.
        tau = joint_target_ke[dof] * (joint_target_q[coord] - q) - joint_target_kd[dof] * qd
        limit = joint_effort_limit[dof]
        joint_torque[world, j] = wp.clamp(tau, -limit, limit)
    for k in range(NUM_WHEELS):
        wheel_vel[world, k] = joint_qd[world * dofs_per_world + wheel_dof[k]]
    body = world * bodies_per_world + trunk_body
    pose = body_q[body]
    twist = body_qd[body]
    omega = wp.spatial_bottom(twist)
    # Newton body twists are (v_com, omega); the trunk origin moves with v_com + omega x (origin - com).
    com_offset = wp.quat_rotate(wp.transform_get_rotation(pose), body_com[body])
    root_pos_w[world] = wp.transform_get_translation(pose)
    root_quat_w[world] = wp.transform_get_rotation(pose)
    root_lin_vel_w[world] = wp.spatial_top(twist) - wp.cross(omega, com_offset)
    root_ang_vel_w[world] = omega


@wp.kernel
def gather_body_frames_kernel(
    body_q: wp.array[wp.transform],
    foot_bodies: wp.array[wp.int32],
    key_point_bodies: wp.array[wp.int32],
    key_point_offsets: wp.array[wp.vec3],
    bodies_per_world: int,
    # outputs
    foot_pos_w: wp.array2d[wp.vec3],
    foot_quat_w: wp.array2d[wp.quat],
    key_points_w: wp.array2d[wp.vec3],
):
    world = wp.tid()
    for side in range(2):
        pose = body_q[world * bodies_per_world + foot_bodies[side]]
        foot_pos_w[world, side] = wp.transform_get_translation(pose)
        foot_quat_w[world, side] = wp.transform_get_rotation(pose)
    for k in range(4):
        pose = body_q[world * bodies_per_world + key_point_bodies[k]]
        key_points_w[world, k] = wp.transform_point(pose, key_point_offsets[k])


@wp.kernel
def clear_contact_sums_kernel(
    # outputs
    wheel_normal_force: wp.array2d[float],
    nonwheel_contact: wp.array[float],
    contact_count: wp.array[wp.int32],
    body_ground_touch: wp.array2d[wp.int32],
):
    world = wp.tid()
    for k in range(NUM_WHEELS):
        wheel_normal_force[world, k] = 0.0
    nonwheel_contact[world] = 0.0
    contact_count[world] = 0
    for body in range(body_ground_touch.shape[1]):
        body_ground_touch[world, body] = 0


@wp.kernel
def accumulate_ground_contacts_kernel(
    rigid_contact_count: wp.array[wp.int32],
    contact_shape0: wp.array[wp.int32],
    contact_shape1: wp.array[wp.int32],
    contact_normal: wp.array[wp.vec3],
    contact_f: wp.array[wp.spatial_vector],
    shape_body: wp.array[wp.int32],
    shape_wheel: wp.array[wp.int32],
    shapes_per_world: int,
    bodies_per_world: int,
    robot_shape_count: int,
    # outputs
    wheel_normal_force: wp.array2d[float],
    nonwheel_contact: wp.array[float],
    contact_count: wp.array[wp.int32],
    body_ground_touch: wp.array2d[wp.int32],
):
    contact = wp.tid()
    if contact >= rigid_contact_count[0]:
        return
    shape0 = contact_shape0[contact]
    shape1 = contact_shape1[contact]
    if shape0 < 0 or shape1 < 0:
        return
    # Ground contacts pair one robot shape with the static ground (body -1).
    robot_shape = shape0
    if shape_body[shape0] < 0:
        robot_shape = shape1
    elif shape_body[shape1] >= 0:
        return  # robot-robot contact (self-collision is off; defensive)
    if robot_shape >= robot_shape_count:
        return
    world = robot_shape / shapes_per_world
    wp.atomic_add(contact_count, world, 1)
    slot = shape_wheel[robot_shape % shapes_per_world]
    normal_force = wp.abs(wp.dot(wp.spatial_top(contact_f[contact]), wp.normalize(contact_normal[contact])))
    if slot >= 0:
        wp.atomic_add(wheel_normal_force, world, slot, normal_force)
    else:
        wp.atomic_add(nonwheel_contact, world, 1.0)
        body_ground_touch[world, shape_body[robot_shape] - world * bodies_per_world] = 1  # same value from all


@wp.func
def shape_lowest_z(geo_type: int, scale: wp.vec3, pose: wp.transform) -> float:
    """Lowest world z [m] of a sphere, box, capsule or cylinder (Newton: axis local z, scale = radius, half height)."""
    p = wp.transform_get_translation(pose)
    rotation = wp.transform_get_rotation(pose)
    ex = wp.quat_rotate(rotation, wp.vec3(1.0, 0.0, 0.0))
    ey = wp.quat_rotate(rotation, wp.vec3(0.0, 1.0, 0.0))
    ez = wp.quat_rotate(rotation, wp.vec3(0.0, 0.0, 1.0))
    drop = scale[0]  # sphere
    if geo_type == int(newton.GeoType.BOX):
        drop = wp.abs(ex[2]) * scale[0] + wp.abs(ey[2]) * scale[1] + wp.abs(ez[2]) * scale[2]
    elif geo_type == int(newton.GeoType.CAPSULE):
        drop = wp.abs(ez[2]) * scale[1] + scale[0]
    elif geo_type == int(newton.GeoType.CYLINDER):
        drop = wp.abs(ez[2]) * scale[1] + scale[0] * wp.sqrt(wp.max(1.0 - ez[2] * ez[2], 0.0))
    return p[2] - drop


@wp.kernel
def probe_ground_touch_kernel(
    body_q: wp.array[wp.transform],
    shape_body: wp.array[wp.int32],
    shape_transform: wp.array[wp.transform],
    shape_type: wp.array[wp.int32],
    shape_scale: wp.array[wp.vec3],
    probe_shapes: wp.array[wp.int32],
    shapes_per_world: int,
    bodies_per_world: int,
    ground_height: float,
    # outputs
    nonwheel_contact: wp.array[float],
    body_ground_touch: wp.array2d[wp.int32],
):
    """Count the probe shapes of each world whose lowest point is below ``ground_height`` (ground touch)."""
    world, k = wp.tid()
    shape = world * shapes_per_world + probe_shapes[k]
    pose = wp.transform_multiply(body_q[shape_body[shape]], shape_transform[shape])
    if shape_lowest_z(shape_type[shape], shape_scale[shape], pose) < ground_height:
        wp.atomic_add(nonwheel_contact, world, 1.0)
        body_ground_touch[world, shape_body[shape] - world * bodies_per_world] = 1


@wp.kernel
def count_ground_touch_kernel(
    body_ground_touch: wp.array2d[wp.int32],
    body_contact_class: wp.array[wp.int32],
    # outputs
    fall_contact: wp.array[float],
    undesired_contact: wp.array[float],
):
    """Count each world's bodies touching the ground per ``GroundContactClass`` (a body counts once)."""
    world = wp.tid()
    falls = float(0.0)
    undesired = float(0.0)
    for body in range(body_contact_class.shape[0]):
        if body_ground_touch[world, body] != 0:
            kind = body_contact_class[body]
            if kind == 2:
                falls += 1.0
            elif kind == 1:
                undesired += 1.0
    fall_contact[world] = falls
    undesired_contact[world] = undesired


@wp.kernel
def threshold_wheel_contacts_kernel(
    wheel_normal_force: wp.array2d[float],
    threshold: float,
    # output
    wheel_contact: wp.array2d[float],
):
    world, k = wp.tid()
    wheel_contact[world, k] = wp.where(wheel_normal_force[world, k] > threshold, 1.0, 0.0)


@wp.kernel
def reset_joint_state_kernel(
    world_mask: wp.array[wp.bool],
    root_pos: wp.array[wp.vec3],
    root_quat: wp.array[wp.quat],
    root_lin_vel: wp.array[wp.vec3],
    root_ang_vel: wp.array[wp.vec3],
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    wheel_vel: wp.array2d[float],
    body_joint_coord: wp.array[wp.int32],
    body_joint_dof: wp.array[wp.int32],
    wheel_coord: wp.array[wp.int32],
    wheel_dof: wp.array[wp.int32],
    body_com: wp.array[wp.vec3],
    trunk_body: int,
    coords_per_world: int,
    dofs_per_world: int,
    bodies_per_world: int,
    # outputs
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    joint_target_q: wp.array[float],
):
    """Write the masked worlds' reset state into Newton's joint coordinates.

    ``root_lin_vel`` is the trunk-origin velocity and ``root_ang_vel`` the angular velocity, both world frame
    (what ``gather_robot_state_kernel`` reads back). Newton 1.8's free-joint ``joint_qd`` is ``(v, omega)``,
    linear first, with ``v`` the velocity of the child body's COM, both in the joint's parent frame, which for
    our root joint is the world (``joint_X_p`` = identity, tests/sim/test_reset_state.py).
    """
    world = wp.tid()
    if not world_mask[world]:
        return
    q0 = world * coords_per_world
    qd0 = world * dofs_per_world
    p = root_pos[world]
    r = wp.normalize(root_quat[world])
    for i in range(3):
        joint_q[q0 + i] = p[i]
    for i in range(4):
        joint_q[q0 + 3 + i] = r[i]
    w = root_ang_vel[world]
    # origin → COM velocity: v_com = v_origin + omega x (R com), with this world's (possibly randomized) COM
    v = root_lin_vel[world] + wp.cross(w, wp.quat_rotate(r, body_com[world * bodies_per_world + trunk_body]))
    for i in range(3):
        joint_qd[qd0 + i] = v[i]
        joint_qd[qd0 + 3 + i] = w[i]
    for j in range(NUM_BODY_JOINTS):
        joint_q[q0 + body_joint_coord[j]] = joint_pos[world, j]
        joint_qd[qd0 + body_joint_dof[j]] = joint_vel[world, j]
        joint_target_q[q0 + body_joint_coord[j]] = joint_pos[world, j]
    for k in range(NUM_WHEELS):
        joint_q[q0 + wheel_coord[k]] = 0.0
        joint_qd[qd0 + wheel_dof[k]] = wheel_vel[world, k]


@wp.kernel
def or_flags_kernel(
    source: wp.array[wp.int32],
    mask: int,
    # output
    target: wp.array[wp.int32],
):
    world = wp.tid()
    target[world] = target[world] | (source[world] & mask)

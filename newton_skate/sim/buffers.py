"""``SimBuffers``: the simulator's per-world device arrays in our joint order, allocated once (the env kernels read
them, torch views alias them)."""

from __future__ import annotations

import warp as wp

from newton_skate.sim.config import NUM_BODY_JOINTS, NUM_WHEELS


class SimBuffers:
    """Per-world arrays in our joint order, allocated once; the env kernels read them."""

    def __init__(self, num_worlds: int, device, *, bodies_per_world: int = 1):
        w = num_worlds
        self.joint_target = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        """PD position targets [rad], ``[world, 23]``."""
        self.joint_pos = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.joint_vel = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.joint_torque = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        """Applied PD torque [N·m]."""
        self.wheel_vel = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)
        """Wheel spin rates [rad/s] about the foot's +y axis, left rear→front then right."""
        self.wheel_normal_force = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)
        """Ground normal force on each wheel [N] (last physics substep)."""
        self.wheel_contact = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)
        self.nonwheel_contact = wp.zeros(w, dtype=float, device=device)
        """Ground contacts of non-wheel shapes (count)."""
        self.body_ground_touch = wp.zeros((w, bodies_per_world), dtype=wp.int32, device=device)
        """1 where a body's non-wheel shape touches the ground, ``[world, bodies_per_world]``."""
        self.fall_contact = wp.zeros(w, dtype=float, device=device)
        """Bodies of class ``GroundContactClass.FALL`` touching the ground (count)."""
        self.undesired_contact = wp.zeros(w, dtype=float, device=device)
        """Bodies of class ``GroundContactClass.UNDESIRED`` touching the ground (count)."""
        self.contact_count = wp.zeros(w, dtype=wp.int32, device=device)
        """Ground contacts per world (count)."""
        self.root_pos_w = wp.zeros(w, dtype=wp.vec3, device=device)
        self.root_quat_w = wp.zeros(w, dtype=wp.quat, device=device)
        self.root_lin_vel_w = wp.zeros(w, dtype=wp.vec3, device=device)
        """Trunk-origin velocity [m/s], world frame."""
        self.root_ang_vel_w = wp.zeros(w, dtype=wp.vec3, device=device)
        self.foot_pos_w = wp.zeros((w, 2), dtype=wp.vec3, device=device)
        self.foot_quat_w = wp.zeros((w, 2), dtype=wp.quat, device=device)
        self.key_points_w = wp.zeros((w, 4), dtype=wp.vec3, device=device)
        # reset inputs (rows of worlds being reset are filled by the caller)
        self.reset_mask = wp.zeros(w, dtype=wp.bool, device=device)
        self.reset_root_pos = wp.zeros(w, dtype=wp.vec3, device=device)
        self.reset_root_quat = wp.zeros(w, dtype=wp.quat, device=device)
        self.reset_root_lin_vel = wp.zeros(w, dtype=wp.vec3, device=device)
        """Trunk-origin velocity [m/s], world frame (``reset_joint_state_kernel`` turns it into Newton's)."""
        self.reset_root_ang_vel = wp.zeros(w, dtype=wp.vec3, device=device)
        """Trunk angular velocity [rad/s], world frame."""
        self.reset_joint_pos = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.reset_joint_vel = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.reset_wheel_vel = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)

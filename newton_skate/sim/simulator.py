"""The skating simulator: Newton model + SolverMuJoCo, one control step = ``decimation`` physics steps.

Data flow per control step (all on the device, CUDA-graph captured on GPU):
``joint_target [W,23]`` (our joint order) → scatter into ``control.joint_target_q`` → ``decimation`` ×
``SolverMuJoCo.step`` (contact forces exported on the last substep) → gather kernels write per-world
arrays in our order (``SimBuffers``) that the env kernels read and torch views alias.

Choices (measured on CPU, see the issue note and ``benchmarks/``):
- 200 Hz physics, decimation 4 → 50 Hz control (the paper's rate).
- MuJoCo Warp, Newton solver, pyramidal cone, implicitfast; iteration caps 3 / 5 (solver / line search; mjlab's
  are 10 / 20): the physics tests' numbers are unchanged with them (``SimConfig.solver_iterations``).
- Capacities (issue 28): MuJoCo Warp pools contacts over worlds (``nconmax × W``) but limits constraint rows per
  world (``njmax``). ``njmax`` = rows per contact × ``contact_bound`` (the most ground contacts one world's shapes
  can produce) + joint-limit rows; ``nconmax`` = the measured capacity (``MEASURED_MAX_CONTACTS`` × 1.5 + a fallen
  robot's links) + a share of the bound's excess, so one world can reach the bound. Overflow is never silent: the
  ``OVERFLOW`` observable bitmask is kept per world, ``check_overflow()`` raises, and ``overflow_flags``
  is a device array the env logs without a host sync.
- The ``barrel`` model needs Newton's collision pipeline (``use_mujoco_contacts=False``).
"""

from __future__ import annotations

import newton
import numpy as np
import warp as wp

from newton_skate.robot import t1
from newton_skate.robot.skate import WheelModel, WheelModelKind
from newton_skate.sim.buffers import SimBuffers
from newton_skate.sim.config import (
    GROUND_PROBE_HEIGHT,
    LIMIT_ROWS,
    NUM_BODY_JOINTS,
    NUM_WHEELS,
    ROWS_PER_CONTACT,
    WHEEL_CONTACT_FORCE_THRESHOLD,
    ContactOverflowError,
    GroundContactClass,
    SimConfig,
    check_solver_options,
    contact_bound,
    contact_capacity,
    contact_solimp,
    pooled_contact_capacity,
)
from newton_skate.sim.model import RobotLayout, build_model
from newton_skate.sim.sim_kernels import (
    accumulate_ground_contacts_kernel,
    clear_contact_sums_kernel,
    count_ground_touch_kernel,
    gather_body_frames_kernel,
    gather_robot_state_kernel,
    or_flags_kernel,
    probe_ground_touch_kernel,
    reset_joint_state_kernel,
    scatter_joint_targets_kernel,
    threshold_wheel_contacts_kernel,
)

# --------------------------------------------------------------------------- buffers + simulator


class SkateSimulator:
    """N worlds of the T1 on skates, stepped at the control rate."""

    def __init__(self, cfg: SimConfig):
        self.cfg = cfg
        self.wheel_model = WheelModel.parse(cfg.wheel_model)
        if cfg.decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {cfg.decimation}")
        check_solver_options(cfg)
        self.model, self.layout = build_model(
            cfg.num_worlds,
            self.wheel_model,
            device=cfg.device,
            usd_path=cfg.usd_path,
            ground_friction=cfg.ground_friction,
            wheels_only=cfg.ground_contacts == "wheels",
        )
        if cfg.contact_solimp_dmin is not None or cfg.contact_solimp_dmax is not None:
            self._set_contact_solimp(contact_solimp(cfg))
        self.device = self.model.device
        self.num_worlds = cfg.num_worlds
        self.use_newton_contacts = self.wheel_model.kind is WheelModelKind.BARREL
        self.ground_probe = cfg.ground_contacts == "wheels"
        """Non-wheel ground touch by height test instead of solver contacts."""
        self.contact_bound = self._contact_bound()
        """Most ground contacts one world can produce (``config.contact_bound``)."""
        mean_capacity = contact_capacity(self.wheel_model, wheels_only=self.ground_probe)
        self.nconmax = cfg.nconmax or pooled_contact_capacity(mean_capacity, self.contact_bound, cfg.num_worlds)
        self.njmax = cfg.njmax or (ROWS_PER_CONTACT[cfg.cone] * self.contact_bound + LIMIT_ROWS)
        self.solver = newton.solvers.SolverMuJoCo(
            self.model,
            nconmax=self.nconmax,
            njmax=self.njmax,
            iterations=cfg.solver_iterations,
            ls_iterations=cfg.ls_iterations,
            cone=cfg.cone,
            solver=cfg.solver,
            tolerance=cfg.tolerance,
            ls_tolerance=cfg.ls_tolerance,
            jacobian=cfg.jacobian,
            integrator="implicitfast",
            use_mujoco_contacts=not self.use_newton_contacts,
        )
        self._silence_convergence_warnings()
        if not cfg.warm_start:
            self._disable_warm_start()
        rigid_contact_max = self.solver.get_max_contact_count()
        self.collision_pipeline = newton.CollisionPipeline(
            self.model, rigid_contact_max=rigid_contact_max, soft_contact_max=0
        )
        self.contacts = self.collision_pipeline.contacts()
        kinds = {self.solver.ObservableKind.CONTACT_F, self.solver.ObservableKind.OVERFLOW}
        self.observables = self.solver.observables(kinds, contacts=self.contacts)
        self.state_0 = self.model.state()
        self.state_1 = self.model.state()
        self.control = self.model.control()
        self.buffers = SimBuffers(cfg.num_worlds, self.device, bodies_per_world=self.layout.bodies_per_world)
        self._upload_layout()
        self.overflow_flags = wp.zeros(cfg.num_worlds, dtype=wp.int32, device=self.device)
        """OR of the solver's buffer-overflow bits (``capacity_overflow_mask``) over the last control step."""
        self.graph = None
        self._set_initial_state()

    # ------------------------------------------------------------------ setup

    def _contact_bound(self) -> int:
        """``config.contact_bound`` of one world; Newton's own contacts (``barrel``) keep the measured capacity."""
        if self.use_newton_contacts:
            return contact_capacity(self.wheel_model, wheels_only=self.ground_probe)
        lay = self.layout
        per_world = slice(0, lay.shapes_per_world)
        collide = int(newton.ShapeFlags.COLLIDE_SHAPES)
        colliding = (self.model.shape_flags.numpy()[per_world] & collide) != 0
        return contact_bound(self.model.shape_type.numpy()[per_world], lay.shape_wheel, colliding)

    def _silence_convergence_warnings(self) -> None:
        """Keep MuJoCo Warp's overflow prints, drop its per-step "iteration limit reached" prints.

        With 10 solver iterations (a throughput choice) hitting the limit is normal during falls; buffer
        overflows are still printed and, separately, raised by ``check_overflow``.
        """
        import mujoco_warp as mjw

        opt = self.solver.mjw_model.opt
        opt.warn_overflow = (
            int(opt.warn_overflow) & ~int(mjw.OverflowType.ITERATIONS) & ~int(mjw.OverflowType.LS_ITERATIONS)
        )

    def _disable_warm_start(self) -> None:
        """Set MuJoCo's ``warmstart`` disable bit (read at launch time, so before any graph capture)."""
        import mujoco_warp as mjw

        opt = self.solver.mjw_model.opt
        opt.disableflags = int(opt.disableflags) | int(mjw.DisableBit.WARMSTART)

    def _upload_layout(self) -> None:
        layout: RobotLayout = self.layout
        dev = self.device
        self._body_joint_coord = wp.array(layout.body_joint_coord, dtype=wp.int32, device=dev)
        self._body_joint_dof = wp.array(layout.body_joint_dof, dtype=wp.int32, device=dev)
        self._wheel_coord = wp.array(layout.wheel_coord, dtype=wp.int32, device=dev)
        self._wheel_dof = wp.array(layout.wheel_dof, dtype=wp.int32, device=dev)
        self._foot_bodies = wp.array(layout.foot_bodies, dtype=wp.int32, device=dev)
        self._key_point_bodies = wp.array(layout.key_point_bodies, dtype=wp.int32, device=dev)
        self._key_point_offsets = wp.array(np.asarray(t1.KEY_POINT_OFFSETS), dtype=wp.vec3, device=dev)
        self._shape_wheel = wp.array(layout.shape_wheel, dtype=wp.int32, device=dev)
        self._robot_shape_count = layout.shapes_per_world * self.num_worlds
        probes = np.flatnonzero(layout.shape_is_collider & (layout.shape_wheel < 0)).astype(np.int32)
        self._probe_shapes = wp.array(probes, dtype=wp.int32, device=dev)
        """Shapes (index in a world) whose ground touch is a height test when ``ground_probe``."""
        colliding = self._colliding_nonwheel_bodies()
        self._body_contact_class = wp.array(
            np.where(np.isin(np.arange(layout.bodies_per_world), colliding), GroundContactClass.UNDESIRED, 0).astype(
                np.int32
            ),
            dtype=wp.int32,
            device=dev,
        )
        """``GroundContactClass`` of each body; until ``set_ground_contact_bodies``: every colliding one UNDESIRED."""

    def _colliding_nonwheel_bodies(self) -> np.ndarray:
        lay = self.layout
        shape_body = self.model.shape_body.numpy()[: lay.shapes_per_world]
        return np.unique(shape_body[lay.shape_is_collider & (lay.shape_wheel < 0)])

    def set_ground_contact_bodies(self, *, fall: tuple[str, ...], undesired: tuple[str, ...]) -> None:
        """Classify the non-wheel bodies' ground touch: ``fall`` bodies count in ``buffers.fall_contact``,
        ``undesired`` ones in ``buffers.undesired_contact``; every colliding non-wheel body must be in one set.

        Raises:
            ValueError: an unknown or wheel body, a body in both sets, or a colliding body in neither.
        """
        names = self.layout.body_names
        unknown = [n for n in (*fall, *undesired) if n not in names]
        if unknown:
            raise ValueError(f"ground-contact bodies {unknown} are not bodies of the model; bodies: {list(names)}")
        both = sorted(set(fall) & set(undesired))
        if both:
            raise ValueError(f"bodies {both} are both fall and undesired ground-contact bodies")
        wheels = sorted({names[b] for b in self.layout.wheel_bodies} & {*fall, *undesired})
        if wheels:
            raise ValueError(f"wheel bodies {wheels} cannot be fall or undesired ground-contact bodies")
        classes = np.zeros(self.layout.bodies_per_world, dtype=np.int32)
        classes[[names.index(n) for n in undesired]] = GroundContactClass.UNDESIRED
        classes[[names.index(n) for n in fall]] = GroundContactClass.FALL
        missing = [names[b] for b in self._colliding_nonwheel_bodies() if classes[b] == 0]
        if missing:
            raise ValueError(f"colliding bodies {missing} are neither fall nor undesired ground-contact bodies")
        self._body_contact_class.assign(classes)

    def default_joint_pos(self) -> np.ndarray:
        """Default skating crouch [23] in our joint order [rad]."""
        pose = t1.default_joint_pos()
        return np.array([pose[n] for n in t1.JOINT_NAMES], dtype=np.float32)

    def default_root_height(self) -> float:
        """Trunk height [m] that puts the wheels on the ground in the default crouch (from FK)."""
        q = self.model.joint_q.numpy()[: self.layout.coords_per_world].copy()
        q[self.layout.body_joint_coord] = self.default_joint_pos()
        q[2] = 0.0
        body_q = _fk_one_world(self.model, q, self.layout)
        wheel_z = body_q[self.layout.wheel_bodies, 2]
        return float(-(wheel_z.min() - self.cfg.skate.wheel_radius))

    def _set_initial_state(self) -> None:
        w = self.num_worlds
        height = self.default_root_height()
        pose = np.tile(self.default_joint_pos(), (w, 1))
        self.reset(
            np.ones(w, dtype=bool),
            root_pos=np.tile([0.0, 0.0, height], (w, 1)),
            root_quat=np.tile([0.0, 0.0, 0.0, 1.0], (w, 1)),
            joint_pos=pose,
        )
        wp.copy(self.buffers.joint_target, self.buffers.reset_joint_pos)

    # ------------------------------------------------------------------ reset

    def reset(
        self,
        world_mask: np.ndarray,
        *,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        joint_pos: np.ndarray,
        root_lin_vel: np.ndarray | None = None,
        root_ang_vel: np.ndarray | None = None,
        joint_vel: np.ndarray | None = None,
        wheel_vel: np.ndarray | None = None,
    ) -> None:
        """Reset the worlds in ``world_mask`` [W] to the given full-size [W, ...] states (host arrays).

        ``root_lin_vel`` is the trunk-origin velocity [m/s] and ``root_ang_vel`` [rad/s] the angular velocity, both
        world frame: the values ``buffers.root_lin_vel_w`` / ``root_ang_vel_w`` read back.

        Convenience path for tests, the demo and evaluation; the env writes ``buffers.reset_*`` on the
        device and calls ``apply_reset()`` directly.
        """
        w = self.num_worlds
        b = self.buffers
        zeros3 = np.zeros((w, 3), dtype=np.float32)
        _check_shape("world_mask", world_mask, (w,))
        for name, value, shape in (
            ("root_pos", root_pos, (w, 3)),
            ("root_quat", root_quat, (w, 4)),
            ("joint_pos", joint_pos, (w, NUM_BODY_JOINTS)),
        ):
            _check_shape(name, value, shape)
        b.reset_mask.assign(np.asarray(world_mask, dtype=bool))
        b.reset_root_pos.assign(np.asarray(root_pos, dtype=np.float32))
        b.reset_root_quat.assign(np.asarray(root_quat, dtype=np.float32))
        b.reset_root_lin_vel.assign(zeros3 if root_lin_vel is None else np.asarray(root_lin_vel, np.float32))
        b.reset_root_ang_vel.assign(zeros3 if root_ang_vel is None else np.asarray(root_ang_vel, np.float32))
        b.reset_joint_pos.assign(np.asarray(joint_pos, dtype=np.float32))
        b.reset_joint_vel.assign(
            np.zeros((w, NUM_BODY_JOINTS), np.float32) if joint_vel is None else np.asarray(joint_vel, np.float32)
        )
        b.reset_wheel_vel.assign(
            np.zeros((w, NUM_WHEELS), np.float32) if wheel_vel is None else np.asarray(wheel_vel, np.float32)
        )
        self.apply_reset()
        # keep the policy-side targets consistent with the new pose
        target = b.joint_target.numpy()
        target[np.asarray(world_mask, dtype=bool)] = np.asarray(joint_pos, np.float32)[np.asarray(world_mask, bool)]
        b.joint_target.assign(target)

    def apply_reset(self) -> None:
        """Write ``buffers.reset_*`` into the masked worlds' joint state, then refresh FK and gathers."""
        b = self.buffers
        lay = self.layout
        wp.launch(
            reset_joint_state_kernel,
            dim=self.num_worlds,
            inputs=[
                b.reset_mask,
                b.reset_root_pos,
                b.reset_root_quat,
                b.reset_root_lin_vel,
                b.reset_root_ang_vel,
                b.reset_joint_pos,
                b.reset_joint_vel,
                b.reset_wheel_vel,
                self._body_joint_coord,
                self._body_joint_dof,
                self._wheel_coord,
                self._wheel_dof,
                self.model.body_com,
                lay.trunk_body,
                lay.coords_per_world,
                lay.dofs_per_world,
                lay.bodies_per_world,
            ],
            outputs=[self.state_0.joint_q, self.state_0.joint_qd, self.control.joint_target_q],
            device=self.device,
        )
        # only the reset worlds' bodies move; one articulation per world, so the world mask is the articulation mask
        newton.eval_fk(
            self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0, mask=self.buffers.reset_mask
        )
        self._gather()

    # ------------------------------------------------------------------ stepping

    def simulate(self) -> None:
        """One control step without a graph of its own (``step`` captures it; the env captures it inside its
        whole-step graph)."""
        b = self.buffers
        lay = self.layout
        wp.launch(
            scatter_joint_targets_kernel,
            dim=(self.num_worlds, NUM_BODY_JOINTS),
            inputs=[b.joint_target, self._body_joint_coord, lay.coords_per_world],
            outputs=[self.control.joint_target_q],
            device=self.device,
        )
        self.overflow_flags.zero_()
        for _ in range(self.cfg.decimation):
            if self.use_newton_contacts:
                self.collision_pipeline.collide(self.state_0, self.contacts)
            self.solver.step(
                self.state_0,
                self.state_1,
                self.control,
                self.contacts,
                self.cfg.physics_dt,
                observables=self.observables,
            )
            _or_into(self.overflow_flags, self.observables.overflow, self.device)
            self.state_0, self.state_1 = self.state_1, self.state_0
        if self.cfg.decimation % 2 == 1:
            # keep state_0 the same object across control steps so a captured graph replays correctly
            self.state_1.assign(self.state_0)
            self.state_0, self.state_1 = self.state_1, self.state_0
        self._gather()

    def _gather(self) -> None:
        b = self.buffers
        lay = self.layout
        s = self.state_0
        wp.launch(
            gather_robot_state_kernel,
            dim=self.num_worlds,
            inputs=[
                s.joint_q,
                s.joint_qd,
                s.body_q,
                s.body_qd,
                self.model.body_com,
                self.control.joint_target_q,
                self.model.joint_target_ke,
                self.model.joint_target_kd,
                self.model.joint_effort_limit,
                self._body_joint_coord,
                self._body_joint_dof,
                self._wheel_dof,
                lay.trunk_body,
                lay.coords_per_world,
                lay.dofs_per_world,
                lay.bodies_per_world,
            ],
            outputs=[
                b.joint_pos,
                b.joint_vel,
                b.joint_torque,
                b.wheel_vel,
                b.root_pos_w,
                b.root_quat_w,
                b.root_lin_vel_w,
                b.root_ang_vel_w,
            ],
            device=self.device,
        )
        wp.launch(
            gather_body_frames_kernel,
            dim=self.num_worlds,
            inputs=[s.body_q, self._foot_bodies, self._key_point_bodies, self._key_point_offsets, lay.bodies_per_world],
            outputs=[b.foot_pos_w, b.foot_quat_w, b.key_points_w],
            device=self.device,
        )
        wp.launch(
            clear_contact_sums_kernel,
            dim=self.num_worlds,
            outputs=[b.wheel_normal_force, b.nonwheel_contact, b.contact_count, b.body_ground_touch],
            device=self.device,
        )
        c = self.contacts
        wp.launch(
            accumulate_ground_contacts_kernel,
            dim=c.rigid_contact_max,
            inputs=[
                c.rigid_contact_count,
                c.rigid_contact_shape0,
                c.rigid_contact_shape1,
                c.rigid_contact_normal,
                self.observables.contact_f,
                self.model.shape_body,
                self._shape_wheel,
                lay.shapes_per_world,
                lay.bodies_per_world,
                self._robot_shape_count,
            ],
            outputs=[b.wheel_normal_force, b.nonwheel_contact, b.contact_count, b.body_ground_touch],
            device=self.device,
        )
        if self.ground_probe and self._probe_shapes.shape[0] > 0:
            m = self.model
            wp.launch(
                probe_ground_touch_kernel,
                dim=(self.num_worlds, self._probe_shapes.shape[0]),
                inputs=[s.body_q, m.shape_body, m.shape_transform, m.shape_type, m.shape_scale, self._probe_shapes,
                        lay.shapes_per_world, lay.bodies_per_world, GROUND_PROBE_HEIGHT],
                outputs=[b.nonwheel_contact, b.body_ground_touch],
                device=self.device,
            )
        wp.launch(
            count_ground_touch_kernel,
            dim=self.num_worlds,
            inputs=[b.body_ground_touch, self._body_contact_class],
            outputs=[b.fall_contact, b.undesired_contact],
            device=self.device,
        )
        wp.launch(
            threshold_wheel_contacts_kernel,
            dim=(self.num_worlds, NUM_WHEELS),
            inputs=[b.wheel_normal_force, WHEEL_CONTACT_FORCE_THRESHOLD],
            outputs=[b.wheel_contact],
            device=self.device,
        )

    def step(self) -> None:
        """Advance one control step with the PD targets in ``buffers.joint_target``."""
        if self.device.is_cuda and self.cfg.use_cuda_graph:
            if self.graph is None:
                with wp.ScopedCapture(device=self.device) as capture:
                    self.simulate()
                self.graph = capture.graph
            wp.capture_launch(self.graph)
        else:
            self.simulate()

    def check_overflow(self) -> None:
        """Raise ``ContactOverflowError`` if any world overflowed a solver buffer in the last step (host sync)."""
        flags = self.overflow_flags.numpy()
        if np.any(flags):
            worlds = np.flatnonzero(flags)
            raise ContactOverflowError(
                f"solver buffers overflowed in {len(worlds)} world(s) (first: world {worlds[0]}, bits "
                f"{int(flags[worlds[0]]):#x}); nconmax={self.nconmax}, njmax={self.njmax} per world. "
                "Raise SimConfig.nconmax/njmax."
            )

    def _set_contact_solimp(self, solimp: tuple[float, ...]) -> None:
        """Give every shape ``solimp`` through Newton's ``mujoco:geom_solimp`` attribute, which ``SolverMuJoCo``
        copies into MuJoCo Warp at its build and again on every ``notify_model_changed``."""
        values = np.tile(np.asarray(solimp, dtype=np.float32), (self.model.shape_count, 1))
        self.model.mujoco.geom_solimp.assign(values)

    def notify_model_changed(self, flags: int) -> None:
        """Tell the solver which model arrays were edited (domain randomization)."""
        self.solver.notify_model_changed(flags)


def capacity_overflow_mask() -> int:
    """Overflow bits that mean dropped contacts or constraint rows (not the solver's iteration limits).

    MuJoCo Warp also reports ITERATIONS / LS_ITERATIONS (convergence, normal during falls with 10
    iterations) and CCD/EPA limits through the same bitmask; those are not buffer overflows.
    """
    import mujoco_warp as mjw

    bits = mjw.OverflowType
    solver = newton.solvers.SolverMuJoCo.OverflowBits
    return int(
        bits.NEFC
        | bits.NJMAX_NNZ
        | bits.BROADPHASE
        | bits.NARROWPHASE
        | bits.NVMAX
        | solver.CONTACT_PIPELINE
        | solver.SOLVER_NCONMAX
    )


def _or_into(target: wp.array, source: wp.array, device) -> None:
    wp.launch(or_flags_kernel, dim=target.shape[0], inputs=[source, _CAPACITY_MASK[0]], outputs=[target], device=device)


_CAPACITY_MASK = [capacity_overflow_mask()]


def _check_shape(name: str, value, shape: tuple[int, ...]) -> None:
    actual = np.shape(value)
    if actual != shape:
        raise ValueError(f"{name} must have shape {shape}, got {actual}")
    if np.asarray(value).dtype != bool and not np.all(np.isfinite(value)):
        raise ValueError(f"{name} contains non-finite values")


def _fk_one_world(model: newton.Model, joint_q: np.ndarray, layout: RobotLayout) -> np.ndarray:
    """Body positions [bodies_per_world, 3] of world 0 for coordinates ``joint_q`` (CPU FK)."""
    q_all = model.joint_q.numpy()
    q_all[: layout.coords_per_world] = joint_q
    q = wp.array(q_all, dtype=float, device=model.device)
    qd = wp.zeros_like(model.joint_qd)
    state = model.state()
    newton.eval_fk(model, q, qd, state)
    return state.body_q.numpy()[: layout.bodies_per_world, :3]

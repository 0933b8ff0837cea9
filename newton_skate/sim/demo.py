"""Gliding demo and contact measurement: the robot holds the skating crouch with PD after a forward push.

``run_demo`` is what ``python -m newton_skate.sim demo`` runs; it returns a ``GlideReport`` whose
``check()`` carries the physical checks (as Newton examples' ``test_final``): the robot stays up, glides
straight, its wheels roll without slipping (ω = v / R) and no solver buffer overflowed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import warp as wp

from newton_skate.sim.simulator import SimConfig, SkateSimulator


@dataclass
class GlideReport:
    """Time series of a glide, per world."""

    wheel_model: str
    control_dt: float
    wheel_radius: float
    root_pos: np.ndarray
    """[T, W, 3] trunk origin [m]."""
    root_lin_vel: np.ndarray
    """[T, W, 3] world frame [m/s]."""
    wheel_vel: np.ndarray
    """[T, W, 8] [rad/s]."""
    wheel_center_vel: np.ndarray
    """[T, W, 8] forward (skate x) velocity of each wheel centre [m/s]."""
    wheel_contact: np.ndarray
    """[T, W, 8] 0/1."""
    foot_pos: np.ndarray
    """[T, W, 2, 3] left/right foot link origins [m]."""
    contact_count: np.ndarray
    """[T, W] ground contacts per world."""
    nonwheel_contact: np.ndarray
    """[T, W]"""
    overflow: np.ndarray
    """[T, W] solver overflow bits."""
    steps_per_second: float = 0.0
    """Env steps per second (worlds × control steps / wall time, after warm-up)."""
    extras: dict = field(default_factory=dict)

    def rolling_error(self, start: int) -> float:
        """Max over contacting wheels of |ω R - v| / |v| after ``start`` steps, v = the wheel centre's speed."""
        v = self.wheel_center_vel[start:]
        rolling = self.wheel_vel[start:] * self.wheel_radius
        mask = (self.wheel_contact[start:] > 0) & (np.abs(v) > 0.05)
        if not np.any(mask):
            return float("inf")
        return float(np.max(np.abs(rolling - v)[mask] / np.abs(v[mask])))

    def check(
        self,
        *,
        min_height: float = 0.5,
        max_lateral_drift: float = 0.05,
        rolling_tolerance: float | None = 0.01,
    ):
        """Raise ``AssertionError`` naming the failed property (fall, drift, slip, overflow, contact).

        ``rolling_tolerance=None`` skips the no-slip check (a robot at rest has no rolling to check).
        """
        lowest = float(self.root_pos[:, :, 2].min())
        assert lowest > min_height, f"robot fell: trunk height reached {lowest:.3f} m (< {min_height} m)"
        drift = float(np.abs(self.root_pos[:, :, 1] - self.root_pos[:1, :, 1]).max())
        assert drift < max_lateral_drift, f"glide not straight: lateral drift {drift:.3f} m"
        if rolling_tolerance is not None:
            settle = min(len(self.root_pos) // 5, 25)
            error = self.rolling_error(settle)
            assert error < rolling_tolerance, f"wheels slip: |ωR - v| / v = {error:.4f} > {rolling_tolerance}"
        assert not np.any(self.overflow), "solver buffers overflowed during the glide"
        assert float(self.nonwheel_contact.max()) == 0.0, "a non-wheel body touched the ground"


def run_glide(
    *,
    worlds: int = 4,
    seconds: float = 5.0,
    wheel_model: str = "slices:9",
    push_speed: float = 1.0,
    lateral_speed: float = 0.0,
    device: str | None = None,
    rrd: Path | None = None,
    record_worlds: int = 4,
    progress: bool = False,
    sim_options: dict | None = None,
) -> GlideReport:
    """Push every world forward (world w at ``push_speed * (1 + 0.25 w)``) and let it glide in the PD crouch.

    ``lateral_speed`` adds a sideways initial velocity [m/s] (the wheels must resist it by friction);
    ``progress`` shows a progress bar with ETA. The recording is closed even if the glide is interrupted.
    ``sim_options`` are further ``SimConfig`` fields (solver options, as the physics tests sweep them).
    """
    sim = SkateSimulator(SimConfig(num_worlds=worlds, wheel_model=wheel_model, device=device, **(sim_options or {})))
    radius = sim.cfg.skate.wheel_radius
    speeds = push_speed * (1.0 + 0.25 * np.arange(worlds))
    height = sim.default_root_height()
    lin_vel = np.zeros((worlds, 3))
    lin_vel[:, 0] = speeds
    lin_vel[:, 1] = lateral_speed
    sim.reset(
        np.ones(worlds, dtype=bool),
        root_pos=np.tile([0.0, 0.0, height], (worlds, 1)),
        root_quat=np.tile([0.0, 0.0, 0.0, 1.0], (worlds, 1)),
        joint_pos=np.tile(sim.default_joint_pos(), (worlds, 1)),
        root_lin_vel=lin_vel,
        wheel_vel=np.repeat((speeds / radius)[:, None], 8, axis=1),  # rolling from the first step: no skid
    )
    recorder = None
    if rrd is not None:
        from newton_skate.replay.recorder import SkateRecorder

        recorder = SkateRecorder(rrd, sim.model, sim.layout, worlds=list(range(min(record_worlds, worlds))))
    steps = int(round(seconds / sim.cfg.control_dt))
    series: dict[str, list] = {
        k: [] for k in ("pos", "vel", "wheel", "center", "contact", "feet", "count", "nonwheel", "overflow")
    }
    wheel_bodies = np.arange(worlds)[:, None] * sim.layout.bodies_per_world + sim.layout.wheel_bodies[None, :]
    b = sim.buffers
    start = None
    try:
        for step in _steps(steps, enabled=progress):
            if step == 1:
                wp.synchronize_device(sim.device)
                start = time.perf_counter()
            sim.step()
            series["pos"].append(b.root_pos_w.numpy().copy())
            series["vel"].append(b.root_lin_vel_w.numpy().copy())
            series["wheel"].append(b.wheel_vel.numpy().copy())
            series["center"].append(_wheel_center_forward_velocity(sim, wheel_bodies))
            series["contact"].append(b.wheel_contact.numpy().copy())
            series["feet"].append(b.foot_pos_w.numpy().copy())
            series["count"].append(b.contact_count.numpy().copy())
            series["nonwheel"].append(b.nonwheel_contact.numpy().copy())
            series["overflow"].append(sim.overflow_flags.numpy().copy())
            if recorder is not None:
                _record(recorder, sim, step)
    finally:
        if recorder is not None:
            recorder.close()
    elapsed = time.perf_counter() - start if start is not None else float("nan")
    return GlideReport(
        wheel_model=str(sim.wheel_model),
        control_dt=sim.cfg.control_dt,
        wheel_radius=radius,
        root_pos=np.asarray(series["pos"]),
        root_lin_vel=np.asarray(series["vel"]),
        wheel_vel=np.asarray(series["wheel"]),
        wheel_center_vel=np.asarray(series["center"]),
        wheel_contact=np.asarray(series["contact"]),
        foot_pos=np.asarray(series["feet"]),
        contact_count=np.asarray(series["count"]),
        nonwheel_contact=np.asarray(series["nonwheel"]),
        overflow=np.asarray(series["overflow"]),
        steps_per_second=worlds * (steps - 1) / elapsed if steps > 1 else 0.0,
        extras={"nconmax": sim.nconmax, "njmax": sim.njmax},
    )


def _steps(steps: int, *, enabled: bool):
    """``range(steps)``, wrapped in a tqdm bar (rate and ETA) when ``enabled``."""
    if not enabled:
        return range(steps)
    from tqdm import tqdm

    return tqdm(range(steps), desc="glide", unit="step", leave=False)


def _wheel_center_forward_velocity(sim: SkateSimulator, wheel_bodies: np.ndarray) -> np.ndarray:
    """[W, 8] velocity of each wheel centre along its rolling direction (wheel COM = centre)."""
    body_q = sim.state_0.body_q.numpy()[wheel_bodies]
    body_qd = sim.state_0.body_qd.numpy()[wheel_bodies]
    # The wheel frame spins about its axle (+y); the rolling direction is axle × up.
    axle = _rotate_xyzw_batch(body_q[..., 3:], np.array([0.0, 1.0, 0.0]))
    forward = np.cross(axle, np.array([0.0, 0.0, 1.0]))
    forward /= np.linalg.norm(forward, axis=-1, keepdims=True)
    return np.sum(body_qd[..., :3] * forward, axis=-1)


def _rotate_xyzw_batch(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``v`` by xyzw quaternions ``q`` (any leading batch shape, or a single quaternion)."""
    u, w = q[..., :3], q[..., 3:4]
    v = np.broadcast_to(v, u.shape)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def ground_contact_points(sim: SkateSimulator) -> dict[int, np.ndarray]:
    """World positions of this step's ground contacts, grouped by world (host copy; demo/eval only)."""
    c = sim.contacts
    count = int(c.rigid_contact_count.numpy()[0])
    if count == 0:
        return {}
    shape0 = c.rigid_contact_shape0.numpy()[:count]
    shape1 = c.rigid_contact_shape1.numpy()[:count]
    point0 = c.rigid_contact_point0.numpy()[:count]
    point1 = c.rigid_contact_point1.numpy()[:count]
    shape_body = sim.model.shape_body.numpy()
    body_q = sim.state_0.body_q.numpy()
    per_world = sim.layout.shapes_per_world
    points: dict[int, list] = {}
    for s0, s1, p0, p1 in zip(shape0, shape1, point0, point1, strict=True):
        shape, local = (s0, p0) if shape_body[s0] >= 0 else (s1, p1)
        body = shape_body[shape]
        if body < 0:
            continue
        pose = body_q[body]
        world_point = pose[:3] + _rotate_xyzw_batch(pose[3:], local)
        points.setdefault(int(shape // per_world), []).append(world_point)
    return {w: np.asarray(p) for w, p in points.items()}


def _record(recorder, sim: SkateSimulator, step: int) -> None:
    b = sim.buffers
    vel = b.root_lin_vel_w.numpy()
    wheel = b.wheel_vel.numpy()
    scalars = {}
    for world in recorder.worlds:
        values = {"base_speed_m_s": float(np.linalg.norm(vel[world, :2]))}
        for k in range(8):
            side = "left" if k < 4 else "right"
            values[f"wheel_speed_rad_s/{side}_{k % 4}"] = float(wheel[world, k])
        scalars[world] = values
    recorder.log_frame(
        step * sim.cfg.control_dt,
        sim.state_0.body_q.numpy(),
        contact_points=ground_contact_points(sim),
        scalars=scalars,
    )


def measure_contacts(wheel_model: str, *, worlds: int = 2, seconds: float = 2.0, device: str | None = None) -> dict:
    """Ground contacts per world (max, mean) and CPU/GPU env-steps/s for one wheel model during a glide."""
    report = run_glide(worlds=worlds, seconds=seconds, wheel_model=wheel_model, device=device)
    return {
        "wheel_model": wheel_model,
        "contacts_max": int(report.contact_count.max()),
        "contacts_mean": float(report.contact_count[5:].mean()),
        "env_steps_per_s": report.steps_per_second,
        "nconmax": report.extras["nconmax"],
        "overflow": bool(np.any(report.overflow)),
    }

"""Simulator configuration: rates, solver options, contact-buffer sizes (``SimConfig``) and the ground-contact
classes; the choices are explained in ``sim/simulator.py``'s docstring."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

from newton_skate.robot import t1
from newton_skate.robot.skate import GROUND_FRICTION, SkateParams, WheelModel, WheelModelKind
from newton_skate.sim.model import DEFAULT_USD_PATH

NUM_BODY_JOINTS = len(t1.JOINT_NAMES)
NUM_WHEELS = 8
WHEEL_CONTACT_FORCE_THRESHOLD = 0.5
"""A wheel is "in contact" when its ground normal force exceeds this [N] (≈ 1.5 % of the robot's weight)."""

MEASURED_MAX_CONTACTS = {
    "sphere": 8,
    "slices:1": 16,
    "slices:3": 48,
    "slices:9": 80,
    "slices:15": 120,
    "barrel": 32,
    "mesh": 16,
}
"""Most ground contacts seen in one world during the settle-and-glide of ``python -m newton_skate.sim contacts``
(CPU, 1 world, nconmax 400). MuJoCo puts two points on each touching slice (its rim circles); right after a
reset up to five slices per wheel touch while the contact settles, then three (6 points per wheel)."""
FALLEN_ROBOT_CONTACTS = 24
"""Head, trunk, arms, shins and foot boxes lying on the floor."""
GROUND_CONTACTS = ("all", "wheels")
"""``SimConfig.ground_contacts`` choices."""
GROUND_PROBE_HEIGHT = 0.0
"""[m] A non-wheel shape whose lowest point is below this height touches the ground (``ground_contacts="wheels"``);
0 is the plane itself, as a solver contact with zero margin."""


class GroundContactClass(enum.IntEnum):
    """What a non-wheel body's ground touch means (``SkateSimulator.set_ground_contact_bodies``)."""

    IGNORED = 0
    """Not counted (the wheels, whose contact is ``wheel_contact``; bodies without collision shapes)."""
    UNDESIRED = 1
    """Counted in ``buffers.undesired_contact`` (the undesired_contacts penalty)."""
    FALL = 2
    """Counted in ``buffers.fall_contact`` (ends the episode)."""


def contact_capacity(model: WheelModel, *, wheels_only: bool = False) -> int:
    """``nconmax`` per world: measured maximum × 1.5, plus a fallen robot's link contacts unless only the wheels
    collide with the ground."""
    key = str(model)
    if key in MEASURED_MAX_CONTACTS:
        measured = MEASURED_MAX_CONTACTS[key]
    elif model.kind is WheelModelKind.SLICES:  # unmeasured N: up to five touching slices, two points each
        measured = NUM_WHEELS * 2 * min(model.slices, 5)
    else:
        raise ValueError(f"no contact measurement for wheel model {model}")
    return int(1.5 * measured) + (0 if wheels_only else FALLEN_ROBOT_CONTACTS)


@dataclass(kw_only=True)
class SimConfig:
    """Simulation settings; defaults are the training settings."""

    num_worlds: int = 1
    wheel_model: str = "slices:9"
    """``slices:N``, ``sphere``, ``barrel`` or ``mesh``."""
    device: str | None = None
    """Warp device; ``None`` picks CUDA when available."""
    usd_path: Path = DEFAULT_USD_PATH
    physics_dt: float = 0.005
    """[s] 200 Hz."""
    decimation: int = 4
    """Physics steps per control step (50 Hz control)."""
    solver_iterations: int = 5
    """MuJoCo solver iterations (upper bound: the solver stops earlier once ``tolerance`` is met). 5, not mjlab's
    10: the physics tests' numbers are identical (benchmarks/README.md) and the env step is 1.23× faster on an H200
    (a standing or gliding robot converges in < 3 iterations; the cap binds only in falls)."""
    ls_iterations: int = 10
    """Line-search iterations per solver iteration (upper bound; 10, not 20, with ``solver_iterations``)."""
    cone: str = "pyramidal"
    """Friction cone, ``pyramidal`` or ``elliptic``."""
    solver: str = "newton"
    """MuJoCo constraint solver, ``newton`` or ``cg``."""
    tolerance: float | None = None
    """Solver convergence tolerance; ``None`` keeps MuJoCo's default (1e-8)."""
    ls_tolerance: float | None = None
    """Line-search tolerance; ``None`` keeps MuJoCo's default (0.01)."""
    warm_start: bool = True
    """Start each solve from the previous step's accelerations (MuJoCo's ``warmstart`` flag)."""
    ground_contacts: str = "all"
    """Which shapes the solver collides with the ground: ``all`` collision shapes, or only the ``wheels``; then
    the other shapes' ground touch (``buffers.nonwheel_contact``) is a height test of their geometry
    (``probe_ground_touch_kernel``) and they pass through the floor, which is fine for bodies whose touch ends
    the episode or is penalized, and saves the solver their contacts."""
    nconmax: int | None = None
    """Contacts per world; ``None`` uses ``contact_capacity(wheel_model)``."""
    njmax: int | None = None
    """Constraint rows per world; ``None`` sizes from nconmax."""
    ground_friction: float = GROUND_FRICTION
    use_cuda_graph: bool = True
    skate: SkateParams = field(default_factory=SkateParams)

    @property
    def control_dt(self) -> float:
        """[s] policy period."""
        return self.physics_dt * self.decimation


class ContactOverflowError(RuntimeError):
    """The solver dropped contacts or constraint rows; raise the buffer sizes."""


def check_solver_options(cfg: SimConfig) -> None:
    """Raise ``ValueError`` naming the first bad solver option of ``cfg``."""
    if cfg.cone not in ("pyramidal", "elliptic"):
        raise ValueError(f"SimConfig.cone must be 'pyramidal' or 'elliptic', got {cfg.cone!r}")
    if cfg.ground_contacts not in GROUND_CONTACTS:
        raise ValueError(f"SimConfig.ground_contacts must be one of {GROUND_CONTACTS}, got {cfg.ground_contacts!r}")
    if cfg.solver not in ("newton", "cg"):
        raise ValueError(f"SimConfig.solver must be 'newton' or 'cg', got {cfg.solver!r}")
    if cfg.solver_iterations < 1 or cfg.ls_iterations < 1:
        raise ValueError(f"SimConfig.solver_iterations and ls_iterations must be >= 1, got "
                         f"{cfg.solver_iterations} and {cfg.ls_iterations}")
    for name in ("tolerance", "ls_tolerance"):
        value = getattr(cfg, name)
        if value is not None and not value > 0.0:
            raise ValueError(f"SimConfig.{name} must be > 0 or None, got {value}")
    for name in ("nconmax", "njmax"):
        value = getattr(cfg, name)
        if value is not None and value < 1:
            raise ValueError(f"SimConfig.{name} must be >= 1 or None, got {value}")

"""Simulator configuration: rates, solver options, contact-buffer sizes (``SimConfig``) and the ground-contact
classes; the choices are explained in ``sim/simulator.py``'s docstring."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, fields
from pathlib import Path

import newton
import numpy as np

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
    """Mean share of the pooled contact buffer per world: measured maximum × 1.5, plus a fallen robot's link
    contacts; with ``wheels_only`` as well (``python -m benchmarks.contact_rows``, 2026-12-18: a lying robot whose
    links pass through the floor sinks onto its skates, and its wheels then make up to 124 contacts at slices:9,
    more than 1.5 × 80); a sphere wheel model without colliding links keeps no margin."""
    key = str(model)
    if key in MEASURED_MAX_CONTACTS:
        measured = MEASURED_MAX_CONTACTS[key]
    elif model.kind is WheelModelKind.SLICES:  # unmeasured N: up to five touching slices, two points each
        measured = NUM_WHEELS * 2 * min(model.slices, 5)
    else:
        raise ValueError(f"no contact measurement for wheel model {model}")
    sinks_onto_slices = wheels_only and model.kind is WheelModelKind.SLICES
    return int(1.5 * measured) + (FALLEN_ROBOT_CONTACTS if sinks_onto_slices or not wheels_only else 0)


GROUND_PAIR_MAX_CONTACTS = {
    newton.GeoType.SPHERE: 1,
    newton.GeoType.ELLIPSOID: 1,
    newton.GeoType.CAPSULE: 2,
    newton.GeoType.CYLINDER: 4,
    newton.GeoType.BOX: 4,
}
"""Most contact points MuJoCo Warp's narrowphase writes for one shape–plane pair (``collision_primitive_core``:
the sphere's centre; the capsule's two ends; the cylinder's two rim points and the two triangle points of its
lower disc; the box's four lowest corners). Other shape types: 4 (``DEFAULT_GROUND_PAIR_MAX_CONTACTS``)."""
DEFAULT_GROUND_PAIR_MAX_CONTACTS = 4
SLICE_MAX_CONTACTS = 2
"""Contact points of one wheel slice: its two rim points. A slice's triangle points lie half a radius above its
lowest rim point unless the slice lies flat, and then only the wheel's bottom slice touches: hence
``LYING_WHEEL_EXTRA_CONTACTS`` per wheel instead of 2 more per slice."""
LYING_WHEEL_EXTRA_CONTACTS = 2
ROWS_PER_CONTACT = {"pyramidal": 4, "elliptic": 3}
"""Constraint rows of one condim-3 contact: 2 (condim - 1) pyramid edges, or normal + 2 friction rows."""
LIMIT_ROWS = 2 * NUM_BODY_JOINTS
"""Joint-limit rows reserved per world (both sides of the 23 limited joints; one is active at a time)."""


def contact_bound(shape_type: np.ndarray, shape_wheel: np.ndarray, colliding: np.ndarray) -> int:
    """Most ground contacts one world can produce: ``SLICE_MAX_CONTACTS`` per cylinder wheel slice plus
    ``LYING_WHEEL_EXTRA_CONTACTS`` per sliced wheel, and ``GROUND_PAIR_MAX_CONTACTS`` per other colliding shape
    (the robot has no self-collision, so every contact is a shape–ground pair).

    Args:
        shape_type: ``[shapes_per_world]`` ``newton.GeoType`` of each robot shape.
        shape_wheel: ``[shapes_per_world]`` wheel slot of each shape, -1 for the others.
        colliding: ``[shapes_per_world]`` whether the shape collides with the ground in the model.
    """
    total = 0
    sliced_wheels = set()
    for kind, wheel, collides in zip(shape_type, shape_wheel, colliding, strict=True):
        if not collides:
            continue
        if wheel >= 0 and int(kind) == int(newton.GeoType.CYLINDER):
            total += SLICE_MAX_CONTACTS
            sliced_wheels.add(int(wheel))
        else:
            total += GROUND_PAIR_MAX_CONTACTS.get(newton.GeoType(int(kind)), DEFAULT_GROUND_PAIR_MAX_CONTACTS)
    return total + LYING_WHEEL_EXTRA_CONTACTS * len(sliced_wheels)


def pooled_contact_capacity(mean_capacity: int, bound: int, num_worlds: int) -> int:
    """``nconmax`` per world such that the pooled buffer (MuJoCo Warp keeps one contact buffer of
    ``nconmax × num_worlds`` for all worlds) holds any one world at ``bound`` while the others average
    ``mean_capacity``."""
    return mean_capacity + max(0, -(-(bound - mean_capacity) // num_worlds))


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
    solver_iterations: int = 3
    """MuJoCo solver iterations (upper bound: the solver stops earlier once ``tolerance`` is met). 3, not mjlab's
    10: the physics tests' numbers are unchanged (benchmarks/README.md) and the env step is faster on an H200 (10 → 5:
    1.23×, 2026-12-15; 5 → 3: 1.15× at 16384 worlds, 2026-12-24). A standing or gliding robot converges in < 3
    iterations; the cap binds only in falls and chaotic contact."""
    ls_iterations: int = 5
    """Line-search iterations per solver iteration (upper bound; 5, not 20, with ``solver_iterations``)."""
    cone: str = "pyramidal"
    """Friction cone, ``pyramidal`` or ``elliptic``."""
    solver: str = "newton"
    """MuJoCo constraint solver, ``newton`` or ``cg``."""
    tolerance: float | None = None
    """Solver convergence tolerance; ``None`` keeps MuJoCo's default (1e-8)."""
    ls_tolerance: float | None = None
    """Line-search tolerance; ``None`` keeps MuJoCo's default (0.01)."""
    jacobian: str = "auto"
    """Constraint Jacobian storage, ``auto``, ``dense`` or ``sparse`` (MuJoCo's ``jacobian`` option: the same
    equations either way). ``auto`` is MuJoCo Warp's choice: sparse above 32 DoFs, so sparse for the skater (37)."""
    warm_start: bool = True
    """Start each solve from the previous step's accelerations (MuJoCo's ``warmstart`` flag)."""
    contact_solimp_dmin: float | None = None
    """MuJoCo ``solimp`` dmin of every collision shape (``None``: MuJoCo's 0.9). A contact's impedance at the
    penetrations a wheel sees (27–120 µm, under the 1 mm ``width``) is close to dmin, so dmin sets how deep a loaded
    wheel sinks and so how many of its slices touch: 0.95 with ``contact_solimp_dmax=0.99`` cuts a skating policy's
    rows by 13 % (Pump) / 20 % (Push) with the physics tests passing (CPU, 2026-12-24,
    ``benchmarks/results/cpu_20261224_contact_solimp/``); 0.99 / 0.999 lifts a wheel off the floor in the sideways
    test. The MuJoCo twin (``eval/mjcf.py``) keeps MuJoCo's defaults."""
    contact_solimp_dmax: float | None = None
    """MuJoCo ``solimp`` dmax of every collision shape (``None``: MuJoCo's 0.95); must be >= dmin."""
    ground_contacts: str = "all"
    """Which shapes the solver collides with the ground: ``all`` collision shapes, or only the ``wheels``; then
    the other shapes' ground touch (``buffers.nonwheel_contact``) is a height test of their geometry
    (``probe_ground_touch_kernel``) and they pass through the floor, which is fine for bodies whose touch ends
    the episode or is penalized, and saves the solver their contacts."""
    nconmax: int | None = None
    """Contacts per world of MuJoCo Warp's pooled contact buffer (``nconmax × num_worlds`` shared by all worlds);
    ``None``: ``pooled_contact_capacity(contact_capacity(wheel_model), contact_bound, num_worlds)``, so one world
    can reach the geometric bound while the others average the measured capacity (issue 28)."""
    njmax: int | None = None
    """Constraint rows per world (a hard per-world limit); ``None``: ``ROWS_PER_CONTACT[cone] × contact_bound +
    LIMIT_ROWS``, the most one world can need."""
    ground_friction: float = GROUND_FRICTION
    use_cuda_graph: bool = True
    skate: SkateParams = field(default_factory=SkateParams)

    @property
    def control_dt(self) -> float:
        """[s] policy period."""
        return self.physics_dt * self.decimation


_TEXT_TYPES = {"int": int, "float": float, "str": str}


def parse_sim_options(text: str) -> dict:
    """``"name=value ..."`` → ``SimConfig`` keyword arguments, each value read as its field's type (int, float, bool,
    str, ``none`` where the field allows None); ``""`` or ``defaults`` → {}. Raises ``ValueError`` naming an unknown
    field, a field that text cannot set, or a value that does not read as its type."""
    if text.strip() in ("", "defaults"):
        return {}
    annotations = {f.name: str(f.type) for f in fields(SimConfig)}
    options = {}
    for item in text.split():
        name, sep, value = item.partition("=")
        if not sep or name not in annotations:
            raise ValueError(f"simulator option {item!r}: expected name=value with a SimConfig field "
                             f"({', '.join(sorted(annotations))})")
        kinds = [k.strip() for k in annotations[name].split("|")]
        if "None" in kinds and value.lower() == "none":
            options[name] = None
            continue
        kind = next(k for k in kinds if k != "None")
        if kind == "bool":
            if value.lower() not in ("true", "false"):
                raise ValueError(f"simulator option {item!r}: {name} takes true or false")
            options[name] = value.lower() == "true"
        elif kind in _TEXT_TYPES:
            try:
                options[name] = _TEXT_TYPES[kind](value)
            except ValueError:
                raise ValueError(f"simulator option {item!r}: {value!r} is not a {kind}") from None
        else:
            raise ValueError(f"simulator option {item!r}: SimConfig.{name} ({annotations[name]}) cannot be set "
                             "from text")
    return options


def check_control_period(cfg: SimConfig) -> None:
    """Raise ``ValueError`` if ``cfg``'s control period (``physics_dt × decimation``) is not the default's 0.02 s, at
    which every policy here is trained: a trained policy would act at another rate than it learned."""
    trained = SimConfig()
    if abs(cfg.control_dt - trained.control_dt) > 1e-12:
        raise ValueError(f"physics_dt × decimation = {cfg.control_dt:g} s, not the {trained.control_dt:g} s control "
                         "period the policies are trained at (change both to keep it)")


def checked_sim_options(items: tuple[str, ...], *, owned: dict[str, str], keep_control_period: bool) -> dict:
    """``NAME=VALUE`` items (a command line's ``--sim``) → checked ``SimConfig`` keyword arguments. ``owned`` maps
    the fields the caller sets from its own flags to those flags. Raises ``ValueError`` naming an unknown field or
    bad value (``parse_sim_options``), an owned field, a bad solver option, or, with ``keep_control_period`` (a
    trained policy acts), a control period other than the policies' 0.02 s."""
    options = parse_sim_options(" ".join(items))
    taken = sorted(set(options) & set(owned))
    if taken:
        raise ValueError(f"{', '.join(taken)} is set by {', '.join(owned[name] for name in taken)} instead")
    cfg = SimConfig(**options)
    check_solver_options(cfg)
    if keep_control_period:
        check_control_period(cfg)
    return options


class ContactOverflowError(RuntimeError):
    """The solver dropped contacts or constraint rows; raise the buffer sizes."""


MUJOCO_DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
"""MuJoCo's default ``solimp`` (dmin, dmax, width [m], midpoint, power), which Newton's shapes carry."""


def contact_solimp(cfg: SimConfig) -> tuple[float, float, float, float, float]:
    """The ``solimp`` every collision shape gets under ``cfg``: MuJoCo's default with ``cfg``'s dmin / dmax."""
    dmin, dmax, *rest = MUJOCO_DEFAULT_SOLIMP
    dmin = dmin if cfg.contact_solimp_dmin is None else float(cfg.contact_solimp_dmin)
    dmax = dmax if cfg.contact_solimp_dmax is None else float(cfg.contact_solimp_dmax)
    return (dmin, dmax, *rest)


def check_solver_options(cfg: SimConfig) -> None:
    """Raise ``ValueError`` naming the first bad solver option of ``cfg``."""
    if cfg.cone not in ("pyramidal", "elliptic"):
        raise ValueError(f"SimConfig.cone must be 'pyramidal' or 'elliptic', got {cfg.cone!r}")
    if cfg.ground_contacts not in GROUND_CONTACTS:
        raise ValueError(f"SimConfig.ground_contacts must be one of {GROUND_CONTACTS}, got {cfg.ground_contacts!r}")
    if cfg.jacobian not in ("auto", "dense", "sparse"):
        raise ValueError(f"SimConfig.jacobian must be 'auto', 'dense' or 'sparse', got {cfg.jacobian!r}")
    if cfg.solver not in ("newton", "cg"):
        raise ValueError(f"SimConfig.solver must be 'newton' or 'cg', got {cfg.solver!r}")
    if cfg.solver_iterations < 1 or cfg.ls_iterations < 1:
        raise ValueError(f"SimConfig.solver_iterations and ls_iterations must be >= 1, got "
                         f"{cfg.solver_iterations} and {cfg.ls_iterations}")
    for name in ("tolerance", "ls_tolerance"):
        value = getattr(cfg, name)
        if value is not None and not value > 0.0:
            raise ValueError(f"SimConfig.{name} must be > 0 or None, got {value}")
    dmin, dmax = contact_solimp(cfg)[:2]
    if not (0.0 < dmin <= dmax < 1.0):
        raise ValueError(f"SimConfig.contact_solimp_dmin and contact_solimp_dmax must satisfy 0 < dmin <= dmax < 1, "
                         f"got {dmin} and {dmax}")
    for name in ("nconmax", "njmax"):
        value = getattr(cfg, name)
        if value is not None and value < 1:
            raise ValueError(f"SimConfig.{name} must be >= 1 or None, got {value}")

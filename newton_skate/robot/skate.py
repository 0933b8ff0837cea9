"""Inline roller skate: frame, four passive wheels, and the selectable wheel collision models.

The paper (Sec. III-A) models each 64 mm wheel's rounded tread as a stack of thin cylinders along the axle.
The true tread is a *sphere band*: the part of a sphere of radius R between the planes |y| <= w/2, so the
tread radius at axle offset y is sqrt(R^2 - y^2).

Choices where the paper and the facts file are silent (all marked as assumptions there too):
- Wheel pitch 0.066 m (64 mm wheel + 2 mm gap), axles centred under the sole at x = 0.010 m, axle height
  0.040 m below the sole (foot-link z = -0.071 m): ground to sole 0.072 m.
- Masses: wheel 0.06 kg, frame + hardware 0.25 kg per skate. Wheel inertia of a solid cylinder.
- Wheel joints: passive revolute about the foot's +y axis, damping 1e-4 N·m·s/rad (bearing drag: at 1 m/s
  eight wheels lose about 0.8 N of thrust, 0.02 m/s² on the 32.6 kg robot) and armature 1e-5 kg·m²,
  which keeps the wheel's 3e-5 kg·m² spin inertia well conditioned in MuJoCo without changing rolling.
- Slice radii: slice i covers y in [y_i^-, y_i^+] and takes the tread radius at its point nearest the wheel
  centre (the largest radius inside the slice). The slice stack therefore circumscribes the true tread,
  touches flat ground at exactly R when upright for every N, and the central slice has radius R.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field


class WheelModelKind(enum.Enum):
    """How a wheel's collision geometry is represented."""

    SLICES = "slices"
    """N thin cylinders along the axle following the sphere-band profile (the paper's model)."""
    SPHERE = "sphere"
    """One sphere of radius R (overestimates the tread volume by ~48 %)."""
    BARREL = "barrel"
    """One Newton cylinder with a barrel (crowned) profile equal to the sphere band."""
    MESH = "mesh"
    """The visual wheel mesh as collision (the paper's unstable "STL" option)."""


SUPPORTED_SLICE_COUNTS_HINT = (1, 3, 9, 15)


GROUND_FRICTION = 0.1
"""Friction coefficient of the flat ground, in Newton (``sim/model.py``) and in the MuJoCo twin (``eval/mjcf.py``).
Low on purpose: both combine a pair's friction by the maximum, so the wheel's own material (``SkateParams.friction``)
sets the wheel–ground friction."""


@dataclass(frozen=True)
class WheelModel:
    """A wheel collision model, written ``slices:N``, ``sphere``, ``barrel`` or ``mesh``."""

    kind: WheelModelKind
    slices: int = 0
    """Number of cylinder slices; only for ``SLICES``."""

    @staticmethod
    def parse(text: str) -> WheelModel:
        """Parse ``slices:N`` / ``sphere`` / ``barrel`` / ``mesh`` (also the USD variant form ``slices_N``)."""
        spec = text.strip().lower().replace("_", ":")
        if spec.startswith("slices"):
            _, _, count = spec.partition(":")
            if not count.isdigit() or int(count) < 1:
                raise ValueError(f"wheel model {text!r}: expected 'slices:N' with N a positive integer, e.g. slices:9")
            return WheelModel(WheelModelKind.SLICES, int(count))
        for kind in (WheelModelKind.SPHERE, WheelModelKind.BARREL, WheelModelKind.MESH):
            if spec == kind.value:
                return WheelModel(kind)
        raise ValueError(f"unknown wheel model {text!r}; choose slices:N (e.g. slices:9), sphere, barrel or mesh")

    def __str__(self) -> str:
        return f"slices:{self.slices}" if self.kind is WheelModelKind.SLICES else self.kind.value

    @property
    def variant_name(self) -> str:
        """The USD variant name (variant names cannot contain ':')."""
        return str(self).replace(":", "_")


DEFAULT_WHEEL_MODEL = WheelModel(WheelModelKind.SLICES, 9)
STANDARD_WHEEL_MODELS: tuple[WheelModel, ...] = (
    *(WheelModel(WheelModelKind.SLICES, n) for n in SUPPORTED_SLICE_COUNTS_HINT),
    WheelModel(WheelModelKind.SPHERE),
    WheelModel(WheelModelKind.BARREL),
    WheelModel(WheelModelKind.MESH),
)
"""The models authored as USD variants."""


@dataclass(frozen=True)
class WheelSlice:
    """One collision cylinder of a sliced wheel, in the wheel frame (axle = +y)."""

    center_y: float
    """Offset along the axle [m]."""
    half_width: float
    """Half the slice thickness along the axle [m]."""
    radius: float
    """[m]"""


@dataclass(frozen=True)
class SkateParams:
    """Geometry, masses and joint properties of one inline skate (both feet use the same values)."""

    wheel_radius: float = 0.032
    """[m] the paper's 64 mm wheel."""
    wheel_width: float = 0.02313
    """[m] the paper's value."""
    wheel_count: int = 4
    wheel_pitch: float = 0.066
    """Axle-to-axle distance [m] (assumption: 64 mm wheel + 2 mm gap)."""
    axle_center_x: float = 0.010
    """Foot-link x of the middle of the axle row [m] (sole pad centre; assumption)."""
    axle_z: float = -0.071
    """Foot-link z of the axles [m]: sole at -0.031 minus a 0.040 m frame (assumption)."""
    sole_z: float = -0.031
    """Foot-link z of the T1 sole, where the frame's mounting plate sits [m]."""
    wheel_mass: float = 0.06
    """[kg] (assumption)."""
    frame_mass: float = 0.25
    """Frame, plate and hardware per skate [kg] (assumption)."""
    wheel_damping: float = 1e-4
    """Passive bearing drag [N·m·s/rad]."""
    wheel_armature: float = 1e-5
    """[kg·m²]"""
    friction: float = 0.8
    """Wheel-ground Coulomb friction (urethane on a smooth floor)."""
    visual_segments: int = 48
    """Mesh resolution of the visual wheel around the axle."""
    side_names: tuple[str, str] = field(default=("Left", "Right"))

    @property
    def axle_x(self) -> tuple[float, ...]:
        """Foot-link x of each axle, rear to front [m]."""
        mid = 0.5 * (self.wheel_count - 1)
        return tuple(self.axle_center_x + (i - mid) * self.wheel_pitch for i in range(self.wheel_count))

    @property
    def frame_center(self) -> tuple[float, float, float]:
        """Foot-link position of the frame body's origin: on the sole, centred over the axles [m]."""
        return (self.axle_center_x, 0.0, self.sole_z)

    @property
    def frame_half_extents(self) -> tuple[float, float, float]:
        """Half sizes of the frame box (sole down to just above the wheel tops) [m]."""
        length = (self.wheel_count - 1) * self.wheel_pitch + self.wheel_radius
        height = max(self.sole_z - (self.axle_z + self.wheel_radius) - 0.002, 0.002)
        return (0.5 * length, 0.5 * max(self.wheel_width + 0.01, 0.03), 0.5 * height)

    @property
    def edge_radius(self) -> float:
        """Tread radius at the wheel's side face [m]."""
        return tread_radius(self.wheel_radius, 0.5 * self.wheel_width)

    def wheel_inertia(self) -> tuple[float, float, float]:
        """Principal inertia (x, y=axle, z) of a solid cylinder wheel about its centre [kg·m²]."""
        m, r, w = self.wheel_mass, self.wheel_radius, self.wheel_width
        radial = m * (3.0 * r * r + w * w) / 12.0
        return (radial, 0.5 * m * r * r, radial)

    def frame_inertia(self) -> tuple[float, float, float]:
        """Principal inertia of the frame box about its centre [kg·m²]."""
        hx, hy, hz = self.frame_half_extents
        m = self.frame_mass
        return (m * (hy * hy + hz * hz) / 3.0, m * (hx * hx + hz * hz) / 3.0, m * (hx * hx + hy * hy) / 3.0)

    @property
    def skate_mass(self) -> float:
        """Frame plus wheels of one skate [kg]."""
        return self.frame_mass + self.wheel_count * self.wheel_mass

    def wheel_slices(self, count: int) -> tuple[WheelSlice, ...]:
        """Split the tread into ``count`` cylinders whose radii follow the sphere band (module docstring)."""
        if count < 1:
            raise ValueError(f"slice count must be >= 1, got {count}")
        half = 0.5 * self.wheel_width
        width = self.wheel_width / count
        slices = []
        for i in range(count):
            lo, hi = -half + i * width, -half + (i + 1) * width
            nearest = 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))
            slices.append(WheelSlice(0.5 * (lo + hi), 0.5 * width, tread_radius(self.wheel_radius, nearest)))
        return tuple(slices)


def tread_radius(sphere_radius: float, axle_offset: float) -> float:
    """Radius of the sphere-band tread at ``axle_offset`` from the wheel's mid-plane [m]."""
    return math.sqrt(max(sphere_radius * sphere_radius - axle_offset * axle_offset, 0.0))


def wheel_names(side: str, count: int = 4) -> tuple[str, ...]:
    """Body names of one skate's wheels, rear to front: ``Left_Wheel_0`` ... (``side`` is Left/Right)."""
    return tuple(f"{side}_Wheel_{i}" for i in range(count))


def wheel_joint_names(side: str, count: int = 4) -> tuple[str, ...]:
    """Joint names of one skate's wheels, rear to front."""
    return tuple(f"{side}_Wheel_{i}_Spin" for i in range(count))


def skate_frame_name(side: str) -> str:
    """Body name of one skate's frame."""
    return f"{side}_Skate_Frame"


def wheel_mesh(params: SkateParams):
    """Return the rounded visual wheel as a ``trimesh.Trimesh`` in the wheel frame (axle = +y) [m].

    A surface of revolution of the sphere-band profile with flat side faces, so the visual matches the
    geometry the ``barrel`` model collides with.
    """
    import numpy as np
    import trimesh

    half = 0.5 * params.wheel_width
    ys = np.linspace(-half, half, 9)
    profile = [(0.0, -half)] + [(tread_radius(params.wheel_radius, y), y) for y in ys] + [(0.0, half)]
    # trimesh revolves a (radius, height) polyline about its z axis; rotate z -> y afterwards.
    mesh = trimesh.creation.revolve(np.asarray(profile), sections=params.visual_segments)
    rotate_z_to_y = trimesh.transformations.rotation_matrix(-math.pi / 2, (1.0, 0.0, 0.0))
    mesh.apply_transform(rotate_z_to_y)
    mesh.merge_vertices()
    mesh.fix_normals()
    return mesh

"""Wheel-contact fidelity: how well each collision model reproduces the sphere-band tread (paper Sec. III-A).

The true tread is a sphere band: the part of a sphere of radius R between the planes |y| <= w/2 (axle = y).
The paper replaces it by a stack of cylinders and argues against a full sphere (which adds eta_extra of the
sphere's volume) and against the visual mesh. Here every model is compared against the band on a flat ground
plane as the wheel leans (rolls) by phi about its rolling direction x.

Conventions (wheel frame: x rolling direction, y axle, z up at phi = 0):
- Leaning by phi rotates the wheel about x so that its top moves towards world +y and the +y end of the axle
  dips: a body point (y, z) lands at world (cos(phi) y + sin(phi) z, -sin(phi) y + cos(phi) z).
- Support height: height of the wheel centre above the ground when the lowest point touches [m].
- Lateral offset: world-horizontal offset of the contact point from the wheel centre, perpendicular to the
  rolling direction, positive towards the lean side [m]. It is the moment arm of the normal force about the
  wheel centre. For the band it is 0 on the sphere part (the contact point sits below the centre, at
  R sin(phi) along the axle) and R sin(phi_edge - phi) < 0 once the edge circle carries the wheel.
- Where several points touch at once (a flat slice at phi = 0) the contact is their centroid, the centre of
  pressure of a uniform line contact.

Every primitive is treated exactly: a sphere's lowest point is below its centre; a tilted cylinder's lowest
point is on one of its rim circles, at the bottom of that circle, so a slice stack reduces to a finite set of
rim points (y, -r); the band and Newton's barrel cylinder are a circular arc plus two end rims; the mesh is
its vertex set (its convex hull has the same lowest point). The mesh is polygonal around the axle too, so it
is also evaluated at spin angles within one segment (choice: the table reports the worst spin angle).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from newton_skate.robot.skate import SkateParams, WheelModel, WheelModelKind, wheel_mesh

ANALYSIS_WHEEL_MODELS: tuple[str, ...] = ("sphere", "slices:1", "slices:3", "slices:9", "slices:15", "barrel", "mesh")
"""Models compared by default (the figure and docs/wheel_models.md)."""

_TIE_TOLERANCE = 1e-12
"""Points lower than the lowest by less than this [m] touch together (flat slice rims at phi = 0)."""


def sphere_volume(params: SkateParams) -> float:
    """Volume of the full sphere of radius R [m³]."""
    return 4.0 / 3.0 * math.pi * params.wheel_radius**3


def band_volume(params: SkateParams, y_lo: float | None = None, y_hi: float | None = None) -> float:
    """Volume of the sphere band between axle offsets ``y_lo`` and ``y_hi`` (default: the whole tread) [m³].

    pi * integral (R^2 - y^2) dy over [y_lo, y_hi], clipped to the tread |y| <= w/2.
    """
    half = 0.5 * params.wheel_width
    lo = -half if y_lo is None else max(y_lo, -half)
    hi = half if y_hi is None else min(y_hi, half)
    if hi <= lo:
        return 0.0
    r2 = params.wheel_radius**2
    return math.pi * (r2 * (hi - lo) - (hi**3 - lo**3) / 3.0)


def paper_numbers(params: SkateParams) -> dict[str, float]:
    """Return the paper's two sphere-vs-band numbers and the volumes behind them.

    Keys: ``eta_extra`` = (V_sphere - V_band) / V_sphere [1], ``phi_edge`` = asin((w/2) / R) [rad],
    ``phi_edge_deg`` [deg], ``sphere_volume`` and ``band_volume`` [m³].
    """
    if not 0.0 < params.wheel_width < 2.0 * params.wheel_radius:
        raise ValueError(
            f"wheel width {params.wheel_width} m must lie in (0, 2R) = (0, {2.0 * params.wheel_radius}) m "
            "for the tread to be a sphere band"
        )
    v_sphere, v_band = sphere_volume(params), band_volume(params)
    phi_edge = math.asin(0.5 * params.wheel_width / params.wheel_radius)
    return {
        "eta_extra": (v_sphere - v_band) / v_sphere,
        "phi_edge": phi_edge,
        "phi_edge_deg": math.degrees(phi_edge),
        "sphere_volume": v_sphere,
        "band_volume": v_band,
    }


def band_support(params: SkateParams, roll_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Support height and lateral offset of the true sphere band, shapes ``[n]`` [m], roll in [rad].

    phi <= phi_edge: the sphere part touches below the centre, height R, offset 0.
    phi > phi_edge: the edge circle (y = w/2, radius r_e) touches, height R cos(phi - phi_edge),
    offset R sin(phi_edge - phi).
    """
    phi = np.asarray(roll_angles, dtype=float)
    radius = params.wheel_radius
    phi_edge = paper_numbers(params)["phi_edge"]
    on_edge = phi > phi_edge
    height = np.where(on_edge, radius * np.cos(phi - phi_edge), radius)
    lateral = np.where(on_edge, radius * np.sin(phi_edge - phi), 0.0)
    return height, lateral


def barrel_support(
    end_radius: float, half_height: float, barrel_radius: float, roll_angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Support height and lateral offset of a Newton barrel cylinder (axis = axle), shapes ``[n]`` [m].

    Newton's side profile is a circular arc of radius ``barrel_radius`` through the end rims, centred on the
    mid-plane at radial distance c = end_radius - sqrt(barrel_radius^2 - half_height^2) from the axis
    (newton/_src/geometry/kernels.py, ``_sdf_barrel_cylinder_data_z``). ``barrel_radius = 0`` is a plain
    cylinder. The arc touches while its normal at the lowest point stays on the arc (barrel_radius sin(phi)
    <= half_height); past that the end rim touches.
    """
    phi = np.asarray(roll_angles, dtype=float)
    sin, cos = np.sin(phi), np.cos(phi)
    rim_height = sin * half_height + cos * end_radius
    rim_lateral = cos * half_height - sin * end_radius
    if barrel_radius == 0.0:
        return rim_height, rim_lateral
    if barrel_radius < half_height:
        raise ValueError(f"barrel radius {barrel_radius} m must be 0 or at least the half height {half_height} m")
    centre = end_radius - math.sqrt(barrel_radius**2 - half_height**2)
    on_arc = barrel_radius * sin <= half_height
    # Arc point in direction (sin, cos) of the (axle, radial) profile plane: (b sin, c + b cos).
    arc_height = barrel_radius + cos * centre
    arc_lateral = -sin * centre
    return np.where(on_arc, arc_height, rim_height), np.where(on_arc, arc_lateral, rim_lateral)


def slice_rim_points(params: SkateParams, count: int) -> np.ndarray:
    """Bottom points of both rim circles of every slice, wheel frame (x, y, z), shape ``[2 * count, 3]`` [m]."""
    points = []
    for piece in params.wheel_slices(count):
        for y in (piece.center_y - piece.half_width, piece.center_y + piece.half_width):
            points.append((0.0, y, -piece.radius))
    return np.asarray(points)


@functools.lru_cache(maxsize=8)
def _wheel_mesh_cached(params: SkateParams):
    """The visual wheel mesh, built once per parameter set (callers must not modify it)."""
    return wheel_mesh(params)


def mesh_vertices(params: SkateParams, spin_angle: float = 0.0) -> np.ndarray:
    """Vertices of the visual wheel mesh spun by ``spin_angle`` [rad] about the axle, shape ``[n, 3]`` [m]."""
    vertices = np.asarray(_wheel_mesh_cached(params).vertices, dtype=float)
    cos, sin = math.cos(spin_angle), math.sin(spin_angle)
    x, z = vertices[:, 0], vertices[:, 2]
    return np.stack([cos * x + sin * z, vertices[:, 1], -sin * x + cos * z], axis=1)


def _lowest_point_sets(points: np.ndarray, roll_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Height [n], lateral offset [n] and touching mask [n, points] of a point set on flat ground."""
    phi = np.asarray(roll_angles, dtype=float)[:, None]
    sin, cos = np.sin(phi), np.cos(phi)
    y, z = points[None, :, 1], points[None, :, 2]
    depth = sin * y - cos * z  # how far below the centre each point is once leaned [m]
    height = depth.max(axis=1)
    touching = depth >= height[:, None] - _TIE_TOLERANCE
    lateral_all = cos * y + sin * z
    lateral = (lateral_all * touching).sum(axis=1) / touching.sum(axis=1)
    return height, lateral, touching


def _model_points(model: WheelModel, params: SkateParams, spin_angle: float) -> np.ndarray | None:
    """The finite point set carrying a model's contact, or ``None`` for smooth models."""
    if model.kind is WheelModelKind.SLICES:
        return slice_rim_points(params, model.slices)
    if model.kind is WheelModelKind.MESH:
        return mesh_vertices(params, spin_angle)
    return None


def support_profile(
    model: WheelModel, params: SkateParams, roll_angles: np.ndarray, *, spin_angle: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Support height and lateral offset of ``model`` leaned by ``roll_angles`` [rad], shapes ``[n]`` [m].

    ``spin_angle`` [rad] turns the mesh about its axle (the other models are round).
    """
    phi = np.asarray(roll_angles, dtype=float)
    if model.kind is WheelModelKind.SPHERE:
        return np.full_like(phi, params.wheel_radius), np.zeros_like(phi)
    if model.kind is WheelModelKind.BARREL:
        # The barrel model: end radius = edge radius, barrel radius = R (its arc centre lands on the axle).
        return barrel_support(params.edge_radius, 0.5 * params.wheel_width, params.wheel_radius, phi)
    points = _model_points(model, params, spin_angle)
    if points is None:
        raise ValueError(f"wheel model {model} has no support profile; expected slices:N, sphere, barrel or mesh")
    height, lateral, _ = _lowest_point_sets(points, phi)
    return height, lateral


@dataclass(frozen=True)
class ContactHops:
    """Discontinuities of the lateral offset as the roll sweeps (contact hopping between rims or vertices)."""

    roll_angles: np.ndarray
    """Roll angle of each hop, shape ``[hops]`` [rad]."""
    jumps: np.ndarray
    """Size of each hop of the lateral offset, shape ``[hops]`` [m]."""

    @property
    def largest(self) -> float:
        """Largest hop [m] (0 for a smooth model)."""
        return float(self.jumps.max()) if self.jumps.size else 0.0


def contact_hops(
    model: WheelModel, params: SkateParams, roll_angles: np.ndarray, *, spin_angle: float = 0.0
) -> ContactHops:
    """Find where the contact point of ``model`` jumps over a sorted roll sweep ``roll_angles`` [rad].

    A point-set model (slices, mesh) touches with one point between hops; a hop happens when another point
    reaches the ground, and its size is their lateral distance at the new angle (the two points are level at
    the hop, so this is their full separation in the leaning plane). Smooth models (sphere, barrel) never hop.
    """
    phi = np.asarray(roll_angles, dtype=float)
    if np.any(np.diff(phi) <= 0.0):
        raise ValueError("roll_angles must be strictly increasing to follow the contact point")
    points = _model_points(model, params, spin_angle)
    if points is None:
        return ContactHops(np.zeros(0), np.zeros(0))
    _, lateral, touching = _lowest_point_sets(points, phi)
    changed = np.nonzero(np.any(touching[1:] != touching[:-1], axis=1))[0]
    sin, cos = np.sin(phi[changed + 1])[:, None], np.cos(phi[changed + 1])[:, None]
    lateral_all = cos * points[None, :, 1] + sin * points[None, :, 2]
    before = touching[changed]
    lateral_before = (lateral_all * before).sum(axis=1) / before.sum(axis=1)
    return ContactHops(phi[changed + 1], np.abs(lateral[changed + 1] - lateral_before))


def model_volume(model: WheelModel, params: SkateParams) -> tuple[float, float, float]:
    """Volume of ``model``, its volume outside the band, and the band volume it misses, each [m³].

    Slices: each slice is a cylinder whose radius is the band's largest radius over its y-interval, so it
    contains the band there; outside = pi r_i^2 (y_i^+ - y_i^-) - band volume over [y_i^-, y_i^+].
    Sphere: contains the band. Barrel: is the band. Mesh: its vertices lie on the band, so its convex hull
    lies inside the (convex) band and only misses volume.
    """
    v_band = band_volume(params)
    if model.kind is WheelModelKind.SLICES:
        total = outside = 0.0
        for piece in params.wheel_slices(model.slices):
            lo, hi = piece.center_y - piece.half_width, piece.center_y + piece.half_width
            cylinder = math.pi * piece.radius**2 * (hi - lo)
            total += cylinder
            outside += cylinder - band_volume(params, lo, hi)
        return total, outside, 0.0
    if model.kind is WheelModelKind.SPHERE:
        v_sphere = sphere_volume(params)
        return v_sphere, v_sphere - v_band, 0.0
    if model.kind is WheelModelKind.BARREL:
        return v_band, 0.0, 0.0
    if model.kind is WheelModelKind.MESH:
        vertices = mesh_vertices(params)
        radial = np.hypot(vertices[:, 0], vertices[:, 2])
        inside = (np.abs(vertices[:, 1]) <= 0.5 * params.wheel_width + 1e-9) & (
            radial <= np.sqrt(np.maximum(params.wheel_radius**2 - vertices[:, 1] ** 2, 0.0)) + 1e-9
        )
        if not inside.all():
            raise ValueError(f"{np.count_nonzero(~inside)} wheel mesh vertices lie outside the sphere band")
        hull = float(_wheel_mesh_cached(params).convex_hull.volume)
        return hull, 0.0, v_band - hull
    raise ValueError(f"wheel model {model} has no volume; expected slices:N, sphere, barrel or mesh")


def fidelity_table(
    params: SkateParams,
    models: tuple[WheelModel, ...] | list[WheelModel],
    *,
    max_roll_deg: float = 35.0,
    samples: int = 3501,
    mesh_spin_samples: int = 5,
) -> list[dict[str, float | str | int]]:
    """Compare each model with the band over roll in [0, ``max_roll_deg``]; one row per model.

    Row keys (lengths in mm, volumes in cm³): ``model``, ``max_height_error_mm`` (max |h - h_band|),
    ``max_offset_error_edge_mm`` (max |offset error| for phi <= phi_edge), ``max_offset_error_past_mm``
    (phi > phi_edge), ``max_offset_jump_mm`` (largest contact hop), ``hops``, ``volume_cm3``,
    ``outside_cm3``, ``outside_percent_band``, ``outside_percent_sphere``, ``outside_percent_model`` (the
    paper's eta_extra for the sphere), ``missing_cm3``.
    The mesh takes the worst of ``mesh_spin_samples`` spin angles across one of its segments.
    """
    if max_roll_deg <= 0.0 or max_roll_deg >= 90.0:
        raise ValueError(f"max_roll_deg must lie in (0, 90), got {max_roll_deg}")
    phi = np.linspace(0.0, math.radians(max_roll_deg), samples)
    band_height, band_lateral = band_support(params, phi)
    past_edge = phi > paper_numbers(params)["phi_edge"]
    v_band, v_sphere = band_volume(params), sphere_volume(params)
    rows: list[dict[str, float | str | int]] = []
    for model in models:
        spins = [0.0]
        if model.kind is WheelModelKind.MESH:
            spins = list(np.linspace(0.0, 2.0 * math.pi / params.visual_segments, mesh_spin_samples, endpoint=False))
        height_error = offset_edge = offset_past = jump = 0.0
        hops = 0
        for spin in spins:
            height, lateral = support_profile(model, params, phi, spin_angle=spin)
            offset_error = np.abs(lateral - band_lateral)
            height_error = max(height_error, float(np.max(np.abs(height - band_height))))
            offset_edge = max(offset_edge, float(offset_error[~past_edge].max(initial=0.0)))
            offset_past = max(offset_past, float(offset_error[past_edge].max(initial=0.0)))
            found = contact_hops(model, params, phi, spin_angle=spin)
            jump, hops = max(jump, found.largest), max(hops, int(found.jumps.size))
        volume, outside, missing = model_volume(model, params)
        rows.append(
            {
                "model": str(model),
                "max_height_error_mm": 1e3 * height_error,
                "max_offset_error_edge_mm": 1e3 * offset_edge,
                "max_offset_error_past_mm": 1e3 * offset_past,
                "max_offset_jump_mm": 1e3 * jump,
                "hops": hops,
                "volume_cm3": 1e6 * volume,
                "outside_cm3": 1e6 * outside,
                "outside_percent_band": 100.0 * outside / v_band,
                "outside_percent_sphere": 100.0 * outside / v_sphere,
                "outside_percent_model": 100.0 * outside / volume,
                "missing_cm3": 1e6 * missing,
            }
        )
    return rows


def format_table(rows: list[dict[str, float | str | int]], params: SkateParams, *, max_roll_deg: float) -> str:
    """Render ``fidelity_table`` rows as a Markdown table with a one-line header of the reference numbers."""
    numbers = paper_numbers(params)
    lines = [
        f"Sphere band R = {1e3 * params.wheel_radius:.1f} mm, w = {1e3 * params.wheel_width:.2f} mm: "
        f"band volume {1e6 * numbers['band_volume']:.2f} cm³, full sphere adds eta_extra = "
        f"{100.0 * numbers['eta_extra']:.2f} % of its volume, phi_edge = {numbers['phi_edge_deg']:.2f}°. "
        f"Roll swept over 0–{max_roll_deg:g}°.",
        "",
        "| model | max height error [mm] | max offset error, phi <= phi_edge [mm] | max offset error, phi > "
        "phi_edge [mm] | largest offset jump [mm] | hops | volume [cm³] | outside band [cm³] | outside [% band] "
        "| outside [% model] | missing [cm³] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        lines.append(
            f"| `{row['model']}` | {row['max_height_error_mm']:.3f} | {row['max_offset_error_edge_mm']:.3f} | "
            f"{row['max_offset_error_past_mm']:.3f} | {row['max_offset_jump_mm']:.3f} | {row['hops']} | "
            f"{row['volume_cm3']:.2f} | {row['outside_cm3']:.3f} | {row['outside_percent_band']:.2f} | "
            f"{row['outside_percent_model']:.2f} | {row['missing_cm3']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def plot_support_profiles(
    params: SkateParams, models: tuple[WheelModel, ...] | list[WheelModel], path: Path, *, max_roll_deg: float = 35.0
) -> None:
    """Save a two-panel figure: support-height error and lateral offset vs roll, band as reference."""
    figure = support_profiles_figure(params, models, max_roll_deg=max_roll_deg)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)


def support_profiles_figure(params: SkateParams, models: tuple[WheelModel, ...] | list[WheelModel], *,
                            max_roll_deg: float = 35.0):
    """The figure of ``plot_support_profiles`` (a matplotlib ``Figure``)."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, safe in tests and headless runs

    phi = np.linspace(0.0, math.radians(max_roll_deg), 3501)
    degrees = np.degrees(phi)
    band_height, band_lateral = band_support(params, phi)
    phi_edge_deg = paper_numbers(params)["phi_edge_deg"]
    figure = Figure(figsize=(11.0, 4.5), layout="constrained")
    height_axes, lateral_axes = figure.subplots(1, 2)
    lateral_axes.plot(degrees, 1e3 * band_lateral, color="black", linewidth=3.0, alpha=0.35, label="sphere band")
    for model in models:
        height, lateral = support_profile(model, params, phi)
        height_axes.plot(degrees, 1e3 * (height - band_height), label=str(model))
        lateral_axes.plot(degrees, 1e3 * lateral, label=str(model))
    for axes in (height_axes, lateral_axes):
        # named in the legend: a text label at the line sat on top of the models' curves
        axes.axvline(phi_edge_deg, color="gray", linestyle="--", linewidth=1.0, label=f"phi_edge = {phi_edge_deg:.2f}°")
        axes.set_xlabel("wheel roll phi [deg]")
        axes.grid(alpha=0.3)
        axes.legend(fontsize="small")
    height_axes.set_ylabel("support height - band [mm]")
    height_axes.set_title("Support height error")
    lateral_axes.set_ylabel("lateral contact offset [mm]")
    lateral_axes.set_title("Lateral offset of the contact from the wheel centre")
    return figure


def run_wheel_analysis(
    plot: Path | None = None,
    table: Path | None = None,
    models: tuple[str, ...] = ANALYSIS_WHEEL_MODELS,
    max_roll_deg: float = 35.0,
) -> list[dict[str, float | str | int]]:
    """Compare the wheel collision models with the true sphere band; print the table, optionally save it.

    Args:
        plot: PNG path for the support-height-error / lateral-offset figure.
        table: Markdown path for the fidelity table.
        models: Wheel models to compare (slices:N, sphere, barrel, mesh).
        max_roll_deg: Largest wheel roll (lean) angle swept [deg].
    """
    params = SkateParams()
    parsed = tuple(WheelModel.parse(text) for text in models)
    rows = fidelity_table(params, parsed, max_roll_deg=max_roll_deg)
    text = format_table(rows, params, max_roll_deg=max_roll_deg)
    print(text, end="")
    if table is not None:
        table.parent.mkdir(parents=True, exist_ok=True)
        table.write_text(text)
    if plot is not None:
        plot_support_profiles(params, parsed, plot, max_roll_deg=max_roll_deg)
    return rows

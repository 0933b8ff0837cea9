"""Rerun recordings of skating rollouts (.rrd files), written headless with rerun-sdk.

Newton ships ``ViewerRerun``, but it always opens a live viewer (a web server or a spawned native window)
besides ``record_to_rrd``, which a headless training/CI machine cannot do; so we log with rerun-sdk
directly: each body's geometry once as a static mesh (from the Newton model, so what you see is what is
simulated, with the rounded visual wheels instead of their collision slices), then per frame one
``Transform3D`` per body, ground-contact points, and time-series plots. Body poses and plot values are buffered
and sent as columns (``send_columns``) every ``FLUSH_FRAMES`` frames and at ``close``: one message per entity and
batch instead of one per entity and frame: 10 s of an evaluation trial took 8.6 MB logged frame by frame and
1.0 MB this way. Contact points, a varying number per frame, are logged per frame.

Entity layout: ``world_<w>/bodies/<body>``, ``world_<w>/contacts``, ``plots/world_<w>/<signal>``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import newton
import numpy as np

if TYPE_CHECKING:  # the simulator records through this module: its layout is only a type here
    from newton_skate.sim.model import RobotLayout

# Colours per shape role (RGB 0-255).
_BODY_COLOR = (170, 175, 185)
_WHEEL_COLOR = (230, 140, 30)
_CONTACT_COLOR = (220, 30, 30)

FLUSH_FRAMES = 250
"""Frames buffered before their poses and plot values are sent (5 s at 50 Hz): bounds what an interrupted run
that is not closed would lose and the memory the buffer holds."""

_OPEN_RECORDERS: weakref.WeakSet = weakref.WeakSet()
"""Recorders not closed yet: ``close_open_recorders`` ends them when a run is interrupted or fails."""


@dataclass(frozen=True)
class _ShapeTable:
    """Host copies of the model's shape arrays, read once per recorder."""

    types: np.ndarray
    scales: np.ndarray
    transforms: np.ndarray
    bodies: np.ndarray
    flags: np.ndarray

    @staticmethod
    def of(model: newton.Model) -> _ShapeTable:
        return _ShapeTable(
            model.shape_type.numpy(),
            model.shape_scale.numpy(),
            model.shape_transform.numpy(),
            model.shape_body.numpy(),
            model.shape_flags.numpy(),
        )


def _shape_mesh(model: newton.Model, table: _ShapeTable, shape: int):
    """Return a trimesh for one Newton shape in its body frame, or ``None`` if it has no display geometry."""
    import trimesh

    geo = int(table.types[shape])
    scale = table.scales[shape]
    if geo == int(newton.GeoType.BOX):
        mesh = trimesh.creation.box(extents=2.0 * scale)
    elif geo == int(newton.GeoType.SPHERE):
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=float(scale[0]))
    elif geo == int(newton.GeoType.CYLINDER):
        mesh = trimesh.creation.cylinder(radius=float(scale[0]), height=2.0 * float(scale[1]), sections=24)
    elif geo == int(newton.GeoType.CAPSULE):
        mesh = trimesh.creation.capsule(radius=float(scale[0]), height=2.0 * float(scale[1]))
    elif geo in (int(newton.GeoType.MESH), int(newton.GeoType.CONVEX_MESH)):
        source = model.shape_source[shape]
        if source is None:
            return None
        mesh = trimesh.Trimesh(np.asarray(source.vertices) * scale, np.asarray(source.indices).reshape(-1, 3))
    else:
        return None
    xform = table.transforms[shape]
    matrix = np.eye(4)
    matrix[:3, :3] = _quat_xyzw_to_matrix(xform[3:])
    matrix[:3, 3] = xform[:3]
    mesh.apply_transform(matrix)
    return mesh


def _quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class SkateRecorder:
    """Write a .rrd of selected worlds of a ``SkateSimulator``-style model."""

    def __init__(
        self,
        path: Path | str,
        model: newton.Model,
        layout: RobotLayout,
        *,
        worlds: list[int] | tuple[int, ...] = (0,),
        spacing: float = 1.2,
        app_id: str = "newton_skate",
    ):
        import rerun as rr

        self._rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.layout = layout
        self.worlds = tuple(worlds)
        self.spacing = spacing
        self.stream = rr.RecordingStream(app_id)
        self.stream.save(str(self.path))
        self.closed = False
        self._times: list[float] = []
        self._poses: list[np.ndarray] = []  # per frame: [worlds, bodies, 7]
        self._scalars: dict[str, list[tuple[int, float]]] = {}  # entity → (frame in the buffer, value)
        _OPEN_RECORDERS.add(self)
        self.stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._log_ground()
        self._log_geometry(model)

    def _log_ground(self) -> None:
        rr = self._rr
        extent = 10.0
        lines = [[(-extent, y, 0.0), (extent, y, 0.0)] for y in np.arange(-extent, extent + 1e-6, 0.5)]
        lines += [[(x, -extent, 0.0), (x, extent, 0.0)] for x in np.arange(-extent, extent + 1e-6, 0.5)]
        self.stream.log("ground", rr.LineStrips3D(lines, colors=(90, 90, 90), radii=0.002), static=True)

    def _log_geometry(self, model: newton.Model) -> None:
        import trimesh

        rr = self._rr
        table = _ShapeTable.of(model)
        lay = self.layout
        wheel_set = set(int(b) for b in lay.wheel_bodies)
        visible = int(newton.ShapeFlags.VISIBLE)
        for local_body, name in enumerate(lay.body_names):
            meshes = []
            for local_shape in range(lay.shapes_per_world):
                if table.bodies[local_shape] != local_body or not (table.flags[local_shape] & visible):
                    continue
                if lay.shape_wheel[local_shape] >= 0:
                    continue  # show the rounded visual wheel, not its collision slices
                mesh = _shape_mesh(model, table, local_shape)
                if mesh is not None:
                    meshes.append(mesh)
            if not meshes:
                continue
            merged = trimesh.util.concatenate(meshes)
            color = _WHEEL_COLOR if local_body in wheel_set else _BODY_COLOR
            for world in self.worlds:
                self.stream.log(
                    f"world_{world}/bodies/{name}",
                    rr.Mesh3D(
                        vertex_positions=merged.vertices.astype(np.float32),
                        triangle_indices=merged.faces.astype(np.uint32),
                        vertex_normals=merged.vertex_normals.astype(np.float32),
                        albedo_factor=color,
                    ),
                    static=True,
                )

    def log_frame(
        self,
        time: float,
        body_q: np.ndarray,
        *,
        contact_points: dict[int, np.ndarray] | None = None,
        scalars: dict[int, dict[str, float]] | None = None,
    ) -> None:
        """Log one frame: ``body_q`` [num_bodies_total, 7] (pos, quat xyzw) from ``state.body_q.numpy()``.

        ``contact_points`` maps world → [n, 3] ground-contact points; ``scalars`` maps world → {name: value}.
        """
        rr = self._rr
        self.stream.set_time("time", duration=time)
        per_world = self.layout.bodies_per_world
        frame = len(self._times)
        self._times.append(float(time))
        poses = np.stack([np.asarray(body_q[w * per_world:(w + 1) * per_world], dtype=np.float64)
                          for w in self.worlds])
        poses[:, :, 1] += (np.arange(len(self.worlds)) * self.spacing)[:, None]  # worlds side by side along y
        self._poses.append(poses)
        for i, world in enumerate(self.worlds):
            if contact_points is not None and world in contact_points:
                points = np.asarray(contact_points[world]).reshape(-1, 3) + np.array([0.0, i * self.spacing, 0.0])
                self.stream.log(f"world_{world}/contacts", rr.Points3D(points, colors=_CONTACT_COLOR, radii=0.006))
            for key, value in (scalars or {}).get(world, {}).items():
                self._scalars.setdefault(f"plots/world_{world}/{key}", []).append((frame, float(value)))
        if len(self._times) >= FLUSH_FRAMES:
            self._flush_columns()

    def _flush_columns(self) -> None:
        """Send the buffered poses and plot values as columns, one message per entity."""
        if not self._times:
            return
        rr = self._rr
        times = np.asarray(self._times)
        poses = np.stack(self._poses)  # [frame, world, body, 7]
        for i, world in enumerate(self.worlds):
            for local_body, name in enumerate(self.layout.body_names):
                pose = poses[:, i, local_body]
                self.stream.send_columns(
                    f"world_{world}/bodies/{name}", indexes=[rr.TimeColumn("time", duration=times)],
                    columns=rr.Transform3D.columns(translation=pose[:, :3], quaternion=pose[:, 3:7]))
        for entity, values in self._scalars.items():
            frames = np.array([f for f, _ in values])
            self.stream.send_columns(entity, indexes=[rr.TimeColumn("time", duration=times[frames])],
                                     columns=rr.Scalars.columns(scalars=np.array([v for _, v in values])))
        self._times, self._poses, self._scalars = [], [], {}

    def close(self) -> None:
        """Flush and close the .rrd file (a second call does nothing)."""
        if self.closed:
            return
        self.closed = True
        _OPEN_RECORDERS.discard(self)
        self._flush_columns()
        self.stream.flush()
        self.stream.disconnect()

    def __enter__(self) -> SkateRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def close_open_recorders() -> list[Path]:
    """Close every recorder still open (an interrupted or failed run), so each .rrd ends as a valid file with
    the frames logged so far; return their paths."""
    paths = []
    for recorder in list(_OPEN_RECORDERS):
        recorder.close()
        paths.append(recorder.path)
    return paths


def read_recording_entities(path: Path | str) -> set[str]:
    """Load a .rrd back and return the entity paths of its first recording (used to check a recording)."""
    from rerun.chunk import RrdReader

    return {chunk.entity_path.lstrip("/") for chunk in RrdReader(str(path)).stream()}

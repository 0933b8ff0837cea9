"""Replay a clip on the T1 in rerun (headless: writes an ``.rrd``).

Links are drawn as line strips from each link to its parent and the trunk and feet as boxes, all from the
NumPy FK; wheels and AMP key points as points; scalar plots show the forward speed (heading frame), the foot
separation, the skate yaws (relative to the trunk heading) and the lowest wheel height per skate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from newton_skate.motion.clip import MotionClip
from newton_skate.motion.dataset import forward_speed
from newton_skate.motion.kinematics import foot_separation_and_yaw, forward_kinematics, kinematic_tree
from newton_skate.robot import t1
from newton_skate.robot.skate import SkateParams


def load_any_clip(path: str | Path, *, segment: int | None = None) -> MotionClip:
    """Load a GMR ``.pkl``/``.npz`` clip, or a dataset ``.npz`` (its reference states; one ``segment`` or all)."""
    from newton_skate.motion.gmr import load_motion

    path = Path(path)
    if path.suffix.lower() == ".npz" and path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if "amp_windows" in data.files:
                rows = np.arange(len(data["segment_ids"]))
                if segment is not None:
                    rows = np.nonzero(data["segment_ids"] == segment)[0]
                    if len(rows) == 0:
                        raise ValueError(f"{path} has no segment {segment}; it has "
                                         f"{int(data['segment_ids'].max()) + 1} (0-based)")
                return MotionClip(float(data["fps"]), data["root_pos"][rows].astype(np.float64),
                                  data["root_quat_xyzw"][rows].astype(np.float64),
                                  data["joint_pos"][rows].astype(np.float64), source=str(path))
    return load_motion(path)


def record_clip(clip: MotionClip, rrd_path: str | Path, *, max_seconds: float | None = None,
                stride: int = 1) -> Path:
    """Write a rerun recording of ``clip`` (at most ``max_seconds``, every ``stride``-th frame) to ``rrd_path``."""
    import rerun as rr

    if stride < 1:
        raise ValueError(f"stride must be a positive integer, got {stride}")
    if max_seconds is not None:
        clip = clip.slice(0, min(clip.num_frames, int(round(max_seconds * clip.fps)) + 1))
    if stride > 1:  # a smaller file: the replay keeps real time, at fps / stride
        clip = MotionClip(clip.fps / stride, clip.root_pos[::stride], clip.root_quat_xyzw[::stride],
                          clip.joint_pos[::stride], source=clip.source, meta=dict(clip.meta))
    rrd_path = Path(rrd_path)
    rrd_path.parent.mkdir(parents=True, exist_ok=True)
    skate = SkateParams()
    state = forward_kinematics(clip.root_pos, clip.root_quat_xyzw, clip.joint_pos, skate=skate)
    separation, yaw = foot_separation_and_yaw(state)
    root_vel = np.gradient(clip.root_pos, 1.0 / clip.fps, axis=0) if clip.num_frames > 1 else np.zeros((1, 3))
    speed = forward_speed(clip.root_quat_xyzw, root_vel)
    quats = state.link_quat_xyzw
    tree = kinematic_tree()
    boxes = [(name, prim) for name in (t1.ROOT_LINK, *t1.FOOT_LINKS) for prim in t1.link(name).collisions]
    box_links = [tree.link_index(name) for name, _ in boxes]

    rec = rr.RecordingStream("newton_skate_motion")
    rec.save(str(rrd_path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    extent = clip.root_pos[:, :2]
    lo, hi = extent.min(axis=0) - 1.0, extent.max(axis=0) + 1.0
    rec.log("world/ground", rr.Boxes3D(mins=[[lo[0], lo[1], -0.01]], sizes=[[*(hi - lo), 0.01]],
                                       colors=[[90, 90, 90]], fill_mode="solid"), static=True)
    for frame in range(clip.num_frames):
        rec.set_time("time", duration=frame / clip.fps)
        pos = state.link_pos[frame]
        strips = [[pos[tree.parent[i]], pos[i]] for i in range(1, len(tree.link_names))]
        rec.log("world/skeleton", rr.LineStrips3D(strips, radii=0.01, colors=[[200, 200, 255]]))
        centres, half_sizes, rotations = [], [], []
        for (_, prim), i in zip(boxes, box_links, strict=True):
            rot = state.link_rot[frame, i]
            centres.append(pos[i] + rot @ np.asarray(prim.pos))
            half_sizes.append(prim.half_extents)
            rotations.append(rr.Quaternion(xyzw=quats[frame, i]))
        rec.log("world/boxes", rr.Boxes3D(centers=centres, half_sizes=half_sizes, quaternions=rotations,
                                          colors=[[255, 170, 60]]))
        rec.log("world/wheels", rr.Points3D(state.wheel_centers[frame], radii=skate.wheel_radius,
                                            colors=[[60, 200, 90]] * 4 + [[220, 70, 70]] * 4))
        rec.log("world/key_points", rr.Points3D(state.key_points[frame], radii=0.02, colors=[[250, 250, 60]]))
        rec.log("plots/forward_speed_m_s", rr.Scalars([speed[frame]]))
        rec.log("plots/foot_separation_m", rr.Scalars([separation[frame]]))
        rec.log("plots/yaw_left_deg", rr.Scalars([np.degrees(yaw[frame, 0])]))
        rec.log("plots/yaw_right_deg", rr.Scalars([np.degrees(yaw[frame, 1])]))
        rec.log("plots/wheel_height_left_m", rr.Scalars([state.wheel_lowest[frame, :4, 2].min()]))
        rec.log("plots/wheel_height_right_m", rr.Scalars([state.wheel_lowest[frame, 4:, 2].min()]))
    rec.flush()
    rec.disconnect()
    return rrd_path

"""AMP discriminator features: one frame function, used by the env and by the motion pipeline.

Paper: the AMP observation (discriminator input) is a window of consecutive state frames. Reference motions
and policy rollouts go through the same ``@wp.func amp_frame`` (STYLE.md §5), so the two distributions the
discriminator compares differ only in the data, never in the feature code.

Frame layout (``AMP_FRAME_SIZE = 60``, float32):

| slice   | size | content                                                                      | unit  |
|---------|------|------------------------------------------------------------------------------|-------|
| 0:21    | 21   | controlled joint positions, absolute (not minus default), T1 order             | rad   |
| 21:42   | 21   | controlled joint velocities                                                    | rad/s |
| 42:54   | 12   | key points (L hand, R hand, L foot, R foot) minus the root position, in the  | m     |
|         |      | base frame, xyz per point                                                     |       |
| 54:57   | 3    | root linear velocity in the base frame                                          | m/s   |
| 57:60   | 3    | root angular velocity in the base frame                                         | rad/s |

Window: ``AMP_WINDOW_LENGTH = 5`` consecutive control-step frames, **oldest first, newest last**, stored as
one ``[world, 5, 60]`` array that the env views as ``[world, 300]`` (row-major, so feature ``k * 60 + i`` is
frame ``k``'s value ``i``). On reset a world's window is refilled with the current frame (5 copies), the
usual AMP choice since there is no history yet. ``amp_windows`` builds demo windows in the same order.

Public API:

- ``amp_frame(root_pos_w, root_quat_w, root_lin_vel_w, root_ang_vel_w, joint_pos, joint_vel, key_points_w,
  row) -> AmpFrame`` (``@wp.func``; ``row`` indexes the 2-D arrays: the world or the motion frame).
- ``launch_update_amp_window(root_pos_w, root_quat_w, root_lin_vel_w, root_ang_vel_w, joint_pos, joint_vel,
  key_points_w, reset_mask, window, device)``: env side; shifts ``window [W, 5, 60]`` in place.
- ``launch_compute_amp_frames(root_pos_w, root_quat_w, root_lin_vel_w, root_ang_vel_w, joint_pos, joint_vel,
  key_points_w, frames, device)``: motion side, Warp arrays of length ``T`` in, ``frames [T, 60]`` out.
- ``amp_frames_from_kinematics(...) -> np.ndarray [T, 60]`` and ``amp_windows(frames, length=5)``: NumPy
  entry points of the motion pipeline.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from newton_skate.kernels.layout import AMP_FRAME_SIZE as AMP_FRAME_SIZE
from newton_skate.kernels.layout import AMP_FRAME_TERMS as AMP_FRAME_TERMS
from newton_skate.kernels.layout import AMP_WINDOW_LENGTH as AMP_WINDOW_LENGTH
from newton_skate.kernels.math import NUM_CONTROLLED_JOINTS, NUM_KEY_POINTS, rotate_into_base

AmpFrame = wp.types.vector(length=AMP_FRAME_SIZE, dtype=wp.float32)
"""One AMP frame as a Warp vector (60 float32)."""

_J = NUM_CONTROLLED_JOINTS
_KP_OFFSET = 2 * NUM_CONTROLLED_JOINTS
_LIN_OFFSET = _KP_OFFSET + 3 * NUM_KEY_POINTS
_ANG_OFFSET = _LIN_OFFSET + 3
assert _ANG_OFFSET + 3 == AMP_FRAME_SIZE


@wp.func
def amp_frame(
    root_pos_w: wp.vec3,
    root_quat_w: wp.quat,
    root_lin_vel_w: wp.vec3,
    root_ang_vel_w: wp.vec3,
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    key_points_w: wp.array2d[wp.vec3],
    row: int,
) -> AmpFrame:
    """Build the 60-value AMP frame of ``row`` (module docstring layout)."""
    f = AmpFrame()
    for j in range(wp.static(_J)):
        f[j] = joint_pos[row, j]
        f[wp.static(_J) + j] = joint_vel[row, j]
    for k in range(wp.static(NUM_KEY_POINTS)):
        p = rotate_into_base(root_quat_w, key_points_w[row, k] - root_pos_w)
        for c in range(3):
            f[wp.static(_KP_OFFSET) + 3 * k + c] = p[c]
    v = rotate_into_base(root_quat_w, root_lin_vel_w)
    w = rotate_into_base(root_quat_w, root_ang_vel_w)
    for c in range(3):
        f[wp.static(_LIN_OFFSET) + c] = v[c]
        f[wp.static(_ANG_OFFSET) + c] = w[c]
    return f


@wp.kernel
def update_amp_window_kernel(
    root_pos_w: wp.array[wp.vec3],
    root_quat_w: wp.array[wp.quat],
    root_lin_vel_w: wp.array[wp.vec3],
    root_ang_vel_w: wp.array[wp.vec3],
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    key_points_w: wp.array2d[wp.vec3],
    reset_mask: wp.array[wp.int32],
    append: int,
    # output (read-modify-write)
    window: wp.array3d[float],
):
    """Refill reset worlds' windows with the current frame; with ``append``, shift the others and append it.

    ``append = 0`` only refills: the env appends every world's frame first, copies the windows out as the
    terminal ones, resets, then refills the worlds that started a new episode.
    """
    world = wp.tid()
    if reset_mask[world] == 0 and append == 0:
        return
    f = amp_frame(
        root_pos_w[world], root_quat_w[world], root_lin_vel_w[world], root_ang_vel_w[world],
        joint_pos, joint_vel, key_points_w, world,
    )
    length = window.shape[1]
    if reset_mask[world] != 0:
        for k in range(length):
            for i in range(wp.static(AMP_FRAME_SIZE)):
                window[world, k, i] = f[i]
    else:
        for k in range(length - 1):
            for i in range(wp.static(AMP_FRAME_SIZE)):
                window[world, k, i] = window[world, k + 1, i]
        for i in range(wp.static(AMP_FRAME_SIZE)):
            window[world, length - 1, i] = f[i]


@wp.kernel
def compute_amp_frames_kernel(
    root_pos_w: wp.array[wp.vec3],
    root_quat_w: wp.array[wp.quat],
    root_lin_vel_w: wp.array[wp.vec3],
    root_ang_vel_w: wp.array[wp.vec3],
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    key_points_w: wp.array2d[wp.vec3],
    # output
    frames: wp.array2d[float],
):
    """Write the AMP frame of every kinematic motion frame ``t``."""
    t = wp.tid()
    f = amp_frame(
        root_pos_w[t], root_quat_w[t], root_lin_vel_w[t], root_ang_vel_w[t], joint_pos, joint_vel, key_points_w, t
    )
    for i in range(wp.static(AMP_FRAME_SIZE)):
        frames[t, i] = f[i]


def launch_update_amp_window(
    root_pos_w: wp.array,
    root_quat_w: wp.array,
    root_lin_vel_w: wp.array,
    root_ang_vel_w: wp.array,
    joint_pos: wp.array,
    joint_vel: wp.array,
    key_points_w: wp.array,
    reset_mask: wp.array,
    window: wp.array,
    device: wp.context.Devicelike = None,
    *,
    append: bool = True,
) -> None:
    """Advance the env's AMP window ``[W, AMP_WINDOW_LENGTH, 60]`` by one control step (in place).

    ``append=False`` only refills the windows of worlds in ``reset_mask`` with their current frame.
    """
    wp.launch(
        update_amp_window_kernel,
        dim=window.shape[0],
        inputs=[root_pos_w, root_quat_w, root_lin_vel_w, root_ang_vel_w, joint_pos, joint_vel, key_points_w,
                reset_mask, int(append)],
        outputs=[window],
        device=device,
    )


def launch_compute_amp_frames(
    root_pos_w: wp.array,
    root_quat_w: wp.array,
    root_lin_vel_w: wp.array,
    root_ang_vel_w: wp.array,
    joint_pos: wp.array,
    joint_vel: wp.array,
    key_points_w: wp.array,
    frames: wp.array,
    device: wp.context.Devicelike = None,
) -> None:
    """Compute ``frames [T, 60]`` from ``T`` kinematic motion frames."""
    wp.launch(
        compute_amp_frames_kernel,
        dim=frames.shape[0],
        inputs=[root_pos_w, root_quat_w, root_lin_vel_w, root_ang_vel_w, joint_pos, joint_vel, key_points_w],
        outputs=[frames],
        device=device,
    )


def _checked(name: str, value: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as contiguous float32 after checking its shape (-1 = any length, must match T)."""
    array = np.ascontiguousarray(np.asarray(value, dtype=np.float32))
    ok = array.ndim == len(shape) and all(s == -1 or s == a for s, a in zip(shape, array.shape, strict=True))
    if not ok:
        expected = "[" + ", ".join("T" if s == -1 else str(s) for s in shape) + "]"
        raise ValueError(f"amp_frames_from_kinematics: {name} must have shape {expected}, got {list(array.shape)}")
    return array


def amp_frames_from_kinematics(
    root_pos_w: np.ndarray,
    root_quat_xyzw: np.ndarray,
    root_lin_vel_w: np.ndarray,
    root_ang_vel_w: np.ndarray,
    joint_pos: np.ndarray,
    joint_vel: np.ndarray,
    key_points_w: np.ndarray,
    device: str = "cpu",
) -> np.ndarray:
    """Compute AMP frames of a kinematic motion clip with the env's ``amp_frame`` function.

    Args:
        root_pos_w: Trunk origin in the world frame [m], shape ``[T, 3]``.
        root_quat_xyzw: Trunk orientation, xyzw, shape ``[T, 4]``; normalized here.
        root_lin_vel_w: Trunk linear velocity in the world frame [m/s], shape ``[T, 3]``.
        root_ang_vel_w: Trunk angular velocity in the world frame [rad/s], shape ``[T, 3]``.
        joint_pos: Controlled joint positions, absolute [rad], shape ``[T, 21]`` (``t1.CONTROLLED_JOINTS`` order).
        joint_vel: Controlled joint velocities [rad/s], shape ``[T, 21]``.
        key_points_w: Key points (L hand, R hand, L foot, R foot) in the world frame [m], shape ``[T, 4, 3]``.
        device: Warp device to run the kernel on.

    Returns:
        AMP frames, float32, shape ``[T, 60]`` (layout: module docstring).
    """
    root_pos = _checked("root_pos_w", root_pos_w, (-1, 3))
    num_frames = root_pos.shape[0]
    quat = _checked("root_quat_xyzw", root_quat_xyzw, (num_frames, 4))
    norms = np.linalg.norm(quat, axis=1, keepdims=True)
    if np.any(~np.isfinite(norms)) or np.any(norms < 1e-6):
        raise ValueError("amp_frames_from_kinematics: root_quat_xyzw has zero-length or non-finite quaternions")
    quat = (quat / norms).astype(np.float32)
    lin = _checked("root_lin_vel_w", root_lin_vel_w, (num_frames, 3))
    ang = _checked("root_ang_vel_w", root_ang_vel_w, (num_frames, 3))
    qpos = _checked("joint_pos", joint_pos, (num_frames, NUM_CONTROLLED_JOINTS))
    qvel = _checked("joint_vel", joint_vel, (num_frames, NUM_CONTROLLED_JOINTS))
    keys = _checked("key_points_w", key_points_w, (num_frames, NUM_KEY_POINTS, 3))
    if num_frames == 0:
        return np.zeros((0, AMP_FRAME_SIZE), dtype=np.float32)
    frames = wp.zeros((num_frames, AMP_FRAME_SIZE), dtype=float, device=device)
    launch_compute_amp_frames(
        wp.array(root_pos, dtype=wp.vec3, device=device),
        wp.array(quat, dtype=wp.quat, device=device),
        wp.array(lin, dtype=wp.vec3, device=device),
        wp.array(ang, dtype=wp.vec3, device=device),
        wp.array(qpos, dtype=float, device=device),
        wp.array(qvel, dtype=float, device=device),
        wp.array(keys, dtype=wp.vec3, device=device),
        frames,
        device=device,
    )
    return frames.numpy()


def amp_windows(frames: np.ndarray, length: int = AMP_WINDOW_LENGTH) -> np.ndarray:
    """Stack consecutive frames into discriminator windows, oldest first, as the env's window.

    Args:
        frames: AMP frames, shape ``[T, F]`` (``F = 60``).
        length: Frames per window.

    Returns:
        Windows, shape ``[T - length + 1, length * F]``; row ``t`` is ``frames[t : t + length]`` flattened.
    """
    frames = np.asarray(frames)
    if frames.ndim != 2:
        raise ValueError(f"amp_windows: frames must be 2-D [T, F], got shape {list(frames.shape)}")
    if length < 1:
        raise ValueError(f"amp_windows: length must be >= 1, got {length}")
    num_windows = frames.shape[0] - length + 1
    if num_windows < 1:
        raise ValueError(f"amp_windows: need at least {length} frames, got {frames.shape[0]}")
    view = np.lib.stride_tricks.sliding_window_view(frames, (length, frames.shape[1]))[:, 0]
    return np.ascontiguousarray(view.reshape(num_windows, length * frames.shape[1]))

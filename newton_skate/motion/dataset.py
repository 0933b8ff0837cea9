"""AMP reference dataset: processed motion → 60-value frames and 5-frame windows, saved per gait as ``.npz``.

The frames come from ``newton_skate.kernels.amp.amp_frames_from_kinematics``, the same ``amp_frame`` function
the environment applies to policy rollouts (STYLE.md §5). Windows never straddle a segment boundary (removed
frames would otherwise glue unrelated motion together).

File layout (``data/motions/{pump,push}_glide.npz``, float32 unless noted):

| key | shape | content |
|---|---|---|
| amp_windows | [N, 300] | discriminator windows, oldest frame first |
| window_end | [N] int32 | frame index of each window's newest frame |
| amp_frames | [T, 60] | per-frame AMP features |
| root_pos, root_quat_xyzw | [T, 3], [T, 4] | trunk pose in the world [m], xyzw |
| root_lin_vel_w, root_ang_vel_w | [T, 3] | world-frame trunk velocities [m/s], [rad/s] |
| joint_pos, joint_vel | [T, 23] | T1_serial order [rad], [rad/s] |
| key_points_w | [T, 4, 3] | AMP key points in the world [m] |
| segment_ids | [T] int32 | clean segment of each frame |
| fps, gait, source, version, joint_names, amp_joint_names, report_json | scalars / str arrays | metadata |

Forward speed (for reference-state initialisation that agrees with the command): ``forward_speed(root_quat_xyzw,
root_lin_vel_w)`` is the root's forward velocity in its yaw (heading) frame [m/s], ``v_x cos ψ + v_y sin ψ``
with ψ the trunk's heading, per frame (NumPy). ``MotionDataset.frame_forward_speed`` [T] holds it per frame
and ``MotionDataset.window_forward_speed`` [N] per window (the speed at the window's newest frame, i.e. at the
state ``sample_states`` would return for that window), both float32 torch tensors on the dataset's device.
It is computed from the stored states at load time, so the file layout is unchanged.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from newton_skate import MOTION_DIR, REPO_ROOT
from newton_skate.robot import t1

if TYPE_CHECKING:  # processing needs scipy; loading a dataset for training does not
    from newton_skate.motion.process import ProcessedMotion

DATASET_VERSION = 1


def default_dataset_path(gait: str) -> Path:
    """Return ``data/motions/<stem>.npz`` of a registered gait (the file its config's ``amp.motion_file`` names)."""
    from newton_skate.tasks import gait_entry

    return MOTION_DIR / f"{gait_entry(gait).dataset_stem}.npz"


def amp_arrays(motion: ProcessedMotion, *, device: str = "cpu") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (frames [T, 60], windows [N, 300], window_end [N]) of a processed motion, per segment."""
    from newton_skate.kernels.amp import AMP_WINDOW_LENGTH, amp_frames_from_kinematics, amp_windows

    controlled = t1.joint_indices(t1.CONTROLLED_JOINTS)
    frames = amp_frames_from_kinematics(
        motion.root_pos, motion.root_quat_xyzw, motion.root_lin_vel_w, motion.root_ang_vel_w,
        motion.joint_pos[:, controlled], motion.joint_vel[:, controlled], motion.key_points_w, device=device,
    )
    windows, ends = [], []
    for segment in np.unique(motion.segment_ids):
        rows = np.nonzero(motion.segment_ids == segment)[0]
        if len(rows) < AMP_WINDOW_LENGTH:
            continue
        windows.append(amp_windows(frames[rows], length=AMP_WINDOW_LENGTH))
        ends.append(rows[AMP_WINDOW_LENGTH - 1:])
    if not windows:
        raise ValueError(f"{motion.source}: no segment has {AMP_WINDOW_LENGTH} frames; nothing to train on")
    return frames, np.concatenate(windows).astype(np.float32), np.concatenate(ends).astype(np.int32)


def save_dataset(motion: ProcessedMotion, path: str | Path, *, gait: str, report: dict) -> Path:
    """Compute the AMP arrays of ``motion`` and write the dataset file (module docstring); return the path."""
    frames, windows, ends = amp_arrays(motion)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    f32 = np.float32
    np.savez_compressed(
        path,
        amp_windows=windows, window_end=ends, amp_frames=frames.astype(f32),
        root_pos=motion.root_pos.astype(f32), root_quat_xyzw=motion.root_quat_xyzw.astype(f32),
        root_lin_vel_w=motion.root_lin_vel_w.astype(f32), root_ang_vel_w=motion.root_ang_vel_w.astype(f32),
        joint_pos=motion.joint_pos.astype(f32), joint_vel=motion.joint_vel.astype(f32),
        key_points_w=motion.key_points_w.astype(f32), segment_ids=motion.segment_ids.astype(np.int32),
        fps=np.float32(motion.fps), gait=np.array(gait), source=np.array(motion.source),
        version=np.int32(DATASET_VERSION), joint_names=np.array(t1.JOINT_NAMES),
        amp_joint_names=np.array(t1.CONTROLLED_JOINTS), report_json=np.array(json.dumps(report)),
    )
    return path


def forward_speed(root_quat_xyzw: np.ndarray, root_lin_vel_w: np.ndarray) -> np.ndarray:
    """Root forward velocity in the yaw (heading) frame [m/s], shape [T], from [T, 4] xyzw and [T, 3] world."""
    x, y, z, w = (root_quat_xyzw[:, i] for i in range(4))
    heading = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))  # yaw of the trunk's x axis
    return np.cos(heading) * root_lin_vel_w[:, 0] + np.sin(heading) * root_lin_vel_w[:, 1]


STATE_KEYS = ("root_pos", "root_quat_xyzw", "root_lin_vel_w", "root_ang_vel_w", "joint_pos", "joint_vel")
"""Reference-state fields returned by ``MotionDataset.sample_states``."""


class MotionDataset:
    """Random AMP windows and reference initial states of one gait, as torch tensors on ``device``."""

    def __init__(self, path: str | Path, device: str | torch.device = "cpu", *, seed: int | None = None):
        """Load a dataset file written by ``save_dataset``; a relative path that does not exist from the working
        directory is taken relative to the repository (task configs say ``data/motions/<gait>.npz``)."""
        path = Path(path)
        if not path.is_absolute() and not path.exists() and (REPO_ROOT / path).exists():
            path = REPO_ROOT / path
        if not path.is_file():
            from newton_skate.tasks import GAITS

            gait = next((g for g, entry in GAITS.items() if entry.dataset_stem == path.stem), "|".join(GAITS))
            raise FileNotFoundError(f"motion dataset {path} not found; build it with "
                                    f"`python -m newton_skate.motion build --gait {gait}`")
        with np.load(path, allow_pickle=False) as data:
            if int(data["version"]) != DATASET_VERSION:
                raise ValueError(f"{path}: dataset version {int(data['version'])}, this code reads "
                                 f"{DATASET_VERSION}; rebuild it with `python -m newton_skate.motion build`")
            self.device = torch.device(device)
            self.fps = float(data["fps"])
            self.gait = str(data["gait"])
            self.source = str(data["source"])
            self.joint_names = tuple(str(n) for n in data["joint_names"])
            self.report = json.loads(str(data["report_json"]))
            self.amp_windows = torch.as_tensor(data["amp_windows"], device=self.device)
            self.window_end = torch.as_tensor(data["window_end"].astype(np.int64), device=self.device)
            self.states = {k: torch.as_tensor(data[k], device=self.device) for k in STATE_KEYS}
            self.segment_ids = torch.as_tensor(data["segment_ids"].astype(np.int64), device=self.device)
            speed = forward_speed(data["root_quat_xyzw"].astype(np.float64), data["root_lin_vel_w"].astype(np.float64))
            self.frame_forward_speed = torch.as_tensor(speed.astype(np.float32), device=self.device)
            """Root forward speed in the heading frame per frame [m/s], shape [T] (module docstring)."""
            self.window_forward_speed = self.frame_forward_speed[self.window_end]
            """Forward speed at each window's newest frame [m/s], shape [N]."""
            self.start_windows = (torch.as_tensor(data["start_windows"].astype(np.int64), device=self.device)
                                  if "start_windows" in data.files else None)
            """Windows a reference-state start may use (those the physics pass found trackable), or None: all."""
        if self.joint_names != t1.JOINT_NAMES:
            raise ValueError(f"{path}: joint order {self.joint_names} differs from T1_serial; rebuild the dataset")
        self._reference_windows: torch.Tensor | None = None
        """Window indices the discriminator's reference draws from (``restrict_reference``), None: all."""
        # on the training device: drawing indices must not copy host memory (a hidden sync) every env step
        self._generator = torch.Generator(device=self.device)
        if seed is not None:
            self._generator.manual_seed(seed)
        else:
            self._generator.seed()

    @property
    def num_windows(self) -> int:
        """Number of AMP windows N."""
        return int(self.amp_windows.shape[0])

    @property
    def num_frames(self) -> int:
        """Number of reference frames T."""
        return int(self.states["root_pos"].shape[0])

    def _indices(self, n: int, among: torch.Tensor | None = None) -> torch.Tensor:
        """``n`` random window indices, drawn from ``among`` (window indices) when given, else from every window."""
        count = self.num_windows if among is None else among.numel()
        picked = torch.randint(0, count, (n,), generator=self._generator, device=self.device)
        return picked if among is None else among[picked]

    def restrict_reference(self, min_forward_speed: float | None) -> int:
        """Let ``sample_amp_windows`` (the discriminator's reference) draw only windows whose newest frame moves
        forward at ``min_forward_speed`` [m/s] or faster (None: every window again); ``sample_states`` keeps every
        window. Return the number of reference windows."""
        if min_forward_speed is None:
            self._reference_windows = None
            return self.num_windows
        kept = torch.nonzero(self.window_forward_speed >= float(min_forward_speed)).flatten()
        if kept.numel() == 0:
            raise ValueError(f"no reference window of {self.source or 'the dataset'} moves at >= {min_forward_speed} "
                             f"m/s (fastest {float(self.window_forward_speed.max()):.3f} m/s)")
        self._reference_windows = kept
        return int(kept.numel())

    def sample_amp_windows(self, n: int) -> torch.Tensor:
        """Return ``n`` random reference windows, shape [n, 300] (only those ``restrict_reference`` kept)."""
        return self.amp_windows[self._indices(n, self._reference_windows)]

    def sample_states(self, n: int) -> dict[str, torch.Tensor]:
        """Return ``n`` random reference states for reference-state initialisation.

        Keys: ``STATE_KEYS`` (root pose, world velocities, 23 joint positions/velocities), ``amp_window``
        [n, 300] (the window ending at that state, to prefill the env's AMP history) and ``frame_index`` [n].
        States are drawn from frames that end a window, so each has 4 predecessors in its segment.
        """
        windows = self._indices(n)
        frames = self.window_end[windows]
        out = {k: v[frames] for k, v in self.states.items()}
        out["amp_window"] = self.amp_windows[windows]
        out["frame_index"] = frames
        return out

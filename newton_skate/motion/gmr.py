"""Import GMR-retargeted motion (github.com/YanjieZe/GMR) and write clips in the same format.

GMR pickle: a dict with
- ``fps``: frame rate [Hz] (number);
- ``root_pos``: root (Trunk) position in the world [m], shape (T, 3);
- ``root_rot``: root orientation as **xyzw** quaternions (GMR converts MuJoCo's wxyz on save), shape (T, 4);
- ``dof_pos``: joint angles [rad], shape (T, n), in the robot XML's joint order;
- optional ``joint_names`` or ``dof_names``: the n names of ``dof_pos``'s columns. Without names, ``n`` must be
  23 and the order is GMR's ``booster_t1`` order, which is T1_serial (``t1.JOINT_NAMES``).
Other keys (``local_body_pos``, ``link_body_list``, ...) are ignored.

``.npz`` files carry the same keys (``fps`` a 0-d array, names as a string array).

Joints are remapped by name. Passive skate wheel joints (``Left_Wheel_0_Spin`` ...) are dropped: they are not
imitation targets. Any other name that is not a T1 joint, and any T1 joint that is missing, is an error unless
the caller lists it in ``drop_joints`` / ``fill_missing`` (missing joints then take ``t1.default_joint_pos``).
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from newton_skate.motion.clip import MotionClip
from newton_skate.robot import t1
from newton_skate.robot.skate import wheel_joint_names

REQUIRED_KEYS = ("fps", "root_pos", "root_rot", "dof_pos")
PASSIVE_JOINTS: tuple[str, ...] = (*wheel_joint_names("Left"), *wheel_joint_names("Right"))
"""Skate wheel joints: passive, never imitation targets."""


class MotionFormatError(ValueError):
    """A motion file is missing keys, has wrong shapes, non-finite values or unknown/missing joints."""


def _as_array(data: dict, key: str, path: str) -> np.ndarray:
    try:
        array = np.asarray(data[key], dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise MotionFormatError(f"{path}: '{key}' is not numeric ({err})") from err
    if not np.all(np.isfinite(array)):
        rows = np.unique(np.nonzero(~np.isfinite(array))[0]).tolist() if array.ndim else [0]
        raise MotionFormatError(f"{path}: '{key}' has non-finite values (frames {rows[:10]})")
    return array


def clip_from_gmr_dict(
    data: dict,
    *,
    source: str = "<dict>",
    drop_joints: tuple[str, ...] = (),
    fill_missing: tuple[str, ...] = (),
) -> MotionClip:
    """Convert a GMR motion dict (module docstring) to a ``MotionClip`` in T1_serial joint order."""
    if not isinstance(data, dict):
        raise MotionFormatError(f"{source}: expected a dict with keys {REQUIRED_KEYS}, got {type(data).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise MotionFormatError(f"{source}: missing key(s) {missing}; a GMR motion needs {list(REQUIRED_KEYS)}")
    fps = _as_array(data, "fps", source)
    if fps.size != 1 or float(fps) <= 0.0:
        raise MotionFormatError(f"{source}: 'fps' must be one positive number, got {data['fps']!r}")
    root_pos = _as_array(data, "root_pos", source)
    root_rot = _as_array(data, "root_rot", source)
    dof_pos = _as_array(data, "dof_pos", source)
    if dof_pos.ndim != 2 or dof_pos.shape[0] < 1:
        raise MotionFormatError(f"{source}: 'dof_pos' must have shape (T, n), got {dof_pos.shape}")
    num = dof_pos.shape[0]
    for key, array, width in (("root_pos", root_pos, 3), ("root_rot", root_rot, 4)):
        if array.shape != (num, width):
            raise MotionFormatError(f"{source}: '{key}' has shape {array.shape}, expected ({num}, {width}) "
                                    f"(T = {num} frames from dof_pos)")
    norms = np.linalg.norm(root_rot, axis=1)
    if np.any(norms < 1e-6):
        raise MotionFormatError(f"{source}: 'root_rot' has zero quaternions at frames "
                                f"{np.nonzero(norms < 1e-6)[0][:10].tolist()}")

    names_key = "joint_names" if "joint_names" in data else "dof_names" if "dof_names" in data else None
    if names_key is None:
        if dof_pos.shape[1] != len(t1.JOINT_NAMES):
            raise MotionFormatError(
                f"{source}: 'dof_pos' has {dof_pos.shape[1]} columns and no 'joint_names'/'dof_names'; without "
                f"names the booster_t1 GMR order of {len(t1.JOINT_NAMES)} joints is assumed")
        names = list(t1.JOINT_NAMES)
    else:
        names = [str(n) for n in np.asarray(data[names_key]).tolist()]
        if len(names) != dof_pos.shape[1]:
            raise MotionFormatError(f"{source}: '{names_key}' has {len(names)} names but 'dof_pos' has "
                                    f"{dof_pos.shape[1]} columns")
        if len(set(names)) != len(names):
            repeated = sorted({n for n in names if names.count(n) > 1})
            raise MotionFormatError(f"{source}: '{names_key}' repeats joint names {repeated}")
    unknown = [n for n in names if n not in t1.JOINT_NAMES and n not in PASSIVE_JOINTS and n not in drop_joints]
    if unknown:
        raise MotionFormatError(f"{source}: unknown joint(s) {unknown}; T1 joints are {', '.join(t1.JOINT_NAMES)} "
                                "(pass --drop-joints NAME ..., or drop_joints=... in Python, to ignore extra joints)")
    absent = [n for n in t1.JOINT_NAMES if n not in names and n not in fill_missing]
    if absent:
        raise MotionFormatError(f"{source}: missing T1 joint(s) {absent} (pass --fill-missing NAME ..., or "
                                "fill_missing=... in Python, to hold them at the default pose)")
    default = t1.default_joint_pos()
    joint_pos = np.empty((num, len(t1.JOINT_NAMES)))
    for i, name in enumerate(t1.JOINT_NAMES):
        joint_pos[:, i] = dof_pos[:, names.index(name)] if name in names else default[name]
    return MotionClip(float(fps), root_pos, root_rot / norms[:, None], joint_pos, source=source)


def load_motion(
    path: str | Path,
    *,
    drop_joints: tuple[str, ...] = (),
    fill_missing: tuple[str, ...] = (),
) -> MotionClip:
    """Load a GMR ``.pkl`` or an ``.npz`` with the same keys (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"motion file not found: {path}")
    suffix = path.suffix.lower()
    if suffix in (".pkl", ".pickle"):
        with path.open("rb") as handle:
            try:
                data = pickle.load(handle)
            except Exception as err:  # corrupt pickles raise many exception types
                raise MotionFormatError(f"{path}: not a readable pickle ({type(err).__name__}: {err})") from err
    elif suffix == ".npz":
        with np.load(path, allow_pickle=False) as archive:
            data = {key: archive[key] for key in archive.files}
    else:
        raise MotionFormatError(f"{path}: unsupported extension {suffix!r}; use a GMR .pkl or an .npz")
    return clip_from_gmr_dict(data, source=str(path), drop_joints=drop_joints, fill_missing=fill_missing)


def gmr_dict(clip: MotionClip) -> dict:
    """Return the GMR motion dict of ``clip`` (names included, GMR's optional keys as None)."""
    return {
        "fps": float(clip.fps),
        "root_pos": np.asarray(clip.root_pos, dtype=np.float64),
        "root_rot": np.asarray(clip.root_quat_xyzw, dtype=np.float64),
        "dof_pos": np.asarray(clip.joint_pos, dtype=np.float64),
        "joint_names": list(t1.JOINT_NAMES),
        "local_body_pos": None,
        "link_body_list": None,
    }


def write_gmr_pickle(clip: MotionClip, path: str | Path) -> Path:
    """Write ``clip`` as a GMR pickle that ``load_motion`` reads back exactly; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as handle:
        pickle.dump(gmr_dict(clip), handle, protocol=pickle.HIGHEST_PROTOCOL)
    return path


def write_motion_npz(clip: MotionClip, path: str | Path) -> Path:
    """Write ``clip`` as an ``.npz`` with the GMR keys (``fps``, ``root_pos``, ``root_rot``, ``dof_pos``,
    ``joint_names``); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = gmr_dict(clip)
    np.savez(path, fps=np.float64(data["fps"]), root_pos=data["root_pos"], root_rot=data["root_rot"],
             dof_pos=data["dof_pos"], joint_names=np.array(data["joint_names"]))
    return path

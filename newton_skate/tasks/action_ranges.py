"""Gait-specific action ranges from the gait's reference motion: ``python -m newton_skate.tasks.action_ranges``.

The paper scales the policy's joint targets "by gait-specific action ranges". Our rule (docs/decisions.md): the
range of joint j is the largest deviation of the reference motion from the action centre c_j (the default crouch,
or for a gait centred on its reference, the crouch + the mean reference offset, ``action_offsets_from_dataset``),

    scale_j = clip(ceil_to_step(max_t |q_ref,j(t) − c_j|), floor, ceiling)

taken as the larger of each left/right pair (the robot is symmetric; a seeded clip need not be), so one unit of
action (the actor's initial noise std) spans what the gait's demonstration uses of that joint.
``floor`` keeps balance authority on joints the demonstration hardly moves; ``ceiling`` keeps exploration noise
from throwing the robot over. The gait configs store the result (tasks/{pump,push}_glide.py) so a policy's
contract does not change silently with a rebuilt dataset; ``tests/tasks/test_task_configs.py`` checks that the
stored ranges still match the shipped datasets.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from newton_skate.robot import t1

RANGE_FLOOR = 0.1
"""Smallest action range [rad per unit action]."""
RANGE_CEILING = 0.6
"""Largest action range [rad per unit action]."""
RANGE_STEP = 0.05
"""Ranges are rounded up to a multiple of this [rad] (stable under small dataset changes)."""


OFFSET_STEP = 0.01
"""Action offsets are rounded to a multiple of this [rad]."""


def _controlled_joint_pos(path: str | Path) -> dict[str, np.ndarray]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"motion dataset {path} does not exist")
    with np.load(path) as data:
        names = [str(n) for n in data["joint_names"]]
        joint_pos = np.asarray(data["joint_pos"], dtype=np.float64)
    missing = [n for n in t1.CONTROLLED_JOINTS if n not in names]
    if missing:
        raise KeyError(f"{path}: dataset has no joint(s) {missing}")
    return {n: joint_pos[:, names.index(n)] for n in t1.CONTROLLED_JOINTS}


def action_offsets_from_dataset(path: str | Path, *, step: float = OFFSET_STEP) -> tuple[float, ...]:
    """Return the action centre's offset from the default crouch per controlled joint: the mean reference pose
    minus the crouch, rounded to ``step`` (docs/decisions.md, "Actions centred on the gait").

    Raises:
        FileNotFoundError: ``path`` does not exist.
        KeyError: the dataset lacks a controlled joint.
    """
    joint_pos, default = _controlled_joint_pos(path), t1.default_joint_pos()
    return tuple(round(round(float(joint_pos[n].mean() - default[n]) / step) * step, 4) + 0.0
                 for n in t1.CONTROLLED_JOINTS)


def action_ranges_from_dataset(
    path: str | Path, *, offsets: tuple[float, ...] | None = None, floor: float = RANGE_FLOOR,
    ceiling: float = RANGE_CEILING, step: float = RANGE_STEP,
) -> tuple[float, ...]:
    """Return the action range of every controlled joint (``t1.CONTROLLED_JOINTS`` order) from a dataset ``.npz``:
    the largest deviation of the reference from the action centre (default crouch + ``offsets``, None: zeros).

    Raises:
        FileNotFoundError: ``path`` does not exist.
        KeyError: the dataset lacks a controlled joint.
    """
    joint_pos, default = _controlled_joint_pos(path), t1.default_joint_pos()
    offset = dict(zip(t1.CONTROLLED_JOINTS, offsets or (0.0,) * len(t1.CONTROLLED_JOINTS), strict=True))
    deviation = {n: float(np.abs(joint_pos[n] - default[n] - offset[n]).max()) for n in t1.CONTROLLED_JOINTS}
    ranges = []
    for name in t1.CONTROLLED_JOINTS:
        mirror = name.replace("Left_", "Right_") if name.startswith("Left_") else name.replace("Right_", "Left_")
        largest = max(deviation[name], deviation.get(mirror, 0.0))
        rounded = math.ceil(round(largest / step, 6)) * step
        ranges.append(round(min(max(rounded, floor), ceiling), 4))
    return tuple(ranges)


def write_ranges_into_config(gait: str, ranges: tuple[float, ...], name: str = "ACTION_RANGES") -> Path:
    """Rewrite the ``<GAIT>_<name>`` tuple in ``newton_skate/tasks/<gait>_glide.py``; return the file."""
    import re

    path = Path(__file__).with_name(f"{gait}_glide.py")
    text = path.read_text(encoding="utf-8")
    v = [repr(float(x)) for x in ranges]
    body = (
        "(\n    " + ", ".join(v[:8]) + ",  # arms: shoulder pitch/roll, elbow pitch/yaw, left then right\n    "
        + v[8] + ",  # waist\n    "
        + ", ".join(v[9:15]) + ",  # left leg: hip pitch/roll/yaw, knee, ankle pitch/roll\n    "
        + ", ".join(v[15:21]) + ",  # right leg\n)"
    )
    pattern = re.compile(r"(" + gait.upper() + "_" + name + r": tuple\[float, \.\.\.\] = )\(\n.*?\n\)", re.S)
    new, count = pattern.subn(lambda m: m.group(1) + body, text)
    if count != 1:
        raise ValueError(f"{path}: no {gait.upper()}_{name} tuple to rewrite")
    path.write_text(new, encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> None:
    """Print the ranges of a gait's shipped dataset (``--write``: store them in the gait's config)."""
    from newton_skate import REPO_ROOT
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.tasks.action_ranges",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=sorted(GAITS), required=True)
    parser.add_argument("--write", action="store_true", help="store the ranges in newton_skate/tasks/<gait>_glide.py")
    args = parser.parse_args(argv)
    cfg = GAITS[args.gait]()
    path = REPO_ROOT / cfg.amp.motion_file
    # a gait centred on its reference (offset set in its config) gets a fresh centre; the crouch stays the crouch
    offsets = action_offsets_from_dataset(path) if cfg.actions.offset is not None else None
    ranges = action_ranges_from_dataset(path, offsets=offsets)
    for k, (name, value) in enumerate(zip(t1.CONTROLLED_JOINTS, ranges, strict=True)):
        print(f"{name:22s} range {value:.2f}" + (f"  offset {offsets[k]:+.2f}" if offsets else ""))
    print(repr(ranges))
    if args.write:
        if offsets is not None:
            write_ranges_into_config(args.gait, offsets, name="ACTION_OFFSET")
        print(f"wrote {write_ranges_into_config(args.gait, ranges)}")


if __name__ == "__main__":
    main()

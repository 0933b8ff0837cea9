"""Gait-specific action ranges from the gait's reference motion: ``python -m newton_skate.tasks.action_ranges``.

The paper scales the policy's joint targets "by gait-specific action ranges". Our rule (docs/decisions.md): the
range of joint j is the largest deviation of the reference motion from the default crouch,

    scale_j = clip(ceil_to_step(max_t |q_ref,j(t) − q_default,j|), floor, ceiling)

taken as the larger of each left/right pair (the robot is symmetric; a seeded clip need not be), so one unit of action (the actor's initial noise std) spans what the gait's demonstration uses of that joint.
``floor`` keeps balance authority on joints the demonstration hardly moves; ``ceiling`` keeps exploration noise
from throwing the robot over. The gait configs store the result (tasks/{pump,push}_glide.py) so a policy's
contract does not change silently with a rebuilt dataset; ``tests/test_task_configs.py`` checks that the stored
ranges still match the shipped datasets.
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


def action_ranges_from_dataset(
    path: str | Path, *, floor: float = RANGE_FLOOR, ceiling: float = RANGE_CEILING, step: float = RANGE_STEP
) -> tuple[float, ...]:
    """Return the action range of every controlled joint (``t1.CONTROLLED_JOINTS`` order) from a dataset ``.npz``.

    Raises:
        FileNotFoundError: ``path`` does not exist.
        KeyError: the dataset lacks a controlled joint.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"motion dataset {path} does not exist")
    with np.load(path) as data:
        names = [str(n) for n in data["joint_names"]]
        joint_pos = np.asarray(data["joint_pos"], dtype=np.float64)
    missing = [n for n in t1.CONTROLLED_JOINTS if n not in names]
    if missing:
        raise KeyError(f"{path}: dataset has no joint(s) {missing}")
    default = t1.default_joint_pos()
    deviation = {n: float(np.abs(joint_pos[:, names.index(n)] - default[n]).max()) for n in t1.CONTROLLED_JOINTS}
    ranges = []
    for name in t1.CONTROLLED_JOINTS:
        mirror = name.replace("Left_", "Right_") if name.startswith("Left_") else name.replace("Right_", "Left_")
        largest = max(deviation[name], deviation.get(mirror, 0.0))
        rounded = math.ceil(round(largest / step, 6)) * step
        ranges.append(round(min(max(rounded, floor), ceiling), 4))
    return tuple(ranges)


def write_ranges_into_config(gait: str, ranges: tuple[float, ...]) -> Path:
    """Rewrite the ``<GAIT>_ACTION_RANGES`` tuple in ``newton_skate/tasks/<gait>_glide.py``; return the file."""
    import re

    path = Path(__file__).with_name(f"{gait}_glide.py")
    text = path.read_text(encoding="utf-8")
    v = [repr(float(x)) for x in ranges]
    body = (
        "(\n    " + ", ".join(v[:8]) + ",  # arms: shoulder pitch/roll, elbow pitch/yaw, left then right\n    "
        + v[8] + ",  # waist\n    " + ", ".join(v[9:15]) + ",  # left leg: hip pitch/roll/yaw, knee, ankle pitch/roll\n    "
        + ", ".join(v[15:21]) + ",  # right leg\n)"
    )
    pattern = re.compile(r"(" + gait.upper() + r"_ACTION_RANGES: tuple\[float, \.\.\.\] = )\(\n.*?\n\)", re.S)
    new, count = pattern.subn(lambda m: m.group(1) + body, text)
    if count != 1:
        raise ValueError(f"{path}: no {gait.upper()}_ACTION_RANGES tuple to rewrite")
    path.write_text(new, encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> None:
    """Print the ranges of a gait's shipped dataset (``--write``: store them in the gait's config)."""
    from newton_skate import REPO_ROOT
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.tasks.action_ranges", description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=sorted(GAITS), required=True)
    parser.add_argument("--write", action="store_true", help="store the ranges in newton_skate/tasks/<gait>_glide.py")
    args = parser.parse_args(argv)
    cfg = GAITS[args.gait]()
    ranges = action_ranges_from_dataset(REPO_ROOT / cfg.amp.motion_file)
    for name, value in zip(t1.CONTROLLED_JOINTS, ranges, strict=True):
        print(f"{name:22s} {value:.2f}")
    print(repr(ranges))
    if args.write:
        print(f"wrote {write_ranges_into_config(args.gait, ranges)}")


if __name__ == "__main__":
    main()

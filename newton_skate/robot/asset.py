"""The USD asset's names, shared by its writer (``usd/author.py``) and its readers (``sim/model.py``,
``usd/inspect.py``, ``robot/asset_check.py``).

The names live here, below both sides, so that the simulator reads the asset without importing its author. This
module imports nothing (the MuJoCo runner reaches it through ``usd/author.py`` and must not reach Warp).
"""

ROOT_PATH = "/T1Skate"
"""The asset's default prim (articulation bodies below it, joints under ``{ROOT_PATH}/Joints``)."""
VARIANT_SET = "wheelModel"
"""Variant set on the root prim: one variant per wheel collision model (``slices_9``, ``sphere``, ...)."""
BARREL_RADIUS_ATTR = "newtonSkate:barrelRadius"
"""Custom attribute of a barrel wheel's cylinder: the crowned barrel's radius [m]."""
WHEEL_SHAPE_PREFIX = "wheel_collision"
"""Name prefix of every wheel collision shape (what the simulator counts as a wheel contact)."""

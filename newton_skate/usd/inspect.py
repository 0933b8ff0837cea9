"""Inspect and validate an authored skater asset.

``inspect_asset`` reads the stage with plain UsdPhysics (no Newton), converts USD's per-degree units back to
SI, and collects every problem it finds; ``AssetError`` lists them, each naming the prim. With ``load=True``
the asset is also imported into Newton and the model counts are reported.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from pxr import Usd, UsdPhysics, UsdShade

from newton_skate.robot.asset import BARREL_RADIUS_ATTR, ROOT_PATH, VARIANT_SET
from newton_skate.robot.skate import WheelModel

RAD_PER_DEG = math.pi / 180.0


class AssetError(ValueError):
    """The asset is malformed; the message lists each problem with its prim path."""


class UnknownVariantError(AssetError):
    """The asset has no variant of the requested wheel model (a bad argument, not a bad file)."""


def _spelled_like(variant: str, names: list[str]) -> list[str]:
    """``names`` (``slices_9``) in the user's spelling (``slices:9`` when they typed a colon), slices by count."""
    spelled = [n.replace("_", ":") if ":" in variant else n for n in names]

    def order(name: str) -> tuple[int, int, str]:
        count = name[len("slices") + 1:]
        return (0, int(count), name) if name.startswith("slices") and count.isdigit() else (1, 0, name)

    return sorted(spelled, key=order)


@dataclass
class BodyInfo:
    """One rigid body as authored."""

    path: str
    mass: float | None
    shapes: Counter = field(default_factory=Counter)


@dataclass
class JointInfo:
    """One joint as authored, in SI units."""

    path: str
    kind: str
    body0: str
    body1: str
    axis: str = ""
    lower: float | None = None
    """[rad]"""
    upper: float | None = None
    """[rad]"""
    stiffness: float | None = None
    """Drive kp [N·m/rad]; ``None`` for a passive joint."""
    damping: float | None = None
    """Drive kd [N·m·s/rad]."""
    passive_damping: float | None = None
    """``newton:damping`` [N·m·s/rad]."""


@dataclass
class AssetReport:
    """What ``inspect`` prints."""

    path: Path
    variant: str
    variants: list[str]
    articulation_root: str | None
    bodies: list[BodyInfo]
    joints: list[JointInfo]
    materials: dict[str, float]
    contact_gaps: set[float]
    model_counts: dict[str, int] | None = None

    @property
    def total_mass(self) -> float:
        """Sum of authored body masses [kg]."""
        return sum(b.mass or 0.0 for b in self.bodies)

    def format(self) -> str:
        """Render the report as text."""
        lines = [f"asset {self.path}  variant {VARIANT_SET}={self.variant}  (available: {', '.join(self.variants)})"]
        lines.append(f"articulation root: {self.articulation_root}")
        lines.append(f"bodies ({len(self.bodies)}), total mass {self.total_mass:.4f} kg:")
        for b in self.bodies:
            shapes = ", ".join(f"{n}×{k}" for k, n in sorted(b.shapes.items())) or "no collision"
            lines.append(f"  {b.path.rsplit('/', 1)[-1]:<22} {b.mass:9.4f} kg   {shapes}")
        driven = [j for j in self.joints if j.stiffness is not None]
        lines.append(f"joints ({len(self.joints)}; {len(driven)} driven):")
        for j in self.joints:
            name = j.path.rsplit("/", 1)[-1]
            if j.kind != "revolute":
                lines.append(f"  {name:<26} {j.kind}")
                continue
            limits = (
                f"[{j.lower:+.3f}, {j.upper:+.3f}] rad" if j.lower is not None and j.upper is not None else "continuous"
            )
            if j.stiffness is not None:
                mode = f"driven kp {j.stiffness:g} N·m/rad, kd {j.damping:g} N·m·s/rad"
            else:
                mode = f"passive, damping {j.passive_damping or 0.0:g} N·m·s/rad"
            lines.append(f"  {name:<26} revolute {j.axis}  {limits:<22} {mode}")
        lines.append(
            "materials: " + ", ".join(f"{k.rsplit('/', 1)[-1]} (friction {v:g})" for k, v in self.materials.items())
        )
        lines.append(f"contact gap(s): {sorted(self.contact_gaps)}")
        if self.model_counts:
            lines.append("Newton model: " + ", ".join(f"{k} {v}" for k, v in self.model_counts.items()))
        return "\n".join(lines)


def _float_attr(prim: Usd.Prim, name: str) -> float | None:
    attr = prim.GetAttribute(name)
    return float(attr.Get()) if attr and attr.HasAuthoredValue() else None


def inspect_asset(path: Path | str, variant: str | None = None, *, load: bool = False) -> AssetReport:
    """Read and validate the asset; raise ``AssetError`` listing every problem (prim path + what is wrong)."""
    path = Path(path)
    if not path.exists():
        raise AssetError(f"{path}: file not found")
    try:
        stage = Usd.Stage.Open(str(path))
    except Exception as error:  # pxr raises Tf.ErrorException with the parser message
        from newton_skate.cli import pxr_error_summary

        raise AssetError(f"{path}: not a readable USD layer ({pxr_error_summary(str(error))})") from error
    if stage is None:
        raise AssetError(f"{path}: not a readable USD layer")
    root = stage.GetDefaultPrim() or stage.GetPrimAtPath(ROOT_PATH)
    if not root or not root.IsValid():
        raise AssetError(f"{path}: no default prim (expected {ROOT_PATH})")
    variants: list[str] = []
    selected = ""
    if root.GetVariantSets().HasVariantSet(VARIANT_SET):
        vset = root.GetVariantSets().GetVariantSet(VARIANT_SET)
        variants = list(vset.GetVariantNames())
        if variant is not None:
            try:
                wanted = WheelModel.parse(variant).variant_name if ":" in variant else variant
            except ValueError:
                wanted = None
            if wanted not in variants:
                raise UnknownVariantError(f"{root.GetPath()}: unknown variant {variant!r} of {VARIANT_SET} (have "
                                          f"{', '.join(_spelled_like(variant, variants))})")
            vset.SetVariantSelection(wanted)
        selected = vset.GetVariantSelection()
    elif variant is not None:
        raise AssetError(f"{root.GetPath()}: has no variant set {VARIANT_SET!r}, cannot select {variant!r}")

    problems: list[str] = []
    bodies: dict[str, BodyInfo] = {}
    joints: list[JointInfo] = []
    materials: dict[str, float] = {}
    gaps: set[float] = set()
    articulation_root = None
    for prim in stage.Traverse():
        path_str = str(prim.GetPath())
        if prim.HasAPI(UsdPhysics.ArticulationRootAPI):
            if articulation_root is not None:
                problems.append(f"{path_str}: second ArticulationRootAPI (first on {articulation_root})")
            articulation_root = path_str
        if prim.HasAPI(UsdPhysics.RigidBodyAPI):
            mass = None
            if not prim.HasAPI(UsdPhysics.MassAPI):
                problems.append(f"{path_str}: rigid body without MassAPI (missing mass)")
            else:
                mass = _float_attr(prim, "physics:mass")
                if mass is None or mass <= 0.0:
                    problems.append(f"{path_str}: MassAPI without a positive authored physics:mass")
                elif not prim.GetAttribute("physics:diagonalInertia").HasAuthoredValue():
                    problems.append(f"{path_str}: MassAPI without authored physics:diagonalInertia")
            bodies[path_str] = BodyInfo(path_str, mass)
        if prim.HasAPI(UsdPhysics.MaterialAPI):
            materials[path_str] = _float_attr(prim, "physics:dynamicFriction") or 0.0
    for prim in stage.Traverse():
        if prim.HasAPI(UsdPhysics.CollisionAPI):
            owner = prim.GetParent()
            while owner and str(owner.GetPath()) not in bodies and owner.GetPath() != root.GetPath():
                owner = owner.GetParent()
            kind = prim.GetTypeName().lower()
            if kind == "cylinder" and prim.GetAttribute(BARREL_RADIUS_ATTR).HasAuthoredValue():
                kind = "barrel"
            if owner and str(owner.GetPath()) in bodies:
                bodies[str(owner.GetPath())].shapes[kind] += 1
            else:
                problems.append(f"{prim.GetPath()}: collision shape outside any rigid body")
            gap = _float_attr(prim, "newton:contactGap")
            gaps.add(gap if gap is not None else float("-inf"))
            bound = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial(materialPurpose="physics")[0]
            if not bound:
                problems.append(f"{prim.GetPath()}: collision shape without a physics material")
        if prim.IsA(UsdPhysics.Joint):
            joints.append(_read_joint(prim, bodies, problems))
    if articulation_root is None:
        problems.append(f"{root.GetPath()}: no prim carries UsdPhysics.ArticulationRootAPI")
    if problems:
        raise AssetError(f"{path}: {len(problems)} problem(s):\n  " + "\n  ".join(problems))
    report = AssetReport(path, selected, variants, articulation_root, list(bodies.values()), joints, materials, gaps)
    if load:
        report.model_counts = _newton_counts(path, selected)
    return report


def _read_joint(prim: Usd.Prim, bodies: dict[str, BodyInfo], problems: list[str]) -> JointInfo:
    path = str(prim.GetPath())
    joint = UsdPhysics.Joint(prim)
    targets = [joint.GetBody0Rel().GetTargets(), joint.GetBody1Rel().GetTargets()]
    ends = []
    for label, target in zip(("body0", "body1"), targets, strict=True):
        if len(target) != 1:
            problems.append(f"{path}: {label} must target exactly one body, has {len(target)}")
            ends.append("")
            continue
        if str(target[0]) not in bodies:
            problems.append(f"{path}: {label} {target[0]} is not a rigid body of the articulation")
        ends.append(str(target[0]))
    if prim.IsA(UsdPhysics.FixedJoint):
        return JointInfo(path, "fixed", *ends)
    if not prim.IsA(UsdPhysics.RevoluteJoint):
        problems.append(f"{path}: unsupported joint type {prim.GetTypeName()}")
        return JointInfo(path, prim.GetTypeName(), *ends)
    revolute = UsdPhysics.RevoluteJoint(prim)
    info = JointInfo(path, "revolute", *ends, axis=str(revolute.GetAxisAttr().Get()))
    lower, upper = _float_attr(prim, "physics:lowerLimit"), _float_attr(prim, "physics:upperLimit")
    if lower is not None and upper is not None and math.isfinite(lower) and math.isfinite(upper):
        info.lower, info.upper = lower * RAD_PER_DEG, upper * RAD_PER_DEG
        if info.lower > info.upper:
            problems.append(f"{path}: lower limit {info.lower:.3f} rad above upper {info.upper:.3f} rad")
    drives = [s for s in prim.GetAppliedSchemas() if s.startswith("PhysicsDriveAPI:")]
    for schema in drives:
        instance = schema.split(":", 1)[1]
        if instance != "angular":
            problems.append(
                f"{path}: DriveAPI:{instance} is not read by Newton for a revolute joint (only 'angular' is)"
            )
    if "PhysicsDriveAPI:angular" in drives:
        drive = UsdPhysics.DriveAPI(prim, "angular")
        stiffness, damping = drive.GetStiffnessAttr().Get(), drive.GetDampingAttr().Get()
        info.stiffness = float(stiffness or 0.0) / RAD_PER_DEG  # USD: per degree
        info.damping = float(damping or 0.0) / RAD_PER_DEG
    passive = _float_attr(prim, "newton:damping")
    info.passive_damping = passive / RAD_PER_DEG if passive is not None else None
    return info


def _newton_counts(path: Path, variant: str) -> dict[str, int]:
    from newton_skate.sim.model import build_model

    model, _ = build_model(1, WheelModel.parse(variant), device="cpu", usd_path=path)
    return {
        "bodies": model.body_count,
        "joints": model.joint_count,
        "dofs": model.joint_dof_count,
        "shapes": model.shape_count,
        "worlds": model.world_count,
    }

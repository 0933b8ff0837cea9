"""Whole-body inverse kinematics of the T1 by damped least squares on the NumPy FK, batched over frames.

Why not ``newton.ik``: Newton's IK (``IKSolver`` with LM/L-BFGS on Warp) works on a ``newton.Model``, which
would tie offline motion preparation to the USD stage and the simulator (owned elsewhere, and needing Warp
module builds on every CPU-only run), and its objectives would be evaluated on a different kinematics code
than the one the filters and the AMP key points use here. The problem is small (6 floating-base + 23 joint
variables, 4 pose tasks per frame) and all frames are independent, so one batched ``np.linalg.solve`` per
iteration on the same FK (``kinematics.py``) is fast enough (about 2 s for 1000 frames × 60 iterations on
one CPU core, with residuals below 0.1 mm / 0.1 mrad for the synthesized gaits) and exactly consistent with
everything downstream.

Method: minimise ``Σ_k w_k |e_k|² + w_post |q - q_nom|²`` over the floating base (world-frame position and
rotation increments) and the free joints. Each iteration solves ``(JᵀWJ + λI) δ = JᵀW e`` with analytic
Jacobians (revolute column: ``[a × (x - o); a]``), applies ``δ`` and clips joints to the URDF limits
(projected DLS).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from newton_skate.motion.kinematics import forward_kinematics, kinematic_tree
from newton_skate.robot import t1

LEG_JOINTS: tuple[str, ...] = tuple(n for n in t1.JOINT_NAMES if "Hip" in n or "Knee" in n or "Ankle" in n)
"""The 12 leg joints, the IK's default free joints (arms, waist and head follow the synthesizer directly)."""


@dataclass
class PoseTask:
    """A world pose target for one link: position [T, 3] and rotation [T, 3, 3] (either may be None)."""

    link: str
    position: np.ndarray | None
    rotation: np.ndarray | None
    position_weight: float = 1.0
    rotation_weight: float = 0.3
    """Weight per radian, relative to the position weight per metre."""


@dataclass(kw_only=True)
class IKSettings:
    """Damped-least-squares settings."""

    iterations: int = 60
    damping: float = 1e-4
    """Levenberg damping λ."""
    posture_weight: float = 1e-5
    """Pull of the free joints toward the initial guess (resolves redundancy)."""
    free_joints: tuple[str, ...] = field(default=LEG_JOINTS)
    move_base: bool = True
    """Let the floating base move; otherwise only the free joints do."""
    limit_fraction: float = 1.0
    """Clip the free joints to this centred fraction of their URDF range (0.9: the env's soft limits)."""


@dataclass
class IKResult:
    """Solved root pose, joints and the largest remaining task errors."""

    root_pos: np.ndarray
    """[m], shape [T, 3]."""
    root_quat_xyzw: np.ndarray
    """Shape [T, 4]."""
    joint_pos: np.ndarray
    """[rad], shape [T, 23]."""
    max_position_error: float
    """Largest position-task error over frames and tasks [m]."""
    max_rotation_error: float
    """Largest rotation-task error [rad]."""


def _ancestor_mask() -> np.ndarray:
    """mask[k, m] = link m is link k or one of its ancestors, shape [L, L]."""
    tree = kinematic_tree()
    num = len(tree.link_names)
    mask = np.zeros((num, num), dtype=bool)
    for k in range(num):
        m = k
        while m >= 0:
            mask[k, m] = True
            m = tree.parent[m]
    return mask


def _skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices of vectors [..., 3], shape [..., 3, 3]."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def solve_ik(
    tasks: list[PoseTask],
    root_pos: np.ndarray,
    root_quat_xyzw: np.ndarray,
    joint_pos: np.ndarray,
    *,
    settings: IKSettings | None = None,
) -> IKResult:
    """Solve the pose tasks from the initial guess (root pose [T,3]/[T,4], joints [T,23]); see module docstring."""
    settings = settings or IKSettings()
    tree = kinematic_tree()
    ancestors = _ancestor_mask()
    free = np.array(t1.joint_indices(settings.free_joints))
    # Link driven by each free joint (tree order), to pick its world axis and origin.
    free_links = np.array([int(np.nonzero(tree.joint_index == j)[0][0]) for j in free])
    lower = np.array([t1.JOINTS[j].lower for j in free])
    upper = np.array([t1.JOINTS[j].upper for j in free])
    margin = 0.5 * (1.0 - settings.limit_fraction) * (upper - lower)
    lower, upper = lower + margin, upper - margin

    root_pos = np.array(root_pos, dtype=np.float64)
    root_rot = Rotation.from_quat(root_quat_xyzw)
    q = np.array(joint_pos, dtype=np.float64)
    q_nominal = q[:, free].copy()
    num_frames = q.shape[0]
    num_base = 6 if settings.move_base else 0
    num_vars = num_base + len(free)

    def residuals(state):
        """Stack task Jacobians [T, m, n], errors [T, m], row weights [m] and the worst errors."""
        rows_j, rows_e, rows_w = [], [], []
        pos_err, rot_err = [0.0], [0.0]
        axes_w = np.einsum("tlij,lj->tli", state.link_rot[:, free_links], tree.axis[free_links])
        origins = state.link_pos[:, free_links]
        for task in tasks:
            k = tree.link_index(task.link)
            on_chain = ancestors[k, free_links].astype(float)  # [F]
            x = state.link_pos[:, k]
            if task.position is not None:
                jac = np.zeros((num_frames, 3, num_vars))
                if num_base:
                    jac[:, :, 0:3] = np.eye(3)
                    jac[:, :, 3:6] = -_skew(x - state.link_pos[:, 0])
                lin = np.cross(axes_w, x[:, None, :] - origins) * on_chain[None, :, None]  # [T, F, 3]
                jac[:, :, num_base:] = lin.transpose(0, 2, 1)
                err = task.position - x
                pos_err.append(float(np.linalg.norm(err, axis=-1).max()))
                rows_j.append(jac), rows_e.append(err), rows_w.append(np.full(3, task.position_weight))
            if task.rotation is not None:
                jac = np.zeros((num_frames, 3, num_vars))
                if num_base:
                    jac[:, :, 3:6] = np.eye(3)
                jac[:, :, num_base:] = (axes_w * on_chain[None, :, None]).transpose(0, 2, 1)
                err = Rotation.from_matrix(task.rotation @ state.link_rot[:, k].transpose(0, 2, 1)).as_rotvec()
                rot_err.append(float(np.linalg.norm(err, axis=-1).max()))
                rows_j.append(jac), rows_e.append(err), rows_w.append(np.full(3, task.rotation_weight))
        return (np.concatenate(rows_j, axis=1), np.concatenate(rows_e, axis=1), np.concatenate(rows_w),
                max(pos_err), max(rot_err))

    for _ in range(settings.iterations):
        state = forward_kinematics(root_pos, root_rot.as_quat(), q)
        jac, err, weight, _, _ = residuals(state)

        def step(jac, weight=weight, err=err):
            """The damped least-squares step for Jacobians [T, m, n]."""
            jtw = jac.transpose(0, 2, 1) * weight[None, None, :]
            lhs = jtw @ jac + settings.damping * np.eye(num_vars)
            rhs = np.einsum("tvm,tm->tv", jtw, err)
            # Posture: w_post |q_free - q_nom|² adds w_post I and w_post (q_nom - q) to the normal equations.
            lhs[:, num_base:, num_base:] += settings.posture_weight * np.eye(len(free))
            rhs[:, num_base:] += settings.posture_weight * (q_nominal - q[:, free])
            return np.linalg.solve(lhs, rhs[..., None])[..., 0]

        delta = step(jac)
        # Active set: a joint at a bound that the step pushes further out is frozen for this step (its Jacobian
        # column zeroed), so the other joints and the base take up its share instead of being undone by the clip.
        target = q[:, free] + delta[:, num_base:]
        blocked = ((target < lower) & (q[:, free] <= lower + 1e-9)) | ((target > upper) & (q[:, free] >= upper - 1e-9))
        if blocked.any():
            jac = jac.copy()
            jac[:, :, num_base:] *= ~blocked[:, None, :]
            delta = step(jac)
            delta[:, num_base:] *= ~blocked
        if num_base:
            root_pos = root_pos + delta[:, 0:3]
            root_rot = Rotation.from_rotvec(delta[:, 3:6]) * root_rot
        q[:, free] = np.clip(q[:, free] + delta[:, num_base:], lower, upper)

    state = forward_kinematics(root_pos, root_rot.as_quat(), q)
    _, _, _, pos_err, rot_err = residuals(state)
    return IKResult(root_pos, root_rot.as_quat(), q, pos_err, rot_err)

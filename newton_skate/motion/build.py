"""The motion pipeline end to end: synthesize or import → process → AMP dataset file.

Without ``--source`` a gait's dataset is synthesized as *sessions* (``sessions.py``): each stands still, starts
from rest, glides at several speeds joined by smooth accelerations, slows down and stops, so the dataset covers
the whole command range (Pump Glide 0-0.7 m/s, denser below 0.3 m/s; Push Glide 0-2 m/s, each session also
mirrored left/right) including zero speed. ``--source`` imports GMR files instead, or as well with
``--with-synth``. Each clip is processed on its own and becomes its own segment(s), so AMP windows never join
two clips.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from newton_skate.motion.clip import MotionClip
from newton_skate.motion.dataset import default_dataset_path, save_dataset
from newton_skate.motion.gmr import load_motion
from newton_skate.motion.process import ProcessedMotion, ProcessSettings, format_report, process_clip
from newton_skate.motion.profile import SpeedProfile, Variation
from newton_skate.motion.sessions import (
    PumpSessionParams,
    PushSessionParams,
    mirror_clip,
    synthesize_pump_session,
    synthesize_push_session,
)
from newton_skate.tasks import pump_glide, push_glide

PUMP_SESSIONS: tuple[tuple[tuple[tuple[float, float], ...], float], ...] = (
    # (plateaus (speed m/s, hold s), peak acceleration m/s²); dense below 0.3 m/s, every one starts and ends
    # standing; the last is close to the task's profile (stand, one speed, stop).
    (((0.0, 2.5), (0.1, 2.0), (0.2, 2.0), (0.3, 2.0), (0.15, 1.5), (0.0, 2.0)), 0.15),
    (((0.0, 2.0), (0.3, 2.0), (0.5, 2.0), (0.7, 2.5), (0.0, 2.5)), 0.2),
    (((0.0, 2.0), (0.4, 3.0), (0.25, 2.0), (0.05, 1.5), (0.0, 2.0)), 0.25),
    (((0.0, 2.0), (0.65, 3.0), (0.35, 2.0), (0.0, 2.5)), 0.2),
)
"""Pump Glide sessions of the committed dataset (0-0.7 m/s)."""
PUSH_SESSIONS: tuple[tuple[tuple[tuple[float, float], ...], float], ...] = (
    (((0.0, 2.0), (0.5, 2.0), (1.0, 2.0), (0.3, 1.5), (0.0, 2.0)), 0.5),
    (((0.0, 1.5), (1.3, 2.0), (2.0, 2.5), (0.0, 2.0)), 0.6),
)
"""Push Glide sessions of the committed dataset (0-2 m/s); each is also shipped mirrored left/right."""
DATASET_SEED = 2026
"""Seed of the first session's variation; session k uses DATASET_SEED + k (mirrors reuse their original's)."""


def _pump_sessions() -> list[PumpSessionParams]:
    return [PumpSessionParams(profile=SpeedProfile(plateaus=plateaus, accel=accel),
                              variation=Variation(seed=DATASET_SEED + k))
            for k, (plateaus, accel) in enumerate(PUMP_SESSIONS)]


def _push_sessions() -> list[PushSessionParams]:
    return [PushSessionParams(profile=SpeedProfile(plateaus=plateaus, accel=accel),
                              variation=Variation(seed=DATASET_SEED + k), first_side=k % 2)
            for k, (plateaus, accel) in enumerate(PUSH_SESSIONS)]


@dataclass(frozen=True, kw_only=True)
class DatasetRecipe:
    """How a gait's committed dataset is synthesized: its sessions, their synthesizer, whether each is mirrored."""

    sessions: Callable[[], list]
    """Synthesis parameters of every session."""
    synthesize: Callable[..., MotionClip]
    """Session parameters → clip."""
    mirrored: bool
    """Also ship each session mirrored left/right (an alternating gait has two sides)."""


DATASET_RECIPES = {
    pump_glide.NAME: DatasetRecipe(sessions=_pump_sessions, synthesize=synthesize_pump_session, mirrored=False),
    push_glide.NAME: DatasetRecipe(sessions=_push_sessions, synthesize=synthesize_push_session, mirrored=True),
}
"""Gait key → dataset recipe (code, not configuration: tests/tasks/test_registry.py checks the keys are exactly
``newton_skate.tasks.GAITS``'s)."""


def _recipe(gait: str) -> DatasetRecipe:
    if gait not in DATASET_RECIPES:
        raise KeyError(f"unknown gait {gait!r}; choose one of {sorted(DATASET_RECIPES)}")
    return DATASET_RECIPES[gait]


def session_params(gait: str) -> list[PumpSessionParams | PushSessionParams]:
    """Synthesis parameters of every session of the committed dataset of ``gait``."""
    return _recipe(gait).sessions()


def synthesized_clips(gait: str, session_overrides: dict | None = None) -> list[MotionClip]:
    """Synthesize the sessions of the committed dataset of ``gait`` (Push: each also mirrored left/right), with
    ``session_overrides`` (field → value of the gait's session parameters, e.g. ``{"push_driven_speed": True}``)
    applied to every session."""
    recipe = _recipe(gait)
    sessions = recipe.sessions()
    if session_overrides:
        known = {f.name for f in dataclasses.fields(sessions[0])}
        unknown = sorted(set(session_overrides) - known)
        if unknown:
            raise ValueError(f"{gait} sessions have no parameter(s) {unknown}; "
                             f"{type(sessions[0]).__name__} has {sorted(known)}")
        sessions = [dataclasses.replace(params, **session_overrides) for params in sessions]
    clips = []
    for params in sessions:
        plateaus = ", ".join(f"{v:g}/{h:g}s" for v, h in params.profile.plateaus)
        clip = recipe.synthesize(params)
        clip.source = f"synth:{gait}-session(seed={params.variation.seed}, accel={params.profile.accel:g}, {plateaus})"
        clips.append(clip)
        if recipe.mirrored:
            clips.append(mirror_clip(clip))
    return clips


def concatenate_motions(motions: list[ProcessedMotion]) -> ProcessedMotion:
    """Join processed motions; segment ids are renumbered so every clip keeps its own segments."""
    if len({m.fps for m in motions}) != 1:
        raise ValueError(f"cannot join motions at different rates {[m.fps for m in motions]}")
    offsets = np.cumsum([0] + [int(m.segment_ids.max()) + 1 if len(m.segment_ids) else 0 for m in motions])
    fields = ("root_pos", "root_quat_xyzw", "root_lin_vel_w", "root_ang_vel_w", "joint_pos", "joint_vel",
              "key_points_w", "frame_index")
    joined = {f: np.concatenate([getattr(m, f) for m in motions]) for f in fields}
    joined["segment_ids"] = np.concatenate([m.segment_ids + o for m, o in zip(motions, offsets, strict=False)])
    return ProcessedMotion(fps=motions[0].fps, source=" + ".join(m.source for m in motions), **joined)


def build_dataset(
    gait: str,
    *,
    source: str | Path | Sequence[str | Path] | None = None,
    with_synth: bool = False,
    out: str | Path | None = None,
    settings: ProcessSettings | None = None,
    drop_joints: tuple[str, ...] = (),
    fill_missing: tuple[str, ...] = (),
    session_overrides: dict | None = None,
) -> tuple[Path, dict, str]:
    """Build one gait's dataset from GMR file(s) ``source``, the synthesizer, or both (``with_synth``).

    Every clip goes through the same ``process_clip`` and keeps its own segments; ``drop_joints`` /
    ``fill_missing`` are passed to ``load_motion`` for every source; ``session_overrides`` to
    ``synthesized_clips``. Return (path, report, text).
    """
    sources = [] if source is None else [source] if isinstance(source, str | Path) else list(source)
    clips = [load_motion(s, drop_joints=drop_joints, fill_missing=fill_missing) for s in sources]
    if not sources or with_synth:
        clips = synthesized_clips(gait, session_overrides=session_overrides) + clips
    processed = [process_clip(clip, settings) for clip in clips]
    motion = concatenate_motions([m for m, _ in processed])
    report = {"gait": gait, "clips": [r for _, r in processed], "frames": int(len(motion.root_pos)),
              "segments": int(motion.segment_ids.max()) + 1 if len(motion.segment_ids) else 0}
    path = save_dataset(motion, out or default_dataset_path(gait), gait=gait, report=report)
    text = "\n\n".join(format_report(r) for _, r in processed)
    text += f"\n\ndataset: {report['frames']} frames at {motion.fps:g} Hz in {report['segments']} segment(s)"
    return path, report, text

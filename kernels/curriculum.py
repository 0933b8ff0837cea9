"""Reward-weight curricula as piecewise-linear functions of the simulation step, computed on the device.

"Simulation step" = one control step of the vectorized env, counted once for all worlds together:
``step = learning_iteration * num_steps_per_env + step_index`` (0 at the start of training). The env keeps it
in a device counter ``[1]`` int32 (advanced with ``math.launch_advance_counter`` after each env step, restored on
resume), so the scales follow training inside a captured CUDA graph.

Each entry ``(key, start_step, end_step, start_scale, end_scale)`` sets the scale of term ``key``:

    scale(n) = start_scale                                              n <= start_step
             = start_scale + (end_scale - start_scale) (n - start_step) / (end_step - start_step)
             = end_scale                                                n >= end_step

Push Glide (the paper): ``wheel_air_time_ratio`` 1.25 -> 0.9 over steps 0-22000; ``support_leg_switch_reward``
0.2 until 5000, then linear to 1.0 at 32000. Terms without an entry keep scale 1.

Public API: ``CurriculumEntry``, ``CurriculumSchedule.build(entries, keys, device)``, ``curriculum_scale(entry,
step)`` (host reference), ``launch_update_curriculum_scales(schedule, step_counter, scales, device)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from newton_skate.kernels.layout import CurriculumEntry as CurriculumEntry


def curriculum_scale(entry: CurriculumEntry, step: int) -> float:
    """Return the scale of ``entry`` at simulation ``step`` (host reference of the kernel)."""
    if step <= entry.start_step:
        return entry.start_scale
    if step >= entry.end_step:
        return entry.end_scale
    ratio = (step - entry.start_step) / (entry.end_step - entry.start_step)
    return entry.start_scale + (entry.end_scale - entry.start_scale) * ratio


@dataclass
class CurriculumSchedule:
    """Device arrays of the entries, ``[C]`` each."""

    term_index: wp.array
    start_step: wp.array
    end_step: wp.array
    start_scale: wp.array
    end_scale: wp.array

    @staticmethod
    def build(entries, keys: tuple[str, ...], device: wp.context.Devicelike = None) -> CurriculumSchedule:
        """Resolve entry keys against the gait's term ``keys``; raise ValueError for an unknown key or bad range."""
        for e in entries:
            if e.key not in keys:
                raise ValueError(f"curriculum key {e.key!r} is not a reward term of this gait; terms: {list(keys)}")
            if e.end_step <= e.start_step:
                raise ValueError(f"curriculum {e.key!r}: end_step {e.end_step} must exceed start_step {e.start_step}")
        return CurriculumSchedule(
            term_index=wp.array(np.array([keys.index(e.key) for e in entries], dtype=np.int32), dtype=wp.int32,
                                device=device),
            start_step=wp.array(np.array([e.start_step for e in entries], dtype=np.int32), dtype=wp.int32,
                                device=device),
            end_step=wp.array(np.array([e.end_step for e in entries], dtype=np.int32), dtype=wp.int32, device=device),
            start_scale=wp.array(np.array([e.start_scale for e in entries], dtype=np.float32), dtype=float,
                                 device=device),
            end_scale=wp.array(np.array([e.end_scale for e in entries], dtype=np.float32), dtype=float, device=device),
        )


@wp.kernel
def update_curriculum_scales_kernel(
    step_counter: wp.array[wp.int32],
    term_index: wp.array[wp.int32],
    start_step: wp.array[wp.int32],
    end_step: wp.array[wp.int32],
    start_scale: wp.array[float],
    end_scale: wp.array[float],
    # output
    scales: wp.array[float],
):
    """Write the scale of curriculum entry ``c`` at the current simulation step (module docstring)."""
    c = wp.tid()
    ratio = float(step_counter[0] - start_step[c]) / float(end_step[c] - start_step[c])
    ratio = wp.clamp(ratio, 0.0, 1.0)
    scales[term_index[c]] = start_scale[c] + (end_scale[c] - start_scale[c]) * ratio


def launch_update_curriculum_scales(
    schedule: CurriculumSchedule, step_counter: wp.array, scales: wp.array, device: wp.context.Devicelike = None
) -> None:
    """Set ``scales [n_terms]`` of the scheduled terms from ``step_counter [1]`` (others untouched)."""
    count = schedule.term_index.shape[0]
    if count == 0:
        return
    wp.launch(
        update_curriculum_scales_kernel,
        dim=count,
        inputs=[step_counter, schedule.term_index, schedule.start_step, schedule.end_step, schedule.start_scale,
                schedule.end_scale],
        outputs=[scales],
        device=device,
    )

"""Episode bookkeeping on the device: sanitized rewards and their episode sums, and the per-step log vector.

Log vector layout (``[num_terms + num_reasons + num_curricula]``), what rsl-rl's logger averages per iteration:

- ``[0, num_terms)``: per reward term, the mean over the worlds that end this step of (episode sum of the term /
  episode length in seconds), i.e. reward per second;
- ``[num_terms, num_terms + num_reasons)``: the fraction of those worlds that ended for each termination reason
  (reason codes 1..num_reasons);
- the rest: the current curriculum scale of each curriculum's term.

When no world ends in a step, the episode part keeps the previous values (a mean over zero worlds is
undefined). Sums are accumulated with atomics into ``scratch``; ``finish_episode_log_kernel`` divides them.
"""

from __future__ import annotations

import warp as wp


@wp.kernel
def finish_rewards_kernel(
    num_terms: int,
    only_positive: int,
    # in/out
    terms: wp.array2d[float],
    reward: wp.array[float],
    episode_sums: wp.array2d[float],
    reward_unclipped: wp.array[float],
):
    world = wp.tid()
    # a non-finite world (NaN actions, diverged physics) scores 0 so it never poisons the batch
    if not wp.isfinite(reward[world]):
        reward[world] = 0.0
    reward_unclipped[world] = reward[world]
    # legged_gym's only_positive_rewards: a surviving step never costs more than it earns (docs/rewards.md)
    if only_positive != 0:
        reward[world] = wp.max(reward[world], 0.0)
    for k in range(num_terms):
        value = terms[world, k]
        if not wp.isfinite(value):
            value = 0.0
            terms[world, k] = 0.0
        episode_sums[world, k] = episode_sums[world, k] + value


@wp.kernel
def accumulate_episode_log_kernel(
    done: wp.array[wp.int32],
    episode_sums: wp.array2d[float],
    episode_time: wp.array[float],
    reason: wp.array[wp.int32],
    min_seconds: float,
    num_terms: int,
    num_reasons: int,
    # output: [num_terms + num_reasons + 1], the last entry counts the worlds that end
    scratch: wp.array[float],
):
    world = wp.tid()
    if done[world] == 0:
        return
    seconds = wp.max(episode_time[world], min_seconds)
    for k in range(num_terms):
        wp.atomic_add(scratch, k, episode_sums[world, k] / seconds)
    code = reason[world]
    if code > 0 and code <= num_reasons:
        wp.atomic_add(scratch, num_terms + code - 1, 1.0)
    wp.atomic_add(scratch, num_terms + num_reasons, 1.0)


@wp.kernel
def finish_episode_log_kernel(
    scratch: wp.array[float],
    num_episode_entries: int,
    curriculum_scales: wp.array[float],
    curriculum_terms: wp.array[wp.int32],
    # in/out
    log_values: wp.array[float],
):
    i = wp.tid()
    if i < num_episode_entries:
        count = scratch[num_episode_entries]
        if count > 0.0:
            log_values[i] = scratch[i] / count
    else:
        log_values[i] = curriculum_scales[curriculum_terms[i - num_episode_entries]]


@wp.kernel
def clear_episode_sums_kernel(
    done: wp.array[wp.int32],
    # output
    episode_sums: wp.array2d[float],
):
    world, k = wp.tid()
    if done[world] != 0:
        episode_sums[world, k] = 0.0


def launch_finish_rewards(num_terms: int, only_positive: bool, *, terms: wp.array, reward: wp.array,
                          episode_sums: wp.array, reward_unclipped: wp.array, device) -> None:
    """Finish the step's reward in place: non-finite worlds score 0, the unclipped sum is kept, the clip at zero
    applied when ``only_positive``, and the terms added to the episode sums."""
    wp.launch(finish_rewards_kernel, dim=reward.shape[0], inputs=[int(num_terms), int(only_positive)],
              outputs=[terms, reward, episode_sums, reward_unclipped], device=device)


def launch_clear_episode_sums(done: wp.array, *, episode_sums: wp.array, device) -> None:
    """Zero the episode sums ``[W, terms]`` of the worlds in ``done``."""
    wp.launch(clear_episode_sums_kernel, dim=episode_sums.shape, inputs=[done], outputs=[episode_sums], device=device)


def launch_episode_log(
    done: wp.array,
    episode_sums: wp.array,
    episode_time: wp.array,
    reason: wp.array,
    curriculum_scales: wp.array,
    curriculum_terms: wp.array,
    *,
    min_seconds: float,
    num_reasons: int,
    scratch: wp.array,
    log_values: wp.array,
    num_curricula: int | None = None,
    device=None,
) -> None:
    """Update ``log_values[:num_terms + num_reasons + num_curricula]`` for this step (module docstring; entries
    after those belong to other writers, e.g. ``kernels/motion_log.py``); ``scratch`` is ``[num_terms +
    num_reasons + 1]``; ``num_curricula`` defaults to the rest of ``log_values``."""
    num_terms = episode_sums.shape[1]
    scratch.zero_()
    wp.launch(
        accumulate_episode_log_kernel,
        dim=done.shape[0],
        inputs=[done, episode_sums, episode_time, reason, float(min_seconds), num_terms, num_reasons],
        outputs=[scratch],
        device=device,
    )
    if num_curricula is None:
        num_curricula = log_values.shape[0] - num_terms - num_reasons
    wp.launch(
        finish_episode_log_kernel,
        dim=num_terms + num_reasons + num_curricula,
        inputs=[scratch, num_terms + num_reasons, curriculum_scales, curriculum_terms],
        outputs=[log_values],
        device=device,
    )

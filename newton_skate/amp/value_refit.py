"""Refit a resumed critic to a changed reward: rescale its output layer so that its values match the returns of the
first rollout (docs/amp.md, "A resumed critic and a changed reward").

A run resumed with a reward of another scale (``env.reward_weight_unit=step`` multiplies the task reward by 1/dt = 50)
keeps a critic whose values are of the old scale. PPO's critic then needs many updates at the resumed, small
learning rate to catch up (value loss 4424 on the first CPU iteration of Push hand-over 4 read per step), and until
it does the advantages lean on a wrong baseline. The fix here is linear and exact in form: the critic's last layer is
linear, so ``V' = a V + b`` is set by scaling its weights by ``a`` and its bias to ``a bias + b``.

``a, b`` solve the least-squares fit of the rollout's GAE returns on the refitted values, where the returns are
themselves computed from the refitted values (they bootstrap from them, with weight ``gamma (1 - lambda) /
(1 - gamma lambda)`` ~ 0.83 at 0.99 / 0.95 and more near the rollout's end). GAE is linear in rewards and values, so
``R(a, b) = G_r + a G_V + b G_1``: the returns of the rewards alone, of the stored values alone (rewards zero) and of
values of one. rsl-rl's own ``compute_returns`` computes all three (with the stored rewards zeroed or the critic's
output layer set to a constant where needed), and the fit's two normal equations are linear in ``a, b``: one
solve, no iteration. Time-out bootstraps already added to the stored rewards keep their old values (a few steps in
a thousand).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class ValueRefit:
    """What one refit did: ``V' = scale V + offset``."""

    scale: float
    offset: float
    value_error_before: float
    """Mean squared (return - value) over the rollout before the refit."""
    value_error_after: float
    """The same after it (returns recomputed with the refitted values)."""
    mean_value_before: float
    mean_value_after: float

    def summary(self) -> str:
        return (f"critic refit to the resumed run's reward: V' = {self.scale:.3g} V {self.offset:+.3g} "
                f"(mean value {self.mean_value_before:.4g} -> {self.mean_value_after:.4g}, value error "
                f"{self.value_error_before:.4g} -> {self.value_error_after:.4g})")


def output_layer(critic: torch.nn.Module) -> torch.nn.Linear:
    """The critic's last layer, which must be linear with one output (rsl-rl's ``MLPModel`` without last activation)."""
    mlp = getattr(critic, "mlp", None)
    last = mlp[-1] if isinstance(mlp, torch.nn.Sequential) and len(mlp) > 0 else None
    if not isinstance(last, torch.nn.Linear) or last.out_features != 1:
        raise TypeError(f"the critic's output is not one linear unit (found {type(last).__name__}): its values cannot "
                        "be rescaled by its last layer")
    return last


def solve_fixed_point(values, rewards_only, values_only, ones_only, reduce=None) -> tuple[float, float]:
    """``a, b`` with ``R = rewards_only + a values_only + b ones_only`` fitted by ``a values + b`` with slope 1 and
    intercept 0 (the two normal equations); ``reduce`` sums the moments across processes (multi-GPU). Where the
    slope is not positive or the system is singular (values of no spread), only the offset is solved (``a = 1``)."""
    v = values.reshape(-1).double()
    g_r, g_v, g_1 = (t.reshape(-1).double() for t in (rewards_only, values_only, ones_only))
    d_v, d_1 = g_v - v, g_1 - 1.0  # residual R - (a v + b) = g_r + a d_v + b d_1
    moments = torch.stack([torch.ones_like(v).sum(), g_r.sum(), d_v.sum(), d_1.sum(),
                           (g_r * v).sum(), (d_v * v).sum(), (d_1 * v).sum()])
    if reduce is not None:
        reduce(moments)
    _, s_r, s_v, s_1, s_rv, s_vv, s_1v = (m / float(moments[0]) for m in moments.tolist())
    det = s_v * s_1v - s_1 * s_vv
    if abs(det) > 1e-12 * max(1.0, abs(s_v * s_1v), abs(s_1 * s_vv)):
        a = (-s_r * s_1v + s_1 * s_rv) / det
        b = (-s_v * s_rv + s_r * s_vv) / det
        if a > 0.0:
            return a, b
    return 1.0, -(s_r + s_v) / s_1


def refit_value_output(critic: torch.nn.Module, storage, compute_returns, *, reduce=None) -> ValueRefit:
    """Rescale ``critic``'s output layer (and ``storage.values``, the rollout's stored values) so that its values are
    the least-squares fit of the returns they bootstrap. ``compute_returns()`` fills ``storage.returns`` from the
    stored rewards and values and the critic's value of the last observation (rsl-rl's ``PPO.compute_returns``); it
    is left computed with the refitted critic."""
    layer = output_layer(critic)
    compute_returns()
    error_before = float(((storage.returns - storage.values) ** 2).mean())
    mean_before = float(storage.values.mean())
    values, rewards = storage.values.clone(), storage.rewards.clone()
    weight, bias = layer.weight.detach().clone(), layer.bias.detach().clone()
    with torch.no_grad():
        storage.values.zero_(); layer.weight.zero_(); layer.bias.zero_()  # noqa: E702
        compute_returns()
        rewards_only = storage.returns.clone()
        storage.rewards.zero_(); storage.values.fill_(1.0); layer.bias.fill_(1.0)  # noqa: E702
        compute_returns()
        ones_only = storage.returns.clone()
        storage.values.copy_(values); layer.weight.copy_(weight); layer.bias.copy_(bias)  # noqa: E702
        compute_returns()
        values_only = storage.returns.clone()
        a, b = solve_fixed_point(values, rewards_only, values_only, ones_only, reduce)
        storage.rewards.copy_(rewards)
        layer.weight.mul_(a)
        layer.bias.mul_(a).add_(b)
        storage.values.mul_(a).add_(b)
    compute_returns()
    error_after = float(((storage.returns - storage.values) ** 2).mean())
    return ValueRefit(scale=a, offset=b, value_error_before=error_before, value_error_after=error_after,
                      mean_value_before=mean_before, mean_value_after=float(storage.values.mean()))

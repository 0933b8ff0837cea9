"""AMP discriminator D_psi, its loss and the style reward (paper Sec. "Adversarial Motion Priors").

The paper trains D with a tanh-bounded, Wasserstein-style objective plus a two-sided gradient penalty:

    L_D = -E_ref[tanh(eta D(z))] + E_pi[tanh(eta D(z))] + lambda_gp E_zhat[(||grad_zhat D(zhat)||_2 - 1)^2]
    zhat = eps z_ref + (1 - eps) z_pi,   eps ~ U(0, 1) per sample
    r_amp = c_amp (1 + tanh(eta D(z_t)))

with the paper's eta = 0.4, lambda_gp = 10 and c_amp = 2.0, so r_amp lies in (0, 2 c_amp). The values come from the
gait config's ``amp`` block (``newton_skate.tasks.common.AmpConstantsCfg``), the one place they are set; nothing here
has a
default for them.

z is the flattened 5-frame AMP window ([batch, 300] for the T1). The paper does not say how z is scaled; we
normalize it with rsl-rl's ``EmpiricalNormalization``, which lives inside the discriminator so that the reference
batch, the policy batch, the interpolates zhat and the reward scoring all see exactly the same transform. Because the
transform is affine, interpolating normalized windows equals normalizing the interpolated raw window, and the gradient
penalty is taken with respect to D's (normalized) input, as in the usual AMP implementations. The normalizer is
updated from sums (not batch means), so a batch that is empty on one process of a multi-GPU run adds nothing instead
of a NaN.

Saturation controls (not in the paper; defaults and measurements in docs/amp.md, "Discriminator saturation"):
the paper's L_D is kept term for term, and :meth:`Discriminator.compute_loss` adds only the logit regularization
``w_logit ||W_out||^2`` on the output layer's weights (as MimicKit and the original AMP code do), which keeps the
raw scores from growing without bound once D separates the two distributions. Weight decay and the number and size
of D's updates are the optimizer's business (``AMPPPO``); :meth:`Discriminator.parameter_groups` splits the
parameters into trunk and output layer for per-group weight decay.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn as nn
from rsl_rl.modules import MLP, EmpiricalNormalization


@dataclass(frozen=True)
class DiscriminatorLoss:
    """Terms of one discriminator loss evaluation (all scalar tensors)."""

    loss: torch.Tensor
    """Total L_D; the only term that carries gradients."""
    d_ref: torch.Tensor
    """Mean raw D output on reference windows (detached)."""
    d_pi: torch.Tensor
    """Mean raw D output on policy windows (detached)."""
    grad_penalty: torch.Tensor
    """Mean (||grad_zhat D(zhat)||_2 - 1)^2, before the lambda_gp weight (detached)."""
    logit_weight_norm_sq: torch.Tensor | None = None
    """||W_out||^2 of D's output layer, before the logit-regularization weight (detached); None when the loss was
    computed without the regularization (:func:`discriminator_loss` alone)."""


def discriminator_loss(
    logits: Callable[[torch.Tensor], torch.Tensor],
    z_ref: torch.Tensor,
    z_pi: torch.Tensor,
    *,
    eta: float,
    lambda_gp: float,
    eps: torch.Tensor | None = None,
) -> DiscriminatorLoss:
    """Compute the paper's discriminator loss for windows already in D's input space.

    Args:
        logits: D as a function of its input, returning raw scores ``[batch, 1]`` or ``[batch]``.
        z_ref: Reference (motion-data) windows, ``[batch, dim]``.
        z_pi: Policy windows, ``[batch, dim]`` (same batch size as ``z_ref``).
        eta: Scale inside the tanh bound.
        lambda_gp: Weight of the gradient penalty.
        eps: Interpolation coefficients ``[batch, 1]``; drawn from U(0, 1) per sample when None.

    Returns:
        The loss and its logged terms.
    """
    if z_ref.shape != z_pi.shape:
        raise ValueError(f"Reference and policy batches must have the same shape, got {z_ref.shape} and {z_pi.shape}.")
    # one forward pass for both batches (a larger GEMM instead of two)
    d_ref, d_pi = logits(torch.cat([z_ref, z_pi])).reshape(-1).split(z_ref.shape[0])
    # Bounded adversarial term: -E_ref[tanh(eta D(z))] + E_pi[tanh(eta D(z))]
    adversarial = -torch.tanh(eta * d_ref).mean() + torch.tanh(eta * d_pi).mean()
    # eps ~ U(0, 1), one per sample
    if eps is None:
        eps = torch.rand(z_ref.shape[0], 1, device=z_ref.device, dtype=z_ref.dtype)
    # zhat = eps z_ref + (1 - eps) z_pi, a leaf so that autograd can differentiate D with respect to it
    z_hat = (eps * z_ref.detach() + (1.0 - eps) * z_pi.detach()).requires_grad_(True)
    d_hat = logits(z_hat)
    # grad_zhat D(zhat); create_graph so that the penalty itself can be back-propagated into psi
    (grad,) = torch.autograd.grad(d_hat.sum(), z_hat, create_graph=True)
    # (||grad_zhat D(zhat)||_2 - 1)^2, averaged over the batch
    grad_penalty = (grad.norm(2, dim=-1) - 1.0).square().mean()
    # L_D = adversarial + lambda_gp * GP
    loss = adversarial + lambda_gp * grad_penalty
    return DiscriminatorLoss(
        loss=loss, d_ref=d_ref.mean().detach(), d_pi=d_pi.mean().detach(), grad_penalty=grad_penalty.detach()
    )


def amp_reward(d: torch.Tensor, *, eta: float, c_amp: float) -> torch.Tensor:
    """Map raw discriminator scores to the style reward r_amp = c_amp (1 + tanh(eta D)), same shape as ``d``."""
    # r_amp = c_amp * (1 + tanh(eta * D(z_t)))
    return c_amp * (1.0 + torch.tanh(eta * d))


class Discriminator(nn.Module):
    """D_psi: AMP-window normalizer followed by an MLP with one raw (unbounded) output."""

    def __init__(
        self,
        input_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (1024, 512),
        activation: str = "elu",
        *,
        eta: float,
        lambda_gp: float,
        c_amp: float,
        logit_reg_weight: float = 0.0,
    ) -> None:
        """Build the normalizer and the MLP.

        Args:
            input_dim: Size of one flattened AMP window (300 for 5 frames of 60 values).
            hidden_dims: Hidden layer sizes of the MLP.
            activation: Activation name understood by rsl-rl (``"elu"``, ``"relu"``, ...).
            eta: Scale inside the tanh of loss and reward.
            lambda_gp: Gradient-penalty weight.
            c_amp: Scale of the style reward.
            logit_reg_weight: Weight w_logit of the output-layer penalty w_logit ||W_out||^2 added to L_D (>= 0).
        """
        if not (logit_reg_weight >= 0 and math.isfinite(logit_reg_weight)):
            raise ValueError(f"logit_reg_weight must be finite and >= 0, got {logit_reg_weight}")
        super().__init__()
        self.input_dim = input_dim
        self.eta = eta
        self.lambda_gp = lambda_gp
        self.c_amp = c_amp
        self.logit_reg_weight = float(logit_reg_weight)
        self.normalizer = EmpiricalNormalization(input_dim)
        self.std_floor: torch.Tensor | None = None
        """``[1, input_dim]`` floor under the normalizer's std (``set_std_floor``), or None."""
        self.mlp = MLP(input_dim, 1, hidden_dims, activation)
        linears = [module for module in self.mlp if isinstance(module, nn.Linear)]
        self.output_layer: nn.Linear = linears[-1]
        """The last linear layer of the MLP (one raw score), whose weights the logit regularization penalizes."""

    def parameter_groups(self) -> tuple[list[nn.Parameter], list[nn.Parameter]]:
        """Return (trunk parameters, output-layer parameters), each in ``parameters()`` order, weights and biases."""
        head = {id(p) for p in self.output_layer.parameters()}
        params = list(self.parameters())
        return [p for p in params if id(p) not in head], [p for p in params if id(p) in head]

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """Score raw AMP windows ``[batch, input_dim]``; returns raw D outputs ``[batch]``."""
        return self.mlp(self.normalizer(z)).squeeze(-1)

    def compute_loss(
        self, z_ref: torch.Tensor, z_pi: torch.Tensor, *, eps: torch.Tensor | None = None
    ) -> DiscriminatorLoss:
        """Compute L_D on raw reference and policy windows ``[batch, input_dim]`` (normalized here, once), plus the
        logit regularization: ``loss = L_D + w_logit ||W_out||^2``."""
        terms = discriminator_loss(
            lambda z: self.mlp(z).float(),  # under autocast the matmuls run in bf16, the loss stays float32
            self.normalizer(z_ref),
            self.normalizer(z_pi),
            eta=self.eta,
            lambda_gp=self.lambda_gp,
            eps=eps,
        )
        # ||W_out||^2 (weights only: the bias shifts both scores alike and cancels in the adversarial term)
        logit_norm_sq = self.output_layer.weight.float().square().sum()
        loss = terms.loss + self.logit_reg_weight * logit_norm_sq if self.logit_reg_weight > 0 else terms.loss
        return dataclasses.replace(terms, loss=loss, logit_weight_norm_sq=logit_norm_sq.detach())

    @torch.no_grad()
    def reward(self, z: torch.Tensor) -> torch.Tensor:
        """Style reward r_amp ``[batch]`` of raw AMP windows ``[batch, input_dim]``."""
        return amp_reward(self(z), eta=self.eta, c_amp=self.c_amp)

    @torch.no_grad()
    def update_normalization(self, z: torch.Tensor) -> None:
        """Update the window statistics from raw windows ``[batch, input_dim]`` (only in train mode).

        The same running update as rsl-rl's ``EmpiricalNormalization.update`` (merged over processes when
        ``torch.distributed`` is initialized), computed from sums so that an empty batch changes nothing.
        """
        norm = self.normalizer
        if not norm.training or (norm.until is not None and norm.count >= norm.until):
            return
        # n, sum z, over every process
        count_x = torch.tensor(z.shape[0], dtype=norm.count.dtype, device=norm.count.device)
        sum_x = z.sum(dim=0, keepdim=True)
        if torch.distributed.is_initialized():
            torch.distributed.all_reduce(count_x)
            torch.distributed.all_reduce(sum_x)
        safe_count = count_x.clamp(min=1).to(z.dtype)
        mean_x = sum_x / safe_count
        # biased batch variance around the global batch mean
        var_sum_x = (z - mean_x).square().sum(dim=0, keepdim=True)
        if torch.distributed.is_initialized():
            torch.distributed.all_reduce(var_sum_x)
        var_x = var_sum_x / safe_count
        # Chan et al.'s parallel merge of (count, mean, var), as EmpiricalNormalization does
        total = norm.count + count_x
        rate = count_x / total.clamp(min=1)
        delta_mean = mean_x - norm._mean
        norm.count.copy_(total)
        norm._mean += rate * delta_mean
        norm._var += rate * (var_x - norm._var + delta_mean * (mean_x - norm._mean))
        std = torch.sqrt(norm._var)
        if self.std_floor is not None:
            std = torch.maximum(std, self.std_floor)
        norm._std.copy_(std)

    def set_std_floor(self, floor: torch.Tensor | None) -> None:
        """Floor ``[input_dim]`` (raw units) under the normalizer's std from the next update on; None: none. Not saved
        in the state dict: it is configuration (``DiscriminatorTrainingCfg.normalizer_std_floor``)."""
        if floor is not None and floor.shape != (self.input_dim,):
            raise ValueError(f"std floor must have shape ({self.input_dim},), got {tuple(floor.shape)}")
        self.std_floor = None if floor is None else floor.to(self.normalizer._std.device).unsqueeze(0)

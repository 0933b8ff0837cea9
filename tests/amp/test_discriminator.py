"""Discriminator loss, gradient penalty and style reward against hand computations."""

from __future__ import annotations

import math
import warnings

import pytest
import torch
import torch.nn as nn
from rsl_rl.modules import EmpiricalNormalization

from newton_skate.amp.discriminator import Discriminator, amp_reward, discriminator_loss

ETA = 0.4
LAMBDA_GP = 10.0
PAPER = {"eta": 0.4, "lambda_gp": 10.0, "c_amp": 2.0}
"""The paper's constants, as the gait configs carry them."""


def linear_discriminator(weight: list[float], bias: float) -> nn.Linear:
    """D(z) = w . z + b with the given weights; grad_z D = w everywhere."""
    layer = nn.Linear(len(weight), 1)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor([weight]))
        layer.bias.fill_(bias)
    return layer


class HalfSquaredNorm(nn.Module):
    """D(z) = 0.5 ||z||^2, so grad_z D = z: the penalty depends on where zhat lies."""

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """Score ``[batch, dim]`` windows."""
        return 0.5 * z.square().sum(-1, keepdim=True)


def test_loss_of_linear_discriminator_hand_computed():
    # D(z) = 3 z0 + 4 z1 + 0.5, ||grad D|| = ||(3, 4)|| = 5 for every zhat
    d = linear_discriminator([3.0, 4.0], 0.5)
    z_ref = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    z_pi = torch.tensor([[0.0, 0.0], [-1.0, 1.0]])
    terms = discriminator_loss(d, z_ref, z_pi, eta=ETA, lambda_gp=LAMBDA_GP)
    # D(ref) = (3.5, 4.5), D(pi) = (0.5, 1.5)
    adversarial = -(math.tanh(0.4 * 3.5) + math.tanh(0.4 * 4.5)) / 2 + (math.tanh(0.4 * 0.5) + math.tanh(0.4 * 1.5)) / 2
    # GP = (5 - 1)^2 = 16
    expected = adversarial + 10.0 * 16.0
    assert terms.d_ref.item() == pytest.approx(4.0)
    assert terms.d_pi.item() == pytest.approx(1.0)
    assert terms.grad_penalty.item() == pytest.approx(16.0)
    assert terms.loss.item() == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(159.451133, abs=1e-5)


def test_loss_gradient_includes_the_penalty():
    # dL/dw = -mean(eta sech^2(eta D_ref) z_ref) + mean(eta sech^2(eta D_pi) z_pi) + lambda 2 (||w|| - 1) w / ||w||
    w = torch.tensor([3.0, 4.0])
    d = linear_discriminator(w.tolist(), 0.5)
    z_ref = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    z_pi = torch.tensor([[0.0, 0.0], [-1.0, 1.0]])
    discriminator_loss(d, z_ref, z_pi, eta=ETA, lambda_gp=LAMBDA_GP).loss.backward()

    def sech2(x: torch.Tensor) -> torch.Tensor:
        return 1.0 - torch.tanh(x).square()

    d_ref, d_pi = z_ref @ w + 0.5, z_pi @ w + 0.5
    expected = (
        -(ETA * sech2(ETA * d_ref)[:, None] * z_ref).mean(0)
        + (ETA * sech2(ETA * d_pi)[:, None] * z_pi).mean(0)
        + LAMBDA_GP * 2.0 * (5.0 - 1.0) * w / 5.0
    )
    torch.testing.assert_close(d.weight.grad[0], expected)
    # dL/db = -mean(eta sech^2(eta D_ref)) + mean(eta sech^2(eta D_pi)); the penalty does not depend on b
    expected_bias = -(ETA * sech2(ETA * d_ref)).mean() + (ETA * sech2(ETA * d_pi)).mean()
    torch.testing.assert_close(d.bias.grad[0], expected_bias)


def test_gradient_penalty_at_interpolates_hand_computed():
    d = HalfSquaredNorm()
    z_ref = torch.tensor([[4.0, 0.0], [0.0, 3.0]])
    z_pi = torch.tensor([[0.0, 0.0], [0.0, 1.0]])
    eps = torch.tensor([[0.25], [0.5]])
    terms = discriminator_loss(d, z_ref, z_pi, eta=ETA, lambda_gp=LAMBDA_GP, eps=eps)
    # zhat = eps z_ref + (1 - eps) z_pi = (1, 0) and (0, 2); grad D(zhat) = zhat
    # GP = mean((1 - 1)^2, (2 - 1)^2) = 0.5  (eps on the policy side would give (3, 0): (3 - 1)^2 = 4)
    assert terms.grad_penalty.item() == pytest.approx(0.5)
    # D(ref) = (8, 4.5), D(pi) = (0, 0.5)
    adversarial = -(math.tanh(0.4 * 8.0) + math.tanh(0.4 * 4.5)) / 2 + (math.tanh(0.0) + math.tanh(0.4 * 0.5)) / 2
    assert terms.loss.item() == pytest.approx(adversarial + 10.0 * 0.5, rel=1e-6)


def test_amp_reward_formula():
    d = torch.tensor([-100.0, -1.0, 0.0, 2.5, 100.0])
    reward = amp_reward(d, eta=0.4, c_amp=2.0)
    # r_amp = 2 (1 + tanh(0.4 D))
    expected = torch.tensor([0.0, 2.0 * (1.0 + math.tanh(-0.4)), 2.0, 2.0 * (1.0 + math.tanh(1.0)), 4.0])
    torch.testing.assert_close(reward, expected)


def test_discriminator_has_no_constants_of_its_own():
    # eta, lambda_gp and c_amp come from the gait config only
    with pytest.raises(TypeError, match="eta"):
        Discriminator(300)
    disc = Discriminator(300, **PAPER)
    assert (disc.eta, disc.lambda_gp, disc.c_amp) == (0.4, 10.0, 2.0)
    linear_sizes = [(m.in_features, m.out_features) for m in disc.mlp if isinstance(m, nn.Linear)]
    assert linear_sizes == [(300, 1024), (1024, 512), (512, 1)]
    assert any(isinstance(m, nn.ELU) for m in disc.mlp)


def test_one_normalizer_for_reference_policy_interpolates_and_reward():
    torch.manual_seed(0)
    disc = Discriminator(3, hidden_dims=[8, 8], **PAPER)
    data = torch.randn(500, 3) * torch.tensor([1.0, 5.0, 0.1]) + torch.tensor([2.0, -1.0, 0.3])
    disc.train()
    disc.update_normalization(data)
    torch.testing.assert_close(disc.normalizer.mean, data.mean(0))
    torch.testing.assert_close(disc.normalizer.std, data.std(0, unbiased=False))

    def normalize(z: torch.Tensor) -> torch.Tensor:
        return (z - data.mean(0)) / (data.std(0, unbiased=False) + disc.normalizer.eps)

    z_ref, z_pi, eps = torch.randn(16, 3), 3.0 * torch.randn(16, 3), torch.rand(16, 1)
    terms = disc.compute_loss(z_ref, z_pi, eps=eps)
    # Reference and policy scores go through the same normalization
    torch.testing.assert_close(terms.d_ref, disc.mlp(normalize(z_ref)).mean())
    torch.testing.assert_close(terms.d_pi, disc.mlp(normalize(z_pi)).mean())
    # Interpolating normalized windows is normalizing the interpolated raw window (affine map)
    z_hat = normalize(eps * z_ref + (1 - eps) * z_pi).requires_grad_(True)
    (grad,) = torch.autograd.grad(disc.mlp(z_hat).sum(), z_hat)
    torch.testing.assert_close(terms.grad_penalty, (grad.norm(dim=-1) - 1).square().mean())
    # The reward scores raw windows through the same normalizer
    expected_reward = 2.0 * (1.0 + torch.tanh(0.4 * disc.mlp(normalize(z_pi)).squeeze(-1)))
    torch.testing.assert_close(disc.reward(z_pi), expected_reward.detach())


def test_loss_under_bf16_autocast_stays_float32_and_close():
    torch.manual_seed(0)
    disc = Discriminator(12, (64, 32), "elu", **PAPER)
    z_ref, z_pi = torch.randn(256, 12), torch.randn(256, 12) + 0.5
    eps = torch.rand(256, 1)
    full = disc.compute_loss(z_ref, z_pi, eps=eps)
    with torch.amp.autocast(device_type="cpu", dtype=torch.bfloat16):
        mixed = disc.compute_loss(z_ref, z_pi, eps=eps)
    assert mixed.loss.dtype == torch.float32
    torch.testing.assert_close(mixed.loss, full.loss, rtol=3e-2, atol=3e-2)
    mixed.loss.backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in disc.parameters())


def test_normalizer_update_matches_rsl_rl_and_ignores_empty_batches():
    torch.manual_seed(0)
    disc = Discriminator(4, hidden_dims=[8], **PAPER)
    reference = EmpiricalNormalization(4)
    disc.train()
    reference.train()
    for batch in (torch.randn(64, 4) * 3.0 + 1.0, torch.randn(32, 4) - 2.0):
        disc.update_normalization(batch)
        reference.update(batch)
    torch.testing.assert_close(disc.normalizer.mean, reference.mean)
    torch.testing.assert_close(disc.normalizer.std, reference.std)
    assert disc.normalizer.count.item() == reference.count.item() == 96
    # rsl-rl's own update turns an empty batch into NaN statistics; ours leaves them unchanged
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # torch: var() of an empty batch
        reference.update(torch.zeros(0, 4))
    assert torch.isnan(reference.mean).all()
    before = {k: v.clone() for k, v in disc.normalizer.state_dict().items()}
    disc.update_normalization(torch.zeros(0, 4))
    for key, value in disc.normalizer.state_dict().items():
        assert torch.equal(value, before[key]), key
    # eval mode freezes the statistics
    disc.eval()
    disc.update_normalization(torch.randn(8, 4))
    assert disc.normalizer.count.item() == 96


def test_logit_regularization_adds_exactly_its_weight_times_the_output_weights_squared_norm():
    torch.manual_seed(0)
    plain = Discriminator(6, (8, 4), **PAPER)
    regularized = Discriminator(6, (8, 4), **PAPER, logit_reg_weight=0.3)
    regularized.load_state_dict(plain.state_dict())
    z_ref, z_pi, eps = torch.randn(5, 6), torch.randn(5, 6) + 1.0, torch.rand(5, 1)
    base, terms = plain.compute_loss(z_ref, z_pi, eps=eps), regularized.compute_loss(z_ref, z_pi, eps=eps)
    w_out = regularized.mlp[-1].weight  # the output layer: 4 -> 1
    assert regularized.output_layer is regularized.mlp[-1] and w_out.shape == (1, 4)
    expected = 0.3 * w_out.detach().square().sum()
    torch.testing.assert_close(terms.loss - base.loss, expected, rtol=1e-6, atol=1e-7)
    torch.testing.assert_close(terms.logit_weight_norm_sq, w_out.detach().square().sum())
    # the paper's terms are untouched
    assert (terms.d_ref, terms.d_pi, terms.grad_penalty) == (base.d_ref, base.d_pi, base.grad_penalty)
    # gradients: + 2 w W_out on the output weights, nothing anywhere else
    base.loss.backward()
    terms.loss.backward()
    for (name, p_plain), p_reg in zip(plain.named_parameters(), regularized.parameters(), strict=True):
        extra = 2 * 0.3 * p_reg.detach() if p_reg is w_out else torch.zeros_like(p_reg)
        torch.testing.assert_close(p_reg.grad - p_plain.grad, extra, rtol=1e-5, atol=1e-6, msg=name)


def test_parameter_groups_split_trunk_and_output_layer():
    disc = Discriminator(6, (8, 4), **PAPER)
    trunk, head = disc.parameter_groups()
    assert [p.shape for p in head] == [(1, 4), (1,)]
    assert head[0] is disc.mlp[-1].weight and head[1] is disc.mlp[-1].bias
    assert [id(p) for p in trunk + head] == [id(p) for p in disc.parameters()]  # parameters() order, all of them


@pytest.mark.parametrize("weight", [-0.1, float("nan"), float("inf")])
def test_bad_logit_regularization_weight_is_refused(weight):
    with pytest.raises(ValueError, match="logit_reg_weight"):
        Discriminator(6, (8, 4), **PAPER, logit_reg_weight=weight)

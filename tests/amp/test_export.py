"""ONNX export: normalizer folded in, dynamic batch, contract written, onnxruntime equals torch."""

from __future__ import annotations

import json

import onnx
import pytest
import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from newton_skate.amp.export import ExportedPolicy, check_onnx_matches_torch, export_policy

CONTRACT = {
    "observation": {"layout": [["base_ang_vel", 3], ["joint_pos", 2]], "history": 1},
    "joint_names": ["a", "b"],
    "action_scale": [0.5, 0.25],
    "action_offset": [0.1, -0.1],
    "pd_gains": {"kp": [20.0, 10.0], "kd": [1.0, 0.5]},
    "control_rate_hz": 50.0,
}


def trained_actor() -> MLPModel:
    """A 5-input, 2-output actor whose normalizer holds non-trivial statistics."""
    torch.manual_seed(0)
    obs = TensorDict({"policy": torch.zeros(1, 5)}, batch_size=[1])
    actor = MLPModel(
        obs,
        {"actor": ["policy"]},
        "actor",
        2,
        hidden_dims=[16, 16],
        obs_normalization=True,
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 1.0},
    )
    data = 3.0 * torch.randn(1000, 5) + torch.arange(5.0)
    actor.train()
    actor.update_normalization(TensorDict({"policy": data}, batch_size=[1000]))
    return actor.eval()


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[MLPModel, ExportedPolicy]:
    """One export shared by the tests of this module (the dynamo exporter takes seconds)."""
    actor = trained_actor()
    return actor, export_policy(actor, tmp_path_factory.mktemp("export"), CONTRACT)


def test_export_writes_model_and_contract(exported):
    _, exported = exported
    assert (exported.obs_dim, exported.action_dim) == (5, 2)
    contract = json.loads(exported.contract_path.read_text())
    assert {key: contract[key] for key in CONTRACT} == CONTRACT
    assert contract["onnx"]["input"] == {"name": "obs", "shape": ["batch", 5], "dtype": "float32"}
    assert contract["onnx"]["output"]["shape"] == ["batch", 2]
    model = onnx.load(str(exported.onnx_path))
    onnx.checker.check_model(model)
    assert model.graph.input[0].type.tensor_type.shape.dim[0].dim_param  # symbolic batch axis


def test_onnx_matches_torch_with_normalizer_folded_in(exported):
    actor, exported = exported
    assert check_onnx_matches_torch(exported.onnx_path, actor, num_samples=64) <= 1e-5
    # The comparison is against the actor's own deterministic forward on raw observations
    import onnxruntime

    obs = torch.randn(7, 5)
    session = onnxruntime.InferenceSession(str(exported.onnx_path), providers=["CPUExecutionProvider"])
    (onnx_actions,) = session.run(None, {"obs": obs.numpy()})
    with torch.no_grad():
        torch_actions = actor(TensorDict({"policy": obs}, batch_size=[7]))
        unnormalized = actor.mlp(obs)
    torch.testing.assert_close(torch.from_numpy(onnx_actions), torch_actions, atol=1e-5, rtol=1e-5)
    assert not torch.allclose(torch_actions, unnormalized, atol=1e-3)


def test_the_onnx_check_scales_with_the_actions_and_catches_a_wrong_export(tmp_path):
    large = trained_actor()
    with torch.no_grad():  # actions ~1e4: float32 rounding alone then exceeds an absolute 1e-5
        large.mlp[-1].weight.mul_(1e4)
        large.mlp[-1].bias.mul_(1e4)
    exported = export_policy(large, tmp_path / "large", CONTRACT)
    error = check_onnx_matches_torch(exported.onnx_path, large, num_samples=64)
    assert error > 1e-5  # an absolute 1e-5 alone would have refused this correct export
    with pytest.raises(AssertionError, match="differ by"):
        check_onnx_matches_torch(exported.onnx_path, large, num_samples=64, rtol=0.0)
    other = trained_actor()
    with torch.no_grad():
        other.mlp[0].weight.add_(0.01)  # another policy: far outside the rounding bound
    with pytest.raises(AssertionError, match="differ by"):
        check_onnx_matches_torch(exported.onnx_path, other, num_samples=64)


def test_contract_errors_are_clear(tmp_path):
    actor = trained_actor()
    with pytest.raises(ValueError, match="reserved"):
        export_policy(actor, tmp_path, {"onnx": {}})
    with pytest.raises(TypeError, match="JSON-serializable"):
        export_policy(actor, tmp_path, {"pd_gains": torch.ones(2)})

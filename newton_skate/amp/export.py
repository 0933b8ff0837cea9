"""Export the trained actor to ONNX with its deployment contract (``policy_contract.json``).

The ONNX graph comes from rsl-rl 5.5's own exporter (``MLPModel.as_onnx``): it copies the empirical observation
normalizer and the MLP, and outputs the deterministic action (the Gaussian mean), so a deployment only feeds the raw
observation vector. Unlike ``OnPolicyRunner.export_policy_to_onnx`` we export with a dynamic batch axis, so that a
deployment may batch worlds. The contract (observation layout and history, joint order, action scale and offsets, PD
gains, control rate) is the caller's dict, written next to the model together with the graph's input/output names
and sizes; ``check_onnx_matches_torch`` compares onnxruntime against torch on random observations.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from rsl_rl.models import MLPModel
from rsl_rl.runners import OnPolicyRunner

ONNX_FILENAME = "policy.onnx"
CONTRACT_FILENAME = "policy_contract.json"


@dataclass(frozen=True)
class ExportedPolicy:
    """Paths and sizes of one export."""

    onnx_path: Path
    contract_path: Path
    obs_dim: int
    action_dim: int


def export_policy(
    runner_or_policy: OnPolicyRunner | MLPModel, out_dir: str | os.PathLike, contract: dict[str, Any]
) -> ExportedPolicy:
    """Write ``policy.onnx`` (normalizer folded in) and ``policy_contract.json`` into ``out_dir``.

    Args:
        runner_or_policy: A trained runner (its ``alg.get_policy()`` is exported) or the actor model itself.
        out_dir: Output folder, created if missing.
        contract: JSON-serializable deployment facts; must not use the reserved key ``"onnx"``.

    Returns:
        Paths of the written files and the graph's sizes.
    """
    policy = runner_or_policy.alg.get_policy() if isinstance(runner_or_policy, OnPolicyRunner) else runner_or_policy
    if "onnx" in contract:
        raise ValueError("The contract key 'onnx' is reserved for the exported graph's description.")
    try:
        json.dumps(contract)
    except TypeError as error:
        raise TypeError(f"The policy contract must be JSON-serializable: {error}") from error
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    onnx_model = policy.as_onnx(verbose=False).to("cpu").eval()
    (dummy,) = onnx_model.get_dummy_inputs()
    with torch.no_grad():
        action_dim = int(onnx_model(dummy).shape[-1])
    onnx_path = out_dir / ONNX_FILENAME
    (input_name,) = onnx_model.input_names
    (output_name,) = onnx_model.output_names
    with warnings.catch_warnings():
        # torch's own exporter trips its pytree deprecation (LeafSpec) while copying the graph: not our code
        warnings.filterwarnings("ignore", message=r".*LeafSpec.*", category=FutureWarning)
        torch.onnx.export(
            onnx_model,
            (dummy,),
            str(onnx_path),
            export_params=True,
            opset_version=18,
            input_names=[input_name],
            output_names=[output_name],
            dynamic_shapes=({0: torch.export.Dim("batch")},),
            external_data=False,
            verbose=False,
        )

    description = {
        "file": ONNX_FILENAME,
        "opset": 18,
        "input": {"name": input_name, "shape": ["batch", onnx_model.input_size], "dtype": "float32"},
        "output": {"name": output_name, "shape": ["batch", action_dim], "dtype": "float32"},
        "observation_normalization": "folded into the graph: feed raw observations",
        "output_semantics": "deterministic action (mean of the Gaussian policy), before scale and offset",
    }
    contract_path = out_dir / CONTRACT_FILENAME
    contract_path.write_text(json.dumps({**contract, "onnx": description}, indent=2) + "\n")
    return ExportedPolicy(onnx_path, contract_path, onnx_model.input_size, action_dim)


def check_onnx_matches_torch(
    onnx_path: str | os.PathLike,
    runner_or_policy: OnPolicyRunner | MLPModel,
    *,
    num_samples: int = 256,
    atol: float = 1.0e-5,
    rtol: float = 1.0e-5,
    seed: int = 0,
) -> float:
    """Run onnxruntime and the torch policy on the same random observations; return the max abs difference.

    Float32 rounding grows with the actions' size, so the bound is ``atol + rtol * max|torch action|``: an absolute
    1e-5 alone failed a Pump snapshot at 1.05e-5 (2026-12-24) and would have failed its hand-over. A wrong export
    (a normalizer left out, other weights) differs by orders of magnitude more.

    Raises:
        AssertionError: If the outputs differ by more than that bound anywhere.
    """
    import onnxruntime

    policy = runner_or_policy.alg.get_policy() if isinstance(runner_or_policy, OnPolicyRunner) else runner_or_policy
    reference = policy.as_onnx(verbose=False).to("cpu").eval()
    generator = torch.Generator().manual_seed(seed)
    obs = 2.0 * torch.randn(num_samples, reference.input_size, generator=generator)
    with torch.no_grad():
        expected = reference(obs).numpy()
    session = onnxruntime.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    (actual,) = session.run(None, {session.get_inputs()[0].name: obs.numpy()})
    error = float(abs(actual - expected).max())
    bound = atol + rtol * float(abs(expected).max())
    if error > bound:
        raise AssertionError(f"ONNX and torch policies differ by {error:.3e} (> {bound:.2e} = atol {atol:.1e} + rtol "
                             f"{rtol:.1e} x max|action|) on {onnx_path}.")
    return error

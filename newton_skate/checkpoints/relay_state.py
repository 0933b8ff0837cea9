"""The relay's resumable training state: ``policies/<gait>/state.pt`` (and, optionally, ``optimizer.pt``).

A policy is trained as a relay of short GPU chunks; each chunk resumes from the state the last one left in the
repository (``python train.py --gait pump --resume policies/pump``). ``state.pt`` is small enough to commit
(float32 weights, no optimizer moments: ~5.6 MB for the default networks) and holds everything a resume must
restore:

- ``actor_state_dict``, ``critic_state_dict`` (with their empirical observation normalizers),
  ``discriminator_state_dict`` (with the AMP-window normalizer);
- ``iteration``: learning iterations completed (the next chunk starts at this index);
- ``sim_step_counter``: the env's simulation-step counter that drives the reward curricula
  (``kernels/curriculum.py``); restored so a relay of chunks follows the schedule of one long run;
- ``learning_rate``: PPO's current adaptive-schedule learning rate (a fresh optimizer starts from it);
- ``config`` (the resolved learner config), ``contract`` (the training env's policy contract), ``relay`` (the
  relay's totals: id, hand-overs, env steps, GPU minutes).

Not saved: the optimizers' Adam moments by default (12 MB more; ``with_optimizer=True`` writes them to
``optimizer.pt``, which is loaded when present) and the AMP replay buffer (1M windows, 1.2 GB): after a resume
it is refilled by the first rollout before the discriminator's first update, and holds only fresh policy windows
until it is full again.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

STATE_FILENAME = "state.pt"
OPTIMIZER_FILENAME = "optimizer.pt"
FORMAT = "newton-skate-relay/1"
REQUIRED_KEYS = ("format", "gait", "wheel_model", "layout_signature", "actor_state_dict", "critic_state_dict",
                 "discriminator_state_dict", "iteration", "sim_step_counter", "learning_rate", "relay")


class RelayStateError(ValueError):
    """A relay state is missing, truncated, corrupted or incomplete."""


def is_relay_state(path: str | os.PathLike) -> bool:
    """True for a relay folder (any directory: it must then hold ``state.pt``) or a file named ``state.pt``."""
    path = Path(path)
    return path.is_dir() or path.name == STATE_FILENAME


def state_file(path: str | os.PathLike) -> Path:
    """``<dir>/state.pt`` for a folder, the path itself for a file; raise ``RelayStateError`` if it is missing."""
    path = Path(path)
    file = path / STATE_FILENAME if path.is_dir() else path
    if not file.is_file():
        raise RelayStateError(f"no relay state: {file} does not exist (a hand-over writes it)")
    return file


def _float32(state_dict: dict) -> dict:
    """Detached CPU copies; floating tensors as float32 (normalizer counts keep their integer dtype)."""
    return {k: (v.detach().to("cpu", torch.float32) if v.is_floating_point() else v.detach().cpu())
            for k, v in state_dict.items()}


def read_state(path: str | os.PathLike) -> dict:
    """Load and validate a relay state file or folder (CPU tensors); raise ``RelayStateError`` naming the problem."""
    file = state_file(path)
    try:
        state = torch.load(file, map_location="cpu", weights_only=False)
    except Exception as error:  # noqa: BLE001 -- any unpickling failure means the file is unusable
        raise RelayStateError(
            f"{file} is not a readable relay state (truncated or corrupted: {type(error).__name__}: {error})"
        ) from error
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        found = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise RelayStateError(f"{file} is not a relay state of format {FORMAT!r} (found {found!r})")
    missing = [k for k in REQUIRED_KEYS if k not in state]
    if missing:
        raise RelayStateError(f"{file} lacks {missing}")
    return state


def build_state(*, actor: dict, critic: dict, discriminator: dict, iteration: int, sim_step_counter: int,
                learning_rate: float, contract: dict, config: dict | None, relay: dict,
                overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """Assemble a relay state dict from network state dicts and the training counters."""
    return {
        "format": FORMAT,
        "gait": contract["gait"],
        "wheel_model": contract["wheel_model"],
        "layout_signature": contract["layout_signature"],
        "actor_state_dict": _float32(actor),
        "critic_state_dict": _float32(critic),
        "discriminator_state_dict": _float32(discriminator),
        "iteration": int(iteration),
        "sim_step_counter": int(sim_step_counter),
        "learning_rate": float(learning_rate),
        "contract": contract,
        "config": config,
        "relay": dict(relay),
        "overrides": list(overrides),  # train.py --set overrides it was trained with; a resume applies them again
    }


def state_from_checkpoint(checkpoint: str | os.PathLike, *, contract: dict, config: dict | None,
                          relay: dict) -> tuple[dict, dict | None]:
    """Relay state (and the optimizer states, or None) from an rsl-rl checkpoint ``model_<it>.pt`` of SkateRunner.

    ``model_<it>.pt`` is saved after iteration ``it``, so ``it + 1`` iterations are complete.
    """
    saved = torch.load(checkpoint, map_location="cpu", weights_only=False)
    meta = (saved.get("infos") or {}).get("newton_skate") or {}
    if "sim_step_counter" not in meta:
        raise RelayStateError(
            f"{checkpoint} has no curriculum step counter (written before checkpoints saved it); resume it with "
            "train.py and hand the new run over"
        )
    learning_rate = meta.get("learning_rate", saved["optimizer_state_dict"]["param_groups"][0]["lr"])
    state = build_state(actor=saved["actor_state_dict"], critic=saved["critic_state_dict"],
                        discriminator=saved["discriminator_state_dict"], iteration=saved["iter"] + 1,
                        sim_step_counter=meta["sim_step_counter"], learning_rate=learning_rate, contract=contract,
                        config=config, relay=relay, overrides=meta.get("overrides", ()))
    optimizers = {"optimizer_state_dict": saved["optimizer_state_dict"],
                  "discriminator_optimizer_state_dict": saved.get("discriminator_optimizer_state_dict")}
    return state, optimizers


def write_state(out_dir: str | os.PathLike, state: dict, optimizers: dict | None = None) -> Path:
    """Write ``state.pt`` (and ``optimizer.pt`` when ``optimizers`` is given, else remove a stale one) atomically."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / STATE_FILENAME
    _atomic_save(state, target)
    optimizer_path = out_dir / OPTIMIZER_FILENAME
    if optimizers is not None:
        _atomic_save({"format": FORMAT, "iteration": state["iteration"], **optimizers}, optimizer_path)
    elif optimizer_path.exists():
        optimizer_path.unlink()  # moments of an older iteration would not match the weights
    return target


def _atomic_save(obj, target: Path) -> None:
    tmp = target.with_name(target.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, target)


def runner_state(runner, *, relay: dict, config: dict | None = None) -> dict:
    """Relay state of a live ``SkateRunner`` after ``runner.iterations_done`` iterations."""
    alg = runner.alg
    return build_state(actor=alg._raw_actor.state_dict(), critic=alg._raw_critic.state_dict(),
                       discriminator=alg.discriminator.state_dict(), iteration=runner.iterations_done,
                       sim_step_counter=runner.sim_step_counter, learning_rate=alg.learning_rate,
                       contract=runner.contract, config=config if config is not None else runner.cfg, relay=relay,
                       overrides=getattr(runner, "config_overrides", ()))


def load_relay_state(runner, path: str | os.PathLike, load_cfg: dict | None = None) -> dict:
    """Restore a ``SkateRunner`` from a relay folder or ``state.pt``; return the state's ``relay`` metadata.

    ``load_cfg`` keys as rsl-rl's (``actor``, ``critic``, ``iteration``, ``optimizer``) plus ``discriminator`` and
    ``discriminator_optimizer`` (AMPPPO's); None loads everything: networks and normalizers, the iteration, the
    curriculum step counter, the learning rate and, if ``optimizer.pt`` is beside the state, both optimizers.
    """
    from newton_skate.amp.runner import CheckpointMismatchError

    file = state_file(path)
    state = read_state(file)
    contract = runner.contract
    if state["gait"] != contract["gait"]:
        raise CheckpointMismatchError(f"{file}: relay state is for gait {state['gait']!r}, this run is "
                                      f"{contract['gait']!r}")
    if state["layout_signature"] != contract["layout_signature"]:
        raise CheckpointMismatchError(
            f"{file}: observation/action layout {state['layout_signature']} differs from this run's "
            f"{contract['layout_signature']} (history length, terms, joints or action scales changed)"
        )
    want = (lambda key: True) if load_cfg is None else (lambda key: bool(load_cfg.get(key)))
    alg = runner.alg
    device = runner.device
    to_device = lambda sd: {k: v.to(device) for k, v in sd.items()}  # noqa: E731
    try:
        if want("actor"):
            alg._raw_actor.load_state_dict(to_device(state["actor_state_dict"]))
        if want("critic"):
            alg._raw_critic.load_state_dict(to_device(state["critic_state_dict"]))
        if want("discriminator"):
            alg.discriminator.load_state_dict(to_device(state["discriminator_state_dict"]))
    except RuntimeError as error:
        raise CheckpointMismatchError(f"{file}: network shapes differ from this run's config ({error})") from error
    if want("iteration"):
        runner.current_learning_iteration = state["iteration"]
        runner.iterations_done = state["iteration"]
        runner.sim_step_counter = state["sim_step_counter"]
        runner.set_learning_rate(state["learning_rate"])
        runner.loaded_state = {"source": str(file), "iteration": state["iteration"],
                               "sim_step_counter": state["sim_step_counter"],
                               "learning_rate": state["learning_rate"], "relay": dict(state["relay"])}
    optimizer_path = file.with_name(OPTIMIZER_FILENAME)
    if want("optimizer") and optimizer_path.is_file():
        optimizers = torch.load(optimizer_path, map_location=device, weights_only=False)
        if optimizers.get("iteration") != state["iteration"]:
            raise RelayStateError(f"{optimizer_path} is from iteration {optimizers.get('iteration')}, "
                                  f"{file} from {state['iteration']}: remove the stale optimizer file")
        alg.optimizer.load_state_dict(optimizers["optimizer_state_dict"])
        runner.set_learning_rate(state["learning_rate"])
        if want("discriminator_optimizer") and optimizers.get("discriminator_optimizer_state_dict") is not None:
            alg.discriminator_optimizer.load_state_dict(optimizers["discriminator_optimizer_state_dict"])
    return dict(state["relay"])

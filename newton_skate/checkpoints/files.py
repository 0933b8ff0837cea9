"""Saved policies, checked before anything is built: rsl-rl checkpoints (``model_<it>.pt`` with newton-skate
metadata), run folders (their latest checkpoint) and relay folders (``policies/<gait>`` holding ``state.pt``).

Opening the file here means a truncated or corrupt file, a file that is not a newton-skate checkpoint, or one of
another gait or observation layout is refused in about the time it takes to import torch (building an env costs
10-20 s on a CPU).
"""

from __future__ import annotations

import re
from pathlib import Path

from newton_skate.cli import CliError, MissingInputError, first_line, say


def _checkpoint_iteration(path: Path) -> int:
    match = re.fullmatch(r"model_(\d+)\.pt", path.name)
    return int(match.group(1)) if match else -1


def resolve_checkpoint(text: str | Path, *, gait: str | None = None, flag: str = "--checkpoint") -> Path:
    """Return the checkpoint file ``text`` names: a ``model_<it>.pt``, or a run folder (its latest one).

    The file is opened here, so a truncated or corrupt file, a file that is not a newton-skate checkpoint, or
    one of the other gait is refused before any environment is built.
    """
    path = Path(text).expanduser()
    if not path.exists():
        raise MissingInputError(f"{flag} {path} does not exist (pass logs/<gait>/<run>/model_<it>.pt or the run "
                                "folder)")
    if path.is_dir():
        models = sorted((p for p in path.glob("model_*.pt") if _checkpoint_iteration(p) >= 0),
                        key=_checkpoint_iteration)
        if not models:
            raise CliError(f"{flag} {path} is a folder without model_<it>.pt checkpoints")
        path = models[-1]
        say(f"{flag}: using {path} (the latest of {len(models)} checkpoint(s) in the folder)")
    check_checkpoint_file(path, gait=gait, flag=flag)
    return path


def check_checkpoint_file(path: Path, *, gait: str | None = None, flag: str = "--checkpoint") -> dict:
    """Load ``path`` on the CPU and check it is a readable newton-skate checkpoint (of ``gait``); return it."""
    import torch

    try:
        saved = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as error:  # truncated zips, pickles and random bytes raise many types
        raise CliError(f"{flag} {path}: not a readable PyTorch checkpoint, the file is truncated or corrupt "
                       f"({type(error).__name__}: {first_line(error)})", exit_code=1) from None
    if not isinstance(saved, dict) or "actor_state_dict" not in saved:
        raise CliError(f"{flag} {path}: not an rsl-rl checkpoint (no actor_state_dict); pass a model_<it>.pt "
                       "written by train.py", exit_code=1)
    meta = (saved.get("infos") or {}).get("newton_skate")
    if meta is None:
        raise CliError(f"{flag} {path}: not a newton-skate checkpoint (no gait/layout metadata)", exit_code=1)
    if gait is not None and meta.get("gait") != gait:
        raise CliError(f"{flag} {path}: checkpoint of the {meta.get('gait')} gait, this run is --gait {gait}")
    if gait is not None and "layout_signature" in meta:
        check_layout(meta["layout_signature"], gait=gait, source=f"{flag} {path}")
    return saved


def expected_layout(gait: str) -> str:
    """The ``layout_signature`` this code's ``gait`` config gives an env, computed without building one."""
    import types

    from newton_skate.env.contract import layout_signature
    from newton_skate.tasks import GAITS

    return layout_signature(types.SimpleNamespace(cfg=GAITS[gait]()))  # what the env's contract will say


def check_layout(signature: str, *, gait: str, source: str) -> None:
    """Raise ``CliError`` (exit 1) if a saved policy's observation/action layout is not this code's for ``gait``."""
    expected = expected_layout(gait)
    if signature != expected:
        raise CliError(f"{source}: trained with another observation/action layout ({signature}, this code: "
                       f"{expected}): history length, observation terms, joints or action scales changed since; "
                       "retrain, or use the code version it was trained with", exit_code=1)


def check_relay_folder(path: Path, *, gait: str | None = None, flag: str = "--checkpoint") -> dict:
    """Read a relay state (``policies/<gait>`` or its ``state.pt``) on the CPU and check it is readable, of
    ``gait`` and of this code's layout; return it. An env costs 50-120 s to build on a loaded CPU: a stale relay
    folder is refused before that, in the time of a missing-path refusal."""
    from newton_skate.checkpoints.relay_state import RelayStateError, read_state

    try:
        state = read_state(path)
    except RelayStateError as error:
        raise CliError(f"{flag} {path}: {first_line(error)}", exit_code=1) from None
    if gait is not None and state["gait"] != gait:
        raise CliError(f"{flag} {path}: relay state of the {state['gait']} gait, this run is --gait {gait}")
    if gait is not None:
        check_layout(state["layout_signature"], gait=gait, source=f"{flag} {path}")
    return state


def resolve_policy_source(text: str | Path, *, gait: str | None = None, flag: str = "--checkpoint") -> Path:
    """A policy to load: a relay folder (``policies/<gait>`` holding ``state.pt``) or its ``state.pt`` as given
    (read and checked here: readable, gait, layout), else a checkpoint file or run folder through
    ``resolve_checkpoint``."""
    path = Path(text).expanduser()
    if path.name == "state.pt" and path.is_file() or path.is_dir() and (path / "state.pt").is_file():
        check_relay_folder(path, gait=gait, flag=flag)
        return path
    if path.is_dir() and not any(path.glob("model_*.pt")):
        raise CliError(f"{flag} {path} is a folder with neither model_<it>.pt checkpoints (a training run) nor "
                       "state.pt (a relay folder)")
    return resolve_checkpoint(path, gait=gait, flag=flag)


def stored_overrides(path: str | Path) -> list[str]:
    """The ``train.py --set`` overrides a relay folder / ``state.pt`` or a ``model_<it>.pt`` was trained with ([]
    for one saved before overrides were stored)."""
    import torch

    from newton_skate.checkpoints.relay_state import is_relay_state, read_state

    path = Path(path)
    if is_relay_state(path):
        return list(read_state(path).get("overrides") or [])
    saved = torch.load(path, map_location="cpu", weights_only=False)
    meta = (saved.get("infos") or {}).get("newton_skate") or {}
    return list(meta.get("overrides") or [])

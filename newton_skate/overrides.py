"""``--set KEY=VALUE``: any field of the gait config or the learner config from the command line.

Keys are dotted paths into two dataclass trees:

- ``env.<field>...`` the gait's task config (``newton_skate.tasks``: rewards, commands, resets, terminations, ...),
  e.g. ``env.reset.speed_tolerance=inf``, ``env.only_positive_rewards=false``;
- ``sim.<field>`` the simulator config (``SimConfig``: solver, contacts, physics steps), e.g.
  ``sim.contact_solimp_dmin=0.95``, ``sim.physics_dt=0.006666666666666667 sim.decimation=3`` (the control period
  stays 0.02 s; the worlds, wheel model and device come from their own flags). The hand-over evaluation and
  ``evaluate.py`` run a policy under the ``sim.`` overrides it was trained with (``sim_overrides``);
- anything else (optionally prefixed ``learner.``) the learner config (``AMPRunnerCfg``), e.g.
  ``ppo.learning_rate=1e-4``, ``amp.learning_rate=5e-5``, ``init_noise_std=0.1``.

Values are parsed by the field's declared type: ``float`` (``inf`` allowed), ``int``, ``bool`` (true/false/1/0/on/
off), ``str``, an enum by member name, ``None`` for optional fields (``none``), tuples as comma-separated items
(``noise_std_range=0.02,0.3``) or a JSON list, and ``Literal`` choices. An unknown key or a value of the wrong type
is a ``CliError`` naming the key (and the nearest known key). The env overrides are applied before the learner
config is derived from the gait config (the learner copies its AMP constants from it), so ``env.amp.eta=0.5``
reaches the discriminator. The list is stored in ``config.json`` and in every checkpoint and relay state, so a
resumed chunk applies the same overrides (``merge_overrides``).
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import json
import math
import types
import typing
from typing import Any, Literal, get_args, get_origin

from newton_skate.cli import CliError

ENV_PREFIX = "env."
SIM_PREFIX = "sim."
LEARNER_PREFIX = "learner."
SIM_FLAGS = {"num_worlds": "--num-envs", "wheel_model": "--wheel-model", "device": "--device"}
"""``SimConfig`` fields a run sets from its own flags, not through ``--set sim.``."""


@dataclasses.dataclass(frozen=True)
class Override:
    """One parsed ``KEY=VALUE`` (``tree`` is "env" or "learner"; ``path`` the fields below the tree's root)."""

    tree: str
    path: tuple[str, ...]
    raw: str

    @property
    def key(self) -> str:
        return ".".join((self.tree, *self.path))

    def text(self) -> str:
        return f"{self.key}={self.raw}"


def parse_override(text: str) -> Override:
    """Split ``KEY=VALUE`` (KEY dotted; ``env.`` for the gait config, ``learner.`` or nothing for the learner)."""
    key, sep, raw = str(text).partition("=")
    key = key.strip()
    if not sep or not key:
        raise CliError(f"--set {text!r}: expected KEY=VALUE, e.g. --set ppo.learning_rate=1e-4 or "
                       "--set env.reset.speed_tolerance=inf")
    if key.startswith(ENV_PREFIX):
        tree, rest = "env", key[len(ENV_PREFIX):]
    elif key.startswith(SIM_PREFIX):
        tree, rest = "sim", key[len(SIM_PREFIX):]
    elif key.startswith(LEARNER_PREFIX):
        tree, rest = "learner", key[len(LEARNER_PREFIX):]
    else:
        tree, rest = "learner", key
    path = tuple(part for part in rest.split("."))
    if not all(path):
        raise CliError(f"--set {text!r}: empty field name in {key!r}")
    return Override(tree, path, raw.strip())


def merge_overrides(stored: list[str] | tuple[str, ...], given: list[str] | tuple[str, ...]) -> list[str]:
    """The overrides of a resumed run: the stored ones, then the given ones; a key given again keeps its newest
    value (in the position of its first appearance)."""
    merged: dict[str, str] = {}
    for text in (*stored, *given):
        override = parse_override(text)
        merged[override.key] = override.text()
    return list(merged.values())


def changed_env_overrides(stored: list[str] | tuple[str, ...], merged: list[str] | tuple[str, ...]) -> list[str]:
    """The ``env.`` overrides of ``merged`` (a resumed run's list) that ``stored`` (its state's) does not hold with the
    same value: what the resume changes in the task, its rewards included."""
    before = {o.key: o.text() for o in map(parse_override, stored)}
    return [o.text() for o in map(parse_override, merged) if o.tree == "env" and before.get(o.key) != o.text()]


def sim_overrides(texts: list[str] | tuple[str, ...]) -> dict:
    """The ``sim.`` overrides of ``texts`` (a run's ``--set`` list) as checked ``SimConfig`` keyword arguments ({}
    without any). A ``CliError`` names a field set by its own flag, a bad solver option or a control period other
    than 0.02 s, at which every policy, relay and evaluation here runs."""
    from newton_skate.sim.config import SimConfig, check_control_period, check_solver_options

    overrides = [o for o in map(parse_override, texts) if o.tree == "sim"]
    for override in overrides:
        if override.path[0] in SIM_FLAGS:
            raise CliError(f"--set {override.text()}: set {override.path[0]} with {SIM_FLAGS[override.path[0]]}")
    cfg = apply_overrides(SimConfig(), overrides, tree="sim")
    try:
        check_solver_options(cfg)
        check_control_period(cfg)
    except ValueError as error:
        raise CliError(f"--set {' '.join(o.text() for o in overrides)}: {error}") from None
    return {o.path[0]: getattr(cfg, o.path[0]) for o in overrides}


def apply_overrides(root: Any, overrides: list[Override], *, tree: str) -> Any:
    """Set each override of ``tree`` on the dataclass ``root`` in place (validating by re-running the owner's
    ``__post_init__``); return ``root``."""
    for override in overrides:
        if override.tree != tree:
            continue
        owner = root
        for depth, name in enumerate(override.path[:-1]):
            owner = _child(owner, name, override, depth)
        name = override.path[-1]
        hints = _field_hints(owner, override, len(override.path) - 1)
        if name not in hints:
            _unknown(override, owner, len(override.path) - 1)
        value = parse_value(override.raw, hints[name], key=override.key)
        try:
            replaced = dataclasses.replace(owner, **{name: value})
        except (TypeError, ValueError) as error:
            raise CliError(f"--set {override.text()}: {error}") from None
        setattr(owner, name, getattr(replaced, name))
    return root


def known_keys(root: Any, tree: str) -> list[str]:
    """Every settable dotted key of a config tree (for hints and ``--help``)."""
    keys = []

    def walk(obj, prefix):
        for field in dataclasses.fields(obj):
            value = getattr(obj, field.name)
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                walk(value, f"{prefix}{field.name}.")
            else:
                keys.append(prefix + field.name)

    walk(root, f"{tree}.")
    return keys


def parse_value(raw: str, annotation: Any, *, key: str) -> Any:
    """Parse ``raw`` as a value of the type ``annotation``; ``CliError`` naming ``key`` when it is not one."""
    try:
        return _parse(raw.strip(), annotation)
    except (ValueError, TypeError, json.JSONDecodeError) as error:
        raise CliError(f"--set {key}={raw}: not a {_type_name(annotation)} ({error})") from None


def _parse(raw: str, annotation: Any) -> Any:
    origin, args = get_origin(annotation), get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if type(None) in args and raw.lower() in ("none", "null"):
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return _parse(raw, option)
            except (ValueError, TypeError, json.JSONDecodeError) as error:
                errors.append(str(error))
        raise ValueError("; ".join(errors))
    if origin is Literal:
        for choice in args:
            if str(choice) == raw:
                return choice
        raise ValueError(f"choose one of {', '.join(map(str, args))}")
    if origin is tuple:
        items = _items(raw)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_parse(str(item), args[0]) for item in items)
        if len(items) != len(args):
            raise ValueError(f"expected {len(args)} items, got {len(items)}")
        return tuple(_parse(str(item), arg) for item, arg in zip(items, args, strict=True))
    if annotation is bool:
        lowered = raw.lower()
        if lowered in ("true", "1", "yes", "on"):
            return True
        if lowered in ("false", "0", "no", "off"):
            return False
        raise ValueError("expected true or false")
    if annotation is int:
        return int(raw)
    if annotation is float:
        value = float(raw)
        if math.isnan(value):
            raise ValueError("NaN is not a setting")
        return value
    if annotation is str:
        return raw
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        for member in annotation:
            if raw.upper() == member.name or raw == str(member.value):
                return member
        raise ValueError(f"choose one of {', '.join(m.name for m in annotation)}")
    raise TypeError(f"fields of type {_type_name(annotation)} cannot be set from the command line")


def _items(raw: str) -> list:
    if raw.startswith("["):
        items = json.loads(raw)
        if not isinstance(items, list):
            raise ValueError("expected a list")
        return items
    return [item.strip() for item in raw.split(",") if item.strip()] if raw else []


def _type_name(annotation: Any) -> str:
    return getattr(annotation, "__name__", None) or str(annotation).replace("typing.", "")


def _field_hints(owner: Any, override: Override, depth: int) -> dict[str, Any]:
    if not dataclasses.is_dataclass(owner):
        _unknown(override, owner, depth)
    hints = typing.get_type_hints(type(owner))
    return {f.name: hints[f.name] for f in dataclasses.fields(owner)}


def _child(owner: Any, name: str, override: Override, depth: int) -> Any:
    hints = _field_hints(owner, override, depth)
    value = getattr(owner, name, None) if name in hints else None
    if not (dataclasses.is_dataclass(value) and not isinstance(value, type)):
        _unknown(override, owner, depth)
    return value


def _unknown(override: Override, owner: Any, depth: int) -> None:
    prefix = ".".join((override.tree, *override.path[:depth]))
    names = [f"{prefix}.{f.name}" for f in dataclasses.fields(owner)] if dataclasses.is_dataclass(owner) else []
    failing = ".".join((override.tree, *override.path[:depth + 1]))
    nearest = difflib.get_close_matches(failing, names, n=1, cutoff=0.0)
    hint = f"; nearest key: {nearest[0]}" if nearest else ""
    raise CliError(f"--set {override.text()}: unknown key {override.key!r}{hint}")

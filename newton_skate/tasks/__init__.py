"""Gait configs and their registry: ``GAITS[name](evaluation=...)`` returns a fresh config.

The registry is the one list of gaits (mjlab's ``tasks/registry.py``): every command line's ``--gait`` choices
(``GAIT_NAMES``, ``Gait``), the learner's per-gait defaults, the evaluation's default engine and protocols and the
hand-over's settings read its entries. A gait is one module beside ``pump_glide.py`` (its reward weights dataclass
and config factory) plus one :class:`GaitEntry` here; the reward table is the weights dataclass itself (its field
names pick the ``kernels/rewards.py`` terms, in order). The per-gait tables that hold code rather than values (the
motion synthesizers, ``newton_skate.motion.build``'s dataset sessions) are keyed by these names, and
tests/tasks/test_registry.py checks that they have exactly the registry's keys.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from newton_skate.tasks import pump_glide, push_glide
from newton_skate.tasks.common import SkateTaskCfg
from newton_skate.tasks.pump_glide import pump_glide_cfg
from newton_skate.tasks.push_glide import push_glide_cfg


@dataclass(frozen=True, kw_only=True)
class GaitEntry:
    """One registered gait: its config factory and the per-gait values of the programs around the env.

    Calling the entry builds a fresh config (``GAITS["pump"](evaluation=True)``), as the factory does.
    """

    name: str
    """Registry key, ``--gait`` value and ``cfg.gait``."""
    make_cfg: Callable[..., SkateTaskCfg]
    """Config factory, ``make_cfg(evaluation: bool = False)``: the env's whole configuration."""
    experiment_name: str
    """Learner log folder name (``AMPRunnerCfg.experiment_name``)."""
    init_noise_std: float
    """The actor's initial std in action units when ``AMPRunnerCfg.init_noise_std_range_fraction`` is None
    (``AMPRunnerCfg.init_noise_std``; docs/decisions.md: both are ~0.05 rad on the legs)."""
    eval_engine: Literal["newton", "mujoco"]
    """``evaluate.py``'s default ``--engine``."""
    protocols: tuple[str, ...]
    """``evaluate.py``'s protocols of this gait (``newton_skate.eval.protocols.PROTOCOLS`` keys), run by default;
    another gait's are refused."""
    handover_steady_delay: bool
    """The hand-over's statistics start ``PUSH_STABLE_DELAY`` (newton_skate/eval/protocols.py, the paper's Push table)
    after the command onset, not right at it: a pushing gait needs that long to reach a steady speed."""
    handover_headline: Literal["completion", "survival"]
    """What the hand-over's ``completion_rate`` is called in progress.csv (``eval_<headline>_<command>``)."""
    speed_bin_width: float
    """[m/s] Forward-speed histogram bin of the dataset's stats report (``python -m newton_skate.motion stats``)."""
    handover_commands: tuple[float, ...] = (0.10, 0.30, 0.50)
    """[m/s] The hand-over evaluation's commanded forward speeds (``relay/evaluation.py``); all in one batched env, so
    more commands cost worlds, not steps."""

    def __call__(self, *, evaluation: bool = False) -> SkateTaskCfg:
        """Build a fresh config of this gait (the evaluation variant with ``evaluation``)."""
        cfg = self.make_cfg(evaluation=evaluation)
        if cfg.gait != self.name:
            raise ValueError(f"gait {self.name!r}: its factory built a config of gait {cfg.gait!r}")
        return cfg

    @property
    def dataset_stem(self) -> str:
        """File stem of the gait's reference dataset (``data/motions/<stem>.npz``), from its ``amp.motion_file``."""
        return self.make_cfg().amp.motion_file.rsplit("/", 1)[-1].removesuffix(".npz")


GAITS: dict[str, GaitEntry] = {}
"""Gait name → entry (callable: ``GAITS[name](evaluation=...)`` returns a fresh config)."""


def register_gait(entry: GaitEntry) -> GaitEntry:
    """Add ``entry`` to ``GAITS`` (a name may be registered once); return it."""
    if entry.name in GAITS:
        raise ValueError(f"gait {entry.name!r} is registered already")
    GAITS[entry.name] = entry
    return entry


register_gait(GaitEntry(
    name=pump_glide.NAME, make_cfg=pump_glide_cfg, experiment_name="t1_pump_glide", init_noise_std=0.15,
    eval_engine="newton", protocols=("pump-sweep", "pump-long-horizon", "robustness"), handover_steady_delay=False,
    handover_headline="completion", speed_bin_width=0.05,
))
register_gait(GaitEntry(
    name=push_glide.NAME, make_cfg=push_glide_cfg, experiment_name="t1_push_glide", init_noise_std=0.1,
    eval_engine="mujoco", protocols=("push-velocity", "push-support", "robustness"), handover_steady_delay=True,
    handover_headline="survival", speed_bin_width=0.1,
    # the paper's five Push commands: milestone 2 reads whether the speed rises through all of them
    handover_commands=(0.1, 0.2, 0.3, 0.4, 0.5),
))

GAIT_NAMES: tuple[str, ...] = tuple(GAITS)
"""The registered gaits at import, in registration order: every ``--gait`` ``choices``."""
Gait = Literal[GAIT_NAMES]  # type: ignore[valid-type]
"""The ``--gait`` type of the tyro command lines (``Literal`` of ``GAIT_NAMES``)."""


def gait_entry(name: str) -> GaitEntry:
    """Return the registered entry of ``name``; raise ``KeyError`` naming the registered gaits."""
    try:
        return GAITS[name]
    except KeyError:
        raise KeyError(f"unknown gait {name!r}; choose one of {', '.join(GAITS)}") from None


__all__ = ["GAITS", "GAIT_NAMES", "Gait", "GaitEntry", "gait_entry", "pump_glide_cfg", "push_glide_cfg",
           "register_gait"]

"""Learner configuration: one dataclass tree per gait, turned into rsl-rl 5.5's runner config dict.

rsl-rl 5.5's ``OnPolicyRunner`` reads ``num_steps_per_env``, ``save_interval``, ``obs_groups`` (observation set ->
env observation groups), ``actor``/``critic`` (model class and kwargs), ``algorithm`` (class and kwargs) and, when
present, ``logger``, ``run_name``, ``check_for_nan`` and ``torch_compile_mode``. The algorithm entry names
``newton_skate.amp.amp_ppo:AMPPPO``; rsl-rl's own ``PPO.construct_algorithm`` builds it and forwards ``amp_cfg``.

The paper gives the AMP constants (eta, lambda_gp, c_amp), the style/task weights per gait and that PPO uses the
adaptive KL schedule with gradient clipping. The AMP constants have one home, the gait config's ``amp`` block
(``newton_skate.tasks.common.AmpConstantsCfg``): :meth:`DiscriminatorTrainingCfg.from_task` copies them into the
learner config, which has no
values of its own for them. The paper does not give the remaining PPO numbers, the discriminator learning rate or
the replay size; those are rsl-rl's defaults and the usual AMP choices, marked below.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from newton_skate.tasks.common import AmpConstantsCfg, SkateTaskCfg


@dataclass(kw_only=True)
class DiscriminatorCfg:
    """Network of the discriminator D_psi (its loss and reward constants are in :class:`DiscriminatorTrainingCfg`)."""

    hidden_dims: tuple[int, ...] = (1024, 512)
    """Hidden layer sizes of the D MLP."""
    activation: str = "elu"
    """Hidden activation of the D MLP."""


@dataclass(kw_only=True)
class DiscriminatorTrainingCfg:
    """AMP block of the algorithm config (``algorithm.amp_cfg``).

    The first five fields are the gait's AMP constants; build them with :meth:`from_task` so that they are the gait
    config's values.
    """

    amp_reward_weight: float
    """w_amp in r = w_amp r_amp + w_task r_task (gait config)."""
    task_reward_weight: float
    """w_task in r = w_amp r_amp + w_task r_task (gait config)."""
    c_amp: float
    """Style reward scale, r_amp = c_amp (1 + tanh(eta D)) (gait config)."""
    eta: float
    """Scale inside tanh in L_D and r_amp (gait config)."""
    lambda_gp: float
    """Gradient-penalty weight of L_D (gait config)."""
    obs_group: str = "amp"
    """Env observation group holding the flattened AMP window of the current step."""
    discriminator: DiscriminatorCfg = field(default_factory=DiscriminatorCfg)
    """Network of D."""
    # Discriminator training. The paper gives L_D and its constants, nothing about how often or how hard D is
    # trained; with rsl-rl's PPO sizes (5 epochs x 4 mini-batches) D took 20 Adam steps per iteration and separated
    # policy from reference within a few dozen iterations (issue 14: D(ref) - D(pi) ~ 19, r_amp 2.04 -> 0.08).
    # The fields below are the saturation controls (docs/amp.md, "Discriminator saturation": measurements).
    learning_rate: float = 2.5e-5
    """Fixed learning rate of D's own optimizer (before: 1e-4; MimicKit 2.5e-4). With 4 steps per iteration this keeps
    D(ref) - D(pi) at 3.4 after 25 iterations against a fixed policy, where 1e-4 reached 6.9 (docs/amp.md)."""
    optimizer: str = "adamw"
    """Optimizer name understood by ``rsl_rl.utils.resolve_optimizer``; ``adamw`` decays weights decoupled from the
    gradient, ``adam`` turns the weight decays below into an L2 term in the gradient."""
    num_updates_per_iteration: int = 4
    """D mini-batches (optimizer steps) per learning iteration (before: PPO's epochs x mini-batches = 20). D's
    separation grows with its step count: 20 steps of 1e-4 reached D(ref) - D(pi) = 10.5 in 25 iterations."""
    batch_size: int = 1024
    """Policy windows per D mini-batch, drawn from the replay buffer, plus as many reference windows (before: the
    rollout / 4, 24576 at 4096 envs). 1024 and 4096 gave the same D(ref) - D(pi) curve (within 0.05 over 13
    iterations), 1024 at a quarter of the cost."""
    logit_reg_weight: float = 0.0
    """w_logit: w_logit ||W_out||^2 (output layer's weights) added to L_D (MimicKit: 0.01). Off: even 1.0 changed
    D(ref) - D(pi) by < 1.5 % (D's scores grow through its hidden layers, ||W_out|| stays ~0.6)."""
    weight_decay: float = 0.0
    """Weight decay of D's hidden layers (weights and biases; HUSKY 1e-3, MimicKit 1e-4). Off: 1e-3 (and 1e-3 on the
    output layer, as an L2 gradient under Adam, with logit regularization 0.01) changed D(ref) - D(pi) by < 0.2 %."""
    output_weight_decay: float = 0.0
    """Weight decay of D's output layer (weights and bias; HUSKY 1e-1). Off, like ``weight_decay``."""
    replay_buffer_size: int = 1_000_000
    """Policy windows kept for D's "fake" batches (not in the paper; common AMP value)."""
    normalizer_std_floor: tuple[float, ...] = ()
    """Floor under the AMP normalizer's std per frame block (``kernels.amp.AMP_FRAME_TERMS`` order: joint positions
    [rad], joint velocities [rad/s], key points [m], root linear [m/s] and angular velocity [rad/s]); () none. The
    reference holds some features nearly constant (root angular velocity std 0.022 rad/s), which the normalizer
    magnifies into a jitter detector (docs/amp.md, "A style signal that survives exploration")."""
    reference_noise_std: tuple[float, ...] = ()
    """Std of Gaussian noise added to the reference windows D trains on (and the normalizer sees), per frame block as
    ``normalizer_std_floor``; () none. Matched to the PD jitter of an exploring policy, it keeps D from telling the
    two apart by jitter alone; the paper's loss is unchanged."""

    def __post_init__(self) -> None:
        """Refuse settings that would make D's training ill-defined, naming the field."""
        for name in ("num_updates_per_iteration", "batch_size", "replay_buffer_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"DiscriminatorTrainingCfg.{name} must be an integer >= 1, got {value!r}")
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"DiscriminatorTrainingCfg.learning_rate must be finite and > 0, got {self.learning_rate}")
        for name in ("logit_reg_weight", "weight_decay", "output_weight_decay"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"DiscriminatorTrainingCfg.{name} must be finite and >= 0, got {value}")
        from newton_skate.kernels.layout import AMP_FRAME_TERMS

        for name in ("normalizer_std_floor", "reference_noise_std"):
            values = tuple(getattr(self, name))
            if values and (len(values) != len(AMP_FRAME_TERMS) or not all(math.isfinite(v) and v >= 0
                                                                           for v in values)):
                raise ValueError(f"DiscriminatorTrainingCfg.{name} needs {len(AMP_FRAME_TERMS)} finite values >= 0 "
                                 f"(one per AMP frame "
                                 f"block: {', '.join(n for n, _ in AMP_FRAME_TERMS)}), got {values}")
            setattr(self, name, tuple(float(v) for v in values))

    @classmethod
    def from_task(cls, amp: AmpConstantsCfg, **learner_fields: Any) -> DiscriminatorTrainingCfg:
        """Build the learner's AMP block from the gait config's ``amp`` block (plus learner-only fields)."""
        return cls(
            amp_reward_weight=amp.amp_reward_weight,
            task_reward_weight=amp.task_reward_weight,
            c_amp=amp.c_amp,
            eta=amp.eta,
            lambda_gp=amp.lambda_gp,
            **learner_fields,
        )

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DiscriminatorTrainingCfg:
        """Rebuild the dataclass from its ``asdict`` form (as stored in the runner config dict)."""
        values = dict(values)
        disc = dict(values.get("discriminator", {}))
        if "hidden_dims" in disc:
            disc["hidden_dims"] = tuple(disc["hidden_dims"])  # the dict form stores lists (YAML-friendly)
        for name in ("normalizer_std_floor", "reference_noise_std"):
            if name in values:
                values[name] = tuple(values[name])
        values["discriminator"] = DiscriminatorCfg(**disc)
        unknown = sorted(set(values) - {f.name for f in fields(cls)})
        if unknown:
            raise ValueError(f"unknown DiscriminatorTrainingCfg fields {unknown} (an older config? D's updates are now"
                             " num_updates_per_iteration x batch_size)")
        return cls(**values)


@dataclass(kw_only=True)
class PPOCfg:
    """PPO hyperparameters (rsl-rl's ``PPO.__init__`` arguments)."""

    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.002
    """Entropy bonus (ours: the 0.01 of 2026-12-15 drifted the std up 0.50 -> 0.57; public AMP codes use 0-0.005).
    With a small std its gradient on the std (∝ 1/std) is strong, and ``AMPRunnerCfg.noise_std_range`` caps it."""
    learning_rate: float = 1.0e-4
    """Initial learning rate; the adaptive schedule then scales it to keep the KL near ``desired_kl``. 1e-4 (MimicKit's;
    rsl-rl's 1e-3 before 2026-12-18): Adam's first steps move every weight by ~lr, and at 1e-3 iteration 0 reached
    KL 10.5 and moved the mean action 0.54 sigma (Pump, 16 CPU worlds; 1e-4: KL 0.08, 0.10 sigma with the
    normalizer warm-up; docs/decisions.md)."""
    max_grad_norm: float = 1.0
    """Gradient clipping of actor and critic (paper: clipped)."""
    optimizer: str = "adam"
    use_clipped_value_loss: bool = False
    """rsl-rl's clipped value loss zeroes a sample's value gradient once it moved ``clip_param`` (0.2) from the rollout
    value: with returns of 40-70 the critic then climbs ~0.2-0.5 per iteration and the value loss stayed 30-67 for
    ~110 iterations (2026-12-15). Off: the plain squared error (Isaac Lab's humanoid_amp normalizes values instead)."""
    schedule: str = "adaptive"
    """KL-adaptive learning rate (paper)."""
    desired_kl: float = 0.01
    normalize_advantage_per_mini_batch: bool = False
    use_mixed_precision: bool = False
    """bf16 autocast of the update's forward passes: rsl-rl's own flag for actor and critic, which AMPPPO also
    applies to the discriminator's loss (scores and the loss itself stay float32). Off by default: a speed
    option measured by ``benchmarks.throughput --mixed-precision``."""


@dataclass(kw_only=True)
class AMPRunnerCfg:
    """Everything ``OnPolicyRunner`` needs besides the env, for one gait."""

    experiment_name: str
    """rsl-rl's experiment name (the gait's ``GaitEntry.experiment_name``)."""
    amp: DiscriminatorTrainingCfg
    """AMP block (weights differ per gait)."""
    ppo: PPOCfg = field(default_factory=PPOCfg)
    """PPO block."""
    num_steps_per_env: int = 24
    """Rollout length per iteration and world."""
    max_iterations: int = 30_000
    """Learning iterations of a full run (our choice; read by train.py, not by rsl-rl)."""
    save_interval: int = 500
    """Checkpoint every this many iterations."""
    run_name: str = ""
    """Optional suffix shown in the console log."""
    logger: str = "tensorboard"
    """rsl-rl log writer."""
    torch_compile_mode: str | None = None
    """rsl-rl's ``torch.compile`` of actor and critic (``default`` or ``max-autotune-no-cudagraphs``); None: off. The
    discriminator stays eager: its gradient penalty needs double backward, which ``torch.compile`` does not do."""
    actor_hidden_dims: tuple[int, ...] = (512, 256, 128)
    critic_hidden_dims: tuple[int, ...] = (512, 256, 128)
    activation: str = "elu"
    init_noise_std: float
    """Initial std of the Gaussian action distribution, in units of the gait's action ranges. Chosen by the first
    episode's length under that noise alone (``python -m newton_skate.analysis.start_probes --probe noise``, 32 CPU
    worlds, 2026-12-16): Pump 0.5 → 0.79 s, 0.25 → 1.31 s, 0.15 → 2.51 s, 0.1 → no fall in 3 s; Push (centred,
    trackable starts) 0.5 → 0.69 s, 0.15 → 1.18 s, 0.1 → 2.22 s, 0.07 → 2.76 s. Pump 0.15 and Push 0.1 are both
    ~0.05 rad on the legs (their ranges differ), like the ≈0.05 of public AMP codes (docs/decisions.md). The gait's
    value is its registry entry's (``GaitEntry.init_noise_std``)."""
    init_noise_std_range_fraction: float | None = 0.02
    """If set: the initial std of each joint is this fraction of the joint's range (upper - lower) [rad], divided by
    the gait's action range of that joint (``init_noise_std`` is then unused); a std in the anchors' units (MimicKit,
    ProtoMotions, Isaac Lab: 0.05 of the half range). None: ``init_noise_std`` action units for every joint.
    docs/decisions.md, "The initial std in radians", has the table per joint and the measurements."""
    noise_std_range: tuple[float, float] = (0.01, 3.0)
    """Clamp of the learned std in action units (rsl-rl's ``std_range``, one range for every action). rsl-rl clamps in
    ``forward``, so a std that reaches a bound gets no gradient there and stays: the range sits well outside the
    per-joint initial values (0.06-0.9 action units at ``init_noise_std_range_fraction`` 0.02); before 2026-12-18
    (scalar std 0.15 / 0.1) it was (0.02, 0.3) / (0.02, 0.2), 2x the initial."""
    normalizer_warmup: bool = True
    """Fit the actor's and critic's observation normalizers on one rollout of the initial policy before the first
    rollout that trains (a fresh run only). Without it (rsl-rl's order) iteration 0's update runs on identity
    normalizers: KL 2-15, and the mean action jumps 0.6-1.3 sigma when they are first fitted."""
    obs_normalization: bool = True
    """Empirical observation normalization in actor and critic (folded into the ONNX export)."""
    refit_value_on_resume: bool = True
    """On a resume whose ``env.`` overrides differ from those the state was trained with (a changed reward, e.g.
    ``env.reward_weight_unit=step``), refit the critic's output layer to the first rollout's returns before its first
    update (``amp/value_refit.py``); a resume with the stored overrides (a relay chunk) is not refit."""
    policy_obs_groups: tuple[str, ...] = ("policy",)
    """Env observation groups fed to the actor."""
    critic_obs_groups: tuple[str, ...] = ("critic",)
    """Env observation groups fed to the critic (privileged)."""


def initial_action_std(cfg: AMPRunnerCfg, action_scale) -> list[float]:
    """The actor's initial std per action (action units, ``t1.CONTROLLED_JOINTS`` order) for ``action_scale``
    [rad per unit action] (the gait config's ``actions.action_scale``)."""
    scale = [float(v) for v in action_scale]
    if cfg.init_noise_std_range_fraction is None:
        return [float(cfg.init_noise_std)] * len(scale)
    from newton_skate.robot import t1

    ranges = [t1.joint(name).upper - t1.joint(name).lower for name in t1.CONTROLLED_JOINTS]
    if len(ranges) != len(scale):
        raise ValueError(f"action_scale has {len(scale)} entries, the robot {len(ranges)} controlled joints")
    return [cfg.init_noise_std_range_fraction * r / s for r, s in zip(ranges, scale, strict=True)]


def amp_runner_cfg(task: SkateTaskCfg | str) -> AMPRunnerCfg:
    """Return a fresh learner config for a gait config (a gait name: its default config).

    The AMP constants come from the config's ``amp`` block; the experiment name and the initial std from the gait's
    registry entry (``newton_skate.tasks.GAITS``), so a registered gait needs no learner code of its own.
    """
    from newton_skate.tasks import GAITS, gait_entry

    if isinstance(task, str):
        task = gait_entry(task)()
    entry = GAITS.get(task.gait)
    if entry is None:
        raise ValueError(f"gait {task.gait!r} of the config is not registered (newton_skate.tasks.GAITS: "
                         f"{', '.join(GAITS)})")
    return AMPRunnerCfg(experiment_name=entry.experiment_name, amp=DiscriminatorTrainingCfg.from_task(task.amp),
                        init_noise_std=entry.init_noise_std)


def build_train_cfg(cfg: AMPRunnerCfg, action_scale=None) -> dict[str, Any]:
    """Build the rsl-rl 5.5 ``train_cfg`` dict for ``OnPolicyRunner(env, train_cfg, log_dir, device)``; with the gait's
    ``action_scale`` and ``init_noise_std_range_fraction`` set, also the per-action initial std
    (``init_std_per_action``, read by ``SkateRunner``; without ``action_scale``, e.g. a runner that only loads a
    trained policy, the scalar ``init_noise_std``). ``normalizer_warmup_steps``: read by ``SkateRunner.learn``."""
    per_action = None
    if cfg.init_noise_std_range_fraction is not None and action_scale is not None:
        per_action = initial_action_std(cfg, action_scale)
    model_common = {"class_name": "MLPModel", "activation": cfg.activation, "obs_normalization": cfg.obs_normalization}
    return {
        "num_steps_per_env": cfg.num_steps_per_env,
        "max_iterations": cfg.max_iterations,
        "save_interval": cfg.save_interval,
        "experiment_name": cfg.experiment_name,
        "run_name": cfg.run_name,
        "logger": cfg.logger,
        "check_for_nan": True,
        "torch_compile_mode": cfg.torch_compile_mode,
        "init_std_per_action": per_action,
        "normalizer_warmup_steps": cfg.num_steps_per_env if cfg.normalizer_warmup else 0,
        "obs_groups": {"actor": list(cfg.policy_obs_groups), "critic": list(cfg.critic_obs_groups)},
        "actor": {
            **model_common,
            "hidden_dims": list(cfg.actor_hidden_dims),
            "distribution_cfg": {
                "class_name": "GaussianDistribution",
                "init_std": cfg.init_noise_std if per_action is None else sum(per_action) / len(per_action),
                "std_range": list(cfg.noise_std_range),
                "std_type": "scalar",
            },
        },
        "critic": {**model_common, "hidden_dims": list(cfg.critic_hidden_dims)},
        "algorithm": {
            "class_name": "newton_skate.amp.amp_ppo:AMPPPO",
            **asdict(cfg.ppo),
            "amp_cfg": _plain(asdict(cfg.amp)),
        },
    }


def _plain(value: Any) -> Any:
    """Turn tuples into lists, recursively, so that the config dict dumps to YAML and JSON alike."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value

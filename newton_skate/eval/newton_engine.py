"""Run an evaluation ``TrialPlan`` in the Newton env (``SkateEnv``, evaluation config: no noise, no DR).

Per-trial commands: the env's command override is shared by all worlds, so the engine sets it to zero (which
stops the gait's own command sampling) and writes each world's command itself after every step, into the env's
command buffer and the command slots of the newest policy-history frame (the in-place history shift carries it
to older frames). At the start all ``K`` frames get the initial command, as the env's reset refill does.

Worlds that terminate are reset inside ``env.step``; the engine keeps each world's first termination and the
metrics ignore what follows (``Traces.alive``). The env's episode length is set past the horizon so no world
times out early. Recording: the plan's ``record`` trials go to ``<record_dir>/<plan>.rrd`` (bodies with spinning
wheels, ground contacts, command vs speed, foot contacts).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from newton_skate.eval.metrics import FILTER_ALPHA, to_yaw_frame
from newton_skate.eval.trials import Traces, TrialPlan, progress

MAX_RECORDED_FRAMES = 1000
"""Longer protocols are recorded at a lower rate (the 100 s long-horizon run at 10 Hz)."""


class NewtonEngine:
    """Evaluate one policy (a checkpoint or freshly initialised) in ``SkateEnv``."""

    name = "newton"

    def __init__(self, gait: str, *, checkpoint: Path | None, wheel_model: str = "slices:9", device: str = "cpu",
                 seed: int = 0, record_dir: Path | None = None, record_every: int = 2, progress: bool = True,
                 stochastic: bool = False, sim_options: dict | None = None):
        self.gait = gait
        self.sim_options = dict(sim_options or {})
        """``SimConfig`` fields of every env this engine builds (``evaluate.py --sim``)."""
        self.checkpoint = checkpoint
        self.wheel_model = wheel_model
        self.device = device
        self.seed = seed
        self.record_dir = record_dir
        self.record_every = max(int(record_every), 1)
        """Record every n-th control step (2: 25 Hz replays, half the file size and time)."""
        self.progress = progress
        self.stochastic = stochastic
        """Sample actions from the policy's Gaussian (its training noise, seeded by ``seed``) instead of acting on
        its mean: a diagnosis of motion that only the noise makes (docs/relay.md, "Hand-over evaluation")."""
        self.policy = None
        self.runner = None
        self.contract: dict | None = None
        self.recordings: list[Path] = []
        """The .rrd files this engine wrote."""
        self.initial_states: dict[str, dict[str, np.ndarray]] = {}
        """Per plan name: each world's start (``root_pos [W,3]``, ``root_quat`` xyzw ``[W,4]``, ``joint_pos [W,23]``
        in T1 order), so the MuJoCo run of the same protocol can start from the same states."""

    def make_env(self, num_envs: int, episode_length: float):
        """Build an evaluation-config env with ``num_envs`` worlds whose episodes outlast ``episode_length`` [s]."""
        from newton_skate.env.skate_env import SkateEnv
        from newton_skate.sim.config import SimConfig
        from newton_skate.tasks import GAITS

        cfg = GAITS[self.gait](evaluation=True)
        cfg.episode_length = float(episode_length)
        sim_cfg = SimConfig(num_worlds=num_envs, wheel_model=self.wheel_model, device=self.device, **self.sim_options)
        return SkateEnv(cfg, num_envs=num_envs, wheel_model=self.wheel_model, device=self.device, seed=self.seed,
                        sim_cfg=sim_cfg)

    def load_policy(self, env) -> None:
        """Build the rsl-rl runner on ``env`` once and take its inference policy (checkpoint actor if given)."""
        if self.policy is not None:
            return
        from newton_skate.amp.runner_cfg import amp_runner_cfg, build_train_cfg
        from newton_skate.checkpoints.runner import ResumableRunner
        from newton_skate.cli import library_output_hidden
        from newton_skate.env.contract import policy_contract

        torch.manual_seed(self.seed)  # the untrained policy's initial weights
        self.contract = policy_contract(env)
        with library_output_hidden():  # rsl-rl prints both networks (30 lines) when it builds them
            runner = ResumableRunner(env, build_train_cfg(amp_runner_cfg(self.gait)), log_dir=None,
                                     device=env.device, contract=self.contract)
        if self.checkpoint is not None:
            runner.load_checked(self.checkpoint, load_cfg={"actor": True})
        self.runner = runner
        self.policy = runner.get_inference_policy(device=env.device)
        if self.stochastic:
            actor = runner.alg.actor
            actor.eval()  # no normalizer update from what it samples
            self.policy = lambda obs: actor(obs, stochastic_output=True)

    def run(self, plan: TrialPlan) -> Traces:
        """Execute ``plan`` with one world per trial and return the raw traces."""
        env = self.make_env(plan.num_trials, plan.duration + 1.0)
        self.load_policy(env)
        dt = env.dt
        steps = int(round(plan.duration / dt))
        commands = plan.commands_at(np.arange(steps + 1) * dt).astype(np.float32)
        if plan.friction is not None:
            env.set_wheel_friction(plan.friction)
        # each trial's own command, through the env's per-world override; reset() rebuilds the observations so
        # the first policy input already carries it
        env.set_command(commands[:, 0])
        env.reset()
        kicks = {int(round(t / dt)): delta for t, delta in plan.kicks}

        n = plan.num_trials
        rec = {k: np.zeros((n, steps) + shape, dtype=np.float32) for k, shape in
               (("root_pos", (3,)), ("root_quat", (4,)), ("root_lin_vel", (3,)), ("root_ang_vel", (3,)),
                ("foot_pos", (2, 3)), ("wheel_contact", (8,)))}
        first = np.full(n, -1, dtype=np.int64)
        reason = np.zeros(n, dtype=np.int64)
        recorder = self._recorder(env, plan)
        # at most MAX_RECORDED_FRAMES per replay (rerun files grow ~30 kB per frame and world)
        stride = max(self.record_every, math.ceil(steps / MAX_RECORDED_FRAMES))
        s = env.sim.buffers
        self.initial_states[plan.name] = {"root_pos": s.root_pos_w.numpy().copy(),
                                          "root_quat": s.root_quat_w.numpy().copy(),
                                          "joint_pos": s.joint_pos.numpy().copy()}
        obs = env.get_observations()
        v_filtered = None
        for step in progress(range(steps), desc=f"{plan.name} ({n} worlds, newton)", enabled=self.progress):
            if step in kicks:
                env.kick_base(kicks[step])
            with torch.inference_mode():
                actions = self.policy(obs)
            env.set_command(commands[:, step + 1])  # the command the observations of this step announce
            obs, _, done, _ = env.step(actions)
            done_np = done.cpu().numpy().astype(bool)
            new = done_np & (first < 0)
            if new.any():
                first[new] = step
                reason[new] = env.buf.reason_t.cpu().numpy()[new]
            rec["root_pos"][:, step] = s.root_pos_w.numpy()
            rec["root_quat"][:, step] = s.root_quat_w.numpy()
            rec["root_lin_vel"][:, step] = s.root_lin_vel_w.numpy()
            rec["root_ang_vel"][:, step] = s.root_ang_vel_w.numpy()
            rec["foot_pos"][:, step] = s.foot_pos_w.numpy()
            rec["wheel_contact"][:, step] = s.wheel_contact.numpy()
            if recorder is not None:
                v_yaw = to_yaw_frame(rec["root_lin_vel"][:, step], rec["root_quat"][:, step])[:, 0]
                v_filtered = v_yaw if v_filtered is None else (1 - FILTER_ALPHA) * v_filtered + FILTER_ALPHA * v_yaw
                if step % stride == 0:
                    self._record(recorder, env, step, commands[:, step + 1], rec, first, v_yaw, v_filtered)
        if recorder is not None:
            recorder.close()
        return Traces(dt=dt, command=commands[:, 1:], first_termination=first, termination_reason=reason, **rec)

    # ------------------------------------------------------------------ rerun

    def _recorder(self, env, plan: TrialPlan):
        if self.record_dir is None or not plan.record:
            return None
        from newton_skate.replay.recorder import SkateRecorder

        path = Path(self.record_dir) / f"{plan.name}.rrd"
        self.recordings.append(path)
        return SkateRecorder(path, env.sim.model, env.sim.layout, worlds=list(plan.record),
                             app_id=f"newton_skate_eval_{plan.name}")

    def _record(self, recorder, env, step: int, command: np.ndarray, rec: dict, first: np.ndarray,
                v_yaw: np.ndarray, v_filtered: np.ndarray) -> None:
        from newton_skate.sim.demo import ground_contact_points

        wheel = env.sim.buffers.wheel_vel.numpy()
        contact = rec["wheel_contact"][:, step]
        scalars = {}
        for world in recorder.worlds:
            values = {
                "speed/command_v_x": float(command[world, 0]),
                "speed/filtered_v_x": float(v_filtered[world]),
                "speed/raw_v_x": float(v_yaw[world]),
                "contact/left": float(contact[world, :4].max()),
                "contact/right": float(contact[world, 4:].max()),
                "terminated": float(first[world] >= 0),
            }
            for k in range(8):
                values[f"wheel_speed_rad_s/{'left' if k < 4 else 'right'}_{k % 4}"] = float(wheel[world, k])
            scalars[world] = values
        recorder.log_frame((step + 1) * env.dt, env.sim.state_0.body_q.numpy(),
                           contact_points=ground_contact_points(env.sim), scalars=scalars)

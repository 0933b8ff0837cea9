"""AMPPPO on SkateRunner (rsl-rl's OnPolicyRunner plus checkpoint contract, training state and the iteration log):
reward mixing, terminal windows, update, logging, checkpoint resume, export."""

from __future__ import annotations

import dataclasses
import glob
import math
import os
import socket

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from rsl_rl.runners import OnPolicyRunner

from newton_skate.amp.amp_ppo import AMPPPO, ITERATION_STATISTICS
from newton_skate.amp.export import check_onnx_matches_torch, export_policy
from newton_skate.amp.iteration_log import read_iterations
from newton_skate.amp.runner import SkateRunner
from newton_skate.amp.runner_cfg import amp_runner_cfg, build_train_cfg

from .conftest import AMP_DIM, NUM_AMP_FRAMES, CircleMotion, PointMassEnv


def tiny_train_cfg(*, mixed_precision: bool = False) -> dict:
    """Pump Glide learner config shrunk to test size (small nets, short rollouts, checkpoint every iteration)."""
    cfg = amp_runner_cfg("pump")
    cfg.ppo.use_mixed_precision = mixed_precision
    cfg.num_steps_per_env = 8
    cfg.save_interval = 1
    cfg.actor_hidden_dims = (32, 32)
    cfg.critic_hidden_dims = (32, 32)
    cfg.ppo.num_learning_epochs = 2
    cfg.ppo.num_mini_batches = 2
    cfg.amp.discriminator.hidden_dims = (32, 16)
    cfg.amp.replay_buffer_size = 1024
    return build_train_cfg(cfg)


POINT_MASS_CONTRACT = {"gait": "point_mass", "wheel_model": "none", "layout_signature": "point_mass/4/6/20"}
"""The policy contract SkateRunner stores in (and checks against) the point mass's checkpoints."""


def make_runner(env, log_dir: str | None = None, *, mixed_precision: bool = False) -> SkateRunner:
    """Build the runner as train.py does (SkateRunner; its learn() warms up the normalizers first)."""
    torch.manual_seed(0)
    return SkateRunner(env, tiny_train_cfg(mixed_precision=mixed_precision), log_dir=log_dir, device="cpu",
                       contract=POINT_MASS_CONTRACT)


def assert_states_equal(actual, expected, path: str = "") -> None:
    """Assert two nested checkpoint structures are bit-identical."""
    if isinstance(expected, dict):
        assert actual.keys() == expected.keys(), path
        for key in expected:
            assert_states_equal(actual[key], expected[key], f"{path}/{key}")
    elif isinstance(expected, (list, tuple)):
        assert len(actual) == len(expected), path
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_states_equal(a, e, f"{path}/{i}")
    elif isinstance(expected, torch.Tensor):
        assert torch.equal(actual, expected), path
    else:
        assert actual == expected, path


def test_runner_builds_amp_ppo_from_class_name(point_mass_env):
    runner = make_runner(point_mass_env(4))
    assert type(runner.alg) is AMPPPO
    assert runner.alg.discriminator.input_dim == AMP_DIM
    # D has its own optimizer; PPO's holds only actor and critic parameters
    ppo_params = {id(p) for group in runner.alg.optimizer.param_groups for p in group["params"]}
    assert not ppo_params & {id(p) for p in runner.alg.discriminator.parameters()}


def test_reset_world_scores_its_terminal_window(point_mass_env, circle_motion):
    env = point_mass_env(4)
    runner = make_runner(env)
    alg = runner.alg
    alg.set_motion_reference(circle_motion)
    env.episode_length_buf[1] = env.max_episode_length - 1  # world 1 times out during this step
    with torch.inference_mode():
        obs = env.get_observations()
        alg.act(obs)
        obs, rewards, dones, extras = env.step(alg.transition.actions)
        values = alg.transition.values.clone()
        alg.process_env_step(obs, rewards, dones, extras)
    assert extras["terminal_amp_env_ids"].tolist() == [1]
    terminal = extras["terminal_amp_obs"][0]
    post_reset = obs["amp"][1]
    # After the reset the returned window repeats the first frame of the new episode; the terminal one does not
    assert torch.equal(post_reset.view(NUM_AMP_FRAMES, -1)[0], post_reset.view(NUM_AMP_FRAMES, -1)[-1])
    assert not torch.equal(terminal, post_reset)
    expected_windows = obs["amp"].clone()
    expected_windows[1] = terminal
    torch.testing.assert_close(alg.amp_replay_buffer.latest(4), expected_windows, rtol=0, atol=0)
    # Stored reward: w_amp r_amp + w_task r_task, plus PPO's time-out bootstrap gamma V(s) on world 1
    r_amp = alg.discriminator.reward(expected_windows)
    assert not torch.allclose(r_amp[1], alg.discriminator.reward(obs["amp"])[1])
    expected = 0.40 * r_amp + 0.60 * rewards + alg.gamma * values.squeeze(-1) * extras["time_outs"]
    torch.testing.assert_close(alg.storage.rewards[0].squeeze(-1), expected)


def test_terminal_windows_of_every_world_replace_the_observed_ones(point_mass_env):
    env = point_mass_env(4)
    alg = make_runner(env).alg
    obs = env.get_observations()
    terminal = torch.randn(4, obs["amp"].shape[1])
    scored = alg.scored_amp_windows(obs, {"terminal_amp_obs": terminal, "terminal_amp_env_ids": torch.arange(4)})
    torch.testing.assert_close(scored, terminal, rtol=0, atol=0)
    one_world = {"terminal_amp_obs": terminal[2:3], "terminal_amp_env_ids": torch.tensor([2])}
    partial = alg.scored_amp_windows(obs, one_world)
    torch.testing.assert_close(partial[2], terminal[2], rtol=0, atol=0)
    torch.testing.assert_close(partial[[0, 1, 3]], obs["amp"][[0, 1, 3]], rtol=0, atol=0)


@pytest.mark.parametrize("mixed_precision", [False, True])
def test_update_reports_amp_terms_and_keeps_d_learning_rate(point_mass_env, circle_motion, mixed_precision):
    env = point_mass_env(16)
    runner = make_runner(env, mixed_precision=mixed_precision)
    assert runner.alg.use_mixed_precision is mixed_precision
    alg = runner.alg
    with pytest.raises(RuntimeError, match="set_motion_reference"):
        alg.update()
    alg.set_motion_reference(circle_motion)
    with pytest.raises(RuntimeError, match="needs a rollout"):
        alg.update()
    obs = env.get_observations()
    task_sum = 0.0
    with torch.inference_mode():
        for _ in range(runner.cfg["num_steps_per_env"]):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            task_sum += rewards.sum().item()
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    d_before = [p.clone() for p in alg.discriminator.parameters()]
    loss_dict = alg.update()
    # Only losses are returned as losses; the AMP and reward statistics have their own names
    assert {"discriminator", "discriminator_grad_penalty", "value", "surrogate", "entropy"} <= loss_dict.keys()
    assert not any(key.startswith("amp") or "reward" in key for key in loss_dict)
    stats = alg.iteration_statistics
    assert set(stats) == set(ITERATION_STATISTICS) - {"Reward/task_unclipped_per_step"}  # the point mass has none
    assert stats["Reward/task_per_step"] == pytest.approx(task_sum / (16 * 8), rel=1e-5)
    assert 0.0 < stats["AMP/style_reward_per_step"] < 4.0
    assert stats["Reward/task_weighted_per_step"] == pytest.approx(0.60 * stats["Reward/task_per_step"])
    assert stats["Reward/style_weighted_per_step"] == pytest.approx(0.40 * stats["AMP/style_reward_per_step"])
    total = stats["Reward/total_per_step"]
    assert total == pytest.approx(stats["Reward/task_weighted_per_step"] + stats["Reward/style_weighted_per_step"])
    assert stats["Reward/task_share"] == pytest.approx(stats["Reward/task_weighted_per_step"] / total)
    assert stats["Reward/task_share"] + stats["Reward/style_share"] == pytest.approx(1.0)
    assert stats["AMP/D_gap"] == pytest.approx(stats["AMP/D_ref"] - stats["AMP/D_policy"])
    assert stats["AMP/nonfinite_windows"] == 0
    # ... and nothing of them is written into the env's log dicts (the runner hands them to the logger)
    assert set(extras["log"]) == {"/point_mass/speed"}
    assert all(math.isfinite(v) for v in (*loss_dict.values(), *stats.values()))
    assert any(not torch.equal(a, b) for a, b in zip(d_before, alg.discriminator.parameters(), strict=True))
    # The normalizer saw this rollout's 128 policy windows and 128 reference windows
    assert alg.discriminator.normalizer.count.item() == 2 * 16 * 8
    # PPO's adaptive schedule may move its lr; D's stays at its own value
    assert [g["lr"] for g in alg.discriminator_optimizer.param_groups] == [alg.amp_cfg.learning_rate] * 2


def test_mixing_uses_the_envs_task_reward_and_logs_the_unclipped_one(point_mass_env, circle_motion):
    env = point_mass_env(8)
    alg = make_runner(env).alg
    alg.set_motion_reference(circle_motion)
    obs = env.get_observations()
    clipped_sum = unclipped_sum = 0.0
    with torch.inference_mode():
        for step in range(8):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            values = alg.transition.values.squeeze(-1).clone()
            # an env with only_positive_rewards: returns max(r, 0) and exposes the raw sum
            unclipped = rewards - 0.9
            clipped = unclipped.clamp(min=0.0)
            clipped_sum, unclipped_sum = clipped_sum + clipped.sum().item(), unclipped_sum + unclipped.sum().item()
            extras["task_reward_unclipped"] = unclipped
            windows = alg.scored_amp_windows(obs, extras)
            r_amp = alg.discriminator.reward(windows)
            alg.process_env_step(obs, clipped, dones, extras)
            bootstrap = alg.gamma * values * extras["time_outs"]
            torch.testing.assert_close(alg.storage.rewards[step].squeeze(-1), 0.4 * r_amp + 0.6 * clipped + bootstrap)
        alg.compute_returns(obs)
    alg.update()
    stats = alg.iteration_statistics
    assert stats["Reward/task_per_step"] == pytest.approx(clipped_sum / 64, rel=1e-5)
    assert stats["Reward/task_unclipped_per_step"] == pytest.approx(unclipped_sum / 64, rel=1e-5)
    assert stats["Reward/task_unclipped_per_step"] < stats["Reward/task_per_step"]


def _poison(extras: dict, obs, world: int, *, terminal: bool) -> None:
    """Put a NaN and an inf into one world's scored window (terminal for every world, or the live one)."""
    if terminal:
        # hand over every world's closing window, as SkateEnv does
        windows = obs["amp"].clone()
        windows[extras["terminal_amp_env_ids"]] = extras["terminal_amp_obs"]
        windows[world, 3] = float("nan")
        extras["terminal_amp_obs"], extras["terminal_amp_env_ids"] = windows, torch.arange(windows.shape[0])
    else:
        extras["terminal_amp_obs"] = extras["terminal_amp_obs"][extras["terminal_amp_env_ids"] != world]
        extras["terminal_amp_env_ids"] = extras["terminal_amp_env_ids"][extras["terminal_amp_env_ids"] != world]
        obs["amp"][world, 0] = float("nan")
        obs["amp"][world, 5] = float("inf")


@pytest.mark.parametrize("terminal", [True, False], ids=["terminal_window", "live_window"])
def test_nonfinite_windows_never_reach_the_discriminator(point_mass_env, circle_motion, terminal):
    env = point_mass_env(8)
    alg = make_runner(env).alg
    alg.set_motion_reference(circle_motion)
    obs = env.get_observations()
    poisoned = {1: 2, 4: 5, 5: 2}  # step -> world
    with torch.inference_mode():
        for step in range(8):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            values = alg.transition.values.squeeze(-1).clone()
            if step in poisoned:
                obs = obs.clone()
                _poison(extras, obs, poisoned[step], terminal=terminal)
            alg.process_env_step(obs, rewards, dones, extras)
            stored = alg.storage.rewards[step].squeeze(-1)
            assert torch.isfinite(stored).all()
            if step in poisoned:
                # the diverged world gets no style reward, only its task reward
                world = poisoned[step]
                bootstrap = alg.gamma * values[world] * extras["time_outs"][world]
                torch.testing.assert_close(stored[world], 0.6 * rewards[world] + bootstrap)
        alg.compute_returns(obs)
    # Only the 64 - 3 finite windows were stored
    assert len(alg.amp_replay_buffer) == 8 * 8 - 3
    assert torch.isfinite(alg.amp_replay_buffer.storage).all()
    alg.update()
    # The normalizer (it saw the 61 kept windows and as many reference windows) and D stay finite
    normalizer = alg.discriminator.normalizer
    assert normalizer.count.item() == 2 * 61
    assert torch.isfinite(normalizer.mean).all() and torch.isfinite(normalizer.std).all()
    assert all(torch.isfinite(p).all() for p in alg.discriminator.parameters())
    assert alg.iteration_statistics["AMP/nonfinite_windows"] == 3
    assert all(math.isfinite(v) for v in alg.iteration_statistics.values())
    # Every later style reward is finite, and the next iteration counts afresh
    with torch.inference_mode():
        for _ in range(8):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            r_amp = alg.discriminator.reward(alg.scored_amp_windows(obs, extras))
            assert torch.isfinite(r_amp).all()
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    alg.update()
    assert alg.iteration_statistics["AMP/nonfinite_windows"] == 0


@pytest.mark.gpu
def test_process_env_step_does_not_sync_with_the_host(point_mass_env, circle_motion):
    env = point_mass_env(8)
    cfg = tiny_train_cfg()
    cfg["multi_gpu"] = None
    alg = AMPPPO.construct_algorithm(env.get_observations().to("cuda"), env, cfg, "cuda")
    alg.set_motion_reference(circle_motion)
    with torch.inference_mode():
        obs = env.get_observations().to("cuda")
        actions = alg.act(obs).cpu()
        obs, rewards, dones, extras = env.step(actions)
        obs = obs.clone()
        _poison(extras, obs, 3, terminal=True)
        obs, rewards, dones = obs.to("cuda"), rewards.to("cuda"), dones.to("cuda")
        extras = {k: v.to("cuda") if torch.is_tensor(v) else v for k, v in extras.items()}
        torch.cuda.synchronize()
        torch.cuda.set_sync_debug_mode("error")
        try:
            alg.process_env_step(obs, rewards, dones, extras)
        finally:
            torch.cuda.set_sync_debug_mode("default")
    assert len(alg.amp_replay_buffer) == 7


def test_motion_reference_must_match_the_amp_window(point_mass_env):
    class WrongSize:
        def sample_amp_windows(self, n: int) -> torch.Tensor:
            return torch.zeros(n, AMP_DIM + 1)

    alg = make_runner(point_mass_env(4)).alg
    with pytest.raises(ValueError, match=f"has {AMP_DIM} values per window"):
        alg.set_motion_reference(WrongSize())
    with pytest.raises(TypeError, match="sample_amp_windows"):
        alg.set_motion_reference(object())


def test_train_checkpoint_resume_export(point_mass_env, circle_motion, tmp_path, capsys):
    log_dir = str(tmp_path / "run")
    env = point_mass_env(16)
    runner = make_runner(env, log_dir)
    runner.alg.set_motion_reference(circle_motion)
    runner.learn(num_learning_iterations=2)
    checkpoints = sorted(os.path.basename(p) for p in glob.glob(os.path.join(log_dir, "model_*.pt")))
    assert checkpoints == ["model_0.pt", "model_1.pt"]

    # Every iteration logged the AMP terms through rsl-rl's logger
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    runner.logger.writer.flush()
    events = EventAccumulator(log_dir)
    events.Reload()
    for key in ("Loss/discriminator", "Loss/discriminator_grad_penalty", *ITERATION_STATISTICS):
        if key != "Reward/task_unclipped_per_step":  # the point mass has no clip
            assert [e.step for e in events.Scalars(key)] == [0, 1], key
    assert not [tag for tag in events.Tags()["scalars"] if tag.startswith("Loss/") and "reward" in tag]
    # iterations.jsonl's episode block shows exactly TensorBoard's episode-extra keys, with the learner's values
    rows = read_iterations(log_dir)
    assert [row["iteration"] for row in rows] == [0, 1]
    extras_tags = {tag for tag in events.Tags()["scalars"] if tag.split("/")[0] in ("AMP", "Reward", "PPO", "")}
    assert {"/point_mass/speed", "AMP/D_gap", "PPO/kl_first"} <= extras_tags
    for row in rows:
        assert set(row["episode"]) == extras_tags
        assert row["episode"]["AMP/D_gap"] == pytest.approx(events.Scalars("AMP/D_gap")[row["iteration"]].value)
    assert rows[-1]["episode"]["AMP/D_ref"] == pytest.approx(runner.alg.iteration_statistics["AMP/D_ref"])
    assert rows[-1]["sim_step_counter"] == env.curriculum_step
    # ... and printed them in rsl-rl's console block under the same names, not as losses
    console = capsys.readouterr().out
    assert console.count("AMP/D_gap:") == 2 and console.count("Reward/task_share:") == 2
    assert "Mean discriminator loss:" in console and "reward loss" not in console

    # Resume into a fresh runner: every parameter, optimizer state, D and the AMP normalizer are bit-identical
    trained = runner.alg.save()
    assert trained["discriminator_state_dict"]["normalizer.count"].item() > 0
    resumed = make_runner(point_mass_env(16, seed=1))
    assert not torch.equal(
        resumed.alg.discriminator.state_dict()["mlp.0.weight"], trained["discriminator_state_dict"]["mlp.0.weight"]
    )
    resumed.load(os.path.join(log_dir, "model_1.pt"))
    assert_states_equal(resumed.alg.save(), trained)
    assert resumed.current_learning_iteration == 1
    assert resumed.alg.learning_rate == runner.alg.learning_rate
    # ... and it trains on
    resumed.alg.set_motion_reference(circle_motion)
    resumed.learn(num_learning_iterations=1)

    # Export the trained actor; onnxruntime agrees with torch
    exported = export_policy(runner, tmp_path / "export", {"control_rate_hz": 10.0})
    assert check_onnx_matches_torch(exported.onnx_path, runner, atol=1e-5) <= 1e-5


def _distributed_worker(rank: int, world_size: int, port: int, out_dir: str) -> None:
    """One rank: different seed, env data and reference samples; one rollout and update; save the state."""
    os.environ["MASTER_ADDR"], os.environ["MASTER_PORT"] = "127.0.0.1", str(port)
    dist.init_process_group("gloo", rank=rank, world_size=world_size)
    try:
        torch.manual_seed(rank)  # ranks start from different weights: broadcast_parameters must align them
        env = PointMassEnv(8, seed=rank)
        cfg = tiny_train_cfg()
        cfg["multi_gpu"] = {"global_rank": rank, "local_rank": rank, "world_size": world_size}
        alg = AMPPPO.construct_algorithm(env.get_observations(), env, cfg, "cpu")
        alg.set_motion_reference(CircleMotion(seed=rank))
        alg.train_mode()
        alg.broadcast_parameters()
        obs = env.get_observations()
        with torch.inference_mode():
            for _ in range(cfg["num_steps_per_env"]):
                obs, rewards, dones, extras = env.step(alg.act(obs))
                alg.process_env_step(obs, rewards, dones, extras)
            alg.compute_returns(obs)
        alg.update()
        torch.save({"state": alg.save(), "rollout": alg.amp_replay_buffer.latest(8)}, f"{out_dir}/rank{rank}.pt")
    finally:
        dist.destroy_process_group()


@pytest.mark.slow
def test_two_ranks_stay_identical(tmp_path):
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    mp.start_processes(_distributed_worker, args=(2, port, str(tmp_path)), nprocs=2, start_method="spawn")
    rank0, rank1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in (0, 1))
    # The ranks saw different data ...
    assert not torch.equal(rank0["rollout"], rank1["rollout"])
    # ... yet actor, critic, D, the AMP normalizer and all optimizer states agree bit for bit
    assert_states_equal(rank1["state"], rank0["state"])


# ---------------------------------------------------------------------------- discriminator saturation controls


def saturation_runner(env, **amp_fields) -> OnPolicyRunner:
    """The tiny runner of :func:`tiny_train_cfg` (PPO: 2 epochs x 2 mini-batches) with ``DiscriminatorTrainingCfg``
    overrides."""
    cfg = amp_runner_cfg("pump")
    cfg.num_steps_per_env = 8
    cfg.actor_hidden_dims = cfg.critic_hidden_dims = (32, 32)
    cfg.ppo.num_learning_epochs = cfg.ppo.num_mini_batches = 2
    cfg.amp.discriminator.hidden_dims = (32, 16)
    cfg.amp.replay_buffer_size = 1024
    cfg.amp = dataclasses.replace(cfg.amp, **amp_fields)
    torch.manual_seed(0)
    return OnPolicyRunner(env, build_train_cfg(cfg), log_dir=None, device="cpu")


def test_update_takes_the_configured_number_of_discriminator_steps_of_the_configured_batch(point_mass_env,
                                                                                          circle_motion):
    env = point_mass_env(8)
    alg = saturation_runner(env, num_updates_per_iteration=3, batch_size=7).alg
    alg.set_motion_reference(circle_motion)
    steps, batches = [], []
    alg.discriminator_optimizer.register_step_post_hook(lambda *_: steps.append(1))
    alg.discriminator.mlp.register_forward_pre_hook(lambda _, inputs: batches.append(inputs[0].shape[0]))
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(8):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    batches.clear()  # forward passes of the rollout's scoring
    alg.update()
    # 3 D steps (not PPO's 2 x 2 = 4), each one pass over 7 reference + 7 policy windows and one over 7 interpolates
    assert len(steps) == 3 and alg.discriminator_update_count == 3
    assert batches == [14, 7] * 3
    alg.update_discriminator(16)
    assert len(steps) == 6 and alg.discriminator_update_count == 6


@pytest.mark.parametrize("optimizer", ["adamw", "adam"])
def test_weight_decay_shrinks_weights_that_get_no_gradient(point_mass_env, optimizer):
    alg = saturation_runner(point_mass_env(4), optimizer=optimizer, learning_rate=0.01, weight_decay=0.1,
                            output_weight_decay=0.5).alg
    trunk, head = alg.discriminator.parameter_groups()
    before = [p.detach().clone() for p in (*trunk, *head)]
    for p in alg.discriminator.parameters():
        p.grad = torch.zeros_like(p)
    alg.discriminator_optimizer.step()
    after = [p.detach() for p in (*trunk, *head)]
    decays = [0.1] * len(trunk) + [0.5] * len(head)
    for b, a, decay in zip(before, after, decays, strict=True):
        if optimizer == "adamw":  # decoupled: p <- p (1 - lr wd) exactly
            torch.testing.assert_close(a, b * (1.0 - 0.01 * decay), rtol=1e-6, atol=1e-8)
        else:  # L2 in the gradient (wd p), normalized by Adam: the first step moves every weight by lr toward 0
            moved = b.abs() > 1e-4  # (Adam's eps matters only for tiny weights)
            torch.testing.assert_close((b - a)[moved], 0.01 * b.sign()[moved], rtol=1e-3, atol=1e-6)
    # without weight decay nothing moves
    plain = saturation_runner(point_mass_env(4), learning_rate=0.01).alg
    before = [p.detach().clone() for p in plain.discriminator.parameters()]
    for p in plain.discriminator.parameters():
        p.grad = torch.zeros_like(p)
    plain.discriminator_optimizer.step()
    assert all(torch.equal(b, a) for b, a in zip(before, plain.discriminator.parameters(), strict=True))


def test_loading_a_discriminator_optimizer_state_keeps_the_configured_settings(point_mass_env, circle_motion):
    env = point_mass_env(8)
    old = saturation_runner(env, optimizer="adam", learning_rate=1e-4).alg
    old.set_motion_reference(circle_motion)
    old.amp_replay_buffer.insert(torch.randn(32, AMP_DIM))
    old.update_discriminator(32)  # Adam moments to carry over
    saved = old.discriminator_optimizer.state_dict()
    one_group = {"state": saved["state"], "param_groups": [
        {**saved["param_groups"][0], "params": [i for g in saved["param_groups"] for i in g["params"]]}]}
    for state in (saved, one_group):  # today's two groups, and the single group of checkpoints before the split
        new = saturation_runner(env, learning_rate=3e-5, weight_decay=1e-3, output_weight_decay=1e-1).alg
        new.discriminator.load_state_dict(old.discriminator.state_dict())
        new.discriminator_optimizer.load_state_dict(state)
        groups = new.discriminator_optimizer.param_groups
        assert [(g["lr"], g["weight_decay"]) for g in groups] == [(3e-5, 1e-3), (3e-5, 1e-1)]
        assert all(g["decoupled_weight_decay"] for g in groups if "decoupled_weight_decay" in g)  # still AdamW
        for p_old, p_new in zip(old.discriminator.parameters(), new.discriminator.parameters(), strict=True):
            moments_old = old.discriminator_optimizer.state[p_old]["exp_avg"]
            torch.testing.assert_close(new.discriminator_optimizer.state[p_new]["exp_avg"], moments_old)

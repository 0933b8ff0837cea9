"""Invariants over every registered gait (mjlab tests/test_task_configs.py style)."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from newton_skate.kernels import observations, rewards
from newton_skate.kernels.amp import AMP_WINDOW_LENGTH
from newton_skate.kernels.commands import CommandMode
from newton_skate.kernels.curriculum import CurriculumSchedule
from newton_skate.robot import t1
from newton_skate.tasks import GAITS

DOCS = Path(__file__).resolve().parents[2] / "docs" / "rewards.md"


def _doc_headings() -> list[str]:
    return re.findall(r"^## (\S+)\s*$", DOCS.read_text(encoding="utf-8"), flags=re.MULTILINE)


def _doc_weights() -> dict[str, dict[str, float]]:
    """The weight table of docs/rewards.md: {key: {"pump": w, "push": w}} ("–" = not used)."""
    table = {}
    text = DOCS.read_text(encoding="utf-8")
    weights = text[text.index("### Weights") :]
    weights = weights[: weights.index("\n### ", 1)]
    for line in weights.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and re.fullmatch(r"[a-z_0-9]+", cells[0]) and cells[0] != "key":
            row = {}
            for gait, cell in zip(("pump", "push"), cells[1:], strict=True):
                cell = cell.replace("−", "-").replace("(curriculum)", "").strip()
                if cell != "–":
                    row[gait] = float(cell)
            table[cells[0]] = row
    return table


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_fields_keys_and_doc_headings_agree(gait):
    cfg = GAITS[gait]()
    fields = tuple(f.name for f in dataclasses.fields(cfg.rewards))
    keys = rewards.term_keys({"pump": rewards.PUMP_GLIDE_TERMS, "push": rewards.PUSH_GLIDE_TERMS}[gait])
    headings = _doc_headings()
    assert fields == keys == rewards.term_keys(rewards.terms_of(cfg.rewards))
    assert tuple(h for h in headings if h in keys) == keys, "docs/rewards.md headings out of the kernel's order"
    assert len(set(headings)) == len(headings)


def test_doc_headings_are_exactly_the_union_of_keys():
    union = {f.name for entry in GAITS.values() for f in dataclasses.fields(entry().rewards)}
    assert set(_doc_headings()) == union == set(rewards.TERMS_BY_KEY)


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_weights_match_the_doc_table(gait):
    cfg = GAITS[gait]()
    table = _doc_weights()
    for key in rewards.term_keys(rewards.terms_of(cfg.rewards)):
        assert table[key][gait] == pytest.approx(getattr(cfg.rewards, key)), key
    assert {k for k, row in table.items() if gait in row} == set(rewards.term_keys(rewards.terms_of(cfg.rewards)))


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_train_and_eval_variants(gait):
    train, evaluation = GAITS[gait](), GAITS[gait](evaluation=True)
    assert train.gait == evaluation.gait == gait
    assert any(train.observations.noise.term_scales().values())
    assert not any(evaluation.observations.noise.term_scales().values()), "evaluation must be noise-free"
    assert not evaluation.domain_randomization.enabled
    # same observation and action layout
    assert train.observations.history_length == evaluation.observations.history_length
    assert train.actions.action_scale == evaluation.actions.action_scale
    assert len(train.actions.action_scale) == len(t1.CONTROLLED_JOINTS)
    assert dataclasses.asdict(train.rewards) == dataclasses.asdict(evaluation.rewards)
    assert GAITS[gait]() is not GAITS[gait]() and GAITS[gait]().rewards is not train.rewards  # fresh objects


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_config_values_are_consistent(gait):
    cfg = GAITS[gait]()
    assert cfg.amp.amp_reward_weight + cfg.amp.task_reward_weight == pytest.approx(1.0)
    assert (cfg.amp.c_amp, cfg.amp.eta, cfg.amp.lambda_gp) == (2.0, 0.4, 10.0)
    assert cfg.amp.motion_file == f"data/motions/{gait}_glide.npz"
    assert AMP_WINDOW_LENGTH == 5
    keys = rewards.term_keys(rewards.terms_of(cfg.rewards))
    CurriculumSchedule.build(cfg.curricula, keys)  # raises on an unknown key
    assert cfg.rewards.survival > 0.0
    assert set(dataclasses.asdict(cfg.reward_params)) == set(rewards.REWARD_PARAM_FIELDS)
    rewards.make_reward_params(**dataclasses.asdict(cfg.reward_params))
    noise = observations.noise_scales_from_terms(cfg.observations.noise.term_scales())
    assert noise.shape == (observations.POLICY_FRAME_SIZE,) and np.all(noise >= 0.0)
    lo, hi = cfg.commands.lin_vel_x
    assert lo <= hi


def test_paper_specific_values():
    pump, push = GAITS["pump"](), GAITS["push"]()
    assert (pump.amp.amp_reward_weight, pump.amp.task_reward_weight) == (0.40, 0.60)
    assert (push.amp.amp_reward_weight, push.amp.task_reward_weight) == (0.45, 0.55)
    assert pump.commands.mode == CommandMode.PUMP_PROFILE and pump.commands.lin_vel_x == (0.2, 0.7)
    assert pump.commands.period == 12.0
    assert push.commands.mode == CommandMode.PUSH_RESAMPLE and push.commands.period == 12.0
    assert push.commands.lin_vel_x == (0.0, 2.0) and push.commands.ang_vel_z == (-0.2, 0.2)
    assert push.commands.lin_vel_y == (0.0, 0.0)
    schedules = {e.key: (e.start_step, e.end_step, e.start_scale, e.end_scale) for e in push.curricula}
    assert schedules == {"wheel_air_time_ratio": (0, 22000, 1.25, 0.9),
                         "support_leg_switch_reward": (5000, 32000, 0.2, 1.0)}
    assert pump.curricula == ()


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_action_ranges_are_the_gaits_own_and_match_its_dataset(gait):
    from newton_skate import REPO_ROOT
    from newton_skate.tasks.action_ranges import RANGE_CEILING, RANGE_FLOOR, action_ranges_from_dataset

    cfg = GAITS[gait]()
    derived = action_ranges_from_dataset(REPO_ROOT / cfg.amp.motion_file, offsets=cfg.actions.offset)
    assert cfg.actions.action_scale == pytest.approx(derived), "rerun python -m newton_skate.tasks.action_ranges"
    assert all(RANGE_FLOOR <= s <= RANGE_CEILING for s in cfg.actions.action_scale)
    others = [GAITS[g]().actions.action_scale for g in GAITS if g != gait]
    assert all(tuple(o) != tuple(cfg.actions.action_scale) for o in others), "ranges must be gait-specific"


def test_action_ranges_cover_the_reference_deviation(tmp_path):
    from newton_skate.tasks.action_ranges import action_ranges_from_dataset

    default = t1.default_joint_pos()
    q = np.array([[default[n] for n in t1.JOINT_NAMES]] * 3, dtype=np.float32)
    knee = t1.JOINT_NAMES.index("Left_Knee_Pitch")
    q[1, knee] += 0.33  # -> 0.35 after rounding up to 0.05
    q[2, t1.JOINT_NAMES.index("Waist")] -= 2.0  # -> ceiling
    path = tmp_path / "clip.npz"
    np.savez(path, joint_names=np.array(t1.JOINT_NAMES), joint_pos=q)
    ranges = dict(zip(t1.CONTROLLED_JOINTS, action_ranges_from_dataset(path), strict=True))
    assert ranges["Left_Knee_Pitch"] == pytest.approx(0.35)
    assert ranges["Waist"] == pytest.approx(0.6)
    assert ranges["Right_Knee_Pitch"] == pytest.approx(0.35)  # mirror pairs share the larger range
    assert ranges["Left_Hip_Yaw"] == pytest.approx(0.1)  # unmoved joint: the floor
    with pytest.raises(FileNotFoundError, match="does not exist"):
        action_ranges_from_dataset(tmp_path / "missing.npz")


def test_push_is_centred_on_its_reference_pose_and_pump_on_the_crouch():
    from newton_skate import REPO_ROOT
    from newton_skate.tasks.action_ranges import action_offsets_from_dataset

    push, pump = GAITS["push"](), GAITS["pump"]()
    assert push.actions.offset == pytest.approx(action_offsets_from_dataset(REPO_ROOT / push.amp.motion_file))
    hip = t1.CONTROLLED_JOINTS.index("Left_Hip_Pitch")
    assert push.actions.offset[hip] < -0.4  # the push crouch is far deeper than the default's
    assert pump.actions.offset is None and not any(pump.actions.offsets())


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_the_discriminator_reference_of_each_gait_leaves_out_its_standing_windows(gait):
    """Both relays trained their measured winners with D's reference restricted to moving windows; a fresh run
    must too, or D rates a standing policy as reference-like (docs/dev/notes_issue27.md, ninth session)."""
    from newton_skate import REPO_ROOT
    from newton_skate.motion.dataset import MotionDataset

    cfg = GAITS[gait]()
    dataset = MotionDataset(REPO_ROOT / cfg.amp.motion_file, seed=0)
    kept = dataset.restrict_reference(cfg.amp.reference_min_speed)
    assert 0.5 * dataset.num_windows < kept < 0.8 * dataset.num_windows  # Pump keeps 63 %, Push 72 %
    sampled = dataset.sample_amp_windows(256)
    moving = dataset.amp_windows[dataset.window_forward_speed >= 0.1]
    assert bool((sampled[:, None, :] == moving[None, :, :]).all(dim=-1).any(dim=1).all())

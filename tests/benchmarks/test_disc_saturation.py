"""benchmarks.disc_saturation: settings parse onto presets, the report table reads the CSV rows."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from benchmarks.disc_saturation import OLD_BATCH, PRESETS, markdown_table, parse_setting
from newton_skate.amp.runner_cfg import amp_runner_cfg


def test_settings_are_amp_config_overrides_on_a_preset():
    assert parse_setting("default") == ("default", {})
    name, old = parse_setting("old")
    assert name == "old" and old["num_updates_per_iteration"] == 20 and old["batch_size"] == OLD_BATCH
    name, mine = parse_setting("old_lr:base=old,learning_rate=2.5e-5,num_updates_per_iteration=3,optimizer=adamw")
    assert name == "old_lr" and mine == {**PRESETS["old"], "learning_rate": 2.5e-5, "num_updates_per_iteration": 3,
                                         "optimizer": "adamw"}
    for preset in PRESETS:  # every preset is a valid DiscriminatorTrainingCfg once the old-batch sentinel is resolved
        values = {k: (64 if v == OLD_BATCH else v) for k, v in PRESETS[preset].items()
                  if k != "zero_blocks"}  # the benchmark's own key (block_mask), not a config field
        dataclasses.replace(amp_runner_cfg("pump").amp, **values)
    with pytest.raises(ValueError, match="unknown setting 'nope'"):
        parse_setting("nope")
    with pytest.raises(ValueError, match="unknown base 'nope'"):
        parse_setting("x:base=nope")
    with pytest.raises(ValueError, match="is not field=value"):
        parse_setting("x:learning_rate")


def test_report_table_shows_the_requested_iterations_and_the_last_one():
    rows = [{"setting": "a", "iteration": str(it), "d_updates": str(4 * (it + 1)), "batch_size": "1024",
             "d_gap": str(0.5 * it), "r_amp_policy_mean": "1.0", "r_amp_policy_std": "0.5",
             "r_amp_policy_p90": "1.5", "r_amp_reference_mean": "3.0"} for it in range(7)]
    lines = markdown_table(rows, iterations=(0, 4, 9)).splitlines()
    assert len(lines) == 2 + 3  # header, rule, iterations 0, 4 and the last reached (6)
    assert lines[2].startswith("| a | 4 x 1024 | 0 | 4 | 0.00 |")
    assert lines[4].startswith("| a | 4 x 1024 | 6 | 28 | 3.00 |")


def test_zero_blocks_masks_the_named_blocks_of_every_frame():
    from benchmarks.disc_saturation import block_mask
    from newton_skate.kernels.amp import AMP_FRAME_SIZE

    name, setting = parse_setting("nv:zero_blocks=joint_vel+root_ang_vel_base,normalizer_std_floor=0/0.5/0/0/0.3")
    assert setting["zero_blocks"] == ("joint_vel", "root_ang_vel_base")
    assert setting["normalizer_std_floor"] == (0.0, 0.5, 0.0, 0.0, 0.3)
    mask = block_mask(setting["zero_blocks"], 5 * AMP_FRAME_SIZE).view(5, AMP_FRAME_SIZE)
    assert mask[:, 21:42].sum() == 0 and mask[:, 57:60].sum() == 0
    assert mask[:, :21].min() == 1 and mask[:, 42:57].min() == 1
    with pytest.raises(ValueError, match="unknown blocks"):
        block_mask(("elbows",), 5 * AMP_FRAME_SIZE)


def test_feature_shift_reads_the_newest_frame_in_reference_stds():
    from benchmarks.disc_saturation import feature_shift
    from newton_skate.kernels.amp import AMP_FRAME_SIZE
    from newton_skate.motion.stats import amp_feature_names

    gen = torch.Generator().manual_seed(0)
    reference = torch.randn(4000, 5 * AMP_FRAME_SIZE, generator=gen)
    policy = torch.randn(4000, 5 * AMP_FRAME_SIZE, generator=gen)
    newest = 4 * AMP_FRAME_SIZE
    policy[:, newest + 5] += 2.0  # the newest frame's joint position 5 sits 2 reference stds off
    policy[:, newest + 30] *= 3.0  # a joint velocity spreads 3x
    policy[:, 5] += 10.0  # the oldest frame is not read
    rows = feature_shift(policy, reference)
    assert rows[0]["feature"] == amp_feature_names()[5] and rows[0]["shift"] == pytest.approx(2.0, abs=0.1)
    by_name = {row["feature"]: row for row in rows}
    assert by_name[amp_feature_names()[30]]["std_ratio"] == pytest.approx(3.0, rel=0.05)
    assert abs(rows[1]["shift"]) < 0.2  # nothing else moved
    with pytest.raises(ValueError, match="whole frames"):
        feature_shift(policy[:, :-1], reference[:, :-1])


def test_reused_windows_meet_the_reference_of_their_checkpoint(tmp_path, monkeypatch):
    """With --windows, the learner (and so D's reference: motion file, reference_min_speed) is built from the same
    checkpoint and --set as the collecting run, not from the gait's defaults."""
    import benchmarks.disc_saturation as ds
    import newton_skate.training.train as train_module

    seen = {}

    class Built(Exception):
        pass

    def capture(train_args):
        seen["args"] = train_args
        raise Built

    monkeypatch.setattr(train_module, "build_run", capture)
    torch.save(torch.zeros(1, 4, 300), tmp_path / "windows.pt")
    args = ds.Args(gait="push", out=tmp_path, windows=tmp_path / "windows.pt", checkpoint=tmp_path / "relay",
                   set=("env.amp.reference_min_speed=0.1",), settings=())
    with pytest.raises(Built):
        ds.main(args)
    assert seen["args"].resume == tmp_path / "relay"
    assert seen["args"].overrides == ("env.amp.reference_min_speed=0.1",)

"""SkateRecorder: poses sent as columns come back as logged, across flushes, and a frame costs ~2 kB."""

from __future__ import annotations

import numpy as np

from newton_skate.replay import recorder as recorder_module
from newton_skate.replay.recorder import SkateRecorder
from newton_skate.robot.skate import WheelModel
from newton_skate.sim.model import build_model


def _trunk_translations(path) -> list[tuple[float, list[float]]]:
    """(time [s], translation) of world 0's trunk, from the .rrd."""
    from rerun.chunk import RrdReader

    out = []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path.lstrip("/") != "world_0/bodies/Trunk" or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "Transform3D:translation" not in batch.schema.names:
            continue
        for t, v in zip(batch.column("time").to_pylist(), batch.column("Transform3D:translation").to_pylist(),
                        strict=True):
            if v:
                out.append((t.total_seconds(), v[0]))
    return sorted(out)


def _record(path, model, layout, frames: int) -> None:
    body_q = model.body_q.numpy().astype(np.float64)
    with SkateRecorder(path, model, layout, worlds=[0, 1]) as rec:
        for k in range(frames):
            moved = body_q.copy()
            moved[:, 0] += 0.01 * k  # everything slides forward 1 cm a frame
            rec.log_frame(0.02 * (k + 1), moved, scalars={0: {"speed": 0.5 * k}})


def test_poses_round_trip_across_flushes(tmp_path, monkeypatch):
    monkeypatch.setattr(recorder_module, "FLUSH_FRAMES", 7)  # several flushes and a partial one at close
    model, layout = build_model(2, WheelModel.parse("slices:1"), device="cpu")
    _record(tmp_path / "many.rrd", model, layout, 60)
    series = _trunk_translations(tmp_path / "many.rrd")
    start = model.body_q.numpy()[layout.body_names.index("Trunk"), :3]
    assert [round(t, 6) for t, _ in series] == [round(0.02 * (k + 1), 6) for k in range(60)]
    for k, (_, translation) in enumerate(series):
        assert np.allclose(translation, start + [0.01 * k, 0.0, 0.0], atol=1e-6)


def test_a_recorded_frame_costs_a_few_kilobytes(tmp_path):
    model, layout = build_model(2, WheelModel.parse("slices:1"), device="cpu")
    _record(tmp_path / "none.rrd", model, layout, 0)
    _record(tmp_path / "many.rrd", model, layout, 200)
    # two worlds × 34 bodies and one plot value: 5.7 kB a frame as one message per body and frame, 2.2 kB as columns
    per_frame = ((tmp_path / "many.rrd").stat().st_size - (tmp_path / "none.rrd").stat().st_size) / 200
    assert per_frame < 3500, per_frame

"""benchmarks.build_profile: stage timers at 2 worlds, nesting and the sum against the total."""

from __future__ import annotations

import json

import newton

from benchmarks.build_profile import GC, KERNELS, BuildProfileArgs, format_table, main, profile_build


def test_stages_of_a_two_world_simulator_build_sum_to_at_most_the_total():
    result = profile_build(2, BuildProfileArgs(device="cpu", env=False))
    cpu = result["cpu_s"]
    top = [label for label in cpu if not label.startswith((" ", "(")) and label not in ("rest", "total")]
    assert sum(cpu[label] for label in top) <= cpu["total"] + 1e-6
    assert cpu["rest"] >= -1e-6
    for label in ("USD open + add_usd + layout", "finalize", "SolverMuJoCo", "CollisionPipeline", KERNELS):
        assert cpu[label] > 0.0, label  # each stage's timer fired
    assert cpu["  put_model"] + cpu["  put_data"] <= cpu["SolverMuJoCo"] + 1e-6  # nested inside their parent
    assert cpu[KERNELS] <= cpu["total"] and cpu[GC] <= cpu["total"]
    assert cpu["motion dataset"] == 0.0  # env=False builds no env
    assert newton.ModelBuilder.finalize.__name__ == "finalize"  # the wrappers are gone after the run


def test_main_writes_json_and_a_table_per_world_count(tmp_path):
    results = main(BuildProfileArgs(device="cpu", worlds=(2,), env=True, out_dir=tmp_path, tag="t"))
    written = json.loads((tmp_path / "t_build_profile.json").read_text())
    assert [r["worlds"] for r in written["results"]] == [2] and written["env"]
    assert results[0]["cpu_s"]["motion dataset"] > 0.0
    table = format_table(results)
    assert table.splitlines()[0] == "| stage | 2 worlds |" and "| total |" in table

"""The per-iteration log: what ``append_iteration`` writes, ``read_iterations`` reads back, torn lines skipped."""

from __future__ import annotations

from newton_skate.amp.iteration_log import ITERATIONS_FILENAME, append_iteration, read_iterations


def test_written_summaries_read_back_from_the_folder_or_the_file(tmp_path):
    rows = [{"iteration": 0, "env_steps": 96, "mean_reward": 1.5}, {"iteration": 1, "env_steps": 96}]
    for row in rows:
        append_iteration(tmp_path, row)
    assert read_iterations(tmp_path) == rows
    assert read_iterations(tmp_path / ITERATIONS_FILENAME) == rows


def test_a_torn_last_line_and_blank_lines_are_skipped(tmp_path):
    append_iteration(tmp_path, {"iteration": 0})
    with open(tmp_path / ITERATIONS_FILENAME, "a") as file:
        file.write("\n[1, 2]\n" + '{"iteration": 1, "env_st')  # a killed process, mid-write
    assert read_iterations(tmp_path) == [{"iteration": 0}]


def test_no_log_reads_as_no_iterations(tmp_path):
    assert read_iterations(tmp_path) == [] and read_iterations(tmp_path / "missing" / ITERATIONS_FILENAME) == []


def test_train_counts_env_steps_through_the_tolerant_reader(tmp_path):
    from newton_skate.training.train import _env_steps_in_run

    for it in range(3):
        append_iteration(tmp_path, {"iteration": it, "env_steps": 10})
    with open(tmp_path / ITERATIONS_FILENAME, "a") as file:
        file.write('{"iteration": 3, "env_st')
    assert _env_steps_in_run(tmp_path, 2) == 20 and _env_steps_in_run(tmp_path, None) is None
    assert _env_steps_in_run(tmp_path / "none", 2) is None



def test_a_gzipped_log_reads_like_the_plain_one(tmp_path):
    """Committed results keep ``iterations.jsonl.gz``: every GPU call carries the tracked tree (64 MiB in all)."""
    import gzip

    rows = [{"iteration": i, "env_steps": 96} for i in range(3)]
    for row in rows:
        append_iteration(tmp_path, row)
    packed = tmp_path / "packed"
    packed.mkdir()
    gz = packed / (ITERATIONS_FILENAME + ".gz")
    gz.write_bytes(gzip.compress((tmp_path / ITERATIONS_FILENAME).read_bytes()))
    assert read_iterations(packed) == rows and read_iterations(gz) == rows

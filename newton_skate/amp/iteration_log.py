"""The run's per-iteration log, ``<log_dir>/iterations.jsonl``: its one writer and its one reader.

``SkateRunner.learn`` (rank 0) appends one JSON summary per learning iteration (``runner.py``,
``_iteration_summary``); the relay's hand-over, its plot, ``train.py``'s resume summary and the benchmarks read it
back. A process killed mid-write leaves a torn last line, which the reader skips. No torch here: reading a log needs
none.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

ITERATIONS_FILENAME = "iterations.jsonl"
"""Per-iteration summary lines written into the run's log dir (rank 0)."""


def append_iteration(log_dir: str | Path, summary: dict) -> None:
    """Append one iteration's summary as a JSON line to ``log_dir/iterations.jsonl``."""
    with open(Path(log_dir) / ITERATIONS_FILENAME, "a") as file:
        file.write(json.dumps(summary) + "\n")


def find_iterations_file(run_dir: str | Path) -> Path | None:
    """``run_dir``'s ``iterations.jsonl``, else its ``iterations.jsonl.gz``, else None."""
    for name in (ITERATIONS_FILENAME, ITERATIONS_FILENAME + ".gz"):
        if (path := Path(run_dir) / name).is_file():
            return path
    return None


def read_iterations(path: str | Path) -> list[dict]:
    """Return the summaries of a run folder's ``iterations.jsonl`` (or of that file itself); [] when absent.

    A folder may hold it gzipped (``iterations.jsonl.gz``: committed results, which every GPU call carries).
    Blank lines, and a line cut off by a killed process (not valid JSON, or not a JSON object), are skipped.
    """
    path = find_iterations_file(path) if Path(path).is_dir() else Path(path)
    if path is None or not path.is_file():
        return []
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    rows = []
    for line in text.splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict):
            rows.append(row)
    return rows

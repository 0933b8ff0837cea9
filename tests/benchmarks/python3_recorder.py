"""A ``python3`` for the shell-script tests: it records each call's arguments and does nothing else."""

from __future__ import annotations

from pathlib import Path


def install_python3_recorder(tmp_path: Path, stdout: str = "") -> tuple[Path, Path]:
    """Write ``tmp_path/bin/python3`` (put the folder first on PATH), which also prints ``stdout`` (e.g. the lines a
    train.py log holds); return (that folder, its calls file)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    calls = tmp_path / "calls.txt"
    printed = tmp_path / "recorder_stdout.txt"
    printed.write_text(stdout)
    recorder = bin_dir / "python3"
    # one append per call (the arguments and the newline in one write): calls of processes run side by side, such as
    # gpu_warm.sh's two gaits, must not interleave
    recorder.write_text(f'#!/bin/sh\nline=$(printf "%s\\037" "$@")\nprintf "%s\\n" "$line" >> "{calls}"\n'
                        f'cat "{printed}"\n')
    recorder.chmod(0o755)
    return bin_dir, calls


def recorded_calls(calls: Path) -> list[list[str]]:
    """Each recorded call's arguments (``train.py ...``, ``-m module ...``); none if python3 was never run."""
    if not calls.is_file():
        return []
    return [line.split("\x1f")[:-1] for line in calls.read_text().splitlines() if line]

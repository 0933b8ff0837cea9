"""The README agrees with the code where it quotes it: the solver iteration caps, and every file the Quickstart
writes lands where git ignores it (a new user's `git status` stays clean)."""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _quickstart_commands() -> list[list[str]]:
    section = README.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    block = section.split("```bash", 1)[1].split("```", 1)[0]
    return [shlex.split(line.split("#", 1)[0]) for line in block.splitlines() if line.strip()]


def test_solver_iteration_numbers_in_the_readme_are_the_code_defaults():
    from newton_skate.sim.simulator import SimConfig

    cfg = SimConfig()
    # "iteration caps 5 / 10" wherever the README gives the solver's iterations; a bare "10 solver iterations"
    # (the old wording) would disagree with the caps and is refused too
    caps = re.findall(r"iteration caps\s+\(?(\d+)\s*/\s*(\d+)", README)
    assert len(caps) >= 2, f"the README states the solver's iteration caps in two places, found {caps}"
    assert set(caps) == {(str(cfg.solver_iterations), str(cfg.ls_iterations))}, caps
    assert not re.search(r"\b\d+\s+solver\s+iterations", README)


def test_every_file_the_quickstart_writes_is_ignored_by_git():
    outputs = []
    for argv in _quickstart_commands():
        for flag in ("--plot", "--rrd", "--out", "--table"):
            if flag in argv:
                outputs.append(argv[argv.index(flag) + 1])
        if "--run-name" in argv:
            outputs.append(f"logs/pump/{argv[argv.index('--run-name') + 1]}/model_2.pt")
    assert len(outputs) >= 4, outputs
    ignored = subprocess.run(["git", "check-ignore", "--no-index", *outputs], cwd=ROOT, capture_output=True,
                             text=True).stdout.split()
    assert sorted(ignored) == sorted(outputs), f"not ignored: {sorted(set(outputs) - set(ignored))}"


def test_the_docs_table_lists_every_user_page_and_notes_live_in_docs_dev():
    """docs/ holds user pages, each listed in the README; working notes (per-issue, GPU sessions) go to docs/dev/."""
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
    assert pages, "docs/ holds no pages"
    section = README.split("### Documentation", 1)[1].split("\n## ", 1)[0]
    assert [p for p in pages if f"(docs/{p})" not in section] == []
    assert [p for p in pages if p.startswith(("notes", "gpu"))] == [], "working notes belong in docs/dev/"
    linked = re.findall(r"\(docs/([^)#]+)\)", section)
    assert [p for p in linked if not (ROOT / "docs" / p).is_file()] == []


def test_every_docs_path_named_in_the_repository_exists():
    """A page moved (to docs/dev/) leaves no stale `docs/<page>.md` behind in code, tests, docs or scripts."""
    tracked = subprocess.run(["git", "ls-files", "*.py", "*.md", "*.sh", "*.toml"], cwd=ROOT, capture_output=True,
                             text=True).stdout.split()
    missing = set()
    for name in tracked:
        if name.startswith("benchmarks/results/") or not (ROOT / name).is_file():
            continue  # results are records of their day
        for path in re.findall(r"\bdocs/[\w/.-]+\.md\b", (ROOT / name).read_text(errors="replace")):
            if not (ROOT / path).is_file() and "<" not in path:
                missing.add(f"{name}: {path}")
    assert sorted(missing) == []


def test_setup_is_two_commands_and_the_constrained_install_is_offered():
    section = README.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    blocks = [b.split("```", 1)[0] for b in section.split("```bash")[1:]]
    assert [line.strip() for line in blocks[0].splitlines() if line.strip()] == ["pip install -e .", "pytest"]
    constrained = [line for block in blocks for line in block.splitlines()
                   if line.startswith("pip install -e . -c .ci/constraints.txt")]
    assert constrained, "the reproducible (constrained) install is not offered"
    assert (ROOT / ".ci" / "constraints.txt").is_file()
    assert "PIP_CONSTRAINT" in (ROOT / ".ci" / "run").read_text()  # what the README calls what CI tests

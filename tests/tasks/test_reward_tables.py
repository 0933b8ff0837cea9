"""The reward tables are the paper's: the copy in docs/rewards.md equals the table parsed from the paper's text.

tests/tasks/test_task_configs.py checks that the gait configs equal the docs copy; this file checks the copy against
``../shared/paper/roller_skating_amp.tex`` (Table ``tab:reward_weights``) when the paper is present.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.tasks.test_task_configs import _doc_weights

PAPER = Path(__file__).resolve().parents[3] / "shared" / "paper" / "roller_skating_amp.tex"


def _latex_number(cell: str) -> float:
    r"""Parse ``0.5``, ``-0.001``, ``$-2{\times}10^{-6}$`` or ``$-10^{-6}$``."""
    text = cell.strip().strip("$").replace("{\\times}", "*").replace("\\times", "*").replace(" ", "")
    match = re.fullmatch(r"(-?)(?:([\d.]+)\*)?10\^\{(-?\d+)\}", text)
    if match:
        sign, mantissa, exponent = match.groups()
        return float(f"{sign}{mantissa or '1'}e{exponent}")
    return float(text)


def parse_paper_reward_table(tex: str) -> dict[str, dict[str, float]]:
    """Return {gait: {key: weight}} in the paper's row order, from the tabular after ``tab:reward_weights``."""
    start = tex.index(r"\label{tab:reward_weights}")
    body = tex[tex.index(r"\midrule", start) : tex.index(r"\bottomrule", start)]
    tables: dict[str, dict[str, float]] = {"pump": {}, "push": {}}
    for row in body.split(r"\\"):
        cells = [c.strip() for c in row.replace(r"\midrule", "").split("&")]
        if len(cells) != 4:
            continue
        for gait, key_cell, weight_cell in (("pump", cells[0], cells[1]), ("push", cells[2], cells[3])):
            key = re.fullmatch(r"\\texttt\{(.+)\}", key_cell)
            if key:
                tables[gait][key.group(1).replace(r"\_", "_")] = _latex_number(weight_cell)
    return tables


def test_latex_number_parser():
    assert _latex_number("0.5") == 0.5
    assert _latex_number("-0.0001") == -1e-4
    assert _latex_number(r"$-2{\times}10^{-6}$") == pytest.approx(-2e-6)
    assert _latex_number(r"$-10^{-6}$") == pytest.approx(-1e-6)


@pytest.mark.skipif(not PAPER.is_file(), reason="the paper's text (../shared/paper) is not in this checkout")
def test_docs_copy_equals_the_papers_table():
    paper = parse_paper_reward_table(PAPER.read_text(encoding="utf-8"))
    assert len(paper["pump"]) == 16 and len(paper["push"]) == 23
    docs = _doc_weights()
    for gait, table in paper.items():
        copy = {key: row[gait] for key, row in docs.items() if gait in row}
        assert set(copy) == set(table), gait
        for key, weight in table.items():
            assert copy[key] == pytest.approx(weight, rel=1e-9), (gait, key)


@pytest.mark.skipif(not PAPER.is_file(), reason="the paper's text (../shared/paper) is not in this checkout")
def test_config_key_order_is_the_papers_row_order():
    import dataclasses

    from newton_skate.tasks import GAITS

    paper = parse_paper_reward_table(PAPER.read_text(encoding="utf-8"))
    for gait, table in paper.items():
        fields = [f.name for f in dataclasses.fields(GAITS[gait]().rewards)]
        assert fields == list(table), gait

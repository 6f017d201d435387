"""Tests of :mod:`maxload.cli.render`: tables rendered from the typed summary record."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from maxload.cli import render
from maxload.results.summary import Summary
from maxload.search.outcomes import NOT_CONVERGED
from maxload.search.payload import max_payload
from maxload.task import load_task

TASK = "single-link"
DATA = Path(__file__).resolve().parents[1] / "results" / "data" / "v1"


@pytest.fixture(scope="module")
def task():
    return load_task(TASK)


@pytest.fixture(scope="module")
def search(task):
    res = max_payload(task, robust=True, certify=False, bracketing="fig1")
    assert res.success
    return res


def test_tables_are_plain_text(search, task):
    summary = Summary.of_result(search, task)
    text = render.summary_table(summary)
    assert "payload" in text and "kg" in text
    table = render.probe_table(search.history)
    assert table.splitlines()[0].split()[:2] == ["#", "m_p"]
    assert len(table.splitlines()) == len(search.history) + 2


def test_tables_of_a_saved_both_run():
    """A ``--method both`` summary written before the typed record renders all its tables."""
    summary = Summary.from_dict(json.loads((DATA / "both" / "summary.json").read_text()))
    head = render.summary_table(summary)
    assert "bracket" in head and "(proved)" in head and "direct limit" in head
    both = render.comparison_table(summary)
    assert both.splitlines()[2].startswith("indirect (PMP search)")
    assert "gap (direct - indirect) / direct: +0.006 %" in both
    assert render.direct_table(summary.direct).startswith("run")


def test_sweep_table_rows_sorted_by_final_time():
    summary = Summary.from_dict(json.loads((DATA / "sweep" / "summary.json").read_text()))
    lines = render.sweep_table(summary).splitlines()
    assert [line.split()[0] for line in lines[2:]] == ["0.9", "1"]


def test_cells():
    assert render.cell(None) == "-" and render.cell(float("nan")) == "-"
    assert render.cell(True) == "yes" and render.cell(1e-5) == "1.000e-05"
    assert render.cell(1.23456789) == "1.2346" and render.cell(float("inf")) == "inf"


def test_the_bracket_row_says_what_its_upper_end_is(search, task):
    """ "infeasible" only with a proof; otherwise what the last probe there found."""
    summary = Summary.of_result(search, task)
    upper = summary.bracket[1]
    probes = [
        dataclasses.replace(p, outcome=NOT_CONVERGED) if p.value == upper else p
        for p in summary.probes
    ]
    assert any(p.value == upper for p in probes)

    def row(proved: bool) -> str:
        s = dataclasses.replace(
            summary,
            probes=probes,
            search=dataclasses.replace(summary.search, bracket_proved=proved),
        )
        return next(
            line for line in render.summary_table(s).splitlines() if line.startswith("bracket")
        )

    assert row(False).endswith(f"{render.cell(upper)} kg not converged")
    assert row(True).endswith(f"{render.cell(upper)} kg infeasible (proved)")

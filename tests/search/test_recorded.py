"""Every bundled task's search gives exactly the probes, payload and bracket recorded.

``tests/data/recorded_searches.json`` was recorded before the search was split into
modules and the Fig. 1 loop became a bracket-state object: the refactoring must not
change a single solver call.  Keys: ``"<task>/plain"`` (``robust=False``),
``"<task>/robust"`` (the robust search, not certified) and ``"<task>/certified"``.
The slow searches run only with ``MAXLOAD_SLOW_TESTS=1``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

import maxload
from maxload.search.payload import max_payload
from maxload.task import with_base_constraint

RECORDED = json.loads(
    (Path(__file__).resolve().parents[1] / "data" / "recorded_searches.json").read_text()
)
#: Environment variable that enables the slow searches.
SLOW_ENV = "MAXLOAD_SLOW_TESTS"
#: Recorded searches that take tens of seconds or more [task/rule].
SLOW = {"puma-track/certified", "wheeled-3link-strong/robust", "wheeled-3link-strong/certified"}
#: Tasks whose robust and certified searches are fast (every plain search is checked, and
#: puma-track's robust one; the slow ones are skipped unless enabled).
FAST_RULES_TASKS = ("wheeled-2link", "single-link", "puma-track-w005", "puma-track-gravity")
#: Fast searches beyond those.
FAST_MORE = {"puma-track/robust"}
#: Tolerance on recorded payloads and probe values (the file holds 10 decimals) [kg].
MATCH = 1e-9
#: Options of max_payload for each recorded rule.
RULES = {
    "plain": {"robust": False, "certify": False},
    "robust": {"certify": False},
    "certified": {"certify": True},
}


def _cases() -> list:
    out = []
    for key in RECORDED:
        name, rule = key.split("/")
        if rule != "plain" and name not in FAST_RULES_TASKS and key not in SLOW | FAST_MORE:
            continue
        marks = []
        if key in SLOW:
            marks.append(
                pytest.mark.skipif(
                    os.environ.get(SLOW_ENV) != "1",
                    reason=f"slow search (tens of seconds): set {SLOW_ENV}=1 to run it",
                )
            )
        out.append(pytest.param(name, rule, id=key, marks=marks))
    return out


def _same(a: float | None, b: float | None) -> bool:
    """Equal within MATCH, NaN (or null in JSON) equal to NaN."""
    a = math.nan if a is None else float(a)
    b = math.nan if b is None else float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= MATCH


@pytest.mark.parametrize(("name", "rule"), _cases())
def test_search_matches_the_recording(name: str, rule: str) -> None:
    expected = RECORDED[f"{name}/{rule}"]
    # recorded under the paper's base-drive rule (checked after solving)
    task = with_base_constraint(maxload.load_task(name), "post-check")
    res = max_payload(task, **RULES[rule])
    got = [(p.value, str(p.outcome)) for p in res.history]
    want = [(float(v), o) for v, o in expected["probes"]]
    assert [o for _, o in got] == [o for _, o in want], got
    assert all(_same(a, b) for (a, _), (b, _) in zip(got, want, strict=True)), got
    assert _same(res.payload, expected["payload"])
    assert all(_same(a, b) for a, b in zip(res.bracket, expected["bracket"], strict=True))

"""Outcomes and statuses as enums, short reprs, and what a search leaves unchanged."""

from __future__ import annotations

import json

import pytest

import maxload
import maxload.search.payload as payload_module
import maxload.search.proofs as proofs_module
from maxload.errors import InvalidValueError
from maxload.results.report import probe_from_dict, probe_to_dict
from maxload.search import (
    OUTCOME_MEANINGS,
    STATUS_MESSAGES,
    UNPROVEN,
    Diagnosis,
    MinTimeResult,
    Outcome,
    PayloadResult,
    Probe,
    SearchStatus,
    max_payload,
    min_time,
)

#: Longest acceptable repr of a result [characters].
REPR_MAX = 500
#: The outcome strings result files hold.
OUTCOME_TEXTS = (
    "feasible",
    "not converged",
    "verification failed",
    "base drive over its bound",
    "infeasible",
)


@pytest.fixture(scope="module")
def single() -> maxload.Task:
    return maxload.load_task("single-link")


@pytest.fixture(scope="module")
def plain(single: maxload.Task) -> PayloadResult:
    return max_payload(single, robust=False, certify=False)


def test_outcomes_are_strings_with_one_table_of_meanings() -> None:
    assert [o.value for o in Outcome] == list(OUTCOME_TEXTS)
    assert set(OUTCOME_MEANINGS) == set(Outcome)
    assert Outcome.FEASIBLE == "feasible" and f"{Outcome.BASE_OVER}" == OUTCOME_TEXTS[3]
    assert json.dumps({"o": Outcome.INFEASIBLE}) == '{"o": "infeasible"}'
    assert set(UNPROVEN) == {o for o in Outcome if o.proves_nothing}
    assert "proves nothing" in Outcome.NOT_CONVERGED.meaning
    # the module constants other code imports are the enum members
    assert payload_module.FEASIBLE is Outcome.FEASIBLE
    assert payload_module.BASE_OVER == "base drive over its bound"


def test_statuses_are_int_enums_with_one_table_of_messages() -> None:
    assert [int(s) for s in SearchStatus] == [0, 1, 2, 3]
    assert set(STATUS_MESSAGES) == set(SearchStatus)
    assert SearchStatus(1) is SearchStatus.NONE_FEASIBLE and SearchStatus.FOUND == 0
    assert "payload_max" in SearchStatus.CEILING.message
    assert json.dumps({"status": SearchStatus.CEILING}) == '{"status": 2}'


def test_probe_outcome_reads_back_as_the_enum(plain: PayloadResult) -> None:
    p = plain.history[0]
    assert isinstance(p.outcome, Outcome)
    d = probe_to_dict(p)
    assert d["outcome"] == "feasible" and type(d["outcome"]) is str
    back = probe_from_dict(json.loads(json.dumps(d)))
    assert back.outcome is Outcome.FEASIBLE
    with pytest.raises(InvalidValueError, match="outcome"):
        Probe(1.0, False, "melted", 0.0, 0, 0, 0.0)


def test_payload_result_repr_is_short_and_names_the_payload(plain: PayloadResult) -> None:
    assert isinstance(plain.status, SearchStatus) and plain.status is SearchStatus.FOUND
    text = repr(plain)
    assert len(text) < REPR_MAX, text
    assert f"payload={plain.payload:.6g} kg" in text and "FOUND" in text
    assert f"probes={plain.probes}" in text
    assert "array(" in text or "nodes=" in text  # the solution summarised, not printed
    assert all(len(repr(p)) < REPR_MAX for p in plain.history)
    assert f"value={plain.history[1].value:.6g}" in repr(plain.history[1])


def test_min_time_result_and_diagnosis_reprs() -> None:
    res = MinTimeResult(True, 0, "m", 1.25, 0.5, None, None, (1.25, 1.2))
    assert res.status is SearchStatus.FOUND
    text = repr(res)
    assert len(text) < REPR_MAX and "final_time=1.25 s" in text
    shortfalls = [{"joint": "joint2", "needed": 49.0, "available": 30.0}] * 300
    diag = Diagnosis(False, shortfalls, "x" * 10_000)
    assert len(repr(diag)) < REPR_MAX and "joint2" in repr(diag)


def test_the_static_check_runs_once_per_search(monkeypatch: pytest.MonkeyPatch) -> None:
    task = maxload.load_task("puma-track-gravity")
    calls: list[float] = []
    real = proofs_module.static_shortfalls

    def counting(t, payload):
        calls.append(float(payload))
        return real(t, payload)

    monkeypatch.setattr(proofs_module, "static_shortfalls", counting)
    monkeypatch.setattr(payload_module, "static_shortfalls", counting)
    res = max_payload(task, certify=False)
    assert res.status is SearchStatus.NONE_FEASIBLE and res.bracket_proved
    assert calls.count(task.search.payload_min) == 1
    assert "joint2" in res.message  # the diagnosis got the check's result


def test_min_time_leaves_the_task_unchanged(single: maxload.Task) -> None:
    masses = [float(i.mass) for i in single.robot.model.inertias]
    before = (single.final_time, single.search, single.robot.payload, single.name)
    res = min_time(single, 0.5, final_time_max=1.2, step=0.2, accuracy=0.05)
    assert res.success and res.final_time < 1.2
    assert (single.final_time, single.search, single.robot.payload, single.name) == before
    assert [float(i.mass) for i in single.robot.model.inertias] == masses
    assert repr(res).startswith("MinTimeResult(final_time=")

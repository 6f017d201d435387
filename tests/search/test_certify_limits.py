"""Certification when the TPBVP answer leaves joint limits that the direct NLP keeps.

The direct NLP bounds positions and speeds by the URDF's limits, the TPBVP does not:
an answer within 2 % of the direct limit that leaves one of those limits answers a
different problem, and is not certified (the message names the joints).  An answer
that keeps them, or leaves only limits the NLP did not bound, is certified as before.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from maxload.model.joint_limits import LimitViolation
from maxload.search.certify import certify_search as _certify
from maxload.search.proofs import describe_limits_left, limits_only_the_nlp_keeps


def _violation(joint, quantity, amount):
    return LimitViolation(
        joint=joint,
        quantity=quantity,
        amount=amount,
        time=1.0,
        value=3.5,
        limit=3.15,
        source="urdf",
    )


NLP = SimpleNamespace(
    joint_limits={"bounded": {"position": ["elbow"], "velocity": ["elbow", "wrist"]}}
)


def _certified(left, nlp=NLP, direct_payload=27.0, best=27.0):
    direct = SimpleNamespace(
        update=lambda warm=None: nlp,
        payload=direct_payload,
        result=nlp,
        starts=1,
        spread=None,
        claim="one local optimum of the direct NLP",
        bound=direct_payload + 0.1,
        task=None,
    )
    bracket = SimpleNamespace(
        history=[],
        accuracy=0.1,
        best=best,
        solution=object(),
        verification=SimpleNamespace(joint_limits=left),
    )
    return _certify(direct, bracket, prober=None)


def test_only_the_limits_the_nlp_bounds_count():
    left = [
        _violation("elbow", "velocity", -0.4),
        _violation("shoulder", "velocity", 0.2),
        _violation("wrist", "position", 0.1),
    ]
    kept = limits_only_the_nlp_keeps(SimpleNamespace(joint_limits=left), NLP)
    assert [(v.joint, v.quantity) for v in kept] == [("elbow", "velocity")]
    assert limits_only_the_nlp_keeps(SimpleNamespace(joint_limits=[]), NLP) == []
    assert limits_only_the_nlp_keeps(None, NLP) == []
    assert limits_only_the_nlp_keeps(SimpleNamespace(joint_limits=left), None) == []


def test_the_excursions_are_named_worst_first():
    left = [_violation("wrist", "velocity", 0.2), _violation("elbow", "velocity", -0.4)]
    assert describe_limits_left(left) == "elbow velocity by 0.4, wrist velocity by 0.2"


def test_an_answer_leaving_a_kept_limit_is_not_certified():
    out = _certified([_violation("elbow", "velocity", -0.398)])
    assert out["certified"] is False and out["gap_cause"] == "joint limits"
    assert "elbow velocity by 0.398" in out["gap_message"]
    assert out["gap_message"].startswith("not certified: within 2 %")
    assert out["direct_payload"] == pytest.approx(27.0)


@pytest.mark.parametrize(
    "left", [[], [_violation("shoulder", "velocity", 0.3)]], ids=["keeps all", "unbounded"]
)
def test_an_answer_keeping_the_nlps_limits_is_certified(left):
    out = _certified(left)
    assert out["certified"] is True and out["gap_cause"] is None


def test_without_limits_in_the_nlp_nothing_changes():
    out = _certified([_violation("elbow", "velocity", -0.4)], nlp=SimpleNamespace(joint_limits={}))
    assert out["certified"] is True

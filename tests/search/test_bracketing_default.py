"""The default bracketing rule and the direct bracketing's way down the grid."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from maxload.errors import InvalidValueError
from maxload.search.bracket import BRACKETINGS, resolve_bracketing
from maxload.search.direct_start import direct_bracket


def test_auto_is_direct_only_for_the_robust_certified_search() -> None:
    assert BRACKETINGS[0] == "auto"
    assert resolve_bracketing("auto", robust=True, certify=True) == "direct"
    assert resolve_bracketing("auto", robust=True, certify=False) == "fig1"
    assert resolve_bracketing("auto", robust=False, certify=False) == "fig1"
    assert resolve_bracketing("fig1", robust=True, certify=True) == "fig1"
    assert resolve_bracketing("direct", robust=True, certify=False) == "direct"
    with pytest.raises(InvalidValueError, match="bracketing"):
        resolve_bracketing("golden", robust=True, certify=True)


class _Prober:
    """Feasible at or below ``limit`` [kg]; records what it was asked."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self.calls: list[tuple[float, str, bool]] = []

    def at(self, mp: float, *, first: str = "warm start", scout: bool = False) -> bool:
        self.calls.append((mp, first, scout))
        return first != "proof" and mp <= self.limit


def test_direct_bracketing_walks_down_in_doubling_grid_steps_after_any_failure() -> None:
    # proof bound 10 kg; grid 0.5 + k 0.125 kg (jump 4, accuracy 0.1); feasible up to 7 kg
    direct = SimpleNamespace(update=lambda: True, bound=10.0, payload=9.98)
    prober = _Prober(7.0)
    assert direct_bracket(direct, 0.5, 4.0, 0.1, 100.0, prober)
    values = [c[0] for c in prober.calls]
    assert values == [9.875, 9.625, 9.375, 8.875, 7.875, 5.875]
    assert all(first == "direct guess" and scout for _, first, scout in prober.calls)


def test_direct_bracketing_hands_over_to_fig1_when_nothing_below_is_feasible() -> None:
    direct = SimpleNamespace(update=lambda: True, bound=2.0, payload=1.99)
    prober = _Prober(0.0)
    assert not direct_bracket(direct, 0.5, 4.0, 0.1, 100.0, prober)
    # 1.875, then 2, 4, 8 grid steps lower while the grid point stays above m_p,min (not 16)
    assert [c[0] for c in prober.calls] == [1.875, 1.625, 1.375, 0.875]


def test_a_feasible_first_probe_is_bounded_by_the_grid_point_above_the_proof_bound() -> None:
    # NLP maximum 9.9 kg, bound 10.2 kg (Richardson and margin): first probe 9.875 kg, the
    # lowest grid point above the bound 10.25 kg is recorded infeasible by proof
    direct = SimpleNamespace(update=lambda: True, bound=10.2, payload=9.9)
    prober = _Prober(100.0)
    assert direct_bracket(direct, 0.5, 4.0, 0.1, 100.0, prober)
    assert prober.calls == [(9.875, "direct guess", True), (10.25, "proof", False)]

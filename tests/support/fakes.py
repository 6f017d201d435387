"""Stand-ins shared by tests that drive the probe logic without solving anything."""

from __future__ import annotations

from types import SimpleNamespace


def fake_result(success: bool, payload: float | None = 1.0) -> SimpleNamespace:
    """What :func:`maxload.search.probe.evaluate_probe` reads of a TPBVP result."""
    return SimpleNamespace(
        success=success,
        payload=payload,
        final_time=1.0,
        message="fake",
        final_error=0.0,
        cost=1.0,
        nodes=10,
        iterations=1,
        attempts=[{}],
    )

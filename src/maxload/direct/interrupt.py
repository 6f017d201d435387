"""Ctrl-C during an IPOPT solve: stop IPOPT, then raise :class:`KeyboardInterrupt`.

CasADi calls the NLP's Python callbacks from C++; a :class:`KeyboardInterrupt`
raised inside one is caught there and reported to IPOPT as a failed evaluation,
so the interrupt is lost and the solve goes on (or ends "infeasible").
:func:`deferred_interrupt` replaces the SIGINT handler while IPOPT runs: the
signal only sets a flag, IPOPT's iteration callback (:func:`stop_callback`)
asks IPOPT to stop at its next iteration, and the interrupt is raised once the
solver has returned.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any


class InterruptFlag:
    """Whether SIGINT arrived while IPOPT ran."""

    def __init__(self) -> None:
        self.raised = False

    def __call__(self, signum: int, frame: Any) -> None:
        self.raised = True


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[InterruptFlag]:
    """Catch SIGINT while the block runs; raise KeyboardInterrupt after it.

    Outside the main thread (where signal handlers cannot be set) the block
    runs unchanged.

    Raises
    ------
    KeyboardInterrupt
        SIGINT arrived while the block ran.
    """
    flag = InterruptFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = signal.signal(signal.SIGINT, flag)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
    if flag.raised:
        raise KeyboardInterrupt("interrupted during the IPOPT solve")


def stop_callback(flag: InterruptFlag, n_x: int, n_g: int) -> Any:
    """An IPOPT iteration callback (CasADi ``iteration_callback``) stopping once ``flag`` is set.

    IPOPT then ends with ``User_Requested_Stop``.
    """
    import casadi as ca

    class _Stop(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("maxload_interrupt", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(n_x)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(n_g)
            return ca.Sparsity(0, 0)

        def eval(self, args: list) -> list:
            return [1 if flag.raised else 0]

    return _Stop()


__all__ = ["InterruptFlag", "deferred_interrupt", "stop_callback"]

"""What the command line prints: tables rendered from the typed record, and search progress.

Tables are plain text (right-aligned numbers, left-aligned text, a rule under
the header) so they read the same on a terminal, in a pipe and in a test.
Progress goes to stderr: one line per probe; on a terminal a rich status line
also shows the probe being solved and its running time.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

if TYPE_CHECKING:
    from maxload.results.sections import DirectSection
    from maxload.results.summary import Summary
    from maxload.search.payload import Probe

PROG = "maxload"
#: Numbers this small or this large are printed in scientific notation.
SCIENTIFIC_BELOW, SCIENTIFIC_ABOVE = 1e-3, 1e6


# ------------------------------------------------------------------ lines
def printable(text: str, keep: str = "") -> str:
    """``text`` with its control characters (but those in ``keep``) escaped.

    Nothing read from a task or a result reaches the terminal raw: an escape
    sequence or a newline in a task name is printed as ``\\x1b`` or ``\\n``,
    so it can neither restyle the terminal nor forge a line.
    """
    out = []
    for ch in str(text):
        if ch in keep or ch.isprintable():
            out.append(ch)
        else:
            out.append(ch.encode("unicode_escape").decode("ascii"))
    return "".join(out)


def say(text: str = "", stream: TextIO | None = None) -> None:
    """Print lines (stdout by default), flushed; control characters but newlines escaped."""
    print(printable(text, keep="\n"), file=stream or sys.stdout, flush=True)


def note(text: str) -> None:
    """A ``maxload: ...`` line on stderr (one line: every control character escaped)."""
    say(f"{PROG}: {printable(text)}", sys.stderr)


def error_line(text: str) -> None:
    """The one-line error of a failed command on stderr."""
    say(f"{PROG}: error: {printable(' '.join(str(text).split()))}", sys.stderr)


def one_line(text: str) -> str:
    """``text`` with its whitespace runs collapsed to single spaces."""
    return " ".join(str(text).split())


# ------------------------------------------------------------------ cells and tables
def cell(x: Any) -> str:
    """A value as a table cell: ``-`` for none, ``yes``/``no``, 4 decimals or scientific."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        x = float(x)
        if math.isnan(x):
            return "-"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        if x != 0 and (abs(x) < SCIENTIFIC_BELOW or abs(x) >= SCIENTIFIC_ABOVE):
            return f"{x:.3e}"
        return f"{x:.4f}".rstrip("0").rstrip(".") if abs(x) < 1e3 else f"{x:.1f}"
    return str(x)


def _is_number(x: Any) -> bool:
    if x is None:
        return True
    return isinstance(x, int | float | np.number) and not isinstance(x, bool)


def format_table(headers: Sequence[str], rows: Sequence[Sequence[Any]], indent: int = 0) -> str:
    """Plain-text table: right-aligned numbers, left-aligned text, a rule under the header."""
    cells = [[cell(x) for x in row] for row in rows]
    widths = [len(h) for h in headers]
    for row in cells:
        for i, c in enumerate(row):
            widths[i] = max(widths[i], len(c))
    numeric = [all(_is_number(row[i]) for row in rows) and bool(rows) for i in range(len(headers))]

    def line(vals: Sequence[str]) -> str:
        parts = [
            v.rjust(w) if num else v.ljust(w)
            for v, w, num in zip(vals, widths, numeric, strict=True)
        ]
        return " " * indent + "  ".join(parts).rstrip()

    out = [line(headers), " " * indent + "  ".join("-" * w for w in widths)]
    out += [line(r) for r in cells]
    return "\n".join(out)


def two_columns(rows: Sequence[tuple[str, str]]) -> str:
    """(what, value) rows aligned on the widest ``what``."""
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def probe_table(probes: Sequence[Probe], unit: str = "kg") -> str:
    """The probes of a search as a table (value, outcome, Eq. 33 error, J, nodes, time)."""
    rows = [
        [
            k,
            p.value,
            str(getattr(p.outcome, "value", p.outcome)),
            p.final_error,
            getattr(p, "cost", math.nan),
            p.nodes,
            max(0, len(p.attempts or []) - 1),
            p.time,
        ]
        for k, p in enumerate(probes, 1)
    ]
    label = "m_p [kg]" if unit == "kg" else f"t_f [{unit}]"
    return format_table(
        ["#", label, "outcome", "Eq.33 error", "J (Eq.26)", "nodes", "retries", "time [s]"], rows
    )


def _verification_row(ver: Any) -> tuple[str, str]:
    return ("verification", ("passed" if ver.passed else "FAILED") + f": {ver.message}")


def _by_source(sources: dict) -> str:
    """``urdf (all 6)`` or ``urdf: a, b; task: c``: joints grouped by where a bound came from."""
    groups: dict[str, list[str]] = {}
    for joint, src in sources.items():
        groups.setdefault(str(src), []).append(str(joint))
    if len(groups) == 1:
        ((src, joints),) = groups.items()
        return f"{src} (all {len(joints)})"
    return "; ".join(f"{src}: {', '.join(joints)}" for src, joints in groups.items())


def bounds_row(described: dict) -> tuple[str, str] | None:
    """Where the task's bounds came from (URDF or task file), from its description."""
    parts = []
    if described.get("actuator_sources"):
        parts.append("torque lines " + _by_source(described["actuator_sources"]))
    if described.get("base_actuator_sources"):
        parts.append("base drive " + _by_source(described["base_actuator_sources"]))
    limits = described.get("limits") or {}
    joints = limits.get("joints") or {}
    if joints:
        for key, what in (("position_source", "ranges"), ("velocity_source", "speed limits")):
            parts.append(f"{what} " + _by_source({j: d.get(key) for j, d in joints.items()}))
        how = "a penalty" if limits.get("indirect") == "penalty" else "checked"
        parts.append(f"limits in the indirect method: {how}")
    armature = described.get("armature") or {}
    if any(v > 0.0 for v in armature.values()):
        values = set(armature.values())
        parts.append(
            f"rotor inertia {values.pop():g} kg·m² on every arm joint"
            if len(values) == 1
            else "rotor inertia " + ", ".join(f"{j} {v:g}" for j, v in armature.items())
        )
    return ("bounds", ", ".join(parts)) if parts else None


def summary_table(summary: Summary) -> str:
    """The headline of a run as two aligned columns (what, value)."""
    task = summary.task
    rows: list[tuple[str, str]] = [
        ("task", f"{task.name or '?'}  ({task.description})".rstrip()),
        ("run", f"{summary.kind}: {summary.status}"),
        ("message", summary.message),
    ]
    bounds = bounds_row(task.described)
    if bounds is not None:
        rows.append(bounds)
    if summary.payload is not None:
        rows.append(("payload", f"{cell(summary.payload)} kg"))
    if summary.final_time is not None:
        rows.append(("final time", f"{cell(summary.final_time)} s"))
    br, search, unit = summary.bracket, summary.search, summary.unit
    if br:
        if search and search.bracket_proved:
            upper = "infeasible (proved)"
        else:  # what the last probe there found: a failure is not a proof
            there = [p for p in summary.probes if p.value == br[1]]
            upper = str(there[-1].outcome) if there else "failed"
        rows.append(("bracket", f"{cell(br[0])} {unit} feasible, {cell(br[1])} {unit} {upper}"))
    if summary.probes:
        text = f"{len(summary.probes)} ({cell(summary.timings.probes)} s)"
        if search:
            rule = "robust" if search.rule == "robust" else "plain Fig. 1 rule"
            text += f", {rule}, {search.retries} retries"
        rows.append(("probes", text))
    if search and search.direct_payload is not None:
        claim = search.direct_claim or "direct NLP maximum"
        spread = search.direct_spread
        text = f"{cell(search.direct_payload)} kg ({claim}" + (
            f", spread {cell(spread)} kg)" if spread is not None else ")"
        )
        if search.gap_message:
            text += f"; {search.gap_message}"
        rows.append(("direct limit", text))
    sol = summary.solution
    if sol and summary.kind == "direct":
        rows += _direct_rows(sol, summary.verification)
    elif sol:
        rows.append(
            (
                "solution",
                f"{sol.get('nodes')} nodes, Eq. 33 error {cell(sol.get('final_error'))}, "
                f"J (Eq. 26) {cell(sol.get('cost'))}, {cell(sol.get('solve_time'))} s",
            )
        )
    if summary.verification:
        rows.append(_verification_row(summary.verification))
    if summary.diagnosis:
        rows.append(("diagnosis", str(summary.diagnosis.get("message", ""))))
    return two_columns(rows)


def _direct_rows(sol: dict, ver: Any) -> list[tuple[str, str]]:
    """Rows of a direct-method outcome: scheme, solver, NLP size, replay error."""
    rows = [
        (
            "method",
            f"direct transcription, {sol.get('method')}, {sol.get('nodes')} nodes "
            f"({sol.get('points')} collocation points)",
        ),
        (
            "solver",
            f"IPOPT {sol.get('message')} (status {sol.get('status')}), "
            f"{sol.get('iterations')} iterations, {cell(sol.get('solve_time'))} s",
        ),
        (
            "NLP",
            f"{sol.get('n_variables')} variables, {sol.get('n_constraints')} constraints, "
            f"constraint violation {cell(sol.get('constraint_violation'))}",
        ),
    ]
    if sol.get("claim"):
        ms = sol.get("multistart") or {}
        text = str(sol["claim"])
        if ms.get("spread") is not None:
            text += f" (best from {ms.get('best')!r}, spread {cell(ms['spread'])} kg)"
        rows.append(("optimum", text))
    if ver:
        rows.append(("replay error", f"{cell(ver.final_error)} (final state, open loop)"))
    return rows


def direct_table(sec: DirectSection) -> str:
    """The direct section of a ``--method both`` run as two aligned columns."""
    rows: list[tuple[str, str]] = [("run", f"direct: {sec.status}"), ("message", sec.message)]
    if sec.payload is not None:
        rows.append(("payload", f"{cell(sec.payload)} kg"))
    rows += _direct_rows(sec.solution or {}, sec.verification)
    if sec.verification:
        rows.append(_verification_row(sec.verification))
    return two_columns(rows)


def comparison_table(summary: Summary) -> str:
    """Both methods side by side: payload, status, work, time, replay final error."""
    d = summary.direct
    sol_d = d.solution or {}
    rows = [
        [
            "indirect (PMP search)",
            summary.payload,
            summary.status,
            f"{len(summary.probes)} probes",
            summary.timings.search,
            summary.verification.final_error if summary.verification else None,
        ],
        [
            f"direct ({d.method}, {d.nodes} nodes)",
            d.payload,
            f"{d.status} ({sol_d.get('message')})",
            f"{sol_d.get('iterations')} iterations",
            sol_d.get("solve_time"),
            d.verification.final_error if d.verification else None,
        ],
    ]
    table = format_table(["method", "m_p [kg]", "result", "work", "time [s]", "replay error"], rows)
    gap = summary.comparison.gap_percent if summary.comparison else None
    text = "-" if gap is None else f"{gap:+.3f} %"
    return f"{table}\ngap (direct - indirect) / direct: {text}"


def sweep_table(summary: Summary) -> str:
    """A time study: the maximum payload (and the direct limit) at each final time."""
    rows = [
        [r.final_time, r.payload, r.direct_payload, r.probes, r.time, r.message]
        for r in summary.rows or ()
    ]
    return format_table(
        ["t_f [s]", "m_p [kg]", "direct [kg]", "probes", "time [s]", "result"], rows
    )


# ------------------------------------------------------------------ progress
def number(x: float | None, digits: int = 4) -> str:
    """A bracket end: ``-`` for none or NaN, ``inf``, else fixed decimals."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if math.isinf(x):
        return "inf"
    return f"{x:.{digits}f}"


class Progress:
    """Search progress on stderr: one line per probe, and a live status on a terminal.

    Parameters
    ----------
    stream
        Where to write (stderr).
    symbol, unit
        ``"m_p"``, ``"kg"`` for payload searches, ``"t_f"``, ``"s"`` for time searches.
    live
        Show a rich status line (spinner, "probe k solving ...", elapsed time) while a probe runs
        (only on a terminal: the probe lines alone otherwise).
    """

    def __init__(self, stream: TextIO, symbol: str, unit: str, live: bool = False) -> None:
        self.stream = stream
        self.symbol = symbol
        self.unit = unit
        self.live = live
        self.count = 0
        self._bar: Any = None
        self._task: Any = None
        self._console: Any = None

    def start(self, header: str) -> None:
        self._write(header)
        if self.live:
            from rich.console import Console
            from rich.progress import Progress as Bar
            from rich.progress import SpinnerColumn, TextColumn, TimeElapsedColumn

            self._console = Console(file=self.stream, highlight=False)
            self._bar = Bar(
                SpinnerColumn(),
                TextColumn("{task.description}"),
                TimeElapsedColumn(),
                console=self._console,
                transient=True,
            )
            self._bar.start()
            self._task = self._bar.add_task(self._status_text(), total=None)

    def _status_text(self) -> str:
        return f"probe {self.count + 1:>2}  solving ..."

    def _write(self, text: str) -> None:
        text = printable(text)
        if self._console is not None:
            self._console.print(text, markup=False, soft_wrap=True)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def bracket_text(self, bracket: tuple[float, float]) -> str:
        lo, hi = bracket
        if self.unit == "kg":  # feasible below, infeasible above
            return f"[{number(lo)}, {number(hi)}) {self.unit}"
        return f"({number(hi)}, {number(lo)}] {self.unit}"  # min-time: infeasible below

    def probe(self, probe: Probe, bracket: tuple[float, float], replayed: bool = False) -> None:
        self.count += 1
        outcome = str(getattr(probe.outcome, "value", probe.outcome))
        outcome += " (replayed)" if replayed else ""
        took = "    -   " if replayed else f"{probe.time:6.2f} s"
        self._write(
            f"  probe {self.count:>2}  {self.symbol} = {probe.value:9.4f} {self.unit}  "
            f"{outcome:<25} {took}  bracket {self.bracket_text(bracket)}"
        )
        if self._bar is not None:  # restart the clock for the next probe
            self._bar.reset(self._task, description=self._status_text())

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


__all__ = [
    "PROG",
    "Progress",
    "cell",
    "comparison_table",
    "direct_table",
    "error_line",
    "format_table",
    "note",
    "one_line",
    "printable",
    "probe_table",
    "say",
    "summary_table",
    "sweep_table",
    "two_columns",
]

"""The argument parser of ``maxload``: verbs, options and their checks.

Each verb's parser records the verb's name (``args.verb``); :mod:`maxload.cli.main`
maps it to its command (:data:`maxload.cli.commands.COMMANDS`).  Bad values
raise :class:`UsageError` (exit code 2, one line on stderr), never ``SystemExit``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

from maxload.cli.render import PROG
from maxload.direct import DEFAULT_NODES
from maxload.direct.transcription import MAX_NODES
from maxload.show.geometry import GEOMETRIES
from maxload.task import FINAL_TIME_RANGE

#: Test hook: behave as if interrupted after this many newly solved probes.
STOP_ENV = "MAXLOAD_STOP_AFTER_PROBES"
DEMO_TASK = "wheeled-2link"
#: Methods of ``maxload solve``.
SOLVE_METHODS = ("indirect", "direct", "both")
#: Fewest mesh nodes of the direct method (maxload.direct.nlp.DirectTranscription).
DIRECT_NODES_MIN = 3
#: Most mesh nodes ``--nodes`` accepts (beyond, the NLP's arrays do not fit in memory).
DIRECT_NODES_MAX = MAX_NODES  # the direct method's own cap [1]
#: Collocation schemes of the direct method (maxload.direct.nlp.METHODS).
DIRECT_SCHEMES = ("trapezoidal", "hermite-simpson")
#: Bracketing rules of the searches.
BRACKETINGS = ("auto", "fig1", "direct")
#: Most final times one ``sweep`` solves.
FINAL_TIMES_MAX = 1000


def _geometry_option(p: argparse.ArgumentParser) -> None:
    """``--geometry visual|collision``: the robot geometry a playback draws."""
    p.add_argument(
        "--geometry",
        choices=GEOMETRIES,
        default="visual",
        help="the robot's URDF geometry drawn: visual (default; meshes of several MB on the "
        "real arms) or collision (their small collision meshes, in one colour)",
    )


class UsageError(Exception):
    """A bad command line (reported like argparse errors, exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def _number(text: str, unit: str, positive: bool) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number [{unit}], got {text!r}") from None
    if not math.isfinite(x) or x < 0 or (positive and x == 0):
        bound = "> 0" if positive else ">= 0"
        raise argparse.ArgumentTypeError(f"expected a finite number {bound} [{unit}], got {text!r}")
    return x


def _nonneg_float(text: str) -> float:
    return _number(text, "kg", positive=False)


def _seconds(text: str) -> float:
    """A duration > 0 [s]."""
    return _number(text, "s", positive=True)


def _final_time(text: str) -> float:
    """A final time [s] inside the task files' range (:data:`maxload.task.FINAL_TIME_RANGE`)."""
    x = _number(text, "s", positive=True)
    lo, hi = FINAL_TIME_RANGE
    if not lo <= x <= hi:
        raise argparse.ArgumentTypeError(
            f"expected a final time in [{lo:g}, {hi:g}] s, got {text!r}"
        )
    return x


def _path(text: str) -> str:
    """A file or directory path: not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty one")
    return text


def _whole(text: str, least: int, what: str = "") -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < least:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {least}{what}, got {text!r}")
    return n


def _pos_int(text: str) -> int:
    return _whole(text, 1)


def _nodes(text: str) -> int:
    n = _whole(text, DIRECT_NODES_MIN, " (mesh nodes)")
    if n > DIRECT_NODES_MAX:
        raise argparse.ArgumentTypeError(f"expected at most {DIRECT_NODES_MAX} mesh nodes, got {n}")
    return n


def parse_final_times(text: str) -> list[float]:
    """``A:B:N`` (N final times from A to B [s]) or ``A,B,...``, sorted and distinct.

    Raises
    ------
    argparse.ArgumentTypeError
        Malformed, non-positive or non-finite.
    """
    import numpy as np

    what = "START:STOP:COUNT (e.g. 1.0:1.6:7) or a comma-separated list of final times [s]"
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1 or (n == 1 and a != b) or b < a:
                raise ValueError
            if n > FINAL_TIMES_MAX:
                raise argparse.ArgumentTypeError(
                    f"at most {FINAL_TIMES_MAX} final times, got {n} in {text!r}"
                )
            values = np.linspace(a, b, n).tolist()
        else:
            values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive final times: {what}, got {text!r}")
    if len(values) > FINAL_TIMES_MAX:
        raise argparse.ArgumentTypeError(
            f"at most {FINAL_TIMES_MAX} final times, got {len(values)}"
        )
    lo, hi = FINAL_TIME_RANGE
    bad = [v for v in values if not lo <= v <= hi]
    if bad:
        raise argparse.ArgumentTypeError(
            f"expected final times in [{lo:g}, {hi:g}] s, got {bad[0]:g} in {text!r}"
        )
    return sorted({round(v, 12) for v in values})


def parse_grid_axis(text: str) -> tuple[str, list]:
    """``PATH=VALUES``: a task field's TOML path and a TOML array of its values.

    Raises
    ------
    argparse.ArgumentTypeError
        No ``=``, an empty path, or values that are not one TOML array.
    """
    import tomllib

    path, sep, rhs = text.partition("=")
    path = path.strip()
    what = "PATH=[V1, V2, ...] with a TOML array of values, e.g. 'actuators.scale=[0.8, 1.2]'"
    if not sep or not path or not rhs.strip():
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    try:
        values = tomllib.loads(f"v = {rhs}")["v"]
    except (tomllib.TOMLDecodeError, ValueError, RecursionError):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not isinstance(values, list) or not values:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return path, values


def parse_what(text: str) -> tuple[str, ...]:
    """A comma-separated list of answers: ``max_payload``, ``min_time`` (``-`` for ``_`` too)."""
    known = ("max_payload", "min_time")
    items = tuple(w.strip().replace("-", "_") for w in text.split(",") if w.strip())
    if not items or any(w not in known for w in items) or len(set(items)) != len(items):
        raise argparse.ArgumentTypeError(
            f"expected max_payload, min_time or max_payload,min_time, got {text!r}"
        )
    return items


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``maxload``."""
    from maxload._version import __version__

    common = _Parser(add_help=False)
    common.add_argument(
        "--json", action="store_true", default=argparse.SUPPRESS, help="print JSON on stdout"
    )
    common.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show logs on stderr",
    )
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="debug logs and tracebacks",
    )
    parser = _Parser(
        prog=PROG,
        description="Maximum load-carrying capacity of mobile manipulators "
        "(Korayem, Nikoobin & Azimirad, Robotica 2009).",
        epilog="TASK: a bundled task name (see 'maxload cases') or a .toml file. "
        "RESULT: a directory written with --out. Exit codes: 0 ok, 1 nothing feasible, "
        "2 bad input, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--json", action="store_true", default=False, help=argparse.SUPPRESS)
    parser.add_argument("-v", "--verbose", action="store_true", default=False, help="show logs")
    parser.add_argument("--debug", action="store_true", default=False, help="show tracebacks")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)

    search_rule = _Parser(add_help=False)
    search_rule.add_argument(
        "--plain",
        action="store_true",
        default=False,
        help="the paper's Fig. 1 rule: a fixed first jump, halved after each failure; the "
        "first solver failure at a payload counts (no retries, no proofs of infeasibility, "
        "no certification), except that the failure bounding the final bracket is solved "
        "once more from the best solution when it was warm-started from a smaller payload",
    )
    search_rule.add_argument(
        "--bracketing",
        choices=BRACKETINGS,
        default="auto",
        help="auto (default): direct for the robust, certified search, fig1 with --plain or "
        "--no-certify; fig1: the paper's search from m_p,min; direct: the direct method's "
        "maximum first, then Fig. 1's grid point just below it (2 probes when the methods "
        "agree), then lower grid points in doubling steps",
    )
    search_rule.add_argument(
        "--no-certify",
        dest="certify",
        action="store_false",
        default=True,
        help="skip the certification by the direct method (by default its limit is "
        "compared with the result and the search resumes when it is > 2 %% higher)",
    )

    out_options = _Parser(add_help=False)
    out_options.add_argument(
        "--force",
        action="store_true",
        default=False,
        help="replace a result of another task in --out DIR",
    )

    def verb(name: str, help_: str, parents: Sequence[_Parser] = ()) -> _Parser:
        p = verbs.add_parser(name, parents=[common, *parents], help=help_, description=help_)
        return p

    verb("cases", "list the bundled tasks")

    p = verb(
        "solve",
        "maximum-payload search (the paper's Fig. 1, robust to solver failures, certified "
        "by the direct method)",
        [search_rule, out_options],
    )
    p.add_argument("task", metavar="TASK")
    p.add_argument(
        "--out", type=_path, metavar="DIR", help="write the result directory (and checkpoints)"
    )
    p.add_argument("--resume", action="store_true", help="continue the search saved in --out DIR")
    p.add_argument(
        "--plot",
        action="store_true",
        default=None,
        help="write the figures into --out DIR (the default with --out)",
    )
    p.add_argument("--no-plot", dest="plot", action="store_false", help="do not write the figures")
    p.add_argument(
        "--method",
        choices=SOLVE_METHODS,
        default="indirect",
        help="indirect: the PMP payload search (default); direct: one NLP by collocation "
        "and IPOPT; both: the two, compared",
    )
    p.add_argument(
        "--nodes",
        type=_nodes,
        metavar="N",
        help=f"mesh nodes of the direct method (default {DEFAULT_NODES})",
    )
    p.add_argument(
        "--scheme",
        choices=DIRECT_SCHEMES,
        help=f"collocation of the direct method (default {DIRECT_SCHEMES[0]})",
    )
    p.add_argument(
        "--starts",
        type=_pos_int,
        default=None,
        metavar="K",
        help="guesses of the direct NLP, in --method direct/both and in the search (proofs, "
        "direct guesses, certification): its limit is the best of K local optima (default 32 "
        "when the task bounds its base drive inside the PMP, else 1: one local optimum, "
        "from the straight-line guess)",
    )

    p = verb("tpbvp", "solve the TPBVP at one payload and verify it", [out_options])
    p.add_argument("task", metavar="TASK")
    p.add_argument("--payload", type=_nonneg_float, required=True, metavar="KG")
    p.add_argument("--final-time", type=_final_time, metavar="S", help="override t_f [s]")
    p.add_argument("--out", type=_path, metavar="DIR")
    p.add_argument("--plot", action="store_true", help="also write the figures into --out DIR")

    p = verb("min-time", "minimum final time at a payload", [out_options])
    p.add_argument("task", metavar="TASK")
    p.add_argument("--payload", type=_nonneg_float, required=True, metavar="KG")
    p.add_argument("--out", type=_path, metavar="DIR")
    p.add_argument("--plot", action="store_true", help="also write the figures into --out DIR")

    p = verb(
        "sweep",
        "maximum payload for each final time (Table V) and each point of a grid of task fields",
        [search_rule, out_options],
    )
    p.add_argument("task", metavar="TASK")
    p.add_argument(
        "--final-times",
        type=parse_final_times,
        metavar="A:B:N",
        help="N final times from A to B [s], or a comma-separated list",
    )
    p.add_argument(
        "--grid",
        type=parse_grid_axis,
        action="append",
        default=[],
        metavar="PATH=VALUES",
        help="a task field by its TOML path and the TOML array of its values, e.g. "
        "'cost.W2=[[0.2, 0.2], [0.05, 0.05]]' or 'actuators.scale=[0.8, 1.0, 1.2]' "
        "(repeat for more fields: the points are the product)",
    )
    p.add_argument(
        "--what",
        type=parse_what,
        default=("max_payload",),
        metavar="LIST",
        help="answers per point: max_payload (default), min_time, or max_payload,min_time",
    )
    p.add_argument(
        "--payload",
        type=_nonneg_float,
        metavar="KG",
        help="the payload of the minimum-time search (with --what min_time)",
    )
    p.add_argument(
        "--workers",
        type=_pos_int,
        metavar="N",
        help="parallel processes on this machine, or of the --dask cluster (default: one per core)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--dask",
        action="store_true",
        help="run the points on a Dask LocalCluster of --workers processes (maxload[dask])",
    )
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the points on a running Dask cluster (dask scheduler / dask worker)",
    )
    p.add_argument(
        "--no-worker-timeout",
        type=_seconds,
        default=None,
        metavar="S",
        help="on Dask: give up the unfinished points after the cluster has had no worker for "
        "S seconds (default 120)",
    )
    p.add_argument("--out", type=_path, metavar="DIR")
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the points a sweep in --out DIR finished; rerun the failed and missing ones",
    )

    p = verb("verify", "rebuild a saved solution from its mesh and verify it open loop")
    p.add_argument("result", metavar="RESULT")

    p = verb("plot", "write the figures of a result into its directory")
    p.add_argument("result", metavar="RESULT")

    p = verb("play", "live meshcat playback on 127.0.0.1 (until Ctrl-C)")
    p.add_argument("result", metavar="RESULT")
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    p.add_argument("--loop", action="store_true", help="repeat the motion")
    _geometry_option(p)

    p = verb("html", "write a self-contained HTML playback of a result")
    p.add_argument("result", metavar="RESULT")
    p.add_argument("-o", "--output", type=_path, required=True, metavar="FILE")
    _geometry_option(p)

    p = verb(
        "demo", "solve Case 1 and write its figures and HTML playback", [search_rule, out_options]
    )
    p.add_argument("task", metavar="TASK", nargs="?", default=DEMO_TASK)
    p.add_argument("--out", type=_path, metavar="DIR", help="result directory (default: out/TASK)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted demo search")
    p.set_defaults(plot=False)
    return parser


__all__ = [
    "DEMO_TASK",
    "DIRECT_NODES_MAX",
    "DIRECT_NODES_MIN",
    "DIRECT_SCHEMES",
    "FINAL_TIMES_MAX",
    "SOLVE_METHODS",
    "STOP_ENV",
    "UsageError",
    "build_parser",
    "parse_final_times",
    "parse_grid_axis",
    "parse_what",
]

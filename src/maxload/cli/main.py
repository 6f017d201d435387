"""The ``maxload`` command line.

Verbs::

    maxload cases                                  bundled tasks, one line each
    maxload solve TASK [--out DIR] [--resume]      maximum-payload search (Fig. 1)
        [--method indirect|direct|both]            ... or direct transcription (IPOPT), or both
        [--nodes N] [--scheme trapezoidal|hermite-simpson]
    maxload tpbvp TASK --payload KG [--out DIR]    one TPBVP solve and its verification
    maxload min-time TASK --payload KG [--out DIR] minimum final time at a payload (§5.3)
    maxload sweep TASK --final-times A:B:N         maximum payload for each final time (Table V)
    maxload verify RESULT                          re-verify a saved result (no re-solve)
    maxload plot RESULT                            write the figures into the result directory
    maxload play RESULT                            live meshcat playback on 127.0.0.1
    maxload html RESULT -o FILE                    self-contained HTML playback
    maxload demo [TASK]                            solve, figures and playback in out/TASK

TASK is a bundled task name (``maxload cases``) or a path to a ``.toml`` file;
RESULT is a result directory written with ``--out`` (see :mod:`maxload.results.directory`);
``solve --out DIR`` also writes the figures there unless ``--no-plot``.
A run locks its ``--out DIR`` (a second run into it fails) and refuses a
directory holding another task's result unless ``--force``; ``html -o`` never
replaces a file of the result.  Nothing read from a task or a result is
printed raw: control characters are escaped (see ``docs/robustness.md``).
Every verb takes ``--json`` (print the summary as JSON on stdout),
``--verbose`` (log to stderr) and ``--debug`` (log more; show tracebacks).
Searches show their progress on stderr — each probe, its outcome and the
current bracket — and print their result table on stdout.

The parser is :mod:`maxload.cli.parser`, the commands :mod:`maxload.cli.commands`,
and what they print :mod:`maxload.cli.render` (from the typed
:class:`~maxload.results.summary.Summary`).

Exit codes: 0 success; 1 nothing feasible (no payload, TPBVP not converged,
NLP not solved, verification failed; with ``--method both``: either method) or
an internal error; 2 bad input (an unknown task, a bad
task file, a bad argument, a directory that is not a result: one line on
stderr, ``maxload: error: ...``); 130 interrupted (Ctrl-C; a search leaves a
partial result that ``--resume`` continues).

For tests only: the environment variable ``MAXLOAD_STOP_AFTER_PROBES=k``
makes ``solve``, ``min-time`` and ``demo`` behave as if Ctrl-C were pressed
after k newly solved probes.
"""

from __future__ import annotations

import logging
import os
import sys
import traceback
from collections.abc import Sequence

from maxload.cli.commands import COMMANDS
from maxload.cli.commands.common import EXIT_INFEASIBLE, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from maxload.cli.parser import STOP_ENV, UsageError, build_parser
from maxload.cli.render import PROG, error_line, note
from maxload.errors import MaxloadError
from maxload.results.directory import release_locks

log = logging.getLogger("maxload.cli.main")


def _configure_logging(verbose: bool, debug: bool) -> None:
    import warnings

    level = logging.DEBUG if debug else logging.INFO if verbose else logging.WARNING
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(name)s: %(levelname)s: %(message)s"))
    root = logging.getLogger("maxload")
    root.handlers[:] = [h for h in root.handlers if isinstance(h, logging.NullHandler)]
    root.addHandler(handler)
    root.setLevel(level)
    logging.captureWarnings(True)
    pyw = logging.getLogger("py.warnings")
    pyw.handlers[:] = [handler if (verbose or debug) else logging.NullHandler()]
    pyw.propagate = False
    if not (verbose or debug):
        warnings.filterwarnings("ignore", category=RuntimeWarning)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``maxload``; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version
            return int(exc.code or 0)
        args.argv = argv
        _configure_logging(args.verbose, args.debug)
        return int(COMMANDS[args.verb](args))
    except UsageError as exc:
        if debug:
            traceback.print_exc()
        error_line(f"{exc} (see '{PROG} --help')")
        return EXIT_USAGE
    except MaxloadError as exc:
        if debug:
            traceback.print_exc()
        error_line(str(exc))
        return EXIT_USAGE
    except KeyboardInterrupt:
        note("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        with_devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(with_devnull, sys.stdout.fileno())
        return EXIT_INFEASIBLE
    except Exception as exc:
        if debug:
            traceback.print_exc()
        error_line(
            f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)"
        )
        return EXIT_INFEASIBLE
    finally:
        release_locks()


__all__ = [
    "EXIT_INFEASIBLE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "PROG",
    "STOP_ENV",
    "build_parser",
    "main",
]


if __name__ == "__main__":
    sys.exit(main())

"""The commands of ``maxload`` by verb: each takes the parsed arguments, returns the exit code."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from maxload.cli.commands.inspect import cmd_html, cmd_play, cmd_plot, cmd_verify
from maxload.cli.commands.runs import cmd_cases, cmd_min_time, cmd_tpbvp
from maxload.cli.commands.solve import cmd_demo, cmd_solve
from maxload.cli.commands.sweep import cmd_sweep

#: The command of each verb.
COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "cases": cmd_cases,
    "solve": cmd_solve,
    "tpbvp": cmd_tpbvp,
    "min-time": cmd_min_time,
    "sweep": cmd_sweep,
    "verify": cmd_verify,
    "plot": cmd_plot,
    "play": cmd_play,
    "html": cmd_html,
    "demo": cmd_demo,
}

__all__ = ["COMMANDS"]

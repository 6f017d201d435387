"""The ``maxload`` command line."""

from maxload.cli.main import main

__all__ = ["main"]

"""Result directories: the typed summary record, NPZ trajectories, search checkpoints.

:class:`~maxload.results.summary.Summary` is the schema of ``summary.json``;
:mod:`~maxload.results.directory` prepares, writes and reads result directories;
:mod:`~maxload.results.npz` encodes and decodes trajectories;
:mod:`~maxload.results.checkpoint` keeps ``probes.json`` for ``--resume``.
"""

from maxload.results.checkpoint import SearchCheckpoint, read_probes
from maxload.results.directory import (
    ResultStore,
    SavedResult,
    load_result,
    prepare_directory,
    write_direct_result,
    write_result,
)
from maxload.results.npz import SavedDirectTrajectory, SavedTrajectory, load_trajectory
from maxload.results.summary import Summary

__all__ = [
    "ResultStore",
    "SavedDirectTrajectory",
    "SavedResult",
    "SavedTrajectory",
    "SearchCheckpoint",
    "Summary",
    "load_result",
    "load_trajectory",
    "prepare_directory",
    "read_probes",
    "write_direct_result",
    "write_result",
]

"""Figures of a design study (:func:`maxload.sweep`): a payload curve, or a heat map.

* one parameter varies (the final time, or one scalar field such as
  ``actuators.scale``): the maximum payload $m_p$ against it, with the direct
  method's limit as a second curve and the search's final bracket
  [feasible, infeasible] as error bars (``payload_vs_final_time`` for the final
  time, the paper's Table V study; ``payload_vs_<path>`` otherwise);
* two parameters vary: a heat map of $m_p$ over the two, its value written in
  each cell (``payload_map``); no feasible payload reads "none", a point that
  failed "failed".

Points with no feasible payload are marked on the axis; the figures take the
rows of a study (:class:`~maxload.search.points.SweepRow`), so they draw a study
read back from its directory as well as one just run.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.results.names import FIGURE_FORMATS, TIME_STUDY_FIGURE
from maxload.search.grid import FINAL_TIME
from maxload.show.plots import (
    FIG_WIDTH,
    TITLE_FONTSIZE,
    _figure,
    _math_safe,
    _one_legend,
    save_figure,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from maxload.search.points import SweepRow

log = logging.getLogger(__name__)

#: Stem of the heat map of a two-parameter study.
MAP_FIGURE = "payload_map"
#: Labels of the parameters on the axes.
AXIS_LABELS = {FINAL_TIME: "final time $t_f$ [s]", "actuators.scale": "actuator scale [1]"}


def _value(row: SweepRow, path: str) -> Any:
    if path == FINAL_TIME:
        return float(row.final_time)
    return (row.parameters or {}).get(path)


def _label(value: Any) -> str:
    if isinstance(value, float | int) and not isinstance(value, bool):
        return f"{value:.4g}"
    if isinstance(value, list) and all(isinstance(v, int | float) for v in value):
        return "[" + ", ".join(f"{v:.3g}" for v in value) + "]"
    return json.dumps(value)


def _axis_label(path: str) -> str:
    return AXIS_LABELS.get(path, _math_safe(path))


def varying(rows: Sequence[SweepRow], parameters: Sequence[str]) -> list[str]:
    """The parameters that take more than one value over ``rows``, in order."""
    out = []
    for p in parameters:
        seen = {json.dumps(_value(r, p), sort_keys=True) for r in rows}
        if len(seen) > 1:
            out.append(p)
    return out


def _distinct(rows: Sequence[SweepRow], path: str) -> list[Any]:
    values: list[Any] = []
    for r in rows:
        v = _value(r, path)
        if v not in values:
            values.append(v)
    return values


def payload_curve_figure(
    rows: Sequence[SweepRow], parameter: str = FINAL_TIME, task_name: str = ""
) -> Figure:
    """Maximum payload $m_p$ [kg] against one parameter, the direct limit and the bracket.

    The error bar of a point spans its final bracket: from $m_p$ (the largest
    feasible payload) up to the smallest infeasible one above it.  A parameter
    with non-numeric values (a weight vector) is drawn at evenly spaced ticks
    labelled with its values.
    """
    values = [_value(r, parameter) for r in rows]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    order = np.argsort(values) if numeric else np.arange(len(rows))
    rows = [rows[i] for i in order]
    values = [values[i] for i in order]
    x = np.asarray(values, dtype=float) if numeric else np.arange(len(rows), dtype=float)
    mp = np.array([np.nan if r.payload is None else float(r.payload) for r in rows])
    high = np.array([np.nan if not r.bracket else float(r.bracket[1]) for r in rows])
    direct = np.array([np.nan if r.direct_payload is None else r.direct_payload for r in rows])
    fig = _figure(figsize=(FIG_WIDTH * 0.85, 4.2), layout="constrained")
    ax = fig.subplots()
    ok = np.isfinite(mp)
    up = np.where(np.isfinite(high[ok]), high[ok] - mp[ok], 0.0)
    ax.errorbar(
        x[ok],
        mp[ok],
        yerr=np.vstack([np.zeros(int(ok.sum())), up]),
        fmt="-o",
        color="C0",
        lw=1.8,
        ms=5,
        capsize=4,
        label="maximum payload (bar: final bracket)",
    )
    for xi, yi in zip(x[ok], mp[ok], strict=True):
        ax.annotate(f"{yi:.3g}", (xi, yi), textcoords="offset points", xytext=(8, -10), fontsize=8)
    has_direct = np.isfinite(direct)
    if np.any(has_direct):
        ax.plot(
            x[has_direct], direct[has_direct], "--s", color="C1", ms=4, label="direct method limit"
        )
    failed = np.array([r.error is not None for r in rows])
    none = ~ok & ~failed
    if np.any(none):
        ax.plot(
            x[none], np.zeros(int(none.sum())), "x", color="C3", ms=8, mew=2, label="infeasible"
        )
    if np.any(failed):
        ax.plot(x[failed], np.zeros(int(failed.sum())), "D", color="C7", ms=6, label="failed")
    if not numeric:
        ax.set_xticks(x, [_label(v) for v in values], rotation=20, fontsize=8)
    ax.set_xlabel(_axis_label(parameter))
    ax.set_ylabel("maximum payload $m_p$ [kg]")
    tops = np.concatenate([mp[ok], high[ok][np.isfinite(high[ok])], direct[has_direct]])
    ax.set_ylim(0.0, 1.15 * float(np.max(tops)) if tops.size else 1.0)
    ax.grid(True, alpha=0.3)
    _one_legend(fig, ax)
    what = "final time $t_f$" if parameter == FINAL_TIME else _math_safe(parameter)
    title = f"{_math_safe(task_name)}: maximum payload $m_p$ against {what}"
    fig.suptitle(title.lstrip(": "), fontsize=TITLE_FONTSIZE)
    return fig


def payload_map_figure(
    rows: Sequence[SweepRow], parameters: Sequence[str], task_name: str = ""
) -> Figure:
    """A heat map of the maximum payload $m_p$ [kg] over two parameters, values in the cells.

    ``parameters[0]`` runs down the rows of the map, ``parameters[1]`` along its
    columns; a cell with no feasible payload reads "none", one whose point
    failed "failed" (both left blank in colour).
    """
    ypath, xpath = parameters[0], parameters[1]
    yvals, xvals = _distinct(rows, ypath), _distinct(rows, xpath)
    grid = np.full((len(yvals), len(xvals)), np.nan)
    text = [["" for _ in xvals] for _ in yvals]
    for r in rows:
        i, j = yvals.index(_value(r, ypath)), xvals.index(_value(r, xpath))
        if r.payload is not None:
            grid[i, j] = float(r.payload)
            text[i][j] = f"{r.payload:.3g}"
        else:
            text[i][j] = "failed" if r.error is not None else "none"
    width = min(FIG_WIDTH * 1.3, 2.5 + 1.1 * len(xvals))
    fig = _figure(figsize=(width, 1.6 + 0.55 * len(yvals)), layout="constrained")
    ax = fig.subplots()
    masked = np.ma.masked_invalid(grid)
    image = ax.imshow(masked, cmap="viridis", aspect="auto", origin="lower")
    finite = grid[np.isfinite(grid)]
    mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
    for i in range(len(yvals)):
        for j in range(len(xvals)):
            light = np.isfinite(grid[i, j]) and grid[i, j] < mid
            ax.text(
                j,
                i,
                text[i][j],
                ha="center",
                va="center",
                fontsize=9,
                color="white" if light else "black",
            )
    ax.set_xticks(range(len(xvals)), [_label(v) for v in xvals], fontsize=8)
    ax.set_yticks(range(len(yvals)), [_label(v) for v in yvals], fontsize=8)
    ax.set_xlabel(_axis_label(xpath))
    ax.set_ylabel(_axis_label(ypath))
    bar = fig.colorbar(image, ax=ax)
    bar.set_label("maximum payload $m_p$ [kg]")
    title = f"{_math_safe(task_name)}: maximum payload $m_p$"
    fig.suptitle(title.lstrip(": "), fontsize=TITLE_FONTSIZE)
    return fig


def _stem(path: str) -> str:
    from maxload.task import safe_path_name

    return TIME_STUDY_FIGURE if path == FINAL_TIME else f"payload_vs_{safe_path_name(path)}"


def write_sweep_figures(
    rows: Sequence[SweepRow],
    parameters: Sequence[str],
    directory: str | os.PathLike[str],
    task_name: str = "",
    formats: Sequence[str] = FIGURE_FORMATS,
) -> list[Path]:
    """Write the study's figure into ``directory``; return the files written.

    One varying parameter: :func:`payload_curve_figure`; two: :func:`payload_map_figure`;
    none or more than two: no figure (logged).
    """
    if not rows:
        return []
    moving = varying(rows, parameters)
    if len(moving) == 1:
        fig = payload_curve_figure(rows, moving[0], task_name)
        return save_figure(fig, directory, _stem(moving[0]), formats)
    if len(moving) == 2:
        return save_figure(
            payload_map_figure(rows, moving, task_name), directory, MAP_FIGURE, formats
        )
    log.info("no sweep figure: %d parameters vary (one or two are drawn)", len(moving))
    return []


__all__ = [
    "MAP_FIGURE",
    "payload_curve_figure",
    "payload_map_figure",
    "varying",
    "write_sweep_figures",
]

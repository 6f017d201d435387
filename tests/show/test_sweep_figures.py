"""Tests of :mod:`maxload.show.sweep_figures` on made-up rows (nothing is solved)."""

from __future__ import annotations

import pytest

from maxload.search.points import SweepRow
from maxload.show import sweep_figures as sf

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def row(tf, payload, scale=1.0, high=None, direct=None, error=None):
    bracket = None if payload is None else [payload, high if high is not None else payload + 0.1]
    return SweepRow(
        final_time=tf,
        payload=payload,
        bracket=bracket,
        direct_payload=direct,
        error=error,
        parameters={"final_time": tf, "actuators.scale": scale},
    )


def test_curve_has_the_direct_limit_and_the_bracket_as_error_bars():
    rows = [row(1.0, 2.0, high=2.3, direct=2.1), row(0.8, 1.0, direct=1.05), row(1.2, None)]
    fig = sf.payload_curve_figure(rows, "final_time", "demo")
    (ax,) = fig.axes
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("direct" in s for s in labels) and any("bracket" in s for s in labels)
    assert "infeasible" in labels
    (bars,) = ax.containers  # the payload curve's error bars
    data, _caps, (segments,) = bars
    assert list(data.get_xdata()) == [0.8, 1.0]  # sorted by final time; infeasible apart
    spans = sorted((s[0][1], s[1][1]) for s in segments.get_segments())
    assert spans == [pytest.approx((1.0, 1.1)), pytest.approx((2.0, 2.3))]
    assert "[s]" in ax.get_xlabel() and "[kg]" in ax.get_ylabel()


def test_heat_map_writes_each_value_in_its_cell(tmp_path):
    rows = [
        row(0.8, 1.0, 0.5),
        row(0.8, 2.0, 1.5),
        row(1.0, 3.0, 0.5),
        row(1.0, None, 1.5, error="WorkerDied: twice"),
    ]
    fig = sf.payload_map_figure(rows, ["final_time", "actuators.scale"], "demo")
    ax = fig.axes[0]
    cells = {
        (round(t.get_position()[0]), round(t.get_position()[1])): t.get_text() for t in ax.texts
    }
    assert cells == {(0, 0): "1", (1, 0): "2", (0, 1): "3", (1, 1): "failed"}
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.5", "1.5"]
    files = sf.write_sweep_figures(rows, ["final_time", "actuators.scale"], tmp_path, "demo")
    assert [f.name for f in files] == ["payload_map.png", "payload_map.svg"]
    assert files[0].read_bytes().startswith(PNG_MAGIC)


def test_which_figure_follows_what_varies(tmp_path):
    one = [row(0.8, 1.0), row(1.0, 2.0)]  # the scale stays: a curve in t_f
    assert [
        f.name for f in sf.write_sweep_figures(one, ["final_time", "actuators.scale"], tmp_path)
    ] == [
        "payload_vs_final_time.png",
        "payload_vs_final_time.svg",
    ]
    scaled = [row(1.0, 1.0, 0.5), row(1.0, 2.0, 1.5)]
    names = [
        f.name for f in sf.write_sweep_figures(scaled, ["final_time", "actuators.scale"], tmp_path)
    ]
    assert names[0] == "payload_vs_actuators.scale.png"
    assert sf.write_sweep_figures([row(1.0, 1.0)], ["final_time"], tmp_path) == []

"""Tests of ``maxload sweep`` with a grid, resume, and the Dask options, run in-process.

Bad input is exit code 2 with one line on stderr, before any work; without Dask,
``--dask`` and ``--scheduler`` name the extra to install.
"""

from __future__ import annotations

import csv
import json
import os
import sys

import pytest

from maxload.cli.main import main

TASK = "single-link"
FAST = ["--bracketing", "direct", "--no-certify"]


def one_error_line(capsys, code: int, argv: list[str], needle: str) -> str:
    assert main(argv) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sweep", TASK], "--final-times"),
        (["sweep", TASK, "--grid", "cost.W2"], "PATH=[V1"),
        (["sweep", TASK, "--grid", "cost.W2=[1"], "PATH=[V1"),
        (["sweep", TASK, "--grid", "cost.W2=3"], "PATH=[V1"),
        (["sweep", TASK, "--grid", "cost.R=[[1e-4]]", "--grid", "cost.R=[[2e-4]]"], "twice"),
        (["sweep", TASK, "--final-times", "1", "--what", "fastest"], "max_payload"),
        (["sweep", TASK, "--final-times", "1", "--what", "min_time"], "--payload"),
        (["sweep", TASK, "--final-times", "1", "--resume"], "--out"),
        (["sweep", TASK, "--final-times", "1", "--dask", "--scheduler", "tcp://x:1"], "--dask"),
        (["sweep", TASK, "--grid", "cost.R=[[1e-4], [0.0]]"], "sweep point cost.R = [0.0]"),
        (["sweep", TASK, "--grid", "actuators.scale=[-1]"], "positive finite scale"),
        (["sweep", TASK, "--final-times", "1", "--no-worker-timeout", "0"], "> 0 [s]"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, argv, needle):
    out = [] if "--resume" in argv else ["--out", str(tmp_path / "o")]
    one_error_line(capsys, 2, [*argv, *out], needle)
    assert not (tmp_path / "o").exists()  # nothing was started


@pytest.mark.parametrize("option", [["--dask"], ["--scheduler", "tcp://127.0.0.1:1"]])
def test_without_dask_the_options_name_the_extra(capsys, monkeypatch, option):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    line = one_error_line(
        capsys, 2, ["sweep", TASK, "--final-times", "1", *option], "maxload[dask]"
    )
    assert option[0] in line and "pip install" in line


def test_grid_sweep_writes_rows_csv_and_resumes(capsys, tmp_path):
    out = tmp_path / "g"
    argv = ["sweep", TASK, "--final-times", "0.9,1.0", "--grid", "cost.R=[[1e-4]]", *FAST]
    assert main([*argv, "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "at 2 points" in cap.err and "tf-0.9_cost.R-" in cap.err
    lines = cap.out.splitlines()
    assert lines[1].split()[:2] == ["t_f", "[s]"] and "cost.R" in lines[1]
    assert [ln.split()[0] for ln in lines[3:5]] == ["0.9", "1"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "sweep" and summary["status"] == "complete"
    assert summary["parameters"] == ["final_time", "cost.R"]
    with open(out / "sweep.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["payload"]) for r in rows] == [r["payload"] for r in summary["rows"]]
    assert (out / "payload_vs_final_time.png").is_file()  # only the final time varies
    assert main([*argv, "--out", str(out), "--resume", "--json"]) == 0
    cap = capsys.readouterr()
    assert "2 points kept" in cap.err
    again = json.loads(cap.out)
    assert [r["payload"] for r in again["rows"]] == [r["payload"] for r in summary["rows"]]


#: Environment variable that enables the slow tests.
SLOW_ENV = "MAXLOAD_SLOW_TESTS"


def test_scheduler_runs_the_points_on_a_running_cluster(capsys, tmp_path):
    pytest.importorskip("distributed")
    from maxload.study import dask_local_cluster

    argv = ["sweep", TASK, "--final-times", "1.0", *FAST, "--json"]
    assert main(argv) == 0
    here = json.loads(capsys.readouterr().out)
    with dask_local_cluster(1) as client:
        address = client.scheduler.address
        assert main([*argv, "--scheduler", address, "--out", str(tmp_path / "s")]) == 0
    cap = capsys.readouterr()
    assert f"on the Dask scheduler at {address}" in cap.err
    there = json.loads(cap.out)
    assert [(r["payload"], r["bracket"]) for r in there["rows"]] == [
        (r["payload"], r["bracket"]) for r in here["rows"]
    ]


def test_scheduler_that_does_not_answer_is_one_line(capsys, monkeypatch):
    pytest.importorskip("distributed")
    from maxload.study import executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 2.0)
    argv = ["sweep", TASK, "--final-times", "1", "--scheduler", "tcp://127.0.0.1:9"]
    one_error_line(capsys, 2, argv, "running Dask scheduler")


@pytest.mark.skipif(
    os.environ.get(SLOW_ENV) != "1",
    reason=f"starts a Dask LocalCluster of its own: set {SLOW_ENV}=1 to run it",
)
def test_dask_starts_a_local_cluster(capsys):
    pytest.importorskip("distributed")
    argv = ["sweep", TASK, "--final-times", "0.9,1.0", *FAST, "--dask", "--workers", "2"]
    assert main(argv) == 0
    assert "on a Dask LocalCluster of 2 workers" in capsys.readouterr().err


@pytest.mark.skipif(
    os.environ.get(SLOW_ENV) != "1",
    reason=f"a real Ctrl-C on a 2-worker sweep (tens of seconds): set {SLOW_ENV}=1 to run it",
)
def test_ctrl_c_on_a_pool_leaves_a_partial_sweep_and_resume_finishes_it(tmp_path):
    """SIGINT to the whole process group (a terminal's Ctrl-C) while 2 workers solve."""
    import signal
    import subprocess
    import time

    out = tmp_path / "c"
    argv = ["sweep", TASK, "--final-times", "0.9,1.0,1.1,1.2", "--no-certify", "--workers", "2"]
    env = {k: v for k, v in os.environ.items() if k != "MAXLOAD_STOP_AFTER_PROBES"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "maxload.cli", *argv, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                rows = json.loads((out / "summary.json").read_text()).get("rows") or []
            except (OSError, ValueError):
                rows = []
            if rows:
                break
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 1 <= len(summary["rows"]) < 4
    with open(out / "sweep.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == len(summary["rows"])
    assert main([*argv, "--out", str(out), "--resume"]) == 0
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"

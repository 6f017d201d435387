"""Tests of the ``maxload`` command line, each verb run as a subprocess on cheap inputs.

Every verb runs once on the ``single-link`` task; the bad-input paths check
exit code 2, exactly one line on stderr and no traceback.  ``solve --method
direct|both`` compares with the single link's closed form
(u_max t_f² / (4 Δθ) − I) / L² = 1.2582 kg within 0.5 % (test_direct.py's
tolerance: the discrete bang-bang switch costs O(h²)).  Resume uses the
test hook ``MAXLOAD_STOP_AFTER_PROBES`` (the CLI then behaves as after Ctrl-C).
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from maxload.cli.main import STOP_ENV

TASK = "single-link"
TIMEOUT = 120  # [s] per command
SERVER_TIMEOUT = 60  # [s] for `maxload play` to print its URL
#: The task whose resumed search used to end lower than the uninterrupted one.
RESUME_TASK = "wheeled-3link-strong"
#: Probes before the interruption of that search (the failure showed after 10).
RESUME_STOP = 10
SLOW_TIMEOUT = 1200  # [s] per command of the resume test on RESUME_TASK (~1 min unloaded)
HAVE_VIZ = importlib.util.find_spec("maxload.show.viz") is not None
#: Maximum payload of the single link, closed form (1/3 kg m² rod, 10 N m, quarter turn in 1 s).
SINGLE_LINK_PAYLOAD = 10.0 / (4 * math.pi / 2) - 1.0 / 3.0
#: Direct payload vs the closed form [1].
DIRECT_RTOL = 5e-3


def run(
    *args: str, env: dict | None = None, cwd: Path | None = None, timeout: float = TIMEOUT
) -> subprocess.CompletedProcess:
    full_env = dict(os.environ)
    full_env.pop(STOP_ENV, None)
    full_env.update(env or {})
    return subprocess.run(
        [sys.executable, "-m", "maxload.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=full_env,
        cwd=cwd,
    )


def ok(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return proc


def bad_input(proc: subprocess.CompletedProcess, *needles: str) -> str:
    """Exit code 2, one line on stderr, no traceback; the line names what is wrong."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("maxload: error: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def single_link_toml() -> str:
    return resources.files("maxload.tasks").joinpath("single-link.toml").read_text("utf-8")


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    """An uninterrupted ``maxload solve single-link --out DIR``."""
    out = tmp_path_factory.mktemp("solved") / "single-link"
    proc = ok(run("solve", TASK, "--out", str(out)))
    assert "payload" in proc.stdout
    return out


def summary(directory: Path) -> dict:
    return json.loads((directory / "summary.json").read_text())


def no_temp_files(directory: Path) -> None:
    assert [p for p in directory.rglob("*") if p.name.endswith(".tmp")] == []


# --------------------------------------------------------------------- verbs
def test_cases_lists_bundled_tasks():
    proc = ok(run("cases"))
    names = [line.split()[0] for line in proc.stdout.splitlines()]
    assert {"single-link", "wheeled-2link", "puma-track"} <= set(names)
    assert json.loads(ok(run("cases", "--json")).stdout)["single-link"].startswith("One rigid")


def test_solve_writes_result_and_shows_progress(solved):
    s = summary(solved)
    assert s["kind"] == "max-payload" and s["status"] == "complete" and s["success"]
    assert s["payload"] > 0 and s["bracket"][0] == s["payload"]
    assert s["verification"]["passed"]
    assert {"summary.json", "trajectory.npz", "probes.json"} <= {p.name for p in solved.iterdir()}
    no_temp_files(solved)


def test_solve_out_writes_the_figures_unless_no_plot(tmp_path, solved):
    names = {p.name for p in solved.iterdir()}
    assert {"angles.png", "angles.svg", "torques.png", "path.svg"} <= names
    out = tmp_path / "quiet"
    proc = ok(run("solve", TASK, "--out", str(out), "--no-plot", "--no-certify"))
    assert not [p for p in out.iterdir() if p.suffix in (".png", ".svg")]
    assert "figures:" not in proc.stdout and summary(out)["status"] == "complete"


def test_solve_progress_on_stderr_table_on_stdout(tmp_path):
    # Fig. 1 from m_p,min: several probes to show (the default brackets from the direct limit)
    proc = ok(run("solve", TASK, "--bracketing", "fig1"))  # no --out: nothing written
    probe_lines = [line for line in proc.stderr.splitlines() if line.lstrip().startswith("probe")]
    assert len(probe_lines) >= 3
    assert all("bracket" in line and "kg" in line for line in probe_lines)
    assert any("feasible" in line for line in probe_lines)
    assert not re.search(r"^\s*probe\s+\d", proc.stdout, re.M)  # progress only on stderr
    assert re.search(r"^payload\s+[\d.]+ kg$", proc.stdout, re.M)
    as_json = json.loads(ok(run("solve", TASK, "--bracketing", "fig1", "--json")).stdout)
    assert as_json["payload"] > 0 and len(as_json["probes"]) == len(probe_lines)


def test_resume_gives_the_uninterrupted_result(tmp_path):
    # Fig. 1 from m_p,min: a search long enough to interrupt after 3 probes
    rule = ("--bracketing", "fig1")
    out = tmp_path / "r"
    stop = 3
    proc = run("solve", TASK, *rule, "--out", str(out), env={STOP_ENV: str(stop)})
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "--resume" in proc.stderr
    part = summary(out)
    assert part["status"] == "interrupted" and part["payload"] is None
    assert len(part["probes"]) == stop
    assert len(json.loads((out / "probes.json").read_text())["probes"]) == stop
    assert not (out / "trajectory.npz").exists()
    no_temp_files(out)
    # a partial result is a result, but has nothing to plot
    bad_input(run("plot", str(out)), "no trajectory")

    proc = ok(run("solve", TASK, *rule, "--out", str(out), "--resume"))
    assert proc.stderr.count("(replayed)") == stop
    full = json.loads(ok(run("solve", TASK, *rule, "--json")).stdout)
    again = summary(out)
    assert again["status"] == "complete"
    assert again["payload"] == full["payload"]
    assert [p["value"] for p in again["probes"]] == [p["value"] for p in full["probes"]]
    no_temp_files(out)


def test_resume_keeps_the_answer_of_a_warm_started_chain(tmp_path):
    """The resumed search warm-starts from the checkpoint's best mesh, not from a cold solve.

    A cold solve at the best payload of an interrupted wheeled-3link-strong search
    converges to another solution, from which the resumed search ended 28 % lower
    (21.75 against 30.1 kg).  The uninterrupted search is the recorded one
    (tests/data/recorded_searches.json, pinned by tests/search/test_recorded.py).
    """
    recorded = json.loads(
        (Path(__file__).resolve().parents[1] / "data" / "recorded_searches.json").read_text()
    )[f"{RESUME_TASK}/robust"]
    out = tmp_path / "r3"
    cmd = ("solve", RESUME_TASK, "--no-certify", "--out", str(out))
    proc = run(*cmd, env={STOP_ENV: str(RESUME_STOP)}, timeout=SLOW_TIMEOUT)
    assert proc.returncode == 130, proc.stderr
    assert (out / "best_mesh.npz").is_file()
    ok(run(*cmd, "--resume", timeout=SLOW_TIMEOUT))
    again = summary(out)
    assert again["status"] == "complete"
    assert again["payload"] == pytest.approx(recorded["payload"], abs=1e-9)
    assert [p["value"] for p in again["probes"]] == pytest.approx(
        [v for v, _ in recorded["probes"]], abs=1e-9
    )
    no_temp_files(out)


def test_solve_is_certified_by_default_and_plain_on_request(solved):
    """The CLI certifies with the direct method unless told not to."""
    s = summary(solved)["search"]
    assert s["rule"] == "robust" and s["certified"] is True and s["gap_cause"] is None
    assert s["direct_payload"] == pytest.approx(SINGLE_LINK_PAYLOAD, rel=DIRECT_RTOL)
    assert abs(s["gap_relative"]) <= 0.02 and "certified" in s["gap_message"]
    assert sum(s["outcomes"].values()) == len(summary(solved)["probes"])
    table = ok(run("solve", TASK)).stdout
    assert re.search(r"^direct limit\s+[\d.]+ kg .*certified", table, re.M)
    assert re.search(r"^probes\s+\d+ .*robust, \d+ retries$", table, re.M)
    plain = json.loads(ok(run("solve", TASK, "--plain", "--json")).stdout)
    assert plain["search"]["rule"] == "plain" and plain["search"]["retries"] == 0
    assert plain["search"]["direct_payload"] is None and plain["search"]["certified"] is None
    # the plain rule stops at the first solver failure: on the single link its warm starts
    # near the limit end on singular collocation Jacobians, which the robust search retries
    assert plain["payload"] <= summary(solved)["payload"]
    lo, hi = plain["bracket"]
    assert 0 < hi - lo < 2 * 0.005 and plain["probes"][-1]["outcome"] != "feasible"
    quick = json.loads(ok(run("solve", TASK, "--no-certify", "--json")).stdout)
    assert quick["search"]["rule"] == "robust" and quick["search"]["certified"] is None
    # direct bracketing: the same payload in two probes (one solved, one proved); the upper
    # ends are Fig. 1 grid points and may differ by the path Fig. 1 took to the limit
    fast = json.loads(ok(run("solve", TASK, "--bracketing", "direct", "--json")).stdout)
    assert fast["payload"] == summary(solved)["payload"] and len(fast["probes"]) == 2
    assert 0 < fast["bracket"][1] - fast["bracket"][0] < 2 * 0.005
    assert fast["probes"][1]["outcome"] == "infeasible" and fast["search"]["bracket_proved"]


def test_tpbvp_and_plot(tmp_path):
    out = tmp_path / "t"
    proc = ok(run("tpbvp", TASK, "--payload", "0.5", "--out", str(out)))
    assert "verification  passed" in proc.stdout
    s = summary(out)
    assert s["kind"] == "tpbvp" and s["payload"] == 0.5 and s["solution"]["success"]
    proc = ok(run("plot", str(out)))
    written = {Path(x).name for x in proc.stdout.split()}
    assert {"angles.png", "torques.svg", "path.png"} <= written
    assert all((out / n).stat().st_size > 0 for n in written)


def test_min_time(tmp_path):
    out = tmp_path / "m"
    proc = ok(run("min-time", TASK, "--payload", "0.5", "--out", str(out), "--json"))
    s = json.loads(proc.stdout)
    assert s["kind"] == "min-time" and s["success"]
    assert 0 < s["final_time"] < 1.5
    assert s["bracket"][1] < s["final_time"] == s["bracket"][0]
    assert summary(out)["final_time"] == s["final_time"]
    assert (out / "trajectory.npz").exists()


def test_verify_recomputes(solved):
    proc = ok(run("verify", str(solved)))
    assert re.search(r"^verification\s+passed", proc.stdout, re.M)
    out = json.loads(ok(run("verify", str(solved), "--json")).stdout)
    assert out["passed"] and out["resolve"]["success"]
    assert out["deviation"]["q"] < 1e-8
    assert out["payload"] == summary(solved)["payload"]


def test_sweep_two_final_times_two_workers(tmp_path):
    out = tmp_path / "sw"
    proc = ok(run("sweep", TASK, "--final-times", "0.8:1.2:2", "--workers", "2", "--out", str(out)))
    assert "with 2 workers" in proc.stderr
    s = summary(out)
    assert s["kind"] == "sweep" and s["status"] == "complete"
    rows = s["rows"]
    assert [r["final_time"] for r in rows] == [0.8, 1.2]
    assert all(r["payload"] > 0 for r in rows)
    assert rows[0]["payload"] < rows[1]["payload"]  # more time, more payload
    assert (out / "payload_vs_final_time.png").exists()
    assert (out / "payload_vs_final_time.svg").exists()
    for r in rows:  # each final time is a complete result of its own
        assert summary(out / r["directory"])["payload"] == r["payload"]
    for line in proc.stdout.splitlines()[3:5]:  # title, header, rule, then the rows
        assert line.split()[0] in ("0.8", "1.2")
    bad_input(run("verify", str(out)), "sweep")


def test_solve_direct_writes_result(tmp_path):
    out = tmp_path / "d"
    proc = ok(
        run("solve", TASK, "--method", "direct", "--nodes", "60", "--out", str(out), "--plot")
    )
    assert "direct method on single-link: trapezoidal collocation, 60 nodes" in proc.stderr
    text = proc.stdout
    assert re.search(r"^run\s+direct: complete$", text, re.M)
    assert re.search(r"^payload\s+[\d.]+ kg$", text, re.M)
    assert re.search(r"^solver\s+IPOPT Solve_Succeeded \(status 0\), \d+ iterations, ", text, re.M)
    assert re.search(r"^replay error\s+\S+ \(final state, open loop\)$", text, re.M)
    assert re.search(r"^verification\s+passed", text, re.M)
    s = summary(out)
    assert s["kind"] == "direct" and s["status"] == "complete" and s["success"]
    assert s["payload"] == pytest.approx(SINGLE_LINK_PAYLOAD, rel=DIRECT_RTOL)
    assert s["solution"]["method"] == "trapezoidal" and s["solution"]["nodes"] == 60
    assert s["solution"]["iterations"] > 0 and s["verification"]["passed"]
    assert s["versions"]["maxload"] and s["trajectory"] == "trajectory.npz"
    with np.load(out / "trajectory.npz") as npz:
        assert {"t", "q", "v", "u", "a", "base_force"} <= set(npz.files)
        assert npz["q"].shape == (1, 60) and float(npz["payload"]) == s["payload"]
    names = {p.name for p in out.iterdir()}
    assert {"angles.png", "velocities.svg", "torques.png", "path.svg"} <= names
    assert "probes.json" not in names
    no_temp_files(out)
    # the saved direct result draws, but has no TPBVP to re-solve
    ok(run("plot", str(out)))
    bad_input(run("verify", str(out)), "direct-method result")


def test_solve_direct_json_hermite_simpson():
    proc = ok(run("solve", TASK, "--method", "direct", "--scheme", "hermite-simpson", "--json"))
    s = json.loads(proc.stdout)
    assert s["kind"] == "direct" and s["success"] and s["probes"] == []
    assert s["solution"]["method"] == "hermite-simpson" and s["solution"]["nodes"] == 100
    assert s["solution"]["points"] == 199
    assert s["payload"] == pytest.approx(SINGLE_LINK_PAYLOAD, rel=DIRECT_RTOL)
    assert s["verification"]["final_error"] < 1e-3


def test_solve_direct_multistart_records_every_optimum():
    proc = ok(run("solve", TASK, "--method", "direct", "--nodes", "40", "--starts", "3", "--json"))
    s = json.loads(proc.stdout)
    sol = s["solution"]
    assert sol["starts"] == 3 and sol["claim"] == "the best of 3 local optima of the direct NLP"
    labels = [o["label"] for o in sol["multistart"]["optima"]]
    assert labels[:2] == ["min-cost", "via 1"] and "straight line" in labels
    assert s["payload"] == pytest.approx(SINGLE_LINK_PAYLOAD, rel=DIRECT_RTOL)
    assert "3 starts" in proc.stderr


def test_solve_both_compares_the_methods(tmp_path):
    out = tmp_path / "b"
    proc = ok(
        run(
            "solve",
            TASK,
            "--method",
            "both",
            "--nodes",
            "60",
            "--bracketing",
            "fig1",
            "--out",
            str(out),
        )
    )
    assert any(line.lstrip().startswith("probe") for line in proc.stderr.splitlines())
    assert "direct method on single-link" in proc.stderr
    rows = {
        line.split()[0]: line
        for line in proc.stdout.splitlines()
        if line[:6] in ("indire", "direct")
    }
    assert re.search(r"^indirect \(PMP search\)\s+[\d.]+\s+complete\s+\d+ probes", rows["indirect"])
    assert re.search(r"^direct \(trapezoidal, 60 nodes\)\s+[\d.]+\s+complete", rows["direct"])
    gap = re.search(r"^gap \(direct - indirect\) / direct: ([-+][\d.]+) %$", proc.stdout, re.M)
    s = summary(out)
    assert s["kind"] == "max-payload" and s["status"] == "complete"
    assert s["verification"]["passed"] and len(s["probes"]) >= 3  # the indirect part as today
    d = s["direct"]
    assert d["success"] and d["nodes"] == 60 and d["verification"]["passed"]
    assert d["trajectory"] == "direct_trajectory.npz"
    assert float(gap.group(1)) == pytest.approx(s["comparison"]["gap_percent"], abs=1e-3)
    assert {"trajectory.npz", "direct_trajectory.npz", "probes.json"} <= {
        p.name for p in out.iterdir()
    }
    no_temp_files(out)


def test_solve_both_json():
    s = json.loads(ok(run("solve", TASK, "--method", "both", "--json")).stdout)
    indirect, direct = s["payload"], s["direct"]["payload"]
    assert indirect > 0 and s["success"] and s["direct"]["success"]
    assert direct == pytest.approx(SINGLE_LINK_PAYLOAD, rel=DIRECT_RTOL)
    # the search reports the feasible end of a bracket narrower than its accuracy
    assert 0 <= direct - indirect < 2 * s["task"]["search"]["accuracy"]
    c = s["comparison"]
    assert c["indirect_payload"] == indirect and c["direct_payload"] == direct
    assert c["gap_percent"] == pytest.approx(100 * (direct - indirect) / direct)


def test_demo_writes_everything(tmp_path):
    out = tmp_path / "demo"
    proc = ok(run("demo", TASK, "--out", str(out)))
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "trajectory.npz", "angles.png", "torques.png", "path.svg"} <= names
    assert "open" in proc.stdout and "maxload play" in proc.stdout
    if HAVE_VIZ:
        assert "playback.html" in names and "playback.html" in proc.stdout


@pytest.mark.skipif(not HAVE_VIZ, reason="maxload.show.viz not available")
def test_html(tmp_path, solved):
    target = tmp_path / "play.html"
    proc = ok(run("html", str(solved), "-o", str(target)))
    assert proc.stdout.strip() == str(target)
    assert target.read_text(encoding="utf-8").lstrip().lower().startswith("<!doctype html")
    assert "collision geometry" not in target.read_text(encoding="utf-8")


@pytest.mark.skipif(not HAVE_VIZ, reason="maxload.show.viz not available")
def test_html_with_collision_geometry(tmp_path, solved):
    target = tmp_path / "collision.html"
    proc = ok(run("html", str(solved), "-o", str(target), "--geometry", "collision"))
    assert proc.stdout.strip() == str(target)
    assert "; collision geometry</div>" in target.read_text(encoding="utf-8")


@pytest.mark.skipif(not HAVE_VIZ, reason="maxload.show.viz not available")
def test_play_prints_url_and_stops_on_ctrl_c(solved):
    proc = subprocess.Popen(
        [sys.executable, "-m", "maxload.cli", "play", str(solved)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + SERVER_TIMEOUT
        line = ""
        while not line and time.monotonic() < deadline and proc.poll() is None:
            line = proc.stdout.readline()
        assert line.startswith("http://127.0.0.1:"), (line, proc.poll())
        # Ctrl-C is the documented way out of the playing loop: send it once the
        # command says it is playing, not while it is still printing the URL.
        note = ""
        while "Ctrl-C" not in note and time.monotonic() < deadline and proc.poll() is None:
            note = proc.stderr.readline()
        assert "Ctrl-C" in note, (note, proc.poll())
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


# ----------------------------------------------------------------- bad input
def test_unknown_task_name():
    line = bad_input(run("solve", "no-such-task"), "unknown task", "single-link")
    assert "no-such-task" in line


def test_missing_task_file(tmp_path):
    bad_input(run("tpbvp", str(tmp_path / "nope.toml"), "--payload", "1"), "file not found")


def test_unreadable_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = [unclosed\n")
    bad_input(run("solve", str(path)), "not valid TOML")


def test_toml_with_a_wrong_type(tmp_path):
    path = tmp_path / "wrong.toml"
    path.write_text(single_link_toml().replace("final_time = 1.0", 'final_time = "fast"'))
    bad_input(run("solve", str(path)), "final_time", "expected a number")


def test_toml_with_a_missing_field(tmp_path):
    path = tmp_path / "missing.toml"
    text = re.sub(r"(?m)^R = .*$", "", single_link_toml())
    path.write_text(text)
    bad_input(run("tpbvp", str(path), "--payload", "1"), "cost.R", "missing")


def test_not_a_result_directory(tmp_path):
    bad_input(run("verify", str(tmp_path / "missing")), "no such result directory")
    bad_input(run("verify", str(tmp_path)), "not a maxload result directory")
    (tmp_path / "summary.json").write_text("{ corrupt")
    bad_input(run("verify", str(tmp_path)), "corrupt")


@pytest.mark.parametrize("verb", ["plot", "play", "html"])
def test_other_verbs_refuse_a_non_result(tmp_path, verb):
    extra = ["-o", str(tmp_path / "x.html")] if verb == "html" else []
    bad_input(run(verb, str(tmp_path), *extra), "not a maxload result directory")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ((), "VERB"),
        (("fly",), "invalid choice"),
        (("tpbvp", TASK), "--payload"),
        (("tpbvp", TASK, "--payload", "-1"), "--payload"),
        (("tpbvp", TASK, "--payload", "heavy"), "--payload"),
        (("sweep", TASK, "--final-times", "1:2"), "--final-times"),
        (("sweep", TASK, "--final-times", "1:2:3", "--workers", "0"), "--workers"),
        (("solve", TASK, "--resume"), "--resume needs --out"),
        (("solve", TASK, "--plot"), "--plot needs --out"),
        (("solve", TASK, "--method", "direct", "--nodes", "1"), "--nodes"),
        (("solve", TASK, "--method", "both", "--scheme", "euler"), "--scheme"),
        (("solve", TASK, "--method", "fast"), "--method"),
        (("solve", TASK, "--method", "direct", "--starts", "0"), "--starts"),
        (("solve", TASK, "--method", "direct", "--starts", "2.5"), "--starts"),
        (("solve", TASK, "--nodes", "50"), "--method direct"),
        (("solve", TASK, "--bracketing", "direct", "--plain"), "--plain"),
        (("solve", TASK, "--bracketing", "golden"), "--bracketing"),
        (("html", "out/x", "-o", "x.html", "--geometry", "wire"), "--geometry"),
        (("play", "out/x", "--geometry", "Visual"), "--geometry"),
    ],
)
def test_bad_arguments(args, needle):
    bad_input(run(*args), needle)


def test_foreign_out_directory_is_not_overwritten(tmp_path):
    (tmp_path / "mine.txt").write_text("keep")
    bad_input(run("tpbvp", TASK, "--payload", "1", "--out", str(tmp_path)), "choose another")
    assert (tmp_path / "mine.txt").read_text() == "keep"


def test_debug_shows_the_traceback():
    proc = run("solve", "no-such-task", "--debug")
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr


def test_no_feasible_payload_exits_1(tmp_path):
    path = tmp_path / "too-fast.toml"
    path.write_text(single_link_toml().replace("final_time = 1.0", "final_time = 0.1"))
    proc = run("solve", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[-1].startswith("maxload: no feasible payload")
    s = summary(tmp_path / "out")
    assert s["status"] == "infeasible" and s["payload"] is None and s["diagnosis"]


def test_infeasible_nlp_exits_1(tmp_path):
    path = tmp_path / "too-fast.toml"
    path.write_text(single_link_toml().replace("final_time = 1.0", "final_time = 0.1"))
    out = tmp_path / "out"
    proc = run("solve", str(path), "--method", "direct", "--nodes", "30", "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[-1].startswith("maxload: no feasible payload: NLP not solved")
    s = summary(out)
    assert s["kind"] == "direct" and s["status"] == "infeasible" and s["payload"] is None
    assert not (out / "trajectory.npz").exists()

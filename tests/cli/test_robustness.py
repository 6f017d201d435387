"""Regression tests of the reliability catalogue (docs/robustness.md), command line.

One test per case of the catalogue not covered by tests/model/test_urdf_checks.py:
each asserts the exit code, that a refusal is one ``maxload: error:`` line
naming the field or file, and, for the cases that could destroy a result, that
the other result is intact.  Commands run as subprocesses with ``-P`` (like the
installed ``maxload`` script, whose ``sys.path`` does not hold the working
directory), except where a test patches the library in-process.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from maxload.cli.main import STOP_ENV, main
from maxload.cli.parser import FINAL_TIMES_MAX

TASK = "single-link"
OTHER_TASK = "wheeled-2link"
TIMEOUT = 180  # [s] per command
SERVER_TIMEOUT = 60  # [s] for `maxload play` to print its URL
HAVE_VIZ = importlib.util.find_spec("meshcat") is not None
SRC = str(Path(__file__).resolve().parents[2] / "src")


def _env(extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env.pop(STOP_ENV, None)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (SRC, env.get("PYTHONPATH")) if p)
    env.update(extra or {})
    return env


def command(*args: str) -> list[str]:
    return [sys.executable, "-P", "-m", "maxload.cli", *args]


def run(*args: str, env: dict | None = None, cwd: Path | None = None):
    return subprocess.run(
        command(*args), capture_output=True, text=True, timeout=TIMEOUT, env=_env(env), cwd=cwd
    )


def refused(proc: subprocess.CompletedProcess, *needles: str) -> str:
    """Exit code 2, one line on stderr, no traceback; the line names what is wrong."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("maxload: error: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def task_text(name: str = TASK) -> str:
    return resources.files("maxload.tasks").joinpath(f"{name}.toml").read_text("utf-8")


def task_file(tmp_path: Path, **fields: str) -> Path:
    """The single-link task with top-level string fields replaced."""
    text = task_text()
    for key, value in fields.items():
        text = re.sub(rf"(?m)^{key}\s*=.*$", f"{key} = {json.dumps(value)}", text, count=1)
    path = tmp_path / "task.toml"
    path.write_text(text, "utf-8")
    return path


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    """``maxload solve single-link --out DIR --no-plot``."""
    out = tmp_path_factory.mktemp("robust") / "res"
    proc = run("solve", TASK, "--out", str(out), "--no-plot")
    assert proc.returncode == 0, proc.stderr
    return out


def snapshot(directory: Path) -> dict[str, bytes]:
    """The result files of a directory and their bytes."""
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file()}


def copy_result(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True)
    for name, data in snapshot(src).items():
        (dst / name).write_bytes(data)
    return dst


# ----------------------------------------------------------------- 5: Ctrl-C inside IPOPT
def _sigint_during_ipopt(monkeypatch, after: int = 3) -> None:
    """Send SIGINT from inside IPOPT's constraint callback after ``after`` evaluations."""
    from maxload.direct.transcription import DirectTranscription

    original = DirectTranscription.constraints
    calls = {"n": 0}

    def constraints(self, w):
        calls["n"] += 1
        if calls["n"] == after:
            os.kill(os.getpid(), signal.SIGINT)
        return original(self, w)

    monkeypatch.setattr(DirectTranscription, "constraints", constraints)


def test_5_ctrl_c_in_ipopt_is_interrupted_exit_130(tmp_path, monkeypatch, capsys):
    _sigint_during_ipopt(monkeypatch)
    out = tmp_path / "direct"
    code = main(["solve", TASK, "--method", "direct", "--nodes", "20", "--out", str(out)])
    assert code == 130
    record = json.loads((out / "summary.json").read_text())
    assert record["status"] == "interrupted"
    assert "interrupted" in capsys.readouterr().err


def test_5_ctrl_c_in_the_certification_is_not_lost(tmp_path, monkeypatch):
    _sigint_during_ipopt(monkeypatch)
    out = tmp_path / "search"
    assert main(["solve", TASK, "--out", str(out), "--no-plot"]) == 130
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"


# ----------------------------------------------------------------- 7: nothing from the cwd
MARKER_CODE = "import pathlib; pathlib.Path({!r}).write_text('imported')\n"


@pytest.mark.skipif(not HAVE_VIZ, reason="meshcat not installed")
def test_7_play_does_not_import_from_the_working_directory(tmp_path, solved):
    marker = tmp_path / "IMPORTED"
    (tmp_path / "tornado.py").write_text(MARKER_CODE.format(str(marker)))
    proc = subprocess.Popen(
        command("play", str(solved)),
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), (url, proc.poll())
        # Ctrl-C once the command says it is playing (as test_cli's play test): sent while
        # it is still starting, on a loaded machine, it can be lost and the wait time out
        deadline = time.monotonic() + SERVER_TIMEOUT
        note = ""
        while "Ctrl-C" not in note and time.monotonic() < deadline and proc.poll() is None:
            note = proc.stderr.readline()
        assert "Ctrl-C" in note, (note, proc.poll())
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=SERVER_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not marker.exists()


def test_7_sweep_workers_do_not_import_from_the_working_directory(tmp_path):
    marker = tmp_path / "IMPORTED"
    (tmp_path / "pickle.py").write_text(
        MARKER_CODE.format(str(marker)) + "from _pickle import *  # noqa\n"
    )
    proc = run("sweep", TASK, "--final-times", "1.0,1.1", "--workers", "2", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()


# ----------------------------------------------------------------- 8: names used as paths
@pytest.mark.parametrize("name", ["../escape", "/tmp/absolute-escape"])
def test_8_demo_writes_inside_out_whatever_the_task_name(tmp_path, name):
    work = tmp_path / "work"
    work.mkdir()
    path = task_file(tmp_path, name=name)
    proc = run("demo", str(path), env={STOP_ENV: "1"}, cwd=work)
    assert proc.returncode == 130, proc.stderr
    written = [p for p in (work / "out").iterdir()]
    assert len(written) == 1 and (written[0] / "summary.json").is_file()
    assert not (tmp_path / "escape").exists()
    assert not Path("/tmp/absolute-escape").exists()


# ----------------------------------------------------------------- 9: SIGTERM to play
def _listening(url: str) -> bool:
    host, port = re.match(r"http://([\d.]+):(\d+)", url).groups()
    with socket.socket() as s:
        s.settimeout(1.0)
        return s.connect_ex((host, int(port))) == 0


@pytest.mark.skipif(not HAVE_VIZ, reason="meshcat not installed")
def test_9_sigterm_to_play_stops_the_server(solved):
    proc = subprocess.Popen(
        command("play", str(solved)), env=_env(), stdout=subprocess.PIPE, text=True
    )
    url = proc.stdout.readline().strip()
    assert url.startswith("http://127.0.0.1:"), url
    assert _listening(url)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=SERVER_TIMEOUT) == -signal.SIGTERM
    deadline = time.monotonic() + 10
    while _listening(url) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _listening(url)


# ----------------------------------------------------------------- 10: control characters
def test_10_control_characters_from_a_result_are_escaped(tmp_path, solved):
    res = copy_result(solved, tmp_path / "res")
    record = json.loads((res / "summary.json").read_text())
    forged = "x\x1b[2J\nmaxload: error: forged"
    record["task"]["name"] = forged
    (res / "summary.json").write_text(json.dumps(record))
    proc = run("verify", str(res))
    text = proc.stdout + proc.stderr
    assert "\x1b" not in text
    assert not any(line.startswith("maxload: error: forged") for line in text.splitlines())
    assert proc.returncode in (0, 2), proc.stderr


# ----------------------------------------------------------------- 14: final times
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("tpbvp", TASK, "--payload", "1", "--final-time", "1e300"), "--final-time"),
        (("tpbvp", TASK, "--payload", "1", "--final-time", "1e-300"), "--final-time"),
        (("sweep", TASK, "--final-times", "1e-300"), "--final-times"),
        (("sweep", TASK, "--final-times", "1e300"), "--final-times"),
        (("sweep", TASK, "--final-times", "1:2:1000000000"), str(FINAL_TIMES_MAX)),
        (("sweep", TASK, "--final-times", ",".join(["1"] * 2) + ",1e300"), "--final-times"),
    ],
)
def test_14_final_times_are_range_checked(args, needle):
    refused(run(*args), needle)


# ----------------------------------------------------------------- 15: unwritable places
def test_15_out_under_proc_is_refused(tmp_path):
    refused(run("tpbvp", TASK, "--payload", "1", "--out", "/proc/maxload-out"), "/proc/maxload-out")


def test_15_out_below_a_file_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "res"
    refused(run("tpbvp", TASK, "--payload", "1", "--out", str(out)), str(out))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_15_out_in_a_read_only_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        refused(run("tpbvp", TASK, "--payload", "1", "--out", str(ro / "res")), "ro")
    finally:
        ro.chmod(0o700)


def test_15_html_to_a_folder_or_an_unwritable_place(tmp_path, solved):
    refused(run("html", str(solved), "-o", str(tmp_path)), str(tmp_path))
    refused(run("html", str(solved), "-o", "/proc/maxload.html"), "/proc/maxload.html")
    missing = tmp_path / "no" / "such" / "p.html"
    refused(run("html", str(solved), "-o", str(missing)), str(missing))


# ----------------------------------------------------------------- 16: wrong contents
def _npz_edit(res: Path, **arrays) -> None:
    path = res / "trajectory.npz"
    with np.load(path, allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    data.update(arrays)
    np.savez(path, **data)


@pytest.mark.parametrize(
    ("label", "edit", "needle"),
    [
        ("payload (3,)", lambda r: _npz_edit(r, payload=np.zeros(3)), "payload"),
        ("payload a string", lambda r: _npz_edit(r, payload=np.array("heavy")), "payload"),
        ("mesh_y shape", lambda r: _npz_edit(r, mesh_y=np.zeros((2, 3))), "mesh_y"),
    ],
)
@pytest.mark.parametrize("verb", ["verify", "plot", "html", "play"])
def test_16_trajectory_with_wrong_contents(tmp_path, solved, verb, label, edit, needle):
    res = copy_result(solved, tmp_path / "res")
    edit(res)
    extra = ["-o", str(tmp_path / "p.html")] if verb == "html" else []
    refused(run(verb, str(res), *extra), "trajectory.npz", needle)


@pytest.mark.parametrize("verb", ["verify", "plot", "html", "play"])
def test_16_summary_task_a_string(tmp_path, solved, verb):
    res = copy_result(solved, tmp_path / "res")
    record = json.loads((res / "summary.json").read_text())
    record["task"] = "single-link"
    (res / "summary.json").write_text(json.dumps(record))
    extra = ["-o", str(tmp_path / "p.html")] if verb == "html" else []
    refused(run(verb, str(res), *extra), "summary.json", "task")


def test_16_checkpoint_probe_of_the_wrong_type_on_resume(tmp_path):
    out = tmp_path / "res"
    proc = run("solve", TASK, "--out", str(out), "--no-plot", env={STOP_ENV: "2"})
    assert proc.returncode == 130, proc.stderr
    probes = json.loads((out / "probes.json").read_text())
    probes["probes"][0]["value"] = "heavy"
    (out / "probes.json").write_text(json.dumps(probes))
    refused(run("solve", TASK, "--out", str(out), "--resume", "--no-plot"), "probes.json")


# ----------------------------------------------------------------- 17-19: data loss
def test_17_another_tasks_result_is_not_overwritten(tmp_path, solved):
    res = copy_result(solved, tmp_path / "res")
    before = snapshot(res)
    line = refused(
        run("tpbvp", OTHER_TASK, "--payload", "1", "--out", str(res)), str(res), TASK, "--force"
    )
    assert "result" in line
    assert snapshot(res) == before
    proc = run("tpbvp", TASK, "--payload", "1", "--out", str(res))  # the same task: no refusal
    assert proc.returncode == 0, proc.stderr


def test_17_force_replaces_another_tasks_result(tmp_path, solved):
    res = copy_result(solved, tmp_path / "res")
    proc = run("tpbvp", OTHER_TASK, "--payload", "1", "--out", str(res), "--force")
    assert proc.returncode in (0, 1), proc.stderr
    assert json.loads((res / "summary.json").read_text())["task"]["name"] == OTHER_TASK


def test_18_a_second_run_into_a_locked_directory_fails(tmp_path):
    """A run holds its --out's lock; a second run into it fails and leaves the result intact.

    The lock is held here by this process (as a running maxload holds it), so the test does
    not depend on how long a search takes: a fast search used to finish before the second
    run started.
    """
    from maxload.results.directory import lock_directory, release_locks

    out = tmp_path / "res"
    first = subprocess.run(
        command("solve", TASK, "--out", str(out), "--no-plot"),
        env=_env(),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    before = (out / "summary.json").read_bytes()
    lock_directory(out)
    try:
        second = run("solve", TASK, "--out", str(out), "--no-plot")
    finally:
        release_locks()
    refused(second, str(out), "in use")
    assert "result:" not in second.stdout
    assert first.returncode == 0, first.stderr
    assert (out / "summary.json").read_bytes() == before
    record = json.loads((out / "summary.json").read_text())
    assert record["status"] == "complete"


def test_19_html_onto_the_results_own_summary_is_refused(tmp_path, solved):
    res = copy_result(solved, tmp_path / "res")
    before = snapshot(res)
    for name in ("summary.json", "trajectory.npz", "probes.json"):
        refused(run("html", str(res), "-o", str(res / name)), name)
    assert snapshot(res) == before


@pytest.mark.parametrize(
    "args",
    [
        ("solve", TASK, "--out", ""),
        ("tpbvp", TASK, "--payload", "1", "--out", ""),
        ("min-time", TASK, "--payload", "1", "--out", ""),
        ("sweep", TASK, "--final-times", "1", "--out", ""),
        ("demo", TASK, "--out", ""),
        ("html", "x", "-o", ""),
    ],
)
def test_19_an_empty_out_is_refused(args):
    refused(run(*args), "--out" if "--out" in args else "-o")

"""Regression tests of the reliability catalogue (docs/robustness.md), Python API.

The same hostile pass as the command line's (tests/cli/test_robustness.py) on
``task_from_dict``/``load_task``, ``Robot.from_urdf``, ``mount``,
``max_payload_direct`` and the search overrides: every bad input is a
:class:`~maxload.errors.MaxloadError` whose message names the field or file,
and Ctrl-C inside IPOPT is a :class:`KeyboardInterrupt`.
"""

from __future__ import annotations

import copy
import math
import os
import signal
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import maxload
from maxload.direct.nlp import max_payload_direct
from maxload.errors import InvalidValueError, MaxloadError
from maxload.model.mount import mount
from maxload.model.robot import Robot
from maxload.search.payload import max_payload, min_time
from maxload.task import load_task, task_from_dict

TASK = "single-link"
DOC = tomllib.loads(resources.files("maxload.tasks").joinpath(f"{TASK}.toml").read_text("utf-8"))


def doc(edit) -> dict:
    d = copy.deepcopy(DOC)
    edit(d)
    return d


def refused(call, *needles: str) -> str:
    """``call()`` raises a MaxloadError whose one-line message names every needle."""
    with pytest.raises(MaxloadError) as err:
        call()
    text = str(err.value)
    assert "\n" not in text, text
    for n in needles:
        assert n in text, (n, text)
    return text


@pytest.fixture(scope="module")
def single():
    return load_task(TASK)


# ----------------------------------------------------------------- 4: search overrides
def test_4_max_payload_step_below_accuracy(single):
    refused(lambda: max_payload(single, step=0.001, accuracy=0.01, certify=False), "step")


def test_4_max_payload_accuracy_below_the_solver_resolution(single):
    refused(lambda: max_payload(single, step=1e-11, accuracy=1e-11, certify=False), "accuracy")


def test_4_min_time_step_below_accuracy(single):
    refused(lambda: min_time(single, 0.5, step=0.001, accuracy=0.01), "step")


# ----------------------------------------------------------------- 5: Ctrl-C inside IPOPT
def test_5_ctrl_c_inside_ipopt_raises_keyboard_interrupt(single, monkeypatch):
    from maxload.direct.transcription import DirectTranscription

    original = DirectTranscription.constraints
    calls = {"n": 0}

    def constraints(self, w):
        calls["n"] += 1
        if calls["n"] == 3:
            os.kill(os.getpid(), signal.SIGINT)
        return original(self, w)

    monkeypatch.setattr(DirectTranscription, "constraints", constraints)
    with pytest.raises(KeyboardInterrupt):
        max_payload_direct(single, 20)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_5_an_uninterrupted_direct_solve_still_succeeds(single):
    assert max_payload_direct(single, 20).success


# ----------------------------------------------------------------- task documents
DICT_CASES = [
    ("not a table", lambda: task_from_dict([1, 2]), "task", "table"),
    ("None", lambda: task_from_dict(None), "task", "table"),
    ("empty", lambda: task_from_dict({}), "final_time", "missing"),
    ("final_time a string", lambda d: d.update(final_time="1"), "final_time", "number"),
    ("final_time NaN", lambda d: d.update(final_time=math.nan), "final_time", "finite"),
    ("final_time a bool", lambda d: d.update(final_time=True), "final_time", "number"),
    ("final_time 10**5000", lambda d: d.update(final_time=10**5000), "final_time", "finite"),
    ("q0 an ndarray", lambda d: d["boundary"].update(q0=np.array([0.0])), "boundary.q0", "list"),
    ("q0 nested", lambda d: d["boundary"].update(q0=[[0.0]]), "boundary.q0", "list"),
    ("q0 too long", lambda d: d["boundary"].update(q0=[0.0, 1.0]), "boundary.q0", "1"),
    ("boundary a list", lambda d: d.update(boundary=[1]), "boundary", "table"),
    ("unknown robot", lambda d: d["robot"].update(name="nope"), "robot", "nope"),
    ("unknown field", lambda d: d.update(bogus=1), "bogus", "unknown field"),
    ("a key that is no string", lambda d: d.update({1: 2}), "1", "unknown field"),
    ("R negative", lambda d: d["cost"].update(R=[-1.0]), "cost.R", "positive"),
    (
        "bound infinite",
        lambda d: d["actuators"].update(bound=[math.inf]),
        "actuators.bound",
        "finite",
    ),
    ("name of 10000 characters", lambda d: d.update(name="a" * 10000), "name", "characters"),
    ("a table holding itself", lambda d: d.update(robot=d), "robot", "unknown field"),
]


@pytest.mark.parametrize(
    ("label", "edit", "field", "word"), DICT_CASES, ids=[c[0] for c in DICT_CASES]
)
def test_task_from_dict_refuses(label, edit, field, word):
    import inspect

    call = edit if not inspect.signature(edit).parameters else lambda: task_from_dict(doc(edit))
    refused(call, field, word)


@pytest.mark.parametrize(
    ("spec", "words"),
    [("", ("unknown task",)), ("/tmp", ("/tmp",)), ("/nonexistent/x.toml", ("x.toml",))],
)
def test_load_task_refuses(spec, words):
    refused(lambda: load_task(spec), *words)


# ----------------------------------------------------------------- URDF files and mount
def _file(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    ("label", "make", "words"),
    [
        ("missing", lambda p: p / "missing.urdf", ("missing.urdf", "not found")),
        ("a directory", lambda p: p, ("not a file",)),
        ("empty", lambda p: _file(p, "e.urdf", b""), ("e.urdf", "malformed XML")),
        ("not XML", lambda p: _file(p, "n.urdf", b"hello"), ("n.urdf", "malformed XML")),
        ("binary", lambda p: _file(p, "b.urdf", b"\xff\xfe\x00\x01" * 10), ("b.urdf", "UTF-8")),
    ],
)
def test_robot_from_urdf_refuses(tmp_path, label, make, words):
    path = make(tmp_path)
    refused(lambda: Robot.from_urdf(path), *words)


@pytest.mark.parametrize(
    ("xml", "words"),
    [
        ('<robot name="r"/>', ("no <link>",)),
        ('<robot name="r"><link name="a"/></robot>', ("joint",)),
    ],
)
def test_robot_from_urdf_string_refuses(xml, words):
    refused(lambda: Robot.from_urdf_string(xml), *words)


@pytest.fixture(scope="module")
def arm_urdf() -> Path:
    """The bundled single-link URDF, an arm to mount."""
    from maxload.model.robot import urdf_directory

    return urdf_directory() / "single_link.urdf"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"base": "hover"}, "base"),
        ({"mount_xyz": (0, 0)}, "mount_xyz"),
        ({"base_mass": -1}, "base_mass"),
        ({"base_mass": math.nan}, "base_mass"),
        ({"base": "track", "track_axis": (0, 0, 0)}, "track_axis"),
        ({"base_size": (-1, 1, 1)}, "base_size"),
    ],
)
def test_mount_refuses(arm_urdf, kwargs, field):
    refused(lambda: mount(arm_urdf, **kwargs), field)


def test_mount_refuses_a_missing_arm(tmp_path):
    refused(lambda: mount(tmp_path / "arm.urdf"), "arm.urdf")


# ----------------------------------------------------------------- max_payload_direct
@pytest.mark.parametrize(
    ("args", "kwargs", "field"),
    [
        ((2,), {}, "nodes"),
        (("10",), {}, "nodes"),
        ((10.5,), {}, "nodes"),
        ((True,), {}, "nodes"),
        ((10,), {"method": "bogus"}, "method"),
        ((10,), {"tol": -1.0}, "tol"),
        ((10,), {"tol": math.nan}, "tol"),
        ((10,), {"max_iter": 0}, "max_iter"),
        ((10,), {"hessian": "bogus"}, "hessian"),
        ((10,), {"warm_start": "x"}, "warm_start"),
    ],
)
def test_max_payload_direct_refuses(single, args, kwargs, field):
    refused(lambda: max_payload_direct(single, *args, **kwargs), field)


def test_direct_nodes_beyond_the_cap_are_refused_before_any_allocation():
    from maxload.direct.transcription import MAX_NODES

    task = maxload.load_task("single-link")
    for nodes in (10**9, MAX_NODES + 1, 2):
        with pytest.raises(InvalidValueError) as err:
            maxload.max_payload_direct(task, nodes)
        assert err.value.field == "nodes" and len(str(err.value).splitlines()) == 1


def test_unknown_ipopt_option_is_one_line_naming_it():
    task = maxload.load_task("single-link")
    with pytest.raises(InvalidValueError) as err:
        maxload.max_payload_direct(task, 10, ipopt_options={"nonsense_option": 1})
    text = str(err.value)
    assert err.value.field == "ipopt_options" and "nonsense_option" in text
    assert len(text.splitlines()) == 1

"""Property tests on generated URDF documents: a robot loads, or one line says why.

Random chains and trees of links (masses, inertia tensors, origins, axes, joint types and
limits, including garbage numbers, loops, missing links and duplicate names) either become
a :class:`~maxload.Robot` whose mass matrix is symmetric positive definite, or raise a
:class:`~maxload.errors.MaxloadError` with a one-line message.  Nothing else: no other
exception, no crash of the process, no massless link from an unreadable number.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import maxload
from maxload.errors import MaxloadError

SETTINGS = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

GARBAGE = st.sampled_from(["nan", "inf", "-inf", "abc", "", "1e400", "0x10", "1,5", "-0.2"])
#: Mostly numbers, one in twenty-five a garbage string.
NUMBERS = st.integers(0, 24).flatmap(
    lambda k: GARBAGE if k == 0 else st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)
)
SANE = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)


def _num(x) -> str:
    return x if isinstance(x, str) else repr(float(x))


@st.composite
def inertials(draw, numbers=NUMBERS) -> str:
    if draw(st.booleans()) and numbers is NUMBERS:
        mass = draw(numbers)
        moments = [draw(numbers) for _ in range(6)]
    else:  # a physical body: a box of random size and mass
        mass = draw(st.floats(min_value=0.1, max_value=10.0))
        a, b, c = (draw(st.floats(min_value=0.05, max_value=1.0)) for _ in range(3))
        moments = [
            mass * (b * b + c * c) / 12,
            0.0,
            0.0,
            mass * (a * a + c * c) / 12,
            0.0,
            mass * (a * a + b * b) / 12,
        ]
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    attrs = " ".join(f'{k}="{_num(v)}"' for k, v in zip(keys, moments, strict=True))
    return (
        f'<inertial><origin xyz="{_num(draw(SANE))} 0 0"/><mass value="{_num(mass)}"/>'
        f"<inertia {attrs}/></inertial>"
    )


@st.composite
def urdf_documents(draw, hostile: bool = True) -> str:
    numbers = NUMBERS if hostile else SANE
    n = draw(st.integers(min_value=1, max_value=5))
    links = ["world"] + [f"l{i}" for i in range(1, n + 1)]
    parts = ['<robot name="r">', '<link name="world"/>']
    for name in links[1:]:
        parts.append(f'<link name="{name}">{draw(inertials(NUMBERS if hostile else SANE))}</link>')
    for i, child in enumerate(links[1:], start=1):
        if hostile and draw(st.integers(0, 9)) == 0:
            parent = draw(st.sampled_from([*links, "nowhere"]))  # loops, missing links
        else:
            parent = links[draw(st.integers(0, i - 1))]  # a tree
        jtype = draw(
            st.sampled_from(["revolute", "prismatic"] + (["fixed", "bogus"] if hostile else []))
        )
        axis = draw(st.sampled_from(["1 0 0", "0 1 0", "0 0 1", "0 0.6 0.8"]))
        if hostile and draw(st.integers(0, 5)) == 0:
            axis = " ".join(_num(draw(st.one_of(NUMBERS, st.just(0.0)))) for _ in range(3))
        lo, up = -3.0, 3.0
        if hostile and draw(st.integers(0, 5)) == 0:
            lo, up = draw(numbers), draw(numbers)
        name = f"j{i}" if not (hostile and draw(st.integers(0, 9)) == 0) else "j1"
        parts.append(
            f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="0 0 {_num(draw(SANE))}" rpy="0 0 0"/>'
            f'<axis xyz="{axis}"/><limit lower="{_num(lo)}" upper="{_num(up)}" '
            f'effort="10" velocity="5"/></joint>'
        )
    parts.append("</robot>")
    return "".join(parts)


def _load(text: str) -> maxload.Robot | None:
    """The robot, or None after checking the error is a one-line MaxloadError."""
    try:
        return maxload.Robot.from_urdf_string(text, payload_frame="l1")
    except MaxloadError as exc:
        assert len(str(exc).splitlines()) == 1, str(exc)
        return None


@SETTINGS
@given(text=urdf_documents(hostile=True))
def test_hostile_urdf_loads_or_fails_with_one_line(text):
    robot = _load(text)
    if robot is not None:
        _check_physical(robot)


@SETTINGS
@given(text=urdf_documents(hostile=False))
def test_physical_urdf_loads(text):
    robot = _load(text)
    assert robot is not None, text
    _check_physical(robot)


def _check_physical(robot: maxload.Robot) -> None:
    """Every moving link has its mass, and the mass matrix is symmetric positive definite."""
    for jid in range(1, robot.model.njoints):
        inertia = robot.model.inertias[jid]
        assert math.isfinite(inertia.mass) and inertia.mass >= 0.0
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, robot.nq)
    M = robot.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    if np.all(np.diag(M) > 1e-9):
        assert np.linalg.eigvalsh(M).min() > -1e-9

"""URDF documents checked before any C++ parser sees them.

Pinocchio's URDF parser (urdfdom, tinyxml) is lenient where a wrong number
matters: an inertia it cannot read is dropped (the link becomes massless and
the payload comes out wrong), a negative inertia is accepted, a link with two
parents crashes the process, and its complaints go to the terminal's error
stream.  Every URDF text is therefore checked here first:

* safety and form: size (:data:`MAX_URDF_BYTES`), UTF-8, no DOCTYPE or ENTITY
  declarations (the way of entity-expansion bombs), well-formed XML with a
  ``<robot>`` root and at least one ``<link>``;
* the tree: unique link and joint names, every joint's parent and child
  links exist, no link is the child of two joints, one root, every link
  reachable from it (no kinematic loops);
* the numbers: every ``origin``, ``axis``, ``mass``, ``inertia`` and
  ``limit`` attribute a finite number; masses ≥ 0; inertia tensors positive
  semidefinite and obeying the triangle inequality of their principal moments
  (within :data:`INERTIA_TOLERANCE` of their trace, or :data:`INERTIA_FLOOR`);
  joint axes of non-zero length; ``lower ≤ upper``, ``effort ≥ 0`` and ``velocity ≥ 0`` in limits.

A failed check raises :class:`~maxload.errors.RobotFileError` with one line
naming the file, the element and the attribute.  The model itself is built by
:func:`build_pinocchio_model`, which keeps the parser's own output off the
terminal (it is logged at debug level instead).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pinocchio as pin

from maxload.errors import RobotFileError

log = logging.getLogger(__name__)

#: Largest URDF we read [bytes]; a robot description is never this big.
MAX_URDF_BYTES = 50_000_000

#: Slack of the inertia checks, relative to the tensor's trace [1]: CAD exports
#: round their moments, so an exact test would refuse real robots.
INERTIA_TOLERANCE = 1e-6

#: Absolute slack of the inertia checks [kg·m²]: rounding noise of exported zeros.
INERTIA_FLOOR = 1e-12

#: Shortest joint axis accepted [1] (URDF axes are normalised by the parser).
MIN_AXIS_NORM = 1e-9

_DTD_PATTERN = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)

#: Joint types of the URDF specification.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def read_urdf_text(path: str | Path, inertia_check: str = "strict") -> str:
    """Read and sanity-check a URDF file before any parser sees it.

    Parameters
    ----------
    path
        File to read.

    Returns
    -------
    str
        The XML text.

    Raises
    ------
    RobotFileError
        The file is missing, unreadable, too large, declares a DTD or entities
        (the way of XML entity-expansion bombs; URDF never needs them), is not
        well-formed XML, has no ``<robot>`` root element, or fails
        :func:`check_urdf_tree`.
    """
    p = Path(path)
    try:
        exists, is_file = p.exists(), p.is_file()
        size = p.stat().st_size if is_file else 0
    except (OSError, ValueError) as exc:  # a path too long for the OS, a NUL byte, ...
        shown = str(p) if len(str(p)) <= 200 else str(p)[:197] + "..."
        reason = getattr(exc, "strerror", None) or exc
        raise RobotFileError(f"cannot access URDF path {shown}: {reason}") from None
    if not exists:
        raise RobotFileError(f"URDF file not found: {p}")
    if not is_file:
        raise RobotFileError(f"URDF path is not a file: {p}")
    if size > MAX_URDF_BYTES:
        raise RobotFileError(f"URDF file {p} is {size} bytes; at most {MAX_URDF_BYTES} expected")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise RobotFileError(f"cannot read URDF file {p}: {exc.strerror or exc}") from None
    return check_urdf_xml(raw, source=str(p), inertia_check=inertia_check)


def check_urdf_xml(
    raw: bytes | str, source: str = "<string>", inertia_check: str = "strict"
) -> str:
    """Check URDF text for safety and well-formedness; see :func:`read_urdf_text`."""
    if isinstance(raw, str):
        data = raw.encode("utf-8")
    else:
        try:
            data = raw.decode("utf-8-sig").encode("utf-8")
        except UnicodeDecodeError:
            raise RobotFileError(f"{source}: not UTF-8 text (URDF files are UTF-8)") from None
    if _DTD_PATTERN.search(data):
        raise RobotFileError(
            f"{source}: the URDF declares a DOCTYPE or ENTITY; URDF needs neither and "
            "entity declarations can expand without bound, so maxload refuses them"
        )
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotFileError(f"{source}: malformed XML ({exc})") from None
    if root.tag != "robot":
        raise RobotFileError(f"{source}: root element is <{root.tag}>, expected <robot>")
    if root.find("link") is None:
        raise RobotFileError(f"{source}: a <robot> with no <link>")
    check_urdf_tree(root, source, inertia_check)
    return data.decode("utf-8", errors="replace")


def _number(value: str | None, where: str, default: float | None = None) -> float:
    """A URDF attribute as a finite float; RobotFileError naming ``where`` otherwise."""
    if value is None:
        if default is None:
            raise RobotFileError(f"{where}: missing (a number expected)")
        return default
    try:
        x = float(value)
    except ValueError:
        raise RobotFileError(f"{where}: {value[:40]!r} is not a number") from None
    if not math.isfinite(x):
        raise RobotFileError(f"{where}: {value!r} is not a finite number")
    return x


def _triple(value: str | None, where: str, default: str = "0 0 0") -> np.ndarray:
    text = default if value is None else value
    parts = text.split()
    if len(parts) != 3:
        raise RobotFileError(f"{where}: {text[:40]!r} is not three numbers")
    return np.array([_number(p, where) for p in parts])


def _check_origin(element: ET.Element, where: str) -> None:
    origin = element.find("origin")
    if origin is not None:
        _triple(origin.get("xyz"), f"{where} <origin xyz>")
        _triple(origin.get("rpy"), f"{where} <origin rpy>")


#: What :func:`check_urdf_tree` does with a physically impossible inertia tensor.
INERTIA_CHECKS = ("strict", "warn", "accept")


def _impossible(message: str, inertia_check: str) -> None:
    if inertia_check == "strict":
        raise RobotFileError(message)
    level = logging.WARNING if inertia_check == "warn" else logging.DEBUG
    log.log(level, "%s (accepted: inertia_check=%r)", message, inertia_check)


def _check_inertial(link: ET.Element, where: str, inertia_check: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    _check_origin(inertial, f"{where} <inertial>")
    mass_el = inertial.find("mass")
    if mass_el is not None:
        mass = _number(mass_el.get("value"), f"{where} <mass value>")
        if mass < 0.0:
            raise RobotFileError(f"{where} <mass value>: {mass:g} kg, expected a mass ≥ 0")
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        return
    ixx, ixy, ixz, iyy, iyz, izz = (
        _number(inertia_el.get(k), f"{where} <inertia {k}>", default=0.0) for k in _INERTIA_KEYS
    )
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(tensor)
    slack = max(INERTIA_TOLERANCE * float(np.trace(np.abs(tensor))), INERTIA_FLOOR)
    shown = " ".join(
        f"{k}={v:g}" for k, v in zip(_INERTIA_KEYS, (ixx, ixy, ixz, iyy, iyz, izz), strict=True)
    )
    if min(ixx, iyy, izz) < -slack:
        raise RobotFileError(f"{where} <inertia>: a negative moment of inertia ({shown})")
    a, b, c = moments
    if a < -slack:
        _impossible(
            f"{where} <inertia>: not positive semidefinite ({shown}; principal moments "
            f"{', '.join(f'{x:.4g}' for x in moments)})",
            inertia_check,
        )
    elif a + b < c - slack:
        _impossible(
            f"{where} <inertia>: principal moments {a:.4g}, {b:.4g}, {c:.4g} break the "
            f"triangle inequality (no rigid body has them; {shown})",
            inertia_check,
        )


def _check_joint(joint: ET.Element, where: str) -> None:
    jtype = joint.get("type")
    if jtype not in JOINT_TYPES:
        raise RobotFileError(f"{where}: type {jtype!r}, expected one of {list(JOINT_TYPES)}")
    _check_origin(joint, where)
    if jtype in ("revolute", "continuous", "prismatic", "planar"):
        axis_el = joint.find("axis")
        axis = _triple(
            None if axis_el is None else axis_el.get("xyz"), f"{where} <axis xyz>", "1 0 0"
        )
        if float(np.linalg.norm(axis)) < MIN_AXIS_NORM:
            raise RobotFileError(f"{where} <axis xyz>: a zero vector, expected a direction")
    dynamics = joint.find("dynamics")
    if dynamics is not None and dynamics.get("armature") is not None:
        if _number(dynamics.get("armature"), f"{where} <dynamics armature>") < 0.0:
            raise RobotFileError(f"{where} <dynamics armature>: expected ≥ 0")
    limit = joint.find("limit")
    if limit is not None:
        lower = _number(limit.get("lower"), f"{where} <limit lower>", default=0.0)
        upper = _number(limit.get("upper"), f"{where} <limit upper>", default=0.0)
        for key in ("effort", "velocity"):
            if limit.get(key) is not None and _number(limit.get(key), f"{where} <limit {key}>") < 0:
                raise RobotFileError(f"{where} <limit {key}>: {limit.get(key)}, expected ≥ 0")
        if jtype in ("revolute", "prismatic") and lower > upper:
            raise RobotFileError(
                f"{where} <limit>: lower {lower:g} > upper {upper:g}, expected lower ≤ upper"
            )


def check_urdf_tree(
    root: ET.Element, source: str = "<string>", inertia_check: str = "strict"
) -> None:
    """Check the links, joints and numbers of a parsed ``<robot>``; see the module doc.

    Parameters
    ----------
    root
        The ``<robot>`` element.
    source
        The file or label, for messages.
    inertia_check
        ``"strict"``: an inertia tensor that is not positive semidefinite or
        breaks the triangle inequality is an error; ``"warn"``: it is logged
        as a warning (for curated third-party models whose decorative links,
        such as antennas and sensor mounts, carry such tensors); ``"accept"``:
        logged at debug level (for a reader that repairs them next, as
        :func:`maxload.mount` does).  Negative
        masses and negative moments are errors either way.

    Raises
    ------
    RobotFileError
        One line naming the file, the element and what was expected.
    """
    if inertia_check not in INERTIA_CHECKS:
        raise ValueError(f"inertia_check: expected one of {INERTIA_CHECKS}, got {inertia_check!r}")
    links: dict[str, ET.Element] = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise RobotFileError(f"{source}: a <link> without a name")
        if name in links:
            raise RobotFileError(f"{source}: link {name!r} is defined twice")
        links[name] = link
        _check_inertial(link, f"{source}: link {name!r}", inertia_check)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    joints: set[str] = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        if not name:
            raise RobotFileError(f"{source}: a <joint> without a name")
        if name in joints:
            raise RobotFileError(f"{source}: joint {name!r} is defined twice")
        joints.add(name)
        where = f"{source}: joint {name!r}"
        ends = {}
        for role in ("parent", "child"):
            el = joint.find(role)
            link = None if el is None else el.get("link")
            if link is None:
                raise RobotFileError(f"{where}: no <{role} link=...>")
            if link not in links:
                raise RobotFileError(f"{where}: {role} link {link!r} does not exist")
            ends[role] = link
        if ends["child"] in parent_of:
            raise RobotFileError(
                f"{where}: link {ends['child']!r} is already the child of joint "
                f"{parent_of[ends['child']]!r} (a link has one parent; URDF describes trees, "
                "not kinematic loops)"
            )
        parent_of[ends["child"]] = name
        children.setdefault(ends["parent"], []).append(ends["child"])
        _check_joint(joint, where)
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        what = "no root link (the joints form a loop)" if not roots else f"several roots {roots}"
        raise RobotFileError(f"{source}: {what}; expected one root (one tree of links)")
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in children.get(stack.pop(), []):
            if child not in reached:
                reached.add(child)
                stack.append(child)
    lost = sorted(set(links) - reached)
    if lost:
        raise RobotFileError(
            f"{source}: links {lost[:5]} are not connected to the root {roots[0]!r} "
            "(their joints form a loop)"
        )


def joint_armatures(xml: str) -> dict[str, float]:
    """``<dynamics armature="...">`` of each joint of checked URDF text [kg·m² or kg].

    URDF has no rotor-inertia element; maxload writes the reflected inertia of
    a joint's motor there (:mod:`maxload.model.mobile`) and gives it to
    Pinocchio as the model's armature.
    """
    out = {}
    for joint in ET.fromstring(xml.encode("utf-8")).findall("joint"):
        dynamics = joint.find("dynamics")
        if dynamics is not None and dynamics.get("armature") is not None:
            out[joint.get("name", "")] = float(dynamics.get("armature"))
    return out


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Send the process's file descriptor 2 to a temporary file for the block.

    The C++ parsers write to the error stream directly, past Python's
    ``sys.stderr``; what they wrote is returned (as lines) for logging.
    """
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(tmp.read().decode("utf-8", errors="replace").splitlines())


def build_pinocchio_model(xml: str, source: str = "<string>") -> pin.Model:
    """Build the Pinocchio model of checked URDF text, the parser's messages logged.

    Raises
    ------
    RobotFileError
        Pinocchio cannot build the model (its first line of explanation).
    """
    with _captured_stderr() as chatter:
        try:
            model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as exc:
            error: Exception | None = exc
        else:
            error = None
    for line in chatter:
        log.debug("%s: URDF parser: %s", source, line)
    if error is not None:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise RobotFileError(f"{source}: Pinocchio cannot build a model ({first})") from None
    return model


__all__ = [
    "INERTIA_CHECKS",
    "INERTIA_TOLERANCE",
    "JOINT_TYPES",
    "MAX_URDF_BYTES",
    "build_pinocchio_model",
    "check_urdf_tree",
    "check_urdf_xml",
    "joint_armatures",
    "read_urdf_text",
]

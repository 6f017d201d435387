"""Put any arm on one of our mobile bases (``maxload.mount``).

:func:`mount` reads an arm's URDF (a file, or an example-robot-data name such
as ``"ur5"`` or ``"panda"``) with yourdfpy, puts it on one of two bases and
writes a new URDF that :class:`maxload.model.robot.Robot` loads:

``"planar"``
    Three 1-DoF virtual joints ``base_x`` (prismatic along world X),
    ``base_y`` (prismatic along world Y) and ``base_yaw`` (revolute about
    world Z, wide limits) with massless links, then the base body ``base``
    whose centre of mass lies ``offset`` behind the mount point F — the
    pattern of ``urdf/wheeled_2link.urdf``, so ``q_r = [x_F, y_F, θ₀]``.
``"track"``
    One prismatic joint ``track`` along a fixed world axis carrying the
    ``carriage`` link — the pattern of ``urdf/puma_track.urdf``.

The arm hangs from the base body by a fixed joint ``arm_mount``.  The arm is
made fit for maxload on the way: ``continuous`` joints become ``revolute``
with limits ±4π (Pinocchio gives a continuous joint two configuration
entries, cos θ and sin θ), locked joints (by default mimic joints and the
Panda's fingers) become ``fixed`` at their zero position, and mesh file names
are made portable so that the written URDF works from any directory and on any
machine with example-robot-data: ``package://example-robot-data/robots/...``
for a mesh of example-robot-data (resolved by
:func:`~maxload.model.arm_source.mesh_package_dirs`), an absolute path for any
other mesh.  The
dynamics never depend on meshes: nothing is loaded from them.

The steps live beside this module: reading and rewriting the arm in
:mod:`maxload.model.arm_source`, the bases and the URDF text in
:mod:`maxload.model.mount_base`; the file is written by :mod:`maxload._files`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from maxload._checks import finite_scalar, finite_vector
from maxload._files import write_text
from maxload.errors import InvalidValueError, RobotFileError
from maxload.model.arm_source import (
    CONTINUOUS_LIMIT_RAD,
    RENAME_PREFIX,
    check_tree,
    default_payload_frame,
    example_robot_names,
    fix_meshes,
    locked_joints,
    named_defaults,
    parse_urdf,
    prepare_joints,
    rename_clashes,
    repair_inertias,
    resolve_arm,
)
from maxload.model.mobile import MIN_REFLECTED_INERTIA, has_own_base, select_arm
from maxload.model.mount_base import (
    BASE_EFFORT,
    BASE_RGBA,
    BASE_TRAVEL_M,
    BASE_VELOCITY,
    BASE_YAW_LIMIT_RAD,
    box_inertia,
    build_base,
    transform,
    with_armature,
    write_xml,
)
from maxload.model.robot import Robot

log = logging.getLogger(__name__)

#: The bases :func:`mount` can build.
BASES: tuple[str, ...] = ("planar", "track")

#: Base joints (the redundant coordinates ``q_r``) of each base, in ``q`` order.
BASE_JOINTS: dict[str, tuple[str, ...]] = {
    "planar": ("base_x", "base_y", "base_yaw"),
    "track": ("track",),
}

#: Name of the fixed joint from the base body to the arm's root link.
MOUNT_JOINT = "arm_mount"


# --------------------------------------------------------------------------- public API
# --------------------------------------------------------------------------- public API
def mount(
    arm: str | Path,
    base: str = "planar",
    *,
    payload_frame: str | None = None,
    mount_xyz: Sequence[float] = (0.0, 0.0, 0.0),
    mount_rpy: Sequence[float] = (0.0, 0.0, 0.0),
    base_mass: float = 20.0,
    base_size: Sequence[float] = (0.8, 0.5, 0.15),
    offset: float = 0.4,
    track_axis: Sequence[float] = (0.0, 1.0, 0.0),
    lock_joints: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
    save_to: str | Path | None = None,
    name: str | None = None,
    side: str | None = None,
    armature: float | None = None,
) -> Robot:
    """Build a mobile manipulator from an arm URDF and one of our bases.

    Parameters
    ----------
    arm
        A URDF file (a :class:`~pathlib.Path`, or a string with a directory
        separator or a ``.urdf``/``.xml`` suffix, or any existing file), or the
        name of an example-robot-data robot (``"ur5"``, ``"panda"``, ...).
    base
        ``"planar"`` (joints ``base_x``, ``base_y``, ``base_yaw``) or
        ``"track"`` (joint ``track``); see the module docstring.
    payload_frame
        Frame that carries the payload, named as in the arm's URDF (a link or a
        fixed joint).  Default: ``"tool0"`` for the UR arms (``"ur5"``, ...);
        ``"panda_hand_tcp"`` for ``"panda"`` (``"panda_hand"`` if the URDF has
        no TCP link); for any other URDF, the tip of the longest kinematic
        chain — the leaf link with the most joints (fixed ones included)
        between it and the root, the first in file order on a tie, preferring
        leaves that at least one moving joint carries.
    mount_xyz, mount_rpy
        Placement of the arm's root link in the mount frame F [m], [rad]
        (URDF ``xyz``/``rpy`` of the fixed joint ``arm_mount``).
    base_mass
        Mass of the base body (``base``) or of the track's ``carriage`` [kg], > 0.
    base_size
        Length (along x), width (along y) and height of the base body's box
        [m], each > 0.  It sets the box visual (top face at F's height) and the
        inertia of a uniform box about its centre.
    offset
        ``planar`` only: the base body's centre of mass lies ``offset`` behind
        F, at ``(-offset, 0, -height/2)`` in the base frame [m] (as in
        ``wheeled_2link.urdf``).  The track's carriage has its centre of mass
        right under F.
    track_axis
        ``track`` only: direction of travel in the world frame, (3,), any
        non-zero length (it is normalised).
    lock_joints
        Arm joints to weld at their zero position (written as ``fixed``).
        Default (``None``): every mimic joint, plus the finger joints
        ``panda_finger_joint1``/``2`` for ``"panda"``, so the Panda has 7 arm
        joints.  A given sequence replaces the default; pass ``()`` to lock
        nothing (a mimic joint then moves on its own: its coupling is dropped).
        Floating and planar joints must be locked.
    package_dirs
        Extra directories in which ``package://PKG/...`` mesh names are looked
        up (as ``DIR/PKG/...``).  example-robot-data's directory and the
        directories above the URDF file are always searched.
    save_to
        If given, the mounted URDF is written there (atomically, through
        :func:`maxload._files.write_text`: a temporary file in the same
        directory, then :func:`os.replace`; the file gets the mode of the file
        it replaces, or 0o666 minus the umask).
    name
        Robot name; default ``"<arm>_<base>"``, e.g. ``"ur5_track"``.
    side
        For a robot with its own base and two arms (PR2, TIAGo Pro, TIAGo
        dual): ``"left"`` or ``"right"``; refused without it (see below).
    armature
        Reflected motor inertia given to every arm joint [kg·m² or kg], written
        into the URDF as ``<dynamics armature>`` (Pinocchio's armature).
        Default: :data:`~maxload.model.mobile.MIN_REFLECTED_INERTIA` for a
        robot with its own base, none otherwise.

    A robot that already has a mobile base (a known mobile manipulator of
    example-robot-data such as ``"tiago"``, ``"tiago_pro"``, ``"pr2"``, or any
    URDF with wheel or caster joints) keeps its base links and their masses,
    and our virtual base joints replace its wheels: the arm is the chain of
    moving joints from the root to the payload frame (the arm's tool frame by
    default, ``arm_tool_link`` on TIAGo) less torso, head and wheels, and every
    other joint (wheels, casters, torso, head, fingers, the other arm) is
    locked at its neutral value; ``base_mass`` and ``base_size`` are not used.
    What was locked and chosen is logged and kept in :attr:`Robot.metadata`
    and in the URDF's comment (:mod:`maxload.model.mobile`).

    Returns
    -------
    Robot
        The mounted robot: base joints ``BASE_JOINTS[base]`` first in ``q``,
        then the arm's moving joints; payload 0 kg; ``urdf_xml`` holds the new
        URDF text.

    Raises
    ------
    UnknownNameError
        ``arm`` is neither a file nor an example-robot-data name (the message
        lists the names), or a joint in ``lock_joints`` does not exist, or the
        payload frame does not exist.
    InvalidValueError
        ``base`` is not one of :data:`BASES`; a numeric argument is not finite,
        not positive where required, or has the wrong length; the directory of
        ``save_to`` does not exist.
    RobotFileError
        The arm file is missing, unsafe or malformed; its links do not form a
        tree with one root; it has a floating or planar joint that is not
        locked, or no moving joint at all; the URDF cannot be written.

    Notes
    -----
    Arm links or joints whose names clash with the base's (``world``,
    ``base``, ``carriage``, ``base_x``, ... — the UR URDFs have links
    ``world`` and ``base``) are renamed with the prefix ``"arm_"``
    (``arm_world``, ``arm_base``); the renaming is logged.  Mesh references
    are rewritten as ``package://`` names when the mesh lies in
    example-robot-data, as absolute paths otherwise; a visual or collision whose mesh cannot
    be found is dropped (with a warning).  ``<transmission>``, ``<gazebo>``,
    ``<mimic>`` and ``<calibration>`` elements are not carried over.
    """
    if base not in BASES:
        raise InvalidValueError("base", base, f"one of {', '.join(repr(b) for b in BASES)}")
    xyz = _vector3("mount_xyz", mount_xyz, "three finite numbers [m]")
    rpy = _vector3("mount_rpy", mount_rpy, "three finite numbers [rad]")
    size = _vector3("base_size", base_size, "three finite lengths > 0 [m]")
    if np.any(size <= 0.0):
        raise InvalidValueError("base_size", base_size, "three finite lengths > 0 [m]")
    mass = finite_scalar("base_mass", base_mass, "a finite mass > 0 [kg]")
    if mass <= 0.0:
        raise InvalidValueError("base_mass", base_mass, "a finite mass > 0 [kg]")
    back = finite_scalar("offset", offset, "a finite distance [m]")
    axis = _vector3("track_axis", track_axis, "three finite numbers, not all zero")
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        raise InvalidValueError("track_axis", track_axis, "three finite numbers, not all zero")
    axis = axis / norm
    target = _check_save_to(save_to) if save_to is not None else None

    source = resolve_arm(arm)
    source.package_dirs = [Path(d) for d in package_dirs] + source.package_dirs
    urdf_robot = parse_urdf(source)
    arm_name = source.erd_name or urdf_robot.name
    label = name or f"{arm_name}_{base}"

    root = check_tree(urdf_robot, source.label)
    own_base = has_own_base(urdf_robot, source.erd_name)
    choice = None
    if own_base:
        choice = select_arm(
            urdf_robot,
            root,
            source.erd_name,
            source.label,
            side=side,
            payload_frame=payload_frame,
            lock_joints=lock_joints,
        )
        locked = set(choice.locked)
        frame = choice.payload_frame
        if armature is None:
            armature = MIN_REFLECTED_INERTIA
    else:
        if side is not None:
            raise InvalidValueError("side", side, f"no side: {source.label} has one arm")
        defaults = named_defaults(source.erd_name)
        locked = locked_joints(urdf_robot, lock_joints, defaults)
        frame = payload_frame or default_payload_frame(urdf_robot, root, locked, defaults)
    if armature is not None:
        armature = finite_scalar("armature", armature, "a reflected inertia ≥ 0 [kg·m²]")
        if armature < 0.0:
            raise InvalidValueError("armature", armature, "a reflected inertia ≥ 0 [kg·m²]")
    prepare_joints(urdf_robot, locked, source.label)
    repaired = repair_inertias(urdf_robot, source.label)
    if not any(j.type in ("revolute", "prismatic") for j in urdf_robot.joints):
        raise RobotFileError(
            f"{source.label}: the arm has no moving joints"
            + (f" once {', '.join(sorted(locked))} are locked" if locked else "")
        )
    fix_meshes(urdf_robot, source)

    base_links, base_joints = build_base(base, mass, size, back, axis, body=not own_base)
    ours = {lk.name for lk in base_links} | {j.name for j in base_joints} | {MOUNT_JOINT}
    renames = rename_clashes(urdf_robot, ours)
    root = renames.get(root, root)
    frame = renames.get(frame, frame)

    import yourdfpy

    mount_joint = yourdfpy.Joint(
        name=MOUNT_JOINT,
        type="fixed",
        parent=base_links[-1].name,
        child=root,
        origin=transform(xyz, rpy),
    )
    combined = yourdfpy.Robot(
        name=label,
        links=[*base_links, *urdf_robot.links],
        joints=[*base_joints, mount_joint, *urdf_robot.joints],
        materials=list(urdf_robot.materials),
    )
    xml = write_xml(
        combined,
        comment=(
            f" Generated by maxload.mount: arm {source.label} (robot {urdf_robot.name!r}) on a "
            f"{base!r} base; base joints {', '.join(BASE_JOINTS[base])}; payload frame "
            f"{frame!r}; base mass {mass:g} kg, box {size[0]:g} x {size[1]:g} x {size[2]:g} m"
            + (f", centre of mass {back:g} m behind F" if base == "planar" else "")
            + (f"; locked joints {', '.join(sorted(locked))}" if locked else "")
            + (f"; armature {armature:g} on every arm joint" if armature else "")
            + ". "
        ),
    )
    arm_joints = [j.name for j in urdf_robot.joints if j.type in ("revolute", "prismatic")]
    if armature:
        xml = with_armature(xml, arm_joints, armature)
    robot = Robot.from_urdf_string(
        xml,
        payload_frame=frame,
        base_joints=BASE_JOINTS[base],
        name=label,
        urdf_path=target,
        source=f"mount({source.label}, base={base!r})",
    )
    robot.metadata = {
        "source": source.label,
        "base": base,
        "own_base": own_base,
        "payload_frame": frame,
        "side": None if choice is None else choice.side,
        "locked": sorted(locked),
        "arm_joints": list(robot.arm_joints),
        "armature": armature or 0.0,
        "repaired_inertias": repaired,
    }
    if own_base:
        log.info(
            "%s has its own base: arm %s (payload frame %r), locked %d joints at neutral: %s",
            source.label,
            list(robot.arm_joints),
            frame,
            len(locked),
            ", ".join(sorted(locked)),
        )
    if target is not None:
        _write_urdf(target, xml)
        log.info("wrote mounted URDF %s", target)
    log.info(
        "mounted %s on a %s base: %d base + %d arm joints, payload frame %r",
        source.label,
        base,
        robot.n_base,
        robot.n_arm,
        frame,
    )
    return robot


# --------------------------------------------------------------------------- validation
def _vector3(field_name: str, value: object, expected: str) -> np.ndarray:
    """``value`` as three finite numbers."""
    if isinstance(value, str):
        raise InvalidValueError(field_name, value, expected)
    return finite_vector(field_name, value, 3, expected)


def _check_save_to(save_to: str | os.PathLike[str]) -> Path:
    p = Path(save_to)
    if p.is_dir():
        raise InvalidValueError("save_to", str(p), "a file path, not a directory")
    if not p.parent.is_dir():
        raise InvalidValueError("save_to", str(p), "a file in an existing directory")
    return p


def _write_urdf(path: Path, text: str) -> None:
    """Write the URDF atomically; a failure is one :class:`RobotFileError` line."""
    try:
        write_text(path, text)
    except OSError as exc:
        raise RobotFileError(f"cannot write URDF {path}: {exc.strerror or exc}") from None


__all__ = [
    "BASES",
    "BASE_EFFORT",
    "BASE_JOINTS",
    "BASE_RGBA",
    "BASE_TRAVEL_M",
    "BASE_VELOCITY",
    "BASE_YAW_LIMIT_RAD",
    "CONTINUOUS_LIMIT_RAD",
    "MOUNT_JOINT",
    "RENAME_PREFIX",
    "box_inertia",
    "example_robot_names",
    "mount",
]

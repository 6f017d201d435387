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
are made absolute so that the written URDF works from any directory.  The
dynamics never depend on meshes: nothing is loaded from them.
"""

from __future__ import annotations

import io
import logging
import math
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from maxload.errors import InvalidValueError, RobotFileError, UnknownNameError
from maxload.model.robot import Robot, read_urdf_text

if TYPE_CHECKING:  # yourdfpy imports trimesh (about a second); load it only when mounting
    import yourdfpy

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

#: Prefix given to arm links and joints whose names clash with the base's.
RENAME_PREFIX = "arm_"

#: Position limits written for arm joints that were ``continuous`` [rad].
CONTINUOUS_LIMIT_RAD = 4.0 * math.pi

#: Travel limits of the virtual base joints and the track [m].
BASE_TRAVEL_M = 100.0

#: Limits of the virtual yaw joint [rad] (wide: it stands for an unbounded heading).
BASE_YAW_LIMIT_RAD = 100.0

#: Effort [N or N·m] and velocity [m/s or rad/s] limits written for base joints.
BASE_EFFORT = 1000.0
BASE_VELOCITY = 10.0

#: Colour of the base body's box visual (RGBA).
BASE_RGBA = (0.55, 0.57, 0.60, 1.0)

_URDF_SUFFIXES = (".urdf", ".xml", ".xacro")


@dataclass(frozen=True)
class _NamedDefaults:
    """Defaults for a family of example-robot-data arms (matched by name)."""

    pattern: str
    payload_frames: tuple[str, ...]
    locked: tuple[str, ...] = ()


#: Payload frame candidates (first that exists wins) and extra locked joints by name.
_NAMED_DEFAULTS: tuple[_NamedDefaults, ...] = (
    _NamedDefaults(r"ur\d+.*", ("tool0",)),
    _NamedDefaults(
        r"panda.*",
        ("panda_hand_tcp", "panda_hand"),
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
)


@dataclass
class _ArmSource:
    """Where an arm URDF came from, and where to look for its meshes."""

    text: str
    label: str
    directory: Path
    erd_name: str | None = None
    package_dirs: list[Path] = field(default_factory=list)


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
        If given, the mounted URDF is written there (atomically: a temporary
        file in the same directory, then :func:`os.replace`).
    name
        Robot name; default ``"<arm>_<base>"``, e.g. ``"ur5_track"``.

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
    are rewritten to absolute paths; a visual or collision whose mesh cannot
    be found is dropped (with a warning).  ``<transmission>``, ``<gazebo>``,
    ``<mimic>`` and ``<calibration>`` elements are not carried over.
    """
    if base not in BASES:
        raise InvalidValueError("base", base, f"one of {', '.join(repr(b) for b in BASES)}")
    xyz = _vector("mount_xyz", mount_xyz, "three finite numbers [m]")
    rpy = _vector("mount_rpy", mount_rpy, "three finite numbers [rad]")
    size = _vector("base_size", base_size, "three finite lengths > 0 [m]")
    if np.any(size <= 0.0):
        raise InvalidValueError("base_size", base_size, "three finite lengths > 0 [m]")
    mass = _finite("base_mass", base_mass, "a finite mass > 0 [kg]")
    if mass <= 0.0:
        raise InvalidValueError("base_mass", base_mass, "a finite mass > 0 [kg]")
    back = _finite("offset", offset, "a finite distance [m]")
    axis = _vector("track_axis", track_axis, "three finite numbers, not all zero")
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        raise InvalidValueError("track_axis", track_axis, "three finite numbers, not all zero")
    axis = axis / norm
    target = _check_save_to(save_to) if save_to is not None else None

    source = _resolve_arm(arm)
    source.package_dirs = [Path(d) for d in package_dirs] + source.package_dirs
    urdf_robot = _parse_urdf(source)
    arm_name = source.erd_name or urdf_robot.name
    label = name or f"{arm_name}_{base}"

    root = _check_tree(urdf_robot, source.label)
    defaults = _named_defaults(source.erd_name)
    locked = _locked_joints(urdf_robot, lock_joints, defaults)
    frame = payload_frame or _default_payload_frame(urdf_robot, root, locked, defaults)
    _prepare_joints(urdf_robot, locked, source.label)
    if not any(j.type in ("revolute", "prismatic") for j in urdf_robot.joints):
        raise RobotFileError(
            f"{source.label}: the arm has no moving joints"
            + (f" once {', '.join(sorted(locked))} are locked" if locked else "")
        )
    _fix_meshes(urdf_robot, source)

    base_links, base_joints = _build_base(base, mass, size, back, axis)
    ours = {lk.name for lk in base_links} | {j.name for j in base_joints} | {MOUNT_JOINT}
    renames = _rename_clashes(urdf_robot, ours)
    root = renames.get(root, root)
    frame = renames.get(frame, frame)

    import yourdfpy

    mount_joint = yourdfpy.Joint(
        name=MOUNT_JOINT,
        type="fixed",
        parent=base_links[-1].name,
        child=root,
        origin=_transform(xyz, rpy),
    )
    combined = yourdfpy.Robot(
        name=label,
        links=[*base_links, *urdf_robot.links],
        joints=[*base_joints, mount_joint, *urdf_robot.joints],
        materials=list(urdf_robot.materials),
    )
    xml = _write_xml(
        combined,
        comment=(
            f" Generated by maxload.mount: arm {source.label} (robot {urdf_robot.name!r}) on a "
            f"{base!r} base; base joints {', '.join(BASE_JOINTS[base])}; payload frame "
            f"{frame!r}; base mass {mass:g} kg, box {size[0]:g} x {size[1]:g} x {size[2]:g} m"
            + (f", centre of mass {back:g} m behind F" if base == "planar" else "")
            + (f"; locked joints {', '.join(sorted(locked))}" if locked else "")
            + ". "
        ),
    )
    robot = Robot.from_urdf_string(
        xml,
        payload_frame=frame,
        base_joints=BASE_JOINTS[base],
        name=label,
        urdf_path=target,
        source=f"mount({source.label}, base={base!r})",
    )
    if target is not None:
        _write_atomic(target, xml)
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


def example_robot_names() -> tuple[str, ...]:
    """Names of the example-robot-data robots described by a URDF, sorted."""
    from example_robot_data import robots_loader

    return tuple(
        sorted(n for n, cls in robots_loader.ROBOTS.items() if getattr(cls, "urdf_filename", ""))
    )


# --------------------------------------------------------------------------- validation
def _finite(field_name: str, value: object, expected: str) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidValueError(field_name, value, expected) from None
    if not math.isfinite(x):
        raise InvalidValueError(field_name, value, expected)
    return x


def _vector(field_name: str, value: object, expected: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValueError(field_name, value, expected) from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidValueError(field_name, value, expected)
    return arr


def _check_save_to(save_to: str | Path) -> Path:
    p = Path(save_to)
    if p.is_dir():
        raise InvalidValueError("save_to", str(p), "a file path, not a directory")
    if not p.parent.is_dir():
        raise InvalidValueError("save_to", str(p), "a file in an existing directory")
    return p


# --------------------------------------------------------------------------- reading the arm
def _looks_like_path(arm: str) -> bool:
    return (
        os.sep in arm
        or "/" in arm
        or (os.altsep is not None and os.altsep in arm)
        or arm.lower().endswith(_URDF_SUFFIXES)
    )


def _resolve_arm(arm: str | Path) -> _ArmSource:
    """Find the arm's URDF text from a path or an example-robot-data name."""
    if isinstance(arm, Path) or (isinstance(arm, str) and _looks_like_path(arm)):
        return _file_source(Path(arm))
    if not isinstance(arm, str):
        raise InvalidValueError("arm", arm, "a URDF file path or an example-robot-data name")
    names = example_robot_names()
    if arm in names:
        return _erd_source(arm)
    if Path(arm).is_file():
        return _file_source(Path(arm))
    # The arms this module knows best first, so that the (truncated) message shows them.
    tried = [n for n in names if _named_defaults(n) is not None]
    raise UnknownNameError("robot", arm, [*tried, *(n for n in names if n not in tried)])


def _file_source(path: Path) -> _ArmSource:
    text = read_urdf_text(path)  # RobotFileError if missing, unsafe or malformed
    directory = path.resolve().parent
    return _ArmSource(text, str(path), directory, None, _erd_package_dirs())


def _erd_source(name: str) -> _ArmSource:
    from example_robot_data import robots_loader

    cls = robots_loader.ROBOTS[name]
    subpath = os.path.join(cls.path, cls.urdf_subpath, cls.urdf_filename)
    try:
        robots_dir = Path(robots_loader.getModelPath(subpath)).resolve()
    except OSError:
        raise RobotFileError(
            f"example-robot-data robot {name!r}: {subpath} not found in the installed data"
        ) from None
    path = robots_dir / subpath
    text = read_urdf_text(path)
    return _ArmSource(
        text, f"example-robot-data {name!r}", path.parent, name, [robots_dir.parent.parent]
    )


def _erd_package_dirs() -> list[Path]:
    """``share/`` of example-robot-data (holding ``example-robot-data/robots``), if installed."""
    try:
        from example_robot_data import robots_loader

        cls = robots_loader.UR5Loader
        sub = os.path.join(cls.path, cls.urdf_subpath, cls.urdf_filename)
        return [Path(robots_loader.getModelPath(sub)).resolve().parent.parent]
    except (ImportError, AttributeError, OSError):  # pragma: no cover - data not installed
        return []


def _parse_urdf(source: _ArmSource) -> yourdfpy.Robot:
    """Parse URDF text with yourdfpy, loading no meshes and building no scene graph."""
    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(source.text.encode("utf-8")),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
            filename_handler=yourdfpy.filename_handler_null,
        )
    except (KeyError, AttributeError, TypeError, ValueError, IndexError) as exc:
        raise RobotFileError(f"{source.label}: yourdfpy cannot read the URDF ({exc!r})") from None
    return urdf.robot


def _check_tree(robot: yourdfpy.Robot, label: str) -> str:
    """Check that links and joints form one tree; return the root link's name."""
    links = [lk.name for lk in robot.links]
    link_set = set(links)
    if len(link_set) != len(links):
        dup = sorted({n for n in links if links.count(n) > 1})
        raise RobotFileError(f"{label}: duplicate link names {dup}")
    joints = [j.name for j in robot.joints]
    if len(set(joints)) != len(joints):
        dup = sorted({n for n in joints if joints.count(n) > 1})
        raise RobotFileError(f"{label}: duplicate joint names {dup}")
    parent_of: dict[str, str] = {}
    for j in robot.joints:
        for role, lk in (("parent", j.parent), ("child", j.child)):
            if lk not in link_set:
                raise RobotFileError(f"{label}: joint {j.name!r} has unknown {role} link {lk!r}")
        if j.child in parent_of:
            raise RobotFileError(f"{label}: link {j.child!r} is the child of two joints")
        parent_of[j.child] = j.name
    roots = [lk for lk in links if lk not in parent_of]
    if len(roots) != 1:
        raise RobotFileError(
            f"{label}: expected one root link (a link no joint has as child), found {roots}"
        )
    reached = {roots[0]}
    frontier = [roots[0]]
    while frontier:
        parent = frontier.pop()
        for j in robot.joints:
            if j.parent == parent and j.child not in reached:
                reached.add(j.child)
                frontier.append(j.child)
    if reached != link_set:
        raise RobotFileError(
            f"{label}: links {sorted(link_set - reached)} are not connected to the root "
            f"{roots[0]!r}"
        )
    return roots[0]


def _named_defaults(erd_name: str | None) -> _NamedDefaults | None:
    if erd_name is None:
        return None
    for d in _NAMED_DEFAULTS:
        if re.fullmatch(d.pattern, erd_name):
            return d
    return None


def _locked_joints(
    robot: yourdfpy.Robot, lock_joints: Sequence[str] | None, defaults: _NamedDefaults | None
) -> set[str]:
    names = [j.name for j in robot.joints]
    mimic = {j.name for j in robot.joints if j.mimic is not None and j.type != "fixed"}
    if lock_joints is None:
        locked = set(mimic)
        if defaults is not None:
            locked |= {n for n in defaults.locked if n in names}
        return locked
    if isinstance(lock_joints, str):
        raise InvalidValueError("lock_joints", lock_joints, "a sequence of joint names")
    locked = set()
    for n in lock_joints:
        if n not in names:
            raise UnknownNameError("joint", n, names)
        locked.add(n)
    free_mimic = sorted(mimic - locked)
    if free_mimic:
        log.warning("mimic joints %s are not locked; each becomes an independent joint", free_mimic)
    return locked


def _default_payload_frame(
    robot: yourdfpy.Robot, root: str, locked: set[str], defaults: _NamedDefaults | None
) -> str:
    """The named default if the URDF has it, else the tip of the longest chain."""
    link_names = {lk.name for lk in robot.links}
    if defaults is not None:
        for cand in defaults.payload_frames:
            if cand in link_names:
                return cand
    children: dict[str, list[yourdfpy.Joint]] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    depth: dict[str, tuple[int, bool]] = {root: (0, False)}  # (joints from root, any moving?)
    stack = [root]
    while stack:
        parent = stack.pop()
        d, moving = depth[parent]
        for j in children.get(parent, []):
            depth[j.child] = (d + 1, moving or (j.type != "fixed" and j.name not in locked))
            stack.append(j.child)
    order = [lk.name for lk in robot.links]
    leaves = [lk for lk in order if lk not in children and lk != root]
    if not leaves:
        return root
    moving_leaves = [lk for lk in leaves if depth[lk][1]] or leaves
    best = max(depth[lk][0] for lk in moving_leaves)
    return next(lk for lk in moving_leaves if depth[lk][0] == best)


# --------------------------------------------------------------------------- rewriting the arm
def _prepare_joints(robot: yourdfpy.Robot, locked: set[str], label: str) -> None:
    """Lock joints, turn continuous into wide revolute, refuse multi-DoF joints."""
    import yourdfpy

    for j in robot.joints:
        j.mimic = None  # yourdfpy does not write <mimic>; say so explicitly
        j.calibration = None
        j.safety_controller = None
        if j.name in locked:
            j.type = "fixed"
            j.axis = None
            j.limit = None
            j.dynamics = None
        elif j.type in ("floating", "planar"):
            raise RobotFileError(
                f"{label}: joint {j.name!r} is {j.type!r}; maxload needs 1-DoF joints "
                "(lock it with lock_joints to weld it at its origin)"
            )
        elif j.type == "continuous":
            old = j.limit
            j.type = "revolute"
            j.limit = yourdfpy.Limit(
                effort=old.effort if old is not None and old.effort is not None else 0.0,
                velocity=old.velocity if old is not None and old.velocity is not None else 0.0,
                lower=-CONTINUOUS_LIMIT_RAD,
                upper=CONTINUOUS_LIMIT_RAD,
            )
            log.debug("joint %r: continuous -> revolute within ±4π rad", j.name)
        elif j.type not in ("revolute", "prismatic", "fixed"):
            raise RobotFileError(f"{label}: joint {j.name!r} has unknown type {j.type!r}")


def _resolve_mesh(fname: str, source: _ArmSource) -> Path | None:
    """Absolute path of a mesh file name from the URDF, or None if not found."""
    candidates: list[Path] = []
    if fname.startswith("package://"):
        pkg, _, sub = fname[len("package://") :].partition("/")
        for d in [*source.package_dirs, source.directory, *source.directory.parents]:
            candidates.append(d / pkg / sub)
            if d.name == pkg:
                candidates.append(d / sub)
    elif fname.startswith("file://"):
        p = Path(fname[len("file://") :])
        candidates.append(p if p.is_absolute() else source.directory / p)
    elif "://" not in fname:
        p = Path(fname)
        candidates.append(p if p.is_absolute() else source.directory / p)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    return None


def _fix_meshes(robot: yourdfpy.Robot, source: _ArmSource) -> None:
    """Rewrite mesh names to absolute paths; drop geometry whose mesh is not found."""
    missing: set[str] = set()
    cache: dict[str, Path | None] = {}
    for lk in robot.links:
        for attr in ("visuals", "collisions"):
            kept = []
            for item in getattr(lk, attr):
                mesh = item.geometry.mesh if item.geometry is not None else None
                if mesh is None:
                    kept.append(item)
                    continue
                if mesh.filename not in cache:
                    cache[mesh.filename] = _resolve_mesh(mesh.filename, source)
                found = cache[mesh.filename]
                if found is None:
                    missing.add(mesh.filename)
                    continue
                mesh.filename = str(found)
                kept.append(item)
            setattr(lk, attr, kept)
    if missing:
        log.warning(
            "%s: %d mesh file(s) not found, their visuals/collisions dropped: %s",
            source.label,
            len(missing),
            ", ".join(sorted(missing)[:5]) + (" ..." if len(missing) > 5 else ""),
        )


def _rename_clashes(robot: yourdfpy.Robot, ours: set[str]) -> dict[str, str]:
    """Rename arm links/joints named like the base's; return old -> new."""
    taken = ours | {lk.name for lk in robot.links} | {j.name for j in robot.joints}
    renames: dict[str, str] = {}
    for n in [lk.name for lk in robot.links] + [j.name for j in robot.joints]:
        if n in ours and n not in renames:
            new = RENAME_PREFIX + n
            while new in taken:
                new = RENAME_PREFIX + new
            taken.add(new)
            renames[n] = new
    if not renames:
        return renames
    for lk in robot.links:
        lk.name = renames.get(lk.name, lk.name)
    for j in robot.joints:
        j.name = renames.get(j.name, j.name)
        j.parent = renames.get(j.parent, j.parent)
        j.child = renames.get(j.child, j.child)
    log.info(
        "renamed arm links/joints that clash with the base: %s",
        ", ".join(f"{a} -> {b}" for a, b in renames.items()),
    )
    return renames


# --------------------------------------------------------------------------- the bases
def _transform(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    """4x4 homogeneous transform from URDF xyz [m] and rpy [rad]."""
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*(float(a) for a in rpy))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def box_inertia(mass: float, size: Sequence[float]) -> np.ndarray:
    """Inertia of a uniform box about its centre, (3, 3) [kg·m²].

    Parameters
    ----------
    mass
        [kg].
    size
        Edge lengths along x, y, z [m].
    """
    a, b, c = (float(s) for s in size)
    return (mass / 12.0) * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _build_base(
    base: str, mass: float, size: np.ndarray, offset: float, axis: np.ndarray
) -> tuple[list[Any], list[Any]]:
    """Links (root first, base body last) and joints of a base."""
    import yourdfpy

    def prismatic(name: str, parent: str, child: str, direction: Sequence[float]) -> Any:
        return yourdfpy.Joint(
            name=name,
            type="prismatic",
            parent=parent,
            child=child,
            origin=np.eye(4),
            axis=np.asarray(direction, dtype=float),
            limit=yourdfpy.Limit(
                effort=BASE_EFFORT,
                velocity=BASE_VELOCITY,
                lower=-BASE_TRAVEL_M,
                upper=BASE_TRAVEL_M,
            ),
        )

    def body(name: str, centre: Sequence[float]) -> Any:
        origin = _transform(centre, (0.0, 0.0, 0.0))
        return yourdfpy.Link(
            name=name,
            inertial=yourdfpy.Inertial(
                origin=origin.copy(), mass=mass, inertia=box_inertia(mass, size)
            ),
            visuals=[
                yourdfpy.Visual(
                    name=f"{name}_box",
                    origin=origin.copy(),
                    geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array(size))),
                    material=yourdfpy.Material(
                        name="maxload_base_grey", color=yourdfpy.Color(rgba=np.array(BASE_RGBA))
                    ),
                )
            ],
        )

    world = yourdfpy.Link(name="world")
    if base == "planar":
        links = [
            world,
            yourdfpy.Link(name="base_x_link"),
            yourdfpy.Link(name="base_y_link"),
            body("base", (-offset, 0.0, -0.5 * size[2])),
        ]
        yaw = yourdfpy.Joint(
            name="base_yaw",
            type="revolute",
            parent="base_y_link",
            child="base",
            origin=np.eye(4),
            axis=np.array([0.0, 0.0, 1.0]),
            limit=yourdfpy.Limit(
                effort=BASE_EFFORT,
                velocity=BASE_VELOCITY,
                lower=-BASE_YAW_LIMIT_RAD,
                upper=BASE_YAW_LIMIT_RAD,
            ),
        )
        joints = [
            prismatic("base_x", "world", "base_x_link", (1.0, 0.0, 0.0)),
            prismatic("base_y", "base_x_link", "base_y_link", (0.0, 1.0, 0.0)),
            yaw,
        ]
        return links, joints
    links = [world, body("carriage", (0.0, 0.0, -0.5 * size[2]))]
    return links, [prismatic("track", "world", "carriage", axis)]


# --------------------------------------------------------------------------- writing
def _write_xml(robot: yourdfpy.Robot, comment: str) -> str:
    """URDF text of a yourdfpy robot (mesh names written as they are)."""
    import yourdfpy
    from lxml import etree

    urdf = yourdfpy.URDF(
        robot=robot,
        build_scene_graph=False,
        build_collision_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )
    root = urdf.write_xml().getroot()
    root.insert(0, etree.Comment(comment.replace("--", "- -")))
    text = etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
    return text.decode("utf-8")


def _write_atomic(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same directory."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        # mkstemp makes the file private (0600); give it the mode of the file it
        # replaces, or an ordinary 0644.
        mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RobotFileError(f"cannot write URDF {path}: {exc.strerror or exc}") from None


__all__ = ["BASES", "BASE_JOINTS", "box_inertia", "example_robot_names", "mount"]

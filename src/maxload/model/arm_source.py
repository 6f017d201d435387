"""Reading an arm's URDF for :func:`maxload.mount` and making it fit for maxload.

:func:`resolve_arm` finds the URDF text (a file, or an example-robot-data name
such as ``"ur5"``), :func:`parse_urdf` reads it with yourdfpy (no meshes, no
scene graph), :func:`check_tree` checks that its links form one tree, and the
rewriting steps prepare it for the base: locked joints become ``fixed``,
``continuous`` joints ``revolute`` within ±:data:`CONTINUOUS_LIMIT_RAD`, mesh
file names ``package://`` names inside example-robot-data and absolute paths
elsewhere (:func:`portable_mesh_name`), and names that clash with the base's get the prefix
:data:`RENAME_PREFIX`.
"""

from __future__ import annotations

import io
import logging
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from maxload.errors import InvalidValueError, RobotFileError, UnknownNameError
from maxload.model.robot import read_urdf_text

if TYPE_CHECKING:  # yourdfpy imports trimesh (about a second); load it only when mounting
    import yourdfpy

log = logging.getLogger(__name__)

#: Prefix given to arm links and joints whose names clash with the base's.
RENAME_PREFIX = "arm_"

#: Position limits written for arm joints that were ``continuous`` [rad].
CONTINUOUS_LIMIT_RAD = 4.0 * math.pi

#: File suffixes that make a string an arm file path rather than a robot name.
URDF_SUFFIXES = (".urdf", ".xml", ".xacro")


@dataclass(frozen=True)
class NamedDefaults:
    """Defaults for a family of example-robot-data arms (matched by name)."""

    pattern: str
    payload_frames: tuple[str, ...]
    locked: tuple[str, ...] = ()


#: Payload frame candidates (first that exists wins) and extra locked joints by name.
_NAMED_DEFAULTS: tuple[NamedDefaults, ...] = (
    NamedDefaults(r"ur\d+.*", ("tool0",)),
    NamedDefaults(
        r"panda.*",
        ("panda_hand_tcp", "panda_hand"),
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
)


@dataclass
class ArmSource:
    """Where an arm URDF came from, and where to look for its meshes."""

    text: str
    label: str
    directory: Path
    erd_name: str | None = None
    package_dirs: list[Path] = field(default_factory=list)


def example_robot_names() -> tuple[str, ...]:
    """Names of the example-robot-data robots described by a URDF, sorted."""
    from example_robot_data import robots_loader

    return tuple(
        sorted(n for n, cls in robots_loader.ROBOTS.items() if getattr(cls, "urdf_filename", ""))
    )


# --------------------------------------------------------------------------- reading
def _looks_like_path(arm: str) -> bool:
    return (
        os.sep in arm
        or "/" in arm
        or (os.altsep is not None and os.altsep in arm)
        or arm.lower().endswith(URDF_SUFFIXES)
    )


def resolve_arm(arm: str | Path) -> ArmSource:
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
    tried = [n for n in names if named_defaults(n) is not None]
    raise UnknownNameError("robot", arm, [*tried, *(n for n in names if n not in tried)])


def _file_source(path: Path) -> ArmSource:
    text = read_urdf_text(path)  # RobotFileError if missing, unsafe or malformed
    directory = path.resolve().parent
    return ArmSource(text, str(path), directory, None, _erd_package_dirs())


def _erd_source(name: str) -> ArmSource:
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
    # curated models: impossible inertias of decorative links are repaired when mounting
    text = read_urdf_text(path, inertia_check="accept")
    return ArmSource(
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


def parse_urdf(source: ArmSource) -> yourdfpy.Robot:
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


def check_tree(robot: yourdfpy.Robot, label: str) -> str:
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


def named_defaults(erd_name: str | None) -> NamedDefaults | None:
    if erd_name is None:
        return None
    for d in _NAMED_DEFAULTS:
        if re.fullmatch(d.pattern, erd_name):
            return d
    return None


def locked_joints(
    robot: yourdfpy.Robot, lock_joints: Sequence[str] | None, defaults: NamedDefaults | None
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


def default_payload_frame(
    robot: yourdfpy.Robot, root: str, locked: set[str], defaults: NamedDefaults | None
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


# --------------------------------------------------------------------------- rewriting
def prepare_joints(robot: yourdfpy.Robot, locked: set[str], label: str) -> None:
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


def _resolve_mesh(fname: str, source: ArmSource) -> Path | None:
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


#: Slack of the inertia repair, relative to the tensor's trace [1] (as the URDF check's).
REPAIR_TOLERANCE = 1e-6


def repair_inertias(robot: yourdfpy.Robot, label: str) -> list[str]:
    """Make every inertia tensor one a rigid body can have; return the links changed.

    Negative principal moments become zero and a moment larger than the sum
    of the other two is lowered to that sum (the triangle inequality), in the
    tensor's principal axes.  Curated models carry such tensors on decorative
    links (antennas, sensor mounts); each repair is logged.
    """
    import numpy as np

    changed = []
    for link in robot.links:
        inertial = link.inertial
        if inertial is None or inertial.inertia is None:
            continue
        tensor = np.asarray(inertial.inertia, dtype=float)
        moments, axes = np.linalg.eigh(0.5 * (tensor + tensor.T))
        slack = REPAIR_TOLERANCE * max(float(np.sum(np.abs(moments))), 1e-300)
        fixed = np.maximum(moments, 0.0)
        fixed[2] = min(fixed[2], fixed[0] + fixed[1])
        if np.all(np.abs(fixed - moments) <= slack):
            continue
        inertial.inertia = axes @ np.diag(fixed) @ axes.T
        changed.append(link.name)
    if changed:
        log.warning("%s: inertia tensors made physical for links %s", label, changed)
    return changed


def mesh_package_dirs() -> list[Path]:
    """Directories that resolve ``package://`` mesh names written by :func:`maxload.mount`."""
    return _erd_package_dirs()


def _portable_name(found: Path, source: ArmSource) -> str:
    """``package://PKG/...`` when the mesh lies in example-robot-data, else its absolute path.

    Package directories given by the caller stay absolute paths: a later reader
    of the URDF does not know them.
    """
    for d in mesh_package_dirs():
        try:
            rel = found.relative_to(Path(d).resolve())
        except ValueError:
            continue
        return "package://" + rel.as_posix()
    return str(found)


def portable_mesh_name(fname: str, directory: Path | None) -> str | None:
    """A mesh file name of a URDF in ``directory``, as it works from any directory.

    ``package://PKG/...`` when the mesh lies in example-robot-data (resolved by
    :func:`mesh_package_dirs` wherever that package is installed), else its
    absolute path; None when the file cannot be found.  Relative names are
    taken from ``directory`` (None: only absolute and ``package://`` names resolve).
    """
    here = Path(directory) if directory is not None else Path("/nonexistent-directory")
    source = ArmSource("", str(here), here, None, mesh_package_dirs())
    found = _resolve_mesh(fname, source)
    return None if found is None else _portable_name(found, source)


def fix_meshes(robot: yourdfpy.Robot, source: ArmSource) -> None:
    """Rewrite mesh names so the written URDF works anywhere; drop geometry whose mesh is lost.

    A mesh inside example-robot-data is written as ``package://PKG/...``, which
    :func:`mesh_package_dirs` resolves wherever that package is installed; any
    other mesh as its absolute path.
    """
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
                mesh.filename = _portable_name(found, source)
                kept.append(item)
            setattr(lk, attr, kept)
    if missing:
        log.warning(
            "%s: %d mesh file(s) not found, their visuals/collisions dropped: %s",
            source.label,
            len(missing),
            ", ".join(sorted(missing)[:5]) + (" ..." if len(missing) > 5 else ""),
        )


def rename_clashes(robot: yourdfpy.Robot, ours: set[str]) -> dict[str, str]:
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


__all__ = [
    "CONTINUOUS_LIMIT_RAD",
    "RENAME_PREFIX",
    "ArmSource",
    "NamedDefaults",
    "check_tree",
    "default_payload_frame",
    "example_robot_names",
    "fix_meshes",
    "locked_joints",
    "named_defaults",
    "parse_urdf",
    "portable_mesh_name",
    "prepare_joints",
    "rename_clashes",
    "resolve_arm",
]

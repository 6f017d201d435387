"""The robot geometry a scene draws: the URDF's visual or collision elements.

:func:`robot_geometry` reads the geometry of :func:`maxload.show.scene.build_scene`
from the robot's URDF through Pinocchio, for one of :data:`GEOMETRIES`:

* ``"visual"``: the ``<visual>`` elements with the URDF's colours.  The
  example-robot-data arms' visual meshes are COLLADA files of several MB per
  robot, and a page embeds every mesh it draws (9-15 MB per robot).
* ``"collision"``: the ``<collision>`` elements, STL files of a few hundred kB
  per robot (and a few COLLADA ones on TIAGo).  URDF gives collision elements no
  colour: they are drawn in :data:`COLLISION_RGBA` (Pinocchio's default, a
  light grey 0.9, is hard to tell from meshcat's grid).  Links with no collision
  element keep their visual *primitives* (boxes, cylinders, spheres: the base
  bodies maxload adds, the bundled primitive robots), never their meshes.

:func:`viewer_class` is Pinocchio's ``MeshcatVisualizer`` with two mesh-loading
changes: binary STL facets whose normal is written as zero (the UR5's
collision meshes: three.js shades them black) get the normal of their
triangle (:func:`stl_with_normals`), and meshes are sent as meshcat's current
``_meshfile_geometry`` (its ``_meshfile`` logs a deprecation warning in the
browser's console); in collision geometry COLLADA meshes are sent that way too,
so the colour applies (an ``_meshfile_object`` keeps the file's own materials).

Every meshcat and Pinocchio import happens inside these functions.
"""

from __future__ import annotations

import functools
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.errors import InvalidValueError

if TYPE_CHECKING:
    from maxload.model.robot import Robot

log = logging.getLogger(__name__)

#: The robot geometries a scene draws, named after the URDF elements they come from.
GEOMETRIES = ("visual", "collision")
#: Colour of collision geometry, which URDF leaves uncoloured (steel blue; RGBA in [0, 1]).
COLLISION_RGBA = (0.62, 0.70, 0.78, 1.0)
#: Binary STL: 80-byte header, uint32 facet count, then 50 bytes per facet.
_STL_HEADER = 84
_STL_FACET = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


def check_geometry(geometry: object) -> str:
    """``geometry`` if it is one of :data:`GEOMETRIES`; InvalidValueError otherwise."""
    if not isinstance(geometry, str) or geometry not in GEOMETRIES:
        raise InvalidValueError("geometry", geometry, " or ".join(repr(g) for g in GEOMETRIES))
    return geometry


def _urdf_geometry(robot: Robot, kind: Any, dirs: list[str]) -> Any:
    """The URDF's geometry of one Pinocchio ``GeometryType``, meshes found in ``dirs``."""
    import pinocchio as pin

    if robot.urdf_xml:
        return pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, kind, package_dirs=dirs)
    return pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), kind, package_dirs=dirs)


def _primitive_base() -> type:
    """The base class of primitive shapes in the collision library Pinocchio is built with."""
    try:
        import coal as fcl
    except ImportError:  # Pinocchio before 3.2 (hpp-fcl)
        import hppfcl as fcl
    return fcl.ShapeBase


def robot_geometry(robot: Robot, geometry: str = "visual") -> Any:
    """The geometry drawn for ``robot``: its URDF's visual or collision elements.

    Parameters
    ----------
    robot
        The robot (its URDF text or file, its Pinocchio model).
    geometry
        ``"visual"``: the ``<visual>`` elements, with the URDF's colours.
        ``"collision"``: the ``<collision>`` elements, in :data:`COLLISION_RGBA`,
        plus the visual primitives (no meshes) of the links that have no
        collision element.

    Returns
    -------
    pinocchio.GeometryModel
        Empty when the robot has no URDF (a warning is logged).

    Raises
    ------
    InvalidValueError
        ``geometry`` is not one of :data:`GEOMETRIES`.
    RuntimeError, ValueError
        Pinocchio could not read the URDF or one of its mesh files.
    """
    import pinocchio as pin

    from maxload.model.arm_source import mesh_package_dirs

    geometry = check_geometry(geometry)
    if not robot.urdf_xml and robot.urdf_path is None:
        log.warning("robot %s has no URDF: drawing the payload and tool path only", robot.name)
        return pin.GeometryModel()
    dirs = [str(d) for d in mesh_package_dirs()]
    visual = _urdf_geometry(robot, pin.GeometryType.VISUAL, dirs)
    if geometry == "visual":
        return visual
    gmodel = _urdf_geometry(robot, pin.GeometryType.COLLISION, dirs)
    for obj in gmodel.geometryObjects:
        obj.meshColor = np.array(COLLISION_RGBA)
        obj.overrideMaterial = True
    primitive = _primitive_base()
    covered = {obj.parentFrame for obj in gmodel.geometryObjects}
    skipped = []
    for obj in visual.geometryObjects:
        if obj.parentFrame in covered:
            continue
        if not isinstance(obj.geometry, primitive):  # a mesh, not a box, cylinder, sphere, ...
            skipped.append(obj.name)
            continue
        gmodel.addGeometryObject(obj)
    if skipped:
        log.info(
            "robot %s: links without collision geometry whose visual meshes are not drawn: %s",
            robot.name,
            ", ".join(skipped),
        )
    return gmodel


def stl_with_normals(data: bytes) -> bytes:
    """A binary STL file whose zero facet normals are replaced by their triangles' normals.

    Parameters
    ----------
    data
        The file's bytes.

    Returns
    -------
    bytes
        ``data`` itself when it is not a binary STL (ASCII STL, a truncated file)
        or has no zero normal; else a copy with each zero normal replaced by the
        unit normal of its triangle (right-hand rule on the vertex order), which
        stays zero for a degenerate triangle.
    """
    if len(data) < _STL_HEADER:
        return data
    count = int.from_bytes(data[80:84], "little")
    if len(data) != _STL_HEADER + count * _STL_FACET.itemsize:
        return data
    facets = np.frombuffer(data, dtype=_STL_FACET, offset=_STL_HEADER).copy()
    zero = np.linalg.norm(facets["normal"], axis=1) == 0.0
    if not zero.any():
        return data
    v = facets["vertices"][zero].astype(float)
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    norm = np.linalg.norm(cross, axis=1, keepdims=True)
    facets["normal"][zero] = np.divide(cross, norm, out=np.zeros_like(cross), where=norm > 0)
    return data[:_STL_HEADER] + facets.tobytes()


def _mesh_file(contents: Any, mesh_format: str) -> Any:
    """A meshcat geometry that embeds a mesh file (``_meshfile_geometry``)."""
    import meshcat.geometry as mg

    class MeshFile(mg.Geometry):
        def lower(self, object_data: Any) -> dict[str, Any]:
            return {
                "type": "_meshfile_geometry",
                "uuid": self.uuid,
                "format": mesh_format,
                "data": contents,
            }

    return MeshFile()


@functools.cache
def viewer_class(geometry: str) -> type:
    """Pinocchio's ``MeshcatVisualizer`` loading meshes as the module docstring says.

    Parameters
    ----------
    geometry
        One of :data:`GEOMETRIES`.  With ``"collision"`` COLLADA meshes take the
        geometry object's colour; with ``"visual"`` they keep their own.  Either
        model is handed to the visualizer as its *visual* model (the one it
        shows; it hides its collision group), so the robot's nodes are
        ``ROOT/visuals/NAME`` in both.
    """
    import meshcat.geometry as mg
    import umsgpack
    from pinocchio.visualize import MeshcatVisualizer

    uniform = check_geometry(geometry) == "collision"
    _, extcode = mg.threejs_type(np.uint8)

    class Viewer(MeshcatVisualizer):
        def loadMeshFromFile(self, geometry_object: Any) -> Any:
            path = Path(geometry_object.meshPath)
            suffix = path.suffix.lower()
            if suffix == ".stl":
                data = stl_with_normals(path.read_bytes())
                return _mesh_file(umsgpack.Ext(extcode, data), "stl")
            if suffix == ".dae" and uniform:
                return _mesh_file(path.read_text(encoding="utf-8"), "dae")
            return super().loadMeshFromFile(geometry_object)

    return Viewer


__all__ = [
    "COLLISION_RGBA",
    "GEOMETRIES",
    "check_geometry",
    "robot_geometry",
    "stl_with_normals",
    "viewer_class",
]

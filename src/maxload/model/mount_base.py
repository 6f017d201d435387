"""The mobile bases of :func:`maxload.mount` and the URDF text of a mounted robot.

:func:`build_base` makes the links and joints of a ``"planar"`` base (three
1-DoF virtual joints ``base_x``, ``base_y``, ``base_yaw`` and the base body) or
a ``"track"`` (one prismatic joint carrying the ``carriage``); :func:`write_xml`
turns the combined yourdfpy robot into URDF text.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:  # yourdfpy imports trimesh (about a second); load it only when mounting
    import yourdfpy

#: Travel limits of the virtual base joints and the track [m].
BASE_TRAVEL_M = 100.0

#: Limits of the virtual yaw joint [rad] (wide: it stands for an unbounded heading).
BASE_YAW_LIMIT_RAD = 100.0

#: Effort [N or N·m] and velocity [m/s or rad/s] limits written for base joints.
BASE_EFFORT = 1000.0
BASE_VELOCITY = 10.0

#: Colour of the base body's box visual (RGBA).
BASE_RGBA = (0.55, 0.57, 0.60, 1.0)


def transform(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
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


def build_base(
    base: str, mass: float, size: np.ndarray, offset: float, axis: np.ndarray, body: bool = True
) -> tuple[list[Any], list[Any]]:
    """Links (root first, base body last) and joints of a base.

    ``body=False``: the last link is massless and bare (the robot brings its own
    base links, which hang from it).
    """
    import yourdfpy

    make_body = body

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
        if not make_body:
            return yourdfpy.Link(name=name)
        origin = transform(centre, (0.0, 0.0, 0.0))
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
def with_armature(xml: str, joints: Sequence[str], armature: float | Sequence[float]) -> str:
    """URDF text with ``<dynamics armature="...">`` on the named joints.

    ``armature`` is one value for every joint in ``joints`` or one per joint, in
    their order [kg·m² or kg].  urdfdom needs damping and friction in a
    ``<dynamics>`` element; zeros are written where the joint has none.  See
    :mod:`maxload.model.mobile`.
    """
    import xml.etree.ElementTree as ET

    names = list(joints)
    if isinstance(armature, int | float | np.floating | np.integer):
        values = [float(armature)] * len(names)
    else:
        values = [float(a) for a in armature]
        if len(values) != len(names):
            raise ValueError(f"{len(values)} armature values for {len(names)} joints")
    wanted = dict(zip(names, values, strict=True))
    comments = re.findall(r"<!--.*?-->", xml, flags=re.S)
    root = ET.fromstring(xml.encode("utf-8"))
    for joint in root.findall("joint"):
        if joint.get("name") not in wanted:
            continue
        dyn = joint.find("dynamics")
        if dyn is None:
            dyn = ET.SubElement(joint, "dynamics")
        dyn.set("damping", dyn.get("damping", "0"))
        dyn.set("friction", dyn.get("friction", "0"))
        dyn.set("armature", repr(wanted[joint.get("name")]))
    ET.indent(root)
    body = ET.tostring(root, encoding="unicode")
    head = '<?xml version="1.0"?>\n' + "".join(c + "\n" for c in comments[:1])
    return head + body + "\n"


def write_xml(robot: yourdfpy.Robot, comment: str) -> str:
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


__all__ = [
    "BASE_EFFORT",
    "BASE_RGBA",
    "BASE_TRAVEL_M",
    "BASE_VELOCITY",
    "BASE_YAW_LIMIT_RAD",
    "box_inertia",
    "build_base",
    "transform",
    "write_xml",
]

"""Tests of maxload.model.mount: any arm URDF on our planar or track base."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from maxload.errors import InvalidValueError, RobotFileError, UnknownNameError
from maxload.model.mount import BASE_JOINTS, box_inertia, mount
from maxload.model.robot import Robot

#: Same-model agreement of mass matrices [kg, kg·m, kg·m²].
SAME_TOL = 1e-12
#: Kinematic agreement of frame positions [m].
POS_TOL = 1e-12


def random_q(robot: Robot, seed: int) -> np.ndarray:
    """Seeded configuration, (nq,) [rad or m]."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, robot.nq)


def min_eig(robot: Robot, q: np.ndarray) -> float:
    M = robot.mass_matrix(q)
    assert np.array_equal(M, M.T)
    return float(np.linalg.eigvalsh(M).min())


@pytest.fixture(scope="module")
def ur5_track() -> Robot:
    return mount("ur5", base="track")


@pytest.fixture(scope="module")
def panda_planar() -> Robot:
    return mount("panda", base="planar")


# --------------------------------------------------------------------------- UR5 and Panda
def test_ur5_on_track(ur5_track: Robot) -> None:
    r = ur5_track
    assert r.nq == r.nv == 7
    assert r.base_joints == ("track",)
    assert r.n_arm == 6
    assert r.arm_joints[0] == "shoulder_pan_joint"
    assert r.payload_frame == "tool0"
    assert r.model.names[r.payload_joint_id] == "wrist_3_joint"
    assert r.name == "ur5_track"
    for seed in range(3):
        assert min_eig(r, random_q(r, seed)) > 0.0


def test_panda_on_planar_base(panda_planar: Robot) -> None:
    r = panda_planar
    assert r.nq == r.nv == 10
    assert r.base_joints == ("base_x", "base_y", "base_yaw")
    assert r.arm_joints == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert r.payload_frame == "panda_hand_tcp"
    assert r.model.names[r.payload_joint_id] == "panda_joint7"
    for seed in range(3):
        assert min_eig(r, random_q(r, seed)) > 0.0


def test_planar_base_joints_are_one_dof_with_wide_yaw(panda_planar: Robot) -> None:
    root = ET.fromstring(panda_planar.urdf_xml.encode())
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert joints["base_x"].get("type") == "prismatic"
    assert joints["base_y"].get("type") == "prismatic"
    assert joints["base_yaw"].get("type") == "revolute"
    assert float(joints["base_yaw"].find("limit").get("upper")) > 2 * np.pi
    assert joints["panda_finger_joint1"].get("type") == "fixed"
    assert joints["panda_finger_joint2"].get("type") == "fixed"
    assert not any(j.get("type") == "continuous" for j in root.iter("joint"))


def test_planar_base_body_inertia_and_offset() -> None:
    r = mount("panda", base="planar", base_mass=12.0, base_size=(0.6, 0.4, 0.1), offset=0.3)
    # Pinocchio lumps the base body and the arm's fixed root link into one body.
    body = r.model.inertias[r.model.getJointId("base_yaw")]
    base_only = pin.Inertia(12.0, np.array([-0.3, 0.0, -0.05]), box_inertia(12.0, (0.6, 0.4, 0.1)))
    root = ET.fromstring(r.urdf_xml.encode())
    arm_root = next(lk for lk in root.iter("link") if lk.get("name") == "panda_link0")
    m0 = float(arm_root.find("inertial/mass").get("value"))
    assert body.mass == pytest.approx(12.0 + m0, abs=1e-12)
    link0 = body - base_only  # what is left is the arm's root link
    assert link0.mass == pytest.approx(m0, abs=1e-12)
    np.testing.assert_allclose(
        link0.lever,
        [float(x) for x in arm_root.find("inertial/origin").get("xyz").split()],
        atol=1e-9,
    )
    # x_F, y_F are the mount point: at zero yaw and arm angles, F sits at (x, y, 0).
    q = np.zeros(r.nq)
    q[:2] = [1.5, -0.7]
    np.testing.assert_allclose(r.frame_position(q, "panda_link0"), [1.5, -0.7, 0.0], atol=1e-12)


def test_mount_placement() -> None:
    r = mount("ur5", base="track", mount_xyz=(0.1, 0.2, 0.3), mount_rpy=(0.0, 0.0, np.pi / 2))
    q = np.zeros(r.nq)
    np.testing.assert_allclose(r.frame_position(q, "base_link"), [0.1, 0.2, 0.3], atol=1e-12)


def test_name_clashes_are_renamed() -> None:
    # The UR URDFs have links "world" and "base"; the planar base owns both names.
    r = mount("ur5", base="planar")
    assert "arm_world" in r.frame_names
    assert "arm_base" in r.frame_names
    assert r.n_arm == 6


def test_meshes_resolve_from_anywhere_as_package_paths(ur5_track: Robot) -> None:
    """Mesh names are package:// paths into example-robot-data (no path of this machine),
    and each resolves to an existing file through mesh_package_dirs()."""
    from maxload.model.arm_source import mesh_package_dirs

    root = ET.fromstring(ur5_track.urdf_xml.encode())
    names = [m.get("filename") for m in root.iter("mesh")]
    assert names
    dirs = mesh_package_dirs()
    for fname in names:
        assert fname.startswith("package://example-robot-data/"), fname
        rel = fname[len("package://") :]
        assert any((d / rel).is_file() for d in dirs), fname


# --------------------------------------------------------------------------- saving, payload
def test_save_round_trip(tmp_path: Path) -> None:
    target = tmp_path / "ur5_track.urdf"
    r = mount("ur5", base="track", save_to=target)
    assert target.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["ur5_track.urdf"]  # no temp file left
    assert r.urdf_path == target
    again = Robot.from_urdf(target, payload_frame="tool0", base_joints=("track",))
    q = random_q(r, 7)
    np.testing.assert_allclose(again.mass_matrix(q), r.mass_matrix(q), rtol=0, atol=SAME_TOL)


def test_saved_file_mode_follows_the_umask_and_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "ur5_track.urdf"
    old_umask = os.umask(0o022)
    try:
        mount("ur5", base="track", save_to=target)
    finally:
        os.umask(old_umask)
    assert target.stat().st_mode & 0o777 == 0o644
    target.chmod(0o600)
    mount("ur5", base="track", save_to=target)
    assert target.stat().st_mode & 0o777 == 0o600  # a rewrite keeps the old file's mode


def test_failed_save_is_one_robot_file_error_and_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "ur5_track.urdf"
    target.write_text("old urdf", encoding="utf-8")

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(RobotFileError, match="cannot write URDF") as err:
        mount("ur5", base="track", save_to=target)
    assert "\n" not in str(err.value) and "No space left on device" in str(err.value)
    monkeypatch.undo()
    assert target.read_text(encoding="utf-8") == "old urdf"
    assert [p.name for p in tmp_path.iterdir()] == ["ur5_track.urdf"]


@pytest.mark.parametrize("axis", [(0.0, 1.0, 0.0), (1.0, 1.0, 0.0)])
def test_track_moves_tool_along_axis(axis: tuple[float, float, float]) -> None:
    r = mount("ur5", base="track", track_axis=axis)
    unit = np.asarray(axis) / np.linalg.norm(axis)
    q = random_q(r, 3)
    d = 0.37
    q2 = q.copy()
    q2[r.base_q[0]] += d
    shift = r.frame_position(q2) - r.frame_position(q)
    np.testing.assert_allclose(shift, d * unit, atol=POS_TOL)


def test_at_payload_on_mounted_robot(ur5_track: Robot) -> None:
    r = ur5_track.copy()
    q = random_q(r, 11)
    M0 = r.mass_matrix(q)
    r = r.at_payload(3.0)
    assert np.abs(r.mass_matrix(q) - M0).max() > 1e-3
    assert min_eig(r, q) > 0.0
    r = r.at_payload(0.0)
    np.testing.assert_allclose(r.mass_matrix(q), M0, rtol=0, atol=SAME_TOL)


# --------------------------------------------------------------------------- a generic URDF file
GENERIC_URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="root">
    <inertial><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/root.stl"/></geometry></visual>
    <visual><geometry><mesh filename="meshes/missing.stl"/></geometry></visual>
  </link>
  <joint name="j1" type="continuous">
    <parent link="root"/><child link="l1"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.2 0 0"/><mass value="2"/>
      <inertia ixx="0.01" iyy="0.03" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.15 0 0"/><mass value="1"/>
      <inertia ixx="0.005" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="l2"/><child link="tip"/><origin xyz="0.3 0 0"/>
  </joint>
  <link name="tip"/>
  <joint name="f1" type="prismatic">
    <parent link="l2"/><child link="finger1"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <link name="finger1"><inertial><mass value="0.1"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="f2" type="prismatic">
    <parent link="l2"/><child link="finger2"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
    <mimic joint="f1"/>
  </joint>
  <link name="finger2"><inertial><mass value="0.1"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""


@pytest.fixture
def toy_urdf(tmp_path: Path) -> Path:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "root.stl").write_text("solid empty\nendsolid empty\n")
    p = tmp_path / "toy.urdf"
    p.write_text(GENERIC_URDF)
    return p


def test_generic_urdf_file(toy_urdf: Path) -> None:
    r = mount(toy_urdf, base="track", lock_joints=None)
    # j1 (continuous -> revolute), j2, f1 move; f2 is a mimic joint, locked by default.
    assert r.arm_joints == ("j1", "j2", "f1")
    assert r.nq == r.nv == 4
    # Longest chain: root -j1- l1 -j2- l2 -tip_joint- tip (3 joints; the fingers have 3
    # too, and tip comes first in the file).
    assert r.payload_frame == "tip"
    assert r.name == "toy_track"
    j1 = r.model.getJointId("j1")
    assert r.model.upperPositionLimit[r.model.joints[j1].idx_q] == pytest.approx(4 * np.pi)
    meshes = [m.get("filename") for m in ET.fromstring(r.urdf_xml.encode()).iter("mesh")]
    assert meshes == [str((toy_urdf.parent / "meshes" / "root.stl").resolve())]
    assert min_eig(r, random_q(r, 5)) > 0.0


def test_generic_urdf_lock_and_payload_frame(toy_urdf: Path) -> None:
    r = mount(str(toy_urdf), base="planar", lock_joints=["f1", "f2"], payload_frame="l2")
    assert r.arm_joints == ("j1", "j2")
    assert r.payload_frame == "l2"
    assert r.n_base == 3


def test_package_uri_meshes(tmp_path: Path) -> None:
    mesh = tmp_path / "pkgs" / "toy_description" / "meshes" / "root.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_text("solid empty\nendsolid empty\n")
    text = GENERIC_URDF.replace("meshes/root.stl", "package://toy_description/meshes/root.stl")
    p = tmp_path / "elsewhere" / "toy.urdf"
    p.parent.mkdir()
    p.write_text(text)
    r = mount(p, base="track", package_dirs=[tmp_path / "pkgs"])
    meshes = [m.get("filename") for m in ET.fromstring(r.urdf_xml.encode()).iter("mesh")]
    assert meshes == [str(mesh.resolve())]
    # Without the package directory the mesh is not found and its visual is dropped.
    assert "<mesh" not in mount(p, base="track").urdf_xml


def test_floating_joint_must_be_locked(tmp_path: Path) -> None:
    text = GENERIC_URDF.replace('name="j2" type="revolute"', 'name="j2" type="floating"')
    p = tmp_path / "floating.urdf"
    p.write_text(text)
    with pytest.raises(RobotFileError, match="j2"):
        mount(p, base="track")
    r = mount(p, base="track", lock_joints=["j2", "f2"])
    assert r.arm_joints == ("j1", "f1")


# --------------------------------------------------------------------------- errors
def test_unknown_robot_name() -> None:
    with pytest.raises(UnknownNameError, match="ur5") as info:
        mount("no_such_robot")
    assert "panda" in str(info.value)
    assert "talos" in info.value.known


def test_unknown_base() -> None:
    with pytest.raises(InvalidValueError, match=r"base.*planar.*track"):
        mount("ur5", base="wheels")


def test_missing_arm_file(tmp_path: Path) -> None:
    with pytest.raises(RobotFileError, match="not found"):
        mount(tmp_path / "nothing.urdf")
    with pytest.raises(RobotFileError, match="not found"):
        mount("does/not/exist.urdf")


def test_malformed_arm_file(tmp_path: Path) -> None:
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(RobotFileError, match="malformed"):
        mount(p)


def test_entity_declarations_refused(tmp_path: Path) -> None:
    p = tmp_path / "bomb.urdf"
    p.write_text('<!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="x"><link name="&a;"/></robot>')
    with pytest.raises(RobotFileError, match="ENTITY"):
        mount(p)


def test_two_roots(tmp_path: Path) -> None:
    p = tmp_path / "two.urdf"
    p.write_text('<robot name="two"><link name="a"/><link name="b"/></robot>')
    with pytest.raises(RobotFileError, match="one root"):
        mount(p)


def test_arm_without_moving_joints(tmp_path: Path) -> None:
    p = tmp_path / "rigid.urdf"
    p.write_text('<robot name="rigid"><link name="a"/></robot>')
    with pytest.raises(RobotFileError, match="no moving joints"):
        mount(p)


def test_unknown_lock_joint() -> None:
    with pytest.raises(UnknownNameError, match="joint"):
        mount("ur5", base="track", lock_joints=["no_such_joint"])


def test_unknown_payload_frame() -> None:
    with pytest.raises(UnknownNameError, match="frame"):
        mount("ur5", base="track", payload_frame="no_such_frame")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"base_mass": 0.0}, "base_mass"),
        ({"base_mass": float("nan")}, "base_mass"),
        ({"base_size": (0.8, -0.5, 0.1)}, "base_size"),
        ({"base_size": (0.8, 0.5)}, "base_size"),
        ({"mount_xyz": (0.0, np.inf, 0.0)}, "mount_xyz"),
        ({"mount_rpy": "abc"}, "mount_rpy"),
        ({"offset": None}, "offset"),
        ({"track_axis": (0.0, 0.0, 0.0)}, "track_axis"),
    ],
)
def test_invalid_numbers(kwargs: dict, field: str) -> None:
    with pytest.raises(InvalidValueError, match=field):
        mount("ur5", base="track", **kwargs)


def test_save_to_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(InvalidValueError, match="save_to"):
        mount("ur5", base="track", save_to=tmp_path / "no" / "dir" / "x.urdf")


def test_base_joints_table() -> None:
    assert BASE_JOINTS == {"planar": ("base_x", "base_y", "base_yaw"), "track": ("track",)}

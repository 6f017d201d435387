"""The robot: one wrapper around a Pinocchio model (paper §2.2, §5).

:class:`Robot` loads a URDF into a :class:`pinocchio.Model` and
:class:`pinocchio.Data`, names the payload frame, splits the joints into the
base (redundant, ``q_r``) and the arm (``q_nr``) and carries a point-mass
payload on the payload frame's parent joint.  Its dynamics methods are thin
calls to Pinocchio's CRBA and RNEA (and their analytic derivatives); nothing
here is hand-derived.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from maxload._checks import check_payload
from maxload.errors import InvalidValueError, RobotFileError, UnknownNameError
from maxload.model.urdf_checks import (
    build_pinocchio_model,
    check_urdf_xml,
    joint_armatures,
    read_urdf_text,
)

log = logging.getLogger(__name__)

#: Bundled robots: name -> (URDF file name, payload frame, base joints).
BUNDLED_ROBOTS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "wheeled-2link": ("wheeled_2link.urdf", "tool", ("base_x", "base_y", "base_yaw")),
    "wheeled-3link": ("wheeled_3link.urdf", "tool", ("base_x", "base_y", "base_yaw")),
    "puma-track": ("puma_track.urdf", "tool", ("track",)),
    "single-link": ("single_link.urdf", "tool", ()),
}


def urdf_directory() -> Path:
    """Directory holding the bundled URDF files.

    In an installed wheel they sit in ``maxload/urdf``; in a source checkout
    (editable install) in the repository's top-level ``urdf/``.
    """
    here = Path(__file__).resolve().parents[1]  # the maxload package
    for candidate in (here / "urdf", here.parents[1] / "urdf"):
        if candidate.is_dir():
            return candidate
    raise RobotFileError(f"bundled URDF directory not found next to {here}")  # pragma: no cover


class Robot:
    """A mobile manipulator as a Pinocchio model with a point-mass payload.

    Parameters
    ----------
    model
        The Pinocchio model (owned by this object; never monkey-patched).
    payload_frame
        Name of the frame at which the point-mass payload sits.
    base_joints
        Names of the base joints (the redundant coordinates ``q_r``), in any
        order; the arm joints ``q_nr`` are all the others.
    urdf_xml
        The URDF text the model came from (used by the meshcat player).
    name
        A label for messages and reports.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
    base_q, base_v, arm_q, arm_v : (k,) int arrays
        Index sets into ``q`` and ``v`` of the base and arm joints.
    payload : float
        The payload mass this robot carries [kg] (0 for a robot from a URDF; see
        :meth:`at_payload`).
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        payload_frame: str = "tool",
        base_joints: Sequence[str] = (),
        urdf_xml: str | None = None,
        urdf_path: Path | None = None,
        name: str | None = None,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.urdf_xml = urdf_xml
        self.urdf_path = urdf_path
        self.name = name or model.name
        joint_names = list(model.names)[1:]
        for jid in range(1, model.njoints):
            jm = model.joints[jid]
            if jm.nq != 1 or jm.nv != 1:
                raise RobotFileError(
                    f"joint {model.names[jid]!r} has nq={jm.nq}, nv={jm.nv}; maxload needs "
                    "1-DoF joints (write rotary joints as 'revolute' with wide limits, not "
                    "'continuous'; write a planar base as three 1-DoF joints)"
                )
        base = list(base_joints)
        for bj in base:
            if bj not in joint_names:
                raise UnknownNameError("joint", bj, joint_names)
        if len(set(base)) != len(base):
            raise InvalidValueError("base_joints", base, "distinct joint names")
        self.base_joints: tuple[str, ...] = tuple(j for j in joint_names if j in base)
        self.arm_joints: tuple[str, ...] = tuple(j for j in joint_names if j not in base)
        if not self.arm_joints:
            raise InvalidValueError("base_joints", base, "at least one joint left for the arm")

        def idx(names: Sequence[str], attr: str) -> np.ndarray:
            return np.array(
                [getattr(model.joints[model.getJointId(n)], attr) for n in names], dtype=int
            )

        self.base_q = idx(self.base_joints, "idx_q")
        self.base_v = idx(self.base_joints, "idx_v")
        self.arm_q = idx(self.arm_joints, "idx_q")
        self.arm_v = idx(self.arm_joints, "idx_v")

        frame_names = [f.name for f in model.frames]
        if payload_frame not in frame_names:
            raise UnknownNameError("frame", payload_frame, frame_names)
        self.payload_frame = payload_frame
        self.payload_frame_id = model.getFrameId(payload_frame)
        frame = model.frames[self.payload_frame_id]
        self.payload_joint_id = int(frame.parentJoint)
        if self.payload_joint_id == 0:
            raise InvalidValueError(
                "payload_frame", payload_frame, "a frame carried by a moving joint"
            )
        self._payload_placement = frame.placement.copy()
        self._original_inertia = model.inertias[self.payload_joint_id].copy()
        self.payload = 0.0
        #: How the robot was made (``maxload.mount`` records what it locked and chose).
        self.metadata: dict = {}

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        payload_frame: str = "tool",
        base_joints: Sequence[str] = (),
        name: str | None = None,
    ) -> Robot:
        """Load a robot from a URDF file.

        Parameters
        ----------
        path
            URDF file.
        payload_frame
            Frame at which the payload sits (a link or a fixed joint's name).
        base_joints
            Joints of the base (redundant coordinates).
        name
            Label; defaults to the URDF's robot name.

        Raises
        ------
        RobotFileError
            Missing, malformed or unsafe file; unsupported joints.
        UnknownNameError
            A base joint or the payload frame does not exist (the message lists
            the names that do).
        """
        p = Path(path)
        xml = read_urdf_text(p)
        return cls.from_urdf_string(
            xml,
            payload_frame=payload_frame,
            base_joints=base_joints,
            name=name,
            urdf_path=p,
            source=str(p),
        )

    @classmethod
    def from_urdf_string(
        cls,
        xml: str,
        payload_frame: str = "tool",
        base_joints: Sequence[str] = (),
        name: str | None = None,
        urdf_path: Path | None = None,
        source: str = "<string>",
        inertia_check: str = "strict",
    ) -> Robot:
        """Load a robot from URDF text; see :meth:`from_urdf`.

        ``inertia_check`` is passed to
        :func:`~maxload.model.urdf_checks.check_urdf_tree`.
        """
        xml = check_urdf_xml(xml, source=source, inertia_check=inertia_check)
        model = build_pinocchio_model(xml, source)
        armature = joint_armatures(xml)
        if armature:
            values = np.array(model.armature, dtype=float)
            for joint, value in armature.items():
                if model.existJointName(joint):
                    jm = model.joints[model.getJointId(joint)]
                    values[jm.idx_v : jm.idx_v + jm.nv] = value
            model.armature = values
        return cls(
            model,
            payload_frame=payload_frame,
            base_joints=base_joints,
            urdf_xml=xml,
            urdf_path=urdf_path,
            name=name,
        )

    # --------------------------------------------------------------- properties
    @property
    def nq(self) -> int:
        """Number of configuration coordinates (= number of joints here)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity coordinates."""
        return int(self.model.nv)

    @property
    def n_base(self) -> int:
        """Number of base (redundant) coordinates."""
        return len(self.base_joints)

    @property
    def n_arm(self) -> int:
        """Number of arm (non-redundant) coordinates, ``m`` in the paper."""
        return len(self.arm_joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """All joint names in the order of ``q``."""
        return tuple(self.model.names)[1:]

    @property
    def frame_names(self) -> tuple[str, ...]:
        """All frame names."""
        return tuple(f.name for f in self.model.frames)

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity acceleration in the world frame, (3,) [m/s²]."""
        return np.array(self.model.gravity.linear, dtype=float)

    def set_gravity(self, g: Sequence[float]) -> None:
        """Set the gravity acceleration, (3,) [m/s²], e.g. ``(0, 0, -9.81)`` or zeros."""
        arr = np.asarray(g, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise InvalidValueError("gravity", g, "three finite numbers [m/s²]")
        self.model.gravity = pin.Motion(arr, np.zeros(3))

    # ------------------------------------------------------------------ payload
    def at_payload(self, mass: float) -> Robot:
        """This robot carrying a point mass at the payload frame, as a new object.

        The new robot has its own Pinocchio model and data: its payload joint's
        inertia is the *original* inertia plus the point mass.  ``self`` is left
        unchanged, so robots at different payloads can be evaluated interleaved.

        Parameters
        ----------
        mass
            Payload [kg], finite and ≥ 0.

        Returns
        -------
        Robot
            A robot whose :attr:`payload` is ``mass``.
        """
        m = check_payload(mass)
        other = self._clone()
        inertia = self._original_inertia.copy()
        if m > 0.0:
            point = pin.Inertia(m, self._payload_placement.translation.copy(), np.zeros((3, 3)))
            inertia = inertia + point
        other.model.inertias[other.payload_joint_id] = inertia
        other.data = other.model.createData()
        other.payload = m
        return other

    # ----------------------------------------------------------------- dynamics
    def _qv(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise InvalidValueError("q", q.shape, f"shape ({self.nq},)")
        if v is None:
            return q, np.zeros(self.nv)
        v = np.asarray(v, dtype=float)
        if v.shape != (self.nv,):
            raise InvalidValueError("v", v.shape, f"shape ({self.nv},)")
        return q, v

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q), (nv, nv) symmetric [kg, kg·m, kg·m²] (CRBA)."""
        q, _ = self._qv(q)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity terms C(q, v) + G(q), (nv,) [N or N·m]."""
        q, v = self._qv(q, v)
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity G(q), (nv,) [N or N·m]: the torque that holds q at rest."""
        q, _ = self._qv(q)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def _acc(self, a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        if a.shape != (self.nv,):
            raise InvalidValueError("a", a.shape, f"shape ({self.nv},)")
        return a

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics τ = M(q) a + C(q, v) + G(q), (nv,) [N or N·m]."""
        q, v = self._qv(q, v)
        return pin.rnea(self.model, self.data, q, v, self._acc(a)).copy()

    def rnea_derivatives(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Analytic derivatives of inverse dynamics.

        Returns
        -------
        dtau_dq, dtau_dv, M : (nv, nv) arrays
            ∂τ/∂q, ∂τ/∂v and ∂τ/∂a = M(q) (symmetric).
        """
        q, v = self._qv(q, v)
        dq, dv, M = pin.computeRNEADerivatives(self.model, self.data, q, v, self._acc(a))
        M = np.triu(M) + np.triu(M, 1).T
        return dq.copy(), dv.copy(), M

    def _frame_id(self, frame: str | None) -> int:
        if frame is None:
            return self.payload_frame_id
        if not self.model.existFrame(frame):
            raise UnknownNameError("frame", frame, self.frame_names)
        return int(self.model.getFrameId(frame))

    def frame_position(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """World position of a frame (default: the payload frame), (3,) [m]."""
        q, _ = self._qv(q)
        fid = self._frame_id(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).translation.copy()

    def frame_jacobian(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Linear-velocity Jacobian of a frame in world axes, (3, nv) [m/rad or 1]."""
        q, _ = self._qv(q)
        fid = self._frame_id(frame)
        J = pin.computeFrameJacobian(
            self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        # a one-column matrix comes back from the bindings as a 1-D array
        return np.reshape(J, (6, self.nv))[:3].copy()

    def neutral(self) -> np.ndarray:
        """The zero configuration, (nq,)."""
        return pin.neutral(self.model)

    def _clone(self) -> Robot:
        other = Robot(
            self.model.copy(),
            payload_frame=self.payload_frame,
            base_joints=self.base_joints,
            urdf_xml=self.urdf_xml,
            urdf_path=self.urdf_path,
            name=self.name,
        )
        other._original_inertia = self._original_inertia.copy()
        other.metadata = dict(self.metadata)
        return other

    def copy(self) -> Robot:
        """An independent copy (its own model and data) carrying the same payload."""
        return self.at_payload(self.payload)

    def with_armature(self, armature: float | Sequence[float]) -> Robot:
        """This robot with reflected motor inertias on its arm joints, as a new object.

        URDF has no element for a motor's rotor inertia J_r, which its gearbox of
        ratio N reflects onto the joint axis as J_r N² (Pinocchio's *armature*: added
        to the mass matrix's diagonal, and so to CRBA, RNEA and their derivatives).
        The values replace the arm joints' armature (base joints keep theirs) and are
        written into the robot's URDF text as ``<dynamics armature="...">``, so a
        result directory's stored URDF carries them.

        Parameters
        ----------
        armature
            One value for every arm joint, or one per arm joint in
            :attr:`arm_joints` order [kg·m² for revolute, kg for prismatic joints],
            each finite and ≥ 0.

        Raises
        ------
        InvalidValueError
            A negative or non-finite value, or a list of the wrong length.
        """
        from maxload.model.mount_base import with_armature

        expected = (
            f"a reflected inertia ≥ 0 [kg·m²], or a list of {self.n_arm} (one per arm joint: "
            f"{', '.join(self.arm_joints)})"
        )
        if isinstance(armature, bool):
            raise InvalidValueError("armature", armature, expected)
        if isinstance(armature, int | float | np.floating | np.integer):
            values = np.full(self.n_arm, float(armature))
        else:
            try:
                values = np.array([float(a) for a in armature], dtype=float)
            except (TypeError, ValueError):
                raise InvalidValueError("armature", armature, expected) from None
            if values.shape != (self.n_arm,) or any(isinstance(a, bool) for a in armature):
                raise InvalidValueError("armature", armature, expected)
        if not np.all(np.isfinite(values)) or np.any(values < 0.0):
            raise InvalidValueError("armature", armature, expected)
        other = self.copy()
        arm = np.array(other.model.armature, dtype=float)
        arm[self.arm_v] = values
        other.model.armature = arm
        other.data = other.model.createData()
        if other.urdf_xml:
            other.urdf_xml = with_armature(other.urdf_xml, self.arm_joints, values)
        other.metadata["armature"] = dict(zip(self.arm_joints, map(float, values), strict=True))
        return other

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, base={list(self.base_joints)}, arm={list(self.arm_joints)}, "
            f"payload_frame={self.payload_frame!r}, payload={self.payload:g} kg)"
        )


def load_robot(name: str) -> Robot:
    """Load a bundled robot by name (``"wheeled-2link"``, ``"puma-track"``).

    Raises
    ------
    UnknownNameError
        The name is not a bundled robot (the message lists those that are).
    """
    if name not in BUNDLED_ROBOTS:
        raise UnknownNameError("robot", name, BUNDLED_ROBOTS)
    filename, frame, base = BUNDLED_ROBOTS[name]
    return Robot.from_urdf(
        urdf_directory() / filename, payload_frame=frame, base_joints=base, name=name
    )

"""The prescribed base motion and redundancy resolution (paper §2.1, Eq. 1–6, 37–40).

:mod:`~maxload.base_motion.paths` holds the base paths (a quintic along a
line or a track, the differential drive with its nonholonomic heading);
:mod:`~maxload.base_motion.kinematics` the augmented Jacobian and the inverse
kinematics of tool boundary points.
"""

from maxload.base_motion.kinematics import (
    IKBranch,
    augmented_jacobian,
    full_configuration,
    inverse_kinematics,
    joint_accelerations,
    joint_velocities,
    wrap_angle,
)
from maxload.base_motion.paths import (
    BaseMotion,
    CallableBaseMotion,
    DifferentialDrive,
    NoBaseMotion,
    QuinticTrack,
    quintic,
)

__all__ = [
    "BaseMotion",
    "CallableBaseMotion",
    "DifferentialDrive",
    "IKBranch",
    "NoBaseMotion",
    "QuinticTrack",
    "augmented_jacobian",
    "full_configuration",
    "inverse_kinematics",
    "joint_accelerations",
    "joint_velocities",
    "quintic",
    "wrap_angle",
]

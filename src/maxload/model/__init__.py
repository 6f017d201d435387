"""The robot: Pinocchio model, base/arm split, point-mass payload, actuators, mounting.

:class:`~maxload.model.robot.Robot` wraps ``pin.Model``/``pin.Data``;
:class:`~maxload.model.actuators.DCMotorBounds` are the DC-motor torque lines
of Eq. 24; :func:`~maxload.model.mount.mount` puts an arm on one of our bases.
"""

from maxload.model.actuators import DCMotorBounds
from maxload.model.mount import mount
from maxload.model.robot import BUNDLED_ROBOTS, Robot, load_robot

__all__ = ["BUNDLED_ROBOTS", "DCMotorBounds", "Robot", "load_robot", "mount"]

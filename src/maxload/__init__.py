"""maxload — maximum load-carrying capacity of mobile manipulators.

The indirect optimal-control method of Korayem, Nikoobin & Azimirad,
*Maximum load carrying capacity of mobile manipulators: optimal control
approach*, Robotica 27 (2009) 147–159, on Pinocchio and scipy.
"""

from __future__ import annotations

import logging

from maxload.actuators import DCMotorBounds
from maxload.bvp import TPBVPResult, solve_tpbvp
from maxload.dynamics import ReducedDynamics
from maxload.errors import (
    InvalidValueError,
    MaxloadError,
    ResultFileError,
    RobotFileError,
    SingularConfigurationError,
    TaskError,
    UnknownNameError,
)
from maxload.mount import mount
from maxload.pmp import PMPProblem
from maxload.redundancy import (
    CallableBaseMotion,
    DifferentialDrive,
    NoBaseMotion,
    QuinticTrack,
)
from maxload.robot import BUNDLED_ROBOTS, Robot, load_robot
from maxload.search import MinTimeResult, PayloadResult, diagnose, max_payload, min_time
from maxload.task import Task, bundled_tasks, load_task
from maxload.verification import Verification, verify

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "BUNDLED_ROBOTS",
    "CallableBaseMotion",
    "DCMotorBounds",
    "DifferentialDrive",
    "InvalidValueError",
    "MaxloadError",
    "MinTimeResult",
    "NoBaseMotion",
    "PMPProblem",
    "PayloadResult",
    "QuinticTrack",
    "ReducedDynamics",
    "ResultFileError",
    "Robot",
    "RobotFileError",
    "SingularConfigurationError",
    "TPBVPResult",
    "Task",
    "TaskError",
    "UnknownNameError",
    "Verification",
    "__version__",
    "bundled_tasks",
    "diagnose",
    "load_robot",
    "load_task",
    "max_payload",
    "min_time",
    "mount",
    "solve_tpbvp",
    "verify",
]

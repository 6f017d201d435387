"""maxload — maximum load-carrying capacity of mobile manipulators.

The indirect optimal-control method of Korayem, Nikoobin & Azimirad,
*Maximum load carrying capacity of mobile manipulators: optimal control
approach*, Robotica 27 (2009) 147–159, on Pinocchio and scipy.
"""

from __future__ import annotations

import logging

from maxload._version import __version__
from maxload.base_motion import (
    CallableBaseMotion,
    DifferentialDrive,
    NoBaseMotion,
    QuinticTrack,
)
from maxload.direct import max_payload_direct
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
from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.model.actuators import DCMotorBounds
from maxload.model.mount import mount
from maxload.model.robot import BUNDLED_ROBOTS, Robot, load_robot
from maxload.results import SavedResult, load_result
from maxload.search.payload import MinTimeResult, PayloadResult, diagnose, max_payload, min_time
from maxload.study import SweepInterrupted, SweepResult, sweep
from maxload.task import Task, bundled_tasks, load_task
from maxload.trajectory import Trajectory
from maxload.verification import DirectVerification, Verification, verify, verify_direct

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "BUNDLED_ROBOTS",
    "CallableBaseMotion",
    "DCMotorBounds",
    "DifferentialDrive",
    "DirectVerification",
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
    "SavedResult",
    "SingularConfigurationError",
    "SweepInterrupted",
    "SweepResult",
    "TPBVPResult",
    "Task",
    "TaskError",
    "Trajectory",
    "UnknownNameError",
    "Verification",
    "__version__",
    "build_problem",
    "bundled_tasks",
    "diagnose",
    "load_result",
    "load_robot",
    "load_task",
    "max_payload",
    "max_payload_direct",
    "min_time",
    "mount",
    "solve_tpbvp",
    "sweep",
    "verify",
    "verify_direct",
]

"""maxload — maximum load-carrying capacity of mobile manipulators.

The indirect optimal-control method of Korayem, Nikoobin & Azimirad,
*Maximum load carrying capacity of mobile manipulators: optimal control
approach*, Robotica 27 (2009) 147–159, on Pinocchio and scipy.
"""

from __future__ import annotations

import logging

from maxload.errors import (
    InvalidValueError,
    MaxloadError,
    ResultFileError,
    RobotFileError,
    SingularConfigurationError,
    TaskError,
    UnknownNameError,
)
from maxload.robot import BUNDLED_ROBOTS, Robot, load_robot

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "BUNDLED_ROBOTS",
    "InvalidValueError",
    "MaxloadError",
    "ResultFileError",
    "Robot",
    "RobotFileError",
    "SingularConfigurationError",
    "TaskError",
    "UnknownNameError",
    "__version__",
    "load_robot",
]

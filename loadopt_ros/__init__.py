"""loadopt_ros: load-minimising joint configurations for robots in contact tasks.

The solver is a ROS-free library over pinocchio:

- ``model`` (RobotModel), ``statics`` (tau = G + J^T w and its derivatives), ``objectives``;
- ``task`` (LoadTask, the one place its fields are validated), ``manifold`` (task error, the
  admissible set, IK), ``constraints`` (c(q) >= 0 terms of the admissible set);
- ``search`` (the global search ``solve``), ``result`` (SolveResult, Status);
- ``taskfile`` (task files), ``robots`` (the shipped models).

Front ends: ``ros`` (the ROS 2 node; the only subpackage that imports rclpy), ``cli`` (the
``loadopt`` command) and ``solve_log`` (the MCAP log, replay and export).
"""

__version__ = "0.1.0"

from .exceptions import FrameNotFound, InvalidTask, JointNotFound, LoadoptError, ModelError
from .model import RobotModel
from .result import SolveResult, Status
from .search import DEFAULT, REFERENCE, SearchSettings, method_search, solve
from .statics import gravity_loads, joint_loads
from .task import LoadTask
from .taskfile import dump_task_file, load_task_file, task_from_dict, task_to_dict

__all__ = [
    "RobotModel",
    "LoadTask",
    "solve",
    "method_search",
    "SearchSettings",
    "DEFAULT",
    "REFERENCE",
    "SolveResult",
    "Status",
    "joint_loads",
    "gravity_loads",
    "load_task_file",
    "task_from_dict",
    "task_to_dict",
    "dump_task_file",
    "LoadoptError",
    "ModelError",
    "FrameNotFound",
    "JointNotFound",
    "InvalidTask",
    "__version__",
]

"""The follow mode as a ROS-free library (docs/online.md): keep the arm at its least-load posture
while the commanded TCP pose and the measured wrench change.

- ``settings``: FollowSettings (rate, velocity limits, gains, stream timeouts)
- ``streams``: the input streams as plain values and their conversion (pose frame, the
  force/torque sensor's sign and frame to the solver's wrench)
- ``descent``: the objective's least-squares model and the Levenberg-Marquardt load step
- ``follower``: one cycle (pose correction, load step in the null space, limits, branch check)
- ``session``: FollowSession (the stream checks, holding, the branch switch, the state)
- ``global_view``: the global solver in a background process, branch proposals
- ``replay``: a session's logged cycles run again (the same inputs give the same commands)
- ``simulate``: a position-controlled robot and input streams for tests, the benchmark and plots
"""

from .follower import Follower, Step
from .session import Cycle, CycleInputs, FollowSession, SessionState
from .settings import FollowSettings
from .streams import PoseInput, StreamError, WrenchInput, pose_in_base, tool_wrench

__all__ = [
    "Follower",
    "Step",
    "FollowSession",
    "Cycle",
    "CycleInputs",
    "SessionState",
    "FollowSettings",
    "PoseInput",
    "WrenchInput",
    "StreamError",
    "pose_in_base",
    "tool_wrench",
]

"""A Follow goal -> the session: the settings, the action's own model, the options as a LoadTask
(``conversions.follow_task``: the request conversion of the service, so every field means and is
checked the same).

The options' pose is the TCP pose at the latest joint_states (the first target until
``target_pose`` arrives; it only builds the task's constraints) and their wrench is zero: both
come from the streams each cycle.
"""

from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

import numpy as np

from ..exceptions import InvalidTask
from ..online import FollowSession, FollowSettings
from ..online.settings import MAX_RATE_HZ
from . import conversions
from .model_source import build_serving_model

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask
    from .serving import ServingState

# ``action`` below: the FollowAction (follow_action.py imports this module: Any, not imported);
# ``goal``: a loadopt_interfaces Follow goal message (generated, untyped)

MAX_VELOCITY_VALUES = 256


def follow_model(action: Any, state: "ServingState") -> "RobotModel":
    """The action's own RobotModel for the state's model (built once per model id: its pinocchio
    Data is never the solver pool's)."""
    serving = state.serving
    assert serving is not None  # a follow goal is accepted with a model only
    model = action._models.get(serving.model_id)
    if model is None:
        node = action.node
        built = build_serving_model(
            dict(state.values), node._topic_description, 0, topic_semantic=node._topic_semantic
        )
        model = built.model
        action._models = {serving.model_id: model}
    return model


def _goal_number(
    goal: Any, name: str, lo: float, hi: float, zero_means: Optional[float] = None
) -> float:
    """The goal's field ``name`` as a float within [lo, hi] (``zero_means`` replaces 0);
    InvalidTask naming the field for NaN or a value out of range."""
    v = float(getattr(goal, name))
    if v == 0.0 and zero_means is not None:
        return float(zero_means)
    if not np.isfinite(v) or not lo <= v <= hi:
        unset = "" if zero_means is None else ", or 0 for the default"
        raise InvalidTask(f"{name} is {v}: must be within [{lo:g}, {hi:g}]{unset}")
    return v


def _goal_limits(goal: Any, name: str) -> Optional[List[float]]:
    values = list(getattr(goal, name))
    if len(values) > MAX_VELOCITY_VALUES:
        raise InvalidTask(f"{name} has {len(values)} values: at most {MAX_VELOCITY_VALUES}")
    return values or None


def settings_for_goal(goal: Any, values: Dict[str, Any]) -> FollowSettings:
    """The goal's FollowSettings: every number bounded as docs/online.md says, NaN refused with
    the field named (InvalidTask)."""
    rate = _goal_number(goal, "rate_hz", 1.0, MAX_RATE_HZ, values["follow_rate_hz"])
    scale = goal.velocity_scale
    if not np.isfinite(scale) or not 0.0 < scale <= 1.0:
        raise InvalidTask(f"velocity_scale is {scale}: must be within (0, 1]")
    return FollowSettings(
        rate_hz=rate,
        velocity_limits=_goal_limits(goal, "velocity_limits"),
        velocity_scale=float(scale),
        acceleration_limits=_goal_limits(goal, "acceleration_limits"),
        joint_states_timeout=float(values["follow_joint_states_timeout"]),
        wrench_timeout=float(values["follow_wrench_timeout"]),
        pose_timeout=float(values["follow_pose_timeout"]),
    )


def proposal_threshold(goal: Any, values: Dict[str, Any]) -> float:
    """The goal's proposal_threshold in [0, 1] (0: the follow_proposal_threshold parameter)."""
    default = values["follow_proposal_threshold"]
    return _goal_number(goal, "proposal_threshold", 0.0, 1.0, default)


def session_for_goal(
    action: Any, goal: Any, state: "ServingState"
) -> Tuple[FollowSession, "RobotModel", "LoadTask"]:
    """(FollowSession, model, options LoadTask) of a goal; InvalidTask naming a bad option. The
    goal's settings first, then its options (``conversions.follow_task``: one visit each)."""
    if goal.duration < 0 or not np.isfinite(goal.duration):
        raise InvalidTask(f"duration is {goal.duration}: must be >= 0 s (0 = until cancelled)")
    values = state.values
    settings = settings_for_goal(goal, values)
    if goal.global_view:
        proposal_threshold(goal, values)
    model = follow_model(action, state)
    msg, _ = action.node.latest_joint_state()
    task = conversions.follow_task(goal, model, msg, state)
    session = FollowSession(model, task, settings, measured_wrench=not goal.wrench_is_exerted)
    return session, model, task

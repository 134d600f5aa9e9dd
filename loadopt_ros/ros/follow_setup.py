"""A Follow goal -> the session: the settings (``online.settings.settings_for_goal``), the action's
own model, the options as a LoadTask (``conversions.follow_task``: the request conversion of the
service, so every field means and is checked the same).

The options' pose is the TCP pose at the latest joint_states (the first target until
``target_pose`` arrives; it only builds the task's constraints) and their wrench is zero: both
come from the streams each cycle.
"""

from typing import TYPE_CHECKING, Any, Dict, Tuple

import numpy as np

from ..exceptions import InvalidTask
from ..online import FollowSession
from ..online.settings import goal_number, settings_for_goal
from . import conversions
from .model_source import build_serving_model

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask
    from .serving import ServingState

# ``action`` below: the FollowAction (follow_action.py imports this module: Any, not imported);
# ``goal``: a loadopt_interfaces Follow goal message (generated, untyped)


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


def proposal_threshold(goal: Any, values: Dict[str, Any]) -> float:
    """The goal's proposal_threshold in [0, 1] (0: the follow_proposal_threshold parameter)."""
    default = values["follow_proposal_threshold"]
    return goal_number(goal, "proposal_threshold", 0.0, 1.0, default)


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

"""The Follow goal's side of the solve log (solve_log/follow_log.py): the session record at the
start, every ``follow_log_every``-th cycle with its status, every proposal."""

import os
import uuid
from dataclasses import asdict
from typing import Any, Dict, Tuple

from rclpy.node import Node

from ..model import RobotModel
from ..online.global_view import Proposal
from ..online.session import Cycle, CycleInputs, FollowSession
from ..task import LoadTask

from ..online.replay import inputs_to_dict
from ..solve_log.follow_log import PROPOSAL_TYPE, STATUS_TYPE, FollowLogWriter, session_inputs
from .serving import ServingState


class FollowLogger:
    def __init__(
        self,
        state: ServingState,
        goal: Any,
        session: FollowSession,
        model: RobotModel,
        options: LoadTask,
        node: Node,
    ) -> None:
        self.every = int(state.values["follow_log_every"])
        self.id = uuid.UUID(bytes=os.urandom(16)).hex[:12]
        self.names = list(model.joint_names)
        assert state.log is not None and state.serving is not None  # a logged follow goal
        self.w = FollowLogWriter(state.log.log, state.serving.model_id)
        settings = asdict(session.settings)
        settings["measured_wrench"] = session.measured_wrench
        self.w.record(
            self.id, "session", 0, settings, session_inputs(model, options), None, False, ""
        )

    def wants(self, k: int) -> bool:
        """Whether cycle k is logged (every ``follow_log_every``-th, the first included)."""
        return (k - 1) % self.every == 0

    def cycle(
        self, k: int, state_before: Dict[str, Any], inp: CycleInputs, c: Cycle, status_msg: Any
    ) -> None:
        if not self.wants(k):
            return
        self.w.record(
            self.id,
            "cycle",
            k,
            state_before,
            inputs_to_dict(inp),
            None if c.q is None else [float(v) for v in c.q],
            c.held,
            c.reason,
        )
        self.w.put("status", STATUS_TYPE, status_msg)

    def proposal(self, prop: Proposal, switching: bool) -> None:
        self.w.put(
            "proposal",
            PROPOSAL_TYPE,
            {
                "joint_names": self.names,
                "positions": [float(v) for v in prop.q],
                "cost": prop.cost,
                "current_cost": prop.current_cost,
                "gain": prop.gain,
                "distance": prop.distance,
                "switching": bool(switching),
            },
        )

    def close(self) -> Tuple[bool, str]:
        return self.w.close()

"""A follow session's cycles as plain records, and their replay: the same inputs give the same
commands.

A ``cycle_record`` holds everything one cycle depends on (the session state before it and its
``CycleInputs``) and what it commanded. The MCAP log keeps one every ``log_every`` cycles
(solve_log/follow_log.py); ``replay`` restores each record's state, runs the cycle again on a
fresh session of the same model, options and settings, and compares the commands (bit for bit
by default: the cycle is deterministic, numpy and pinocchio on one machine give the same bits).
"""

from typing import TYPE_CHECKING, Any, Dict, List, NamedTuple, Sequence

import numpy as np

from .session import Cycle, CycleInputs, FollowSession
from .settings import FollowSettings
from .streams import PoseInput, WrenchInput

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask

Record = Dict[str, Any]  # plain values (JSON-able): a cycle record, a state, inputs


def cycle_record(state_before: Record, inp: CycleInputs, cycle: Cycle) -> Record:
    """One cycle as plain values (JSON-able)."""
    return {
        "state": state_before,
        "inputs": inputs_to_dict(inp),
        "command": None if cycle.q is None else [float(v) for v in cycle.q],
        "held": bool(cycle.held),
        "reason": cycle.reason,
    }


def inputs_to_dict(inp: CycleInputs) -> Record:
    return {
        "t": float(inp.t),
        "joint_names": list(inp.joint_names),
        "joint_positions": [float(v) for v in inp.joint_positions],
        "joint_time": float(inp.joint_time),
        "pose": None if inp.pose is None else list(inp.pose._asdict().values()),
        "wrench": None if inp.wrench is None else list(inp.wrench._asdict().values()),
    }


def inputs_from_dict(d: Record) -> CycleInputs:
    pose = d.get("pose")
    wrench = d.get("wrench")
    return CycleInputs(
        float(d["t"]),
        tuple(d["joint_names"]),
        tuple(d["joint_positions"]),
        float(d["joint_time"]),
        None if pose is None else PoseInput(pose[0], tuple(pose[1]), tuple(pose[2]), pose[3]),
        None
        if wrench is None
        else WrenchInput(wrench[0], tuple(wrench[1]), tuple(wrench[2]), wrench[3]),
    )


class ReplayResult(NamedTuple):
    cycles: int  # records replayed
    mismatches: List[int]  # indices of records whose command differs
    max_difference: float  # rad | m, largest |command - logged| (0 if none)


def replay(
    model: "RobotModel",
    options: "LoadTask",
    settings: FollowSettings,
    records: Sequence[Record],
    measured_wrench: bool = True,
    tolerance: float = 0.0,
) -> ReplayResult:
    """Run every record's cycle again (see the module docstring); ``tolerance`` rad | m."""
    session = FollowSession(model, options, settings, measured_wrench)
    bad: List[int] = []
    worst = 0.0
    for i, rec in enumerate(records):
        session.restore(dict(rec["state"]))
        c = session.cycle(inputs_from_dict(rec["inputs"]))
        logged = rec["command"]
        if (c.q is None) != (logged is None):
            bad.append(i)
            continue
        if c.q is None:
            continue
        diff = float(np.max(np.abs(np.asarray(c.q) - np.asarray(logged))))
        worst = max(worst, diff)
        if diff > tolerance or bool(c.held) != bool(rec["held"]):
            bad.append(i)
    return ReplayResult(len(records), bad, worst)

"""The data of a follow session's cycles: what one cycle sees (``CycleInputs``), what it gives
(``Cycle``) and what the session keeps between cycles (``SessionState``, plain lists so that it
is copied, logged and restored as it is). Units: rad | m, s, N | N m.
"""

from dataclasses import dataclass
from typing import List, NamedTuple, Optional

import numpy as np

from .streams import PoseInput, WrenchInput


class CycleInputs(NamedTuple):
    """What one cycle sees (times in s on the session's clock)."""

    t: float
    joint_names: tuple = ()
    joint_positions: tuple = ()
    joint_time: float = float("nan")  # when the positions were true (the node: the header stamp)
    pose: Optional[PoseInput] = None
    wrench: Optional[WrenchInput] = None


@dataclass
class SessionState:
    """The session's memory between cycles (rad | m, s)."""

    q_ref: Optional[List[float]] = None  # last command
    d_prev: Optional[List[float]] = None  # last command step (rad | m per cycle)
    # the commanded pose of the last cycle (m, quaternion xyzw)
    target: Optional[List[float]] = None
    stall_best: float = float("inf")  # the smallest pose error since the target came
    stall_since: float = 0.0
    unreachable: str = ""  # why the current target is unreachable ("" while it is not)
    cycles: int = 0
    held: int = 0  # cycles that held
    switch_target: Optional[List[float]] = None
    switch_best: float = float("inf")
    switch_since: float = 0.0


class Cycle(NamedTuple):
    """One cycle's command and status (units as ``follower.Step``)."""

    q: Optional[np.ndarray]  # the command (None: nothing to command yet)
    held: bool
    reason: str  # why it held, or what else to know ("" when nothing)
    mode: str  # "follow" | "hold" | "switch" | "wait"
    cost: float
    at_optimum: bool
    active: str
    position_error: float
    rotation_error: float
    overloaded: tuple
    tracking_error: float  # max |q_measured - q_ref| (rad | m)
    wrench: Optional[np.ndarray]  # the solver's w used (N, N m)
    tau: Optional[np.ndarray]
    compute_time: float  # s of this cycle's computation, wall clock (not part of replay)
    cpu_time: float = 0.0  # s of CPU time of the cycle's thread (what a loaded machine hides)

"""The global view of a follow session: the global solver (``loadopt_ros.solve``) on the current
task in a background process, and the branch proposals it gives.

The follow cycle only walks downhill on its own self-motion branch. ``GlobalView`` solves the
session's current task (the latest commanded pose and wrench, the session's options, the current
configuration as the start) again and again in one worker process (spawned, so that the cycle's
process keeps its interpreter to itself: a solve never delays a cycle through the GIL). When the
global answer is better than the configuration the cycle holds by more than ``threshold``
(relative gain (c_now - c_global) / |c_now|) and lies more than ``min_distance`` (rad | m, the
largest joint difference) away, ``poll`` returns a ``Proposal``. What to do with it is the
session's choice (session.py ``switch_to``; only when the user enables it).

A solve takes up to ``BUDGET`` s; by the time it ends the pose and the wrench may have moved.
``recheck`` therefore evaluates a proposal again against the task NOW (the follower's current
target, the cycle's wrench, the held configuration's cost at that wrench) before it is published
or switched to: its pose error must be within ``POSE_POSITION`` m / ``POSE_ROTATION`` rad of the
current target and its gain at the current wrench must still exceed the threshold; else it is
dropped as stale (the reason says which).
"""

import multiprocessing
import time
from concurrent.futures import Future, ProcessPoolExecutor
from typing import TYPE_CHECKING, Any, Dict, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..arrays import ArrayLike

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask
    from .follower import Follower

# a background solve's answer: (q or None, cost, status, message, solve time s)
Answer = Tuple[Optional[np.ndarray], float, int, str, float]

_MODEL: Optional["RobotModel"] = None  # the worker process's model (_init)
BUDGET = 5.0  # s per background solve (it delays no cycle; a better answer is worth waiting for)
POSE_POSITION = 1e-3  # m: a proposal farther off the current target is stale
POSE_ROTATION = 1e-2  # rad


class Proposal(NamedTuple):
    """A better configuration found by the global solver (rad | m; objective units)."""

    q: np.ndarray
    cost: float  # at q
    current_cost: float  # what the cycle held when the result came
    gain: float  # (current_cost - cost) / |current_cost|
    distance: float  # max |q - q_now| (rad | m)
    solve_time: float  # s
    message: str


def _init(
    robot: Dict[str, Any], effort_limits: ArrayLike, position_limits: Sequence[ArrayLike]
) -> None:
    global _MODEL
    from ..taskfile import robot_from_dict

    model, _ = robot_from_dict(robot)
    model.effort_limit = np.asarray(effort_limits, dtype=float)
    model.lower, model.upper = (np.asarray(v, dtype=float) for v in position_limits)
    _MODEL = model


def _solve(task: "LoadTask") -> Answer:
    from ..search import solve

    assert _MODEL is not None, "the worker's initializer (_init) sets the model"
    res = solve(_MODEL, task)
    q = None if res.q is None else np.asarray(res.q, dtype=float)
    return q, float(res.cost), int(res.status), res.message, float(res.solve_time)


def robot_dict(model: "RobotModel") -> Dict[str, Any]:
    """The task-file ``robot`` mapping of a model (URDF and SRDF inline)."""
    from ..taskfile import task_to_dict
    from ..task import LoadTask

    probe = LoadTask(
        position=np.zeros(3), orientation=np.array([0.0, 0.0, 0.0, 1.0]), wrench=np.zeros(6)
    )
    return task_to_dict(model, probe)["robot"]


class GlobalView:
    """One worker process solving the follow session's task in the background."""

    def __init__(
        self,
        model: "RobotModel",
        threshold: float = 0.05,
        min_distance: float = 0.05,
        budget: float = BUDGET,
    ) -> None:
        self.threshold, self.min_distance = float(threshold), float(min_distance)
        self.budget = float(budget)
        ctx = multiprocessing.get_context("spawn")
        self._pool = ProcessPoolExecutor(
            1,
            mp_context=ctx,
            initializer=_init,
            initargs=(robot_dict(model), model.effort_limit, (model.lower, model.upper)),
        )
        self._future: Optional["Future[Answer]"] = None
        self._submitted = 0.0
        self.solves = 0

    @property
    def busy(self) -> bool:
        return self._future is not None and not self._future.done()

    def submit(self, task: "LoadTask") -> bool:
        """Start a global solve of ``task`` (a LoadTask; its time budget replaced by ``budget``
        s) unless one runs; True if started."""
        if self._future is not None:
            return False
        from dataclasses import replace

        self._future = self._pool.submit(_solve, replace(task, time_budget=self.budget))
        self._submitted = time.monotonic()
        return True

    def poll(self, q_now: ArrayLike, current_cost: float) -> Optional[Proposal]:
        """The finished solve's proposal (None while it runs, when it is not better by the
        threshold, or too close to q_now); the next ``submit`` may start afterwards."""
        fut = self._future
        if fut is None or not fut.done():
            return None
        self._future = None
        self.solves += 1
        try:
            q, cost, status, message, solve_time = fut.result()
        except Exception:  # noqa: BLE001 - a failed background solve proposes nothing
            return None
        return proposal(
            q, cost, q_now, current_cost, self.threshold, self.min_distance, solve_time, message
        )

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def proposal(
    q: Optional[ArrayLike],
    cost: float,
    q_now: ArrayLike,
    current_cost: float,
    threshold: float,
    min_distance: float,
    solve_time: float = 0.0,
    message: str = "",
) -> Optional[Proposal]:
    """The ``Proposal`` of a global answer (q, cost) against the held (q_now, current_cost), or
    None (no answer, not better by ``threshold``, or within ``min_distance``)."""
    if q is None or not np.isfinite(cost) or not np.isfinite(current_cost):
        return None
    gain = (current_cost - cost) / max(abs(current_cost), 1e-12)
    dist = float(np.max(np.abs(np.asarray(q) - np.asarray(q_now))))
    if gain <= threshold or dist <= min_distance:
        return None
    return Proposal(
        np.asarray(q, dtype=float),
        float(cost),
        float(current_cost),
        float(gain),
        dist,
        float(solve_time),
        message,
    )


def recheck(
    prop: Proposal, follower: "Follower", q_now: ArrayLike, wrench: ArrayLike, threshold: float
) -> Tuple[Optional[Proposal], str]:
    """(the proposal with its costs and gain at the current task, "") or (None, why it is stale):
    the module docstring's test, with ``follower`` holding the current target, w the solver's
    wrench (N, N m) now and q_now the configuration the cycle holds."""
    from .. import objectives

    man, model = follower.man, follower.model
    e, _, J = man.error_jacobian(np.asarray(prop.q, dtype=float))
    f = man.fixed
    pos = float(np.linalg.norm(e[[k for k in f if k < 3]])) if f.size else 0.0
    rot = float(np.linalg.norm(e[[k for k in f if k >= 3]])) if f.size else 0.0
    if pos > POSE_POSITION or rot > POSE_ROTATION:
        return None, (
            f"proposal dropped: solved for an earlier target, {pos:.3g} m / {rot:.3g} rad off "
            "the current one"
        )

    def cost(q: np.ndarray, J_q: np.ndarray) -> float:
        import pinocchio as pin

        qp = q if model.plain_layout else model.to_pinocchio(q)
        G = pin.computeGeneralizedGravity(model.pin_model, model.data, qp)
        w = np.asarray(wrench, dtype=float)
        return float(
            objectives.cost(follower.objective, G, w.dot(J_q), follower.weights, follower.tau_max)
        )

    c_prop = cost(np.asarray(prop.q, dtype=float), J)
    c_now = cost(np.asarray(q_now, dtype=float), man.error_jacobian(np.asarray(q_now))[2])
    fresh = proposal(prop.q, c_prop, q_now, c_now, threshold, 0.0, prop.solve_time, prop.message)
    if fresh is None:
        return None, (
            f"proposal dropped: at the current wrench it costs {c_prop:.4g} against "
            f"{c_now:.4g} now (gain below {threshold:g})"
        )
    return fresh._replace(distance=prop.distance), ""

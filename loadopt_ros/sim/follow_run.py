"""Run (c) without DDS: the follow mode's session (``online.FollowSession``) in lockstep with
the MuJoCo robot (``live.LiveRobot``) while the force ramps and turns (docs/sim.md "Run (c)").

Every follow cycle (``rate_hz``): the session gets MuJoCo's joint positions, the task's pose
and the F/T reading (the environment's wrench on the tool, frame "": base axes about the TCP,
as the ROS robot publishes it); its command is the simulated robot's joint reference for the
next 1 / rate_hz s of MuJoCo. Over the first ``ramp_fraction`` of ``duration`` the force loop's
target ramps from ``start_fraction`` x the scenario's force to the force and the surface turns
by ``turn`` (rad, about ``turn_axis``, base axes, default ``live.default_turn_axis``; through
the tip's centre at the task pose: the face stays under the tip, its normal and so the
contact force turn); then both stay. The session's clock is the simulation's: nothing depends
on the machine's speed or load.

Reference (a'): the start posture pressing the final (turned, full) force, measured the same
way. Predicted: ``statics.joint_loads`` at the last command with the final task wrench, and
SLSQP's local optimum from the start there (``search.refine``: an optimum of the start's
self-motion branch, docs/online.md; the follow mode's descent may reach another one) and the
global answer (``search.solve``: what the service answers).

    python -m loadopt_ros.sim.follow_run [SCENARIO ...] [--turn-deg 20]  # or: loadopt sim --follow
"""

import argparse
import sys
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from ..statics import joint_loads
from .live import LiveRobot, default_turn_axis
from .scenarios import SCENARIOS, scenario_task


@dataclass
class FollowRun:
    """What run (c) measured (arrays over the free joints, model order; N m | N)."""

    scenario: str
    joint_names: List[str]
    effort: np.ndarray
    torque_start: np.ndarray  # (a'): the start posture pressing the final wrench, MuJoCo
    torque_follow: np.ndarray  # (c): at the end of the follow run, MuJoCo
    predicted_follow: np.ndarray  # joint_loads at the last command, final wrench
    predicted_branch: np.ndarray  # joint_loads at SLSQP's local optimum from the start
    predicted_global: np.ndarray  # joint_loads at the service's answer
    wrench_final: np.ndarray  # the task convention's w (N, N m) at the end
    force_measured: float  # N, |F| of the F/T reading at the end (mean)
    wrench_measured: np.ndarray  # N, N m: the F/T reading's mean at the end, as the tool's push
    turn: float  # rad
    duration: float  # s
    cycles: int
    held: int
    modes: Dict[str, int] = field(default_factory=dict)
    last_reason: str = ""
    max_pose_error: float = 0.0  # m, the session's held pose error, largest after the first 1 s
    distance_to_global: float = 0.0  # rad | m, max |q_last - q_service|


def _ramp(t: float, duration: float, fraction: float) -> float:
    return min(1.0, t / (fraction * duration))


def _press_steady(robot: LiveRobot, seconds: float, average: float) -> tuple:
    """Advance ``seconds`` in 1 ms steps; the means of the efforts and the wrench over the last
    ``average`` s."""
    n = robot.model.nq
    steps = int(round(seconds / robot.settings.timestep))
    window = int(round(average / robot.settings.timestep))
    tau, wr = [], []
    for k in range(steps):
        robot.advance(robot.settings.timestep)
        if k >= steps - window:
            tau.append(robot.joint_state()[3][:n])
            wr.append(robot.sensor_wrench())
    return np.mean(tau, axis=0), np.mean(wr, axis=0)


def _start_press(scenario: str, turn: float, axis: np.ndarray) -> np.ndarray:
    """(a'): the start posture presses the final wrench (the surface turned by ``turn``)."""
    robot = LiveRobot(scenario)
    robot.tilt_surface(turn, axis)
    robot.set_force(SCENARIOS[scenario].force)
    return _press_steady(robot, 4.0, 0.3)[0]


def run_follow(
    scenario: str,
    duration: float = 8.0,
    turn: float = np.deg2rad(20.0),
    turn_axis=None,
    rate_hz: float = 100.0,
    start_fraction: float = 0.25,
    ramp_fraction: float = 0.5,
    solve_budget: float = 10.0,
) -> FollowRun:
    """Run (c) of ``scenario`` (module docstring); ``solve_budget`` (s): the global solve's."""
    from ..online import FollowSession, FollowSettings
    from ..online.session import CycleInputs
    from ..online.streams import PoseInput, WrenchInput
    from ..task import LoadTask

    sc, model, task = scenario_task(scenario)
    axis = default_turn_axis(sc.direction) if turn_axis is None else np.asarray(turn_axis, float)
    robot = LiveRobot(scenario)
    robot.set_force(start_fraction * sc.force)
    _press_steady(robot, 2.0, 0.1)  # approach and the first press, in the start posture
    opts = LoadTask(position=task.position, orientation=task.orientation, wrench=np.zeros(6))
    session = FollowSession(model, opts, FollowSettings(rate_hz=rate_hz))
    dt = 1.0 / rate_hz
    pose = PoseInput("", tuple(task.position), tuple(task.orientation), 0.0)
    modes: Dict[str, int] = {}
    pe, reason, q_cmd = [], "", np.asarray(task.q_init, dtype=float)
    for k in range(int(round(duration * rate_hz))):
        t = k * dt
        x = _ramp(t, duration, ramp_fraction)
        robot.set_force(sc.force * (start_fraction + (1 - start_fraction) * x))
        robot.tilt_surface(x * turn, axis)
        w = robot.sensor_wrench()
        q = robot.joint_state()[1][: model.nq]
        inp = CycleInputs(
            t, tuple(model.joint_names), tuple(q.tolist()), t, pose._replace(time=t),
            WrenchInput("", tuple(w[:3]), tuple(w[3:]), t),
        )  # fmt: skip
        c = session.cycle(inp)
        modes[c.mode] = modes.get(c.mode, 0) + 1
        if c.held and c.reason:
            reason = c.reason
        if t >= 1.0:
            pe.append(c.position_error)
        if c.q is not None:
            q_cmd = np.asarray(c.q, dtype=float)
            robot.command_positions(q_cmd)
        robot.advance(dt)
    tau_c, w_env = _press_steady(robot, 1.0, 0.3)  # the last command held: steady contact
    st = session.state()
    return _result(scenario, model, task, robot, q_cmd, tau_c, w_env, turn, axis, st, modes,
                   reason, pe, duration, solve_budget)  # fmt: skip


def _result(scenario, model, task, robot, q_cmd, tau_c, w_env, turn, axis, st, modes, reason, pe,
            duration, budget):  # fmt: skip
    from ..search import solve
    from ..search.problem import Problem
    from ..search.refine import refine
    from ..task import LoadTask

    sc = SCENARIOS[scenario]
    d = robot.loop.d_base
    w_final = np.r_[sc.force * d, 0.0, 0.0, 0.0]  # the task convention: the tool's push
    final = LoadTask(position=task.position, orientation=task.orientation, wrench=w_final,
                     q_init=np.asarray(task.q_init), time_budget=budget)  # fmt: skip
    branch = refine(Problem(model, final, time.perf_counter() + 60), final.q_init, maxiter=300)
    glob = solve(model, final)
    return FollowRun(
        scenario=scenario,
        joint_names=list(model.joint_names),
        effort=np.asarray(model.effort_limit, dtype=float),
        torque_start=_start_press(scenario, turn, axis),
        torque_follow=tau_c,
        predicted_follow=joint_loads(model, q_cmd, w_final),
        predicted_branch=joint_loads(model, branch.q, w_final),
        predicted_global=joint_loads(model, glob.q, w_final),
        wrench_final=w_final,
        force_measured=float(np.linalg.norm(w_env[:3])),
        wrench_measured=-np.asarray(w_env, dtype=float),
        turn=float(turn),
        duration=float(duration),
        cycles=int(st["cycles"]),
        held=int(st["held"]),
        modes=modes,
        last_reason=reason,
        max_pose_error=float(np.nanmax(pe)) if pe else float("nan"),
        distance_to_global=float(np.max(np.abs(q_cmd - glob.q))),
    )


def worst_agreement(r: FollowRun) -> float:
    """The largest |tau_MuJoCo - tau_predicted| / effort of (c) (fraction)."""
    return float(np.max(np.abs(r.torque_follow - r.predicted_follow) / r.effort))


def _pct(a: np.ndarray, b: np.ndarray) -> float:
    ra, rb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    return 100.0 * (ra - rb) / ra


def markdown(r: FollowRun) -> str:
    """The run's table (per joint) and summary line."""
    sc = SCENARIOS[r.scenario]
    rows = [
        f"**{r.scenario}** (c): {sc.force:g} N, ramped from a quarter and turned "
        f"{np.rad2deg(r.turn):.0f}° in the first half of {r.duration:g} s; final push (base axes) "
        f"[{r.wrench_final[0]:.2f}, {r.wrench_final[1]:.2f}, {r.wrench_final[2]:.2f}] N.",
        "",
        "| joint | limit | (a') tau | (c) tau | (c) util | reduction | (c) MuJoCo - predicted "
        "| SLSQP from the start | service's answer |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for i, j in enumerate(r.joint_names):
        a, c, lim = r.torque_start[i], r.torque_follow[i], r.effort[i]
        rows.append(
            f"| {j} | {lim:g} | {a:.3f} | {c:.3f} | {100 * abs(c) / lim:.1f} % | "
            f"{abs(a) - abs(c):+.3f} | {100 * (c - r.predicted_follow[i]) / lim:+.3f} % | "
            f"{r.predicted_branch[i]:.3f} | {r.predicted_global[i]:.3f} |"
        )
    worst = worst_agreement(r)
    modes = ", ".join(f"{k} {v}" for k, v in sorted(r.modes.items()))
    rows += [
        "",
        f"rms of MuJoCo's torques: (a') {np.linalg.norm(r.torque_start):.3f}, (c) "
        f"{np.linalg.norm(r.torque_follow):.3f}: measured reduction "
        f"{_pct(r.torque_start, r.torque_follow):.1f} % (SLSQP from the start "
        f"{_pct(r.torque_start, r.predicted_branch):.1f} %, the service's answer "
        f"{_pct(r.torque_start, r.predicted_global):.1f} %). Worst |MuJoCo - predicted|: "
        f"{100 * worst:.2f} % of the joint's limit. F/T at the end {r.force_measured:.2f} N. "
        f"Cycles {r.cycles} (modes: {modes}; {r.held} held"
        + (f", last reason: {r.last_reason}" if r.last_reason else "")
        + f"); largest pose error after 1 s {1e3 * r.max_pose_error:.2f} mm; the last command "
        f"is {r.distance_to_global:.2f} rad | m from the service's answer.",
    ]
    return "\n".join(rows) + "\n"


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", default=list(SCENARIOS), help="sim scenarios")
    ap.add_argument("--turn-deg", type=float, default=20.0, help="the force's turn, degrees")
    args = ap.parse_args(argv)
    bad = [s for s in args.scenarios if s not in SCENARIOS]
    if bad or not (0 <= abs(args.turn_deg) <= 60):
        print(f"follow_run: bad scenario {bad} or --turn-deg {args.turn_deg} (|.| <= 60)",
              file=sys.stderr)  # fmt: skip
        return 2
    parts = [markdown(run_follow(s, turn=np.deg2rad(args.turn_deg))) for s in args.scenarios]
    text = "\n".join(parts)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

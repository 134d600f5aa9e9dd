#!/usr/bin/env python3
"""Record the follow cycles of three fixed scenarios into test/data/follow_trace.json.gz.

    source env.sh && python scripts/record_follow_trace.py [--out test/data/follow_trace.json.gz]

Each scenario is a ``FollowSession`` on the shipped yumi_right (with its SRDF: self-collision
on, margin 0.01 m) run cycle by cycle on an ideal position-controlled robot (the joint_states of
a cycle are the previous command); every cycle is kept as a ``replay.cycle_record`` (the session
state before it, its inputs, its command):

- ``rms_line_ramp``: objective rms, the pose fully held; the sensor force ramps from 0 to 20 N
  (tool z) over 1 s while the pose moves 0.08 m along a line, then jumps 0.05 m (the
  velocity and acceleration limits cut the command), 300 cycles.
- ``max_joint_limit``: objective max, from a start 0.06 rad inside joint 4's upper limit; the
  pose moves 0.15 m in the direction that drives the arm into that limit (the active set of
  the pose correction and the limit rows bind), a constant 10 N force, 200 cycles.
- ``force_free_rz_switch``: objective force, rz free; a constant 15 N force, a branch switch
  towards a configuration 0.3 rad off along the self-motion from cycle 20 (objective
  ``target``; 0.3 rad along a self-motion direction at the start), 150 cycles.

test/test_online_trace.py replays every record with today's code and compares the commands
within 1e-12 rad | m. Re-record only when a change of the follow cycle alters its results on
purpose (a speed-up must not: that is what the fixture checks).
"""

import argparse
import gzip
import json
import re
import sys
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from loadopt_ros import robots  # noqa: E402
from loadopt_ros.model import RobotModel  # noqa: E402
from loadopt_ros.online import CycleInputs, FollowSession, FollowSettings  # noqa: E402
from loadopt_ros.online import PoseInput, WrenchInput  # noqa: E402
from loadopt_ros.online.replay import cycle_record  # noqa: E402
from loadopt_ros.task import LoadTask  # noqa: E402

OUT = REPO / "test" / "data" / "follow_trace.json.gz"
Q0 = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])  # rad
DT = 0.01  # s


def model() -> RobotModel:
    """The shipped yumi_right with its SRDF (self-collision pairs)."""
    info = robots.model_info("yumi_right")
    return RobotModel.from_urdf(
        str(info.urdf_path),
        info.tcp_frame,
        info.base_frame,
        info.locked_joints,
        srdf=str(info.urdf_path.with_suffix(".srdf")),
    )


Stream = Callable[[float], Tuple[np.ndarray, np.ndarray]]  # t -> (position m, force N)


class Scenario:
    """One session's task options, start and streams (t in s)."""

    def __init__(
        self,
        name: str,
        q0: np.ndarray,
        cycles: int,
        stream: Stream,
        options: Dict[str, Any],
        switch: Optional[Tuple[int, np.ndarray]] = None,
    ):
        self.name, self.q0, self.cycles, self.stream = name, q0, cycles, stream
        self.options, self.switch = options, switch

    def task(self, m: RobotModel) -> LoadTask:
        p, quat = m.tcp_pose(self.q0)
        return LoadTask(position=p, orientation=quat, wrench=np.zeros(6), **self.options)


def scenarios(m: RobotModel) -> List[Scenario]:
    p0 = m.tcp_pose(Q0)[0]

    def line_ramp(t: float) -> Tuple[np.ndarray, np.ndarray]:
        s = min(t / 2.0, 1.0)
        p = p0 + s * np.array([0.08, 0.0, 0.0]) + (np.array([0.0, 0.05, 0.0]) if t >= 2.2 else 0)
        return p, np.array([0.0, 0.0, 20.0 * min(t, 1.0)])

    q_lim = Q0.copy()
    q_lim[3] = m.upper[3] - 0.06
    p_lim = m.tcp_pose(q_lim)[0]
    d_lim = m.tcp_pose(np.where(np.arange(7) == 3, m.upper[3] + 0.2, q_lim))[0] - p_lim
    d_lim *= 0.15 / np.linalg.norm(d_lim)

    def into_limit(t: float) -> Tuple[np.ndarray, np.ndarray]:
        return p_lim + min(t / 1.5, 1.0) * d_lim, np.array([0.0, 0.0, 10.0])

    def still(t: float) -> Tuple[np.ndarray, np.ndarray]:
        return p0, np.array([0.0, 15.0, 0.0])

    q_sw = Q0 + 0.3 * np.linalg.svd(m.kinematics(Q0)[2][:5])[2][-1]  # along the self-motion
    return [
        Scenario("rms_line_ramp", Q0, 300, line_ramp, {"objective": "rms"}),
        Scenario("max_joint_limit", q_lim, 200, into_limit, {"objective": "max"}),
        Scenario(
            "force_free_rz_switch",
            Q0,
            150,
            still,
            {"objective": "force", "fixed_axes": [1, 1, 1, 1, 1, 0]},
            switch=(20, q_sw),
        ),
    ]


def run(m: RobotModel, sc: Scenario) -> List[Dict[str, Any]]:
    """Every cycle of ``sc`` as a ``cycle_record`` (the robot takes each command)."""
    session = FollowSession(m, sc.task(m), FollowSettings(), measured_wrench=True)
    quat = tuple(float(v) for v in m.tcp_pose(sc.q0)[1])
    names, q = tuple(m.joint_names), tuple(float(v) for v in sc.q0)
    records = []
    for k in range(sc.cycles):
        t = round(k * DT, 10)
        if sc.switch is not None and k == sc.switch[0]:
            session.switch_to(sc.switch[1], t)
        p, force = sc.stream(t)
        inp = CycleInputs(
            t,
            names,
            q,
            t - 0.002,
            PoseInput("", tuple(float(v) for v in p), quat, t - 0.003),
            WrenchInput("", tuple(float(v) for v in force), (0.0, 0.0, 0.0), t - 0.003),
        )
        before = session.state()
        c = session.cycle(inp)
        records.append(cycle_record(before, inp, c))
        if c.q is not None:
            q = tuple(float(v) for v in c.q)
    return records


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    m = model()
    out = {sc.name: run(m, sc) for sc in scenarios(m)}
    for name, recs in out.items():
        held = sum(r["held"] for r in recs)
        notes = sorted({re.sub(r"[0-9.]+ rad", "x rad", r["reason"]) for r in recs})
        print(f"{name}: {len(recs)} cycles, {held} held; notes: {notes}")
        for r in recs:
            del r["reason"]  # the replay compares commands and holds
    with gzip.open(args.out, "wt") as fh:
        json.dump(out, fh)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

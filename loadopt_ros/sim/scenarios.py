"""The press tasks the simulator runs: one per robot, each a start posture that presses.

A scenario's task: the TCP pose is the start posture's own (FK of ``q_start``), all six pose
components held, the wrench a pure force of ``force`` (N) along ``direction`` (base axes), the
start ``q_start``. Run (a) presses in the start posture, run (b) in the service's answer for
the same task (``runs``). The figures of docs/sim.md come from these scenarios
(``loadopt sim``).
"""

import importlib.metadata
import os
from dataclasses import dataclass
from typing import Callable, Dict, Tuple

import numpy as np

from ..exceptions import ModelError
from ..model import RobotModel
from ..task import LoadTask


@dataclass(frozen=True)
class Scenario:
    """One robot's press: ``q_start`` (free joints, model order; rad | m), ``direction`` (the
    way the tool pushes, base axes), ``force`` (N, the force loop's target)."""

    name: str
    load: Callable[[], RobotModel]
    q_start: Tuple[float, ...]
    direction: Tuple[float, float, float]
    force: float
    description: str


def _shipped(name: str) -> Callable[[], RobotModel]:
    def load() -> RobotModel:
        from ..taskfile import task_from_dict

        model, _ = task_from_dict(
            {
                "robot": {"model": name},
                "pose": {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]},
                "wrench": [0, 0, 0, 0, 0, 0],
            },
            ".",
        )
        return model

    return load


def example_robot_data_urdf(relative: str) -> str:
    """A file of example-robot-data's ``robots`` folder (a pinned dependency)."""
    for f in importlib.metadata.files("example-robot-data") or ():
        s = str(f)
        if s.endswith("example-robot-data/robots/" + relative):
            return str(f.locate())
    raise ModelError(f"example-robot-data has no robots/{relative} (requirements.lock pins it)")


def _panda() -> RobotModel:
    path = example_robot_data_urdf("panda_description/urdf/panda.urdf")
    return RobotModel.from_urdf(path, "panda_hand_tcp", urdf_dir=os.path.dirname(path))


SCENARIOS: Dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "yumi_right",
            _shipped("yumi_right"),
            (-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994),
            (0.0, 0.0, -1.0),
            20.0,
            "the start of examples/yumi_push.yaml presses 20 N down (base -z)",
        ),
        Scenario(
            "panda",
            _panda,
            (0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785398),
            (1.0, 0.0, 0.0),
            30.0,
            "example-robot-data's Panda, arm folded low in front, presses 30 N on a wall ahead "
            "(base +x)",
        ),
        Scenario(
            "ur5e_track",
            _shipped("ur5e_track"),
            (0.5, 0.0, -0.6, 1.0, -1.97, -1.57, 0.0),
            (0.0, 0.0, -1.0),
            40.0,
            "the UR5e on its track (0.5 m along it), reaching out low, presses 40 N down "
            "(base -z)",
        ),
    )
}


def scenario_task(name: str, time_budget: float = 10.0) -> Tuple[Scenario, RobotModel, LoadTask]:
    """(scenario, model, task) of a scenario by name; KeyError text names the valid ones."""
    if name not in SCENARIOS:
        raise ModelError(f"no sim scenario {name!r}; scenarios are {sorted(SCENARIOS)}")
    sc = SCENARIOS[name]
    model = sc.load()
    q = np.array(sc.q_start, dtype=float)
    pose = model.tcp_pose(q)
    d = np.array(sc.direction, dtype=float)
    wrench = np.r_[sc.force * d / np.linalg.norm(d), 0.0, 0.0, 0.0]
    task = LoadTask(
        position=pose.position,
        orientation=pose.orientation,
        wrench=wrench,
        q_init=q,
        time_budget=time_budget,
    )
    return sc, model, task

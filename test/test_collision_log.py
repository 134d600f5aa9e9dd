"""Obstacles and the collision keys round-trip through the solve log, replay and export."""

import glob
import os

import yaml
from loadopt_interfaces.srv import ComputeBestConfiguration
from sensor_msgs.msg import JointState

from loadopt_ros import cli
from loadopt_ros.collision import Obstacle
from loadopt_ros.ros import conversions
from loadopt_ros.search import solve
from loadopt_ros.solve_log import SolveLog
from loadopt_ros.task import LoadTask
from loadopt_ros.taskfile import load_task_file, task_to_dict
from solver_common import shipped


def test_obstacles_through_log_replay_and_export(tmp_path, capsys):
    model = shipped("ur5e_track")
    work = Obstacle(
        "workpiece", "box", (0.2, 0.2, 0.1), position=(0.5, -0.3, 0.05), touch_links=("tool",)
    )
    table = Obstacle("table", "plane", (0, 0, 1, 0.0), touch_links=("track_base",))
    task = LoadTask(
        position=[0.5, -0.3, 0.1],
        orientation=[1, 0, 0, 0],
        wrench=[0, 0, -40, 0, 0, 0],
        obstacles=(table, work),
        collision_margin=0.015,
        time_budget=30.0,
    )
    result = solve(model, task)
    assert result.success, result.message
    log = SolveLog(tmp_path / "log")
    log.log_model("m0", model.urdf_xml, {"robot_model": "ur5e_track"})
    response = conversions.fill_response(
        ComputeBestConfiguration.Response(), result, JointState().header.stamp
    )
    stats = {"evaluations": result.evaluations, "solve_time": result.solve_time_s}
    stats.update(status=int(result.status), time_budget=task.time_budget)
    assert log.log_solve(
        ComputeBestConfiguration.Request(),
        response,
        None,
        "ik seeds",
        task_to_dict(model, task),
        stats,
        "m0",
    ), log.message
    log.close()
    assert cli.main(["replay", str(log.path)]) == 0
    assert "1 same answer" in capsys.readouterr().out
    assert cli.main(["export", str(log.path), str(tmp_path / "out")]) == 0
    (path,) = glob.glob(os.path.join(tmp_path, "out", "*.yaml"))
    with open(path) as f:
        assert yaml.safe_load(f)["obstacles"][1]["id"] == "workpiece"
    m2, t2 = load_task_file(path)
    assert t2.obstacles == task.obstacles and t2.collision_margin == 0.015
    again = solve(m2, t2)
    assert again.status == result.status and again.cost == result.cost

"""A timed path executed in MuJoCo while the tool presses along it (loadopt_ros/sim/path_run.py,
docs/sim.md "Paths"): the controller-style sampling is checked against its points and by finite
differences; on the YuMi's edge path (approach from the start, then 9 waypoints, 10 N down) the
measured torques stay within the effort limits where the timing says they do and follow the
predicted loads, the joints track the trajectory and the contact force its target."""

import numpy as np
import pytest

from loadopt_ros.path import solve_path
from loadopt_ros.path.timing import time_path
from loadopt_ros.sim import SimSettings
from loadopt_ros.sim.path_run import hermite, run_path, summary, surface_of_path

from test_node import shipped_model
from test_path_approach import task


@pytest.fixture(scope="module")
def yumi():
    return shipped_model("yumi_right")


@pytest.fixture(scope="module")
def executed(yumi):
    pt = task()
    res = solve_path(yumi, pt)
    assert res.success, res.message
    timed = time_path(yumi, pt, res)
    assert timed.timed and timed.approach_duration > 0, timed.message
    return timed, run_path(yumi, pt, timed, SimSettings())


def test_hermite_is_the_controllers_cubic_through_the_points():
    t = np.array([0.0, 0.4, 1.0, 1.3])
    P = np.array([[0.0, 1.0], [0.2, 0.8], [0.5, 0.9], [0.6, 0.9]])
    V = np.array([[0.0, 0.0], [0.6, -0.3], [0.2, 0.1], [0.0, 0.0]])
    at = hermite(t, P, V)
    for k in range(len(t)):
        r, rd = at(t[k] + (1e-12 if k == 0 else 0.0))
        np.testing.assert_allclose(r, P[k], atol=1e-9)
    h = 1e-6
    for x in np.linspace(0.01, 1.29, 200):  # central differences of the positions
        fd = (at(x + h)[0] - at(x - h)[0]) / (2 * h)
        np.testing.assert_allclose(fd, at(x)[1], atol=1e-6)
    assert np.all(at(-1.0)[1] == 0) and np.allclose(at(5.0)[0], P[-1])


def test_the_path_in_mujoco(executed):
    timed, run = executed
    text, f = summary(run)
    assert not run.saturated, text
    # within the limits where the timing says so: measured peak below 1, near the predicted peak
    assert f["peak_utilization_predicted"] < 1.0
    assert f["peak_utilization_measured"] < 1.0
    assert abs(f["peak_utilization_measured"] - f["peak_utilization_predicted"]) < 0.03, text
    # the 2 % target most of the time; the servo's lag at the time-optimal trajectory's
    # acceleration jumps (bang-bang) gives short transients above it (docs/sim.md "Paths")
    assert f["median_torque_difference_share"] <= 0.02, text
    assert f["max_torque_difference_share"] < 0.05, text
    assert f["max_tracking_error"] < 5e-3, text
    assert f["max_path_error"] < 1e-3, text
    assert f["rms_force_error"] < 1.0 and f["max_force_error"] < 3.0, text
    assert np.allclose(run.force_target, 10.0)
    assert run.times[0] == pytest.approx(timed.times[timed.waypoint_points[0]])


def test_a_path_off_one_plane_is_refused(yumi):
    pt = task()
    pt.tasks[3].position = pt.tasks[3].position + np.array([0.0, 0.0, 0.01])
    with pytest.raises(ValueError, match="waypoint 4 is 0.01 m off the plane"):
        surface_of_path(yumi, pt, SimSettings())

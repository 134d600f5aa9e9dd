"""The repository builds with colcon in a ROS workspace (both packages), as the README says."""

import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_colcon_build_of_both_packages(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ws = tmp_path / "ws"
    proc = subprocess.run(
        ["bash", str(REPO / "scripts" / "colcon_check.sh"), str(ws)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "Summary: 2 packages finished" in out, out
    assert "[colcon-check] ok" in out
    # ros2 run looks for executables in <prefix>/lib/<package>
    assert (ws / "install" / "loadopt_ros" / "lib" / "loadopt_ros" / "loadopt_node").exists()
    assert (
        ws
        / "install"
        / "loadopt_interfaces"
        / "share"
        / "loadopt_interfaces"
        / "srv"
        / "ComputeBestConfiguration.srv"
    ).exists()

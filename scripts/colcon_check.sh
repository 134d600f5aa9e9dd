#!/usr/bin/env bash
# Builds both packages (loadopt_interfaces from srv_defs/, loadopt_ros at the top) with colcon in a
# throw-away workspace, the way a ROS user would after cloning into <ws>/src, against the venv's ROS
# prefix only (the repo's own install/ is taken off the paths), then checks what was installed.
# Usage: scripts/colcon_check.sh [WORKSPACE_DIR]   (default: a new temporary folder, removed after)
#        COLCON_ARGS=--symlink-install scripts/colcon_check.sh   (further `colcon build` arguments)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="${1:-$(mktemp -d /tmp/loadopt-colcon-XXXXXX)}"
KEEP="${1:+1}"
cleanup() { [ -n "$KEEP" ] || rm -rf "$WS"; }
trap cleanup EXIT

mkdir -p "$WS/src/loadopt_ros"
# the repository as a clone would have it: tracked files plus new ones not ignored
(cd "$ROOT" && git ls-files -co --exclude-standard -z) | (cd "$ROOT" && xargs -0 cp --parents -t "$WS/src/loadopt_ros")

export PATH="$VENV/bin:/usr/local/bin:/usr/bin:/bin"
export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" LD_LIBRARY_PATH="$VENV/lib"
unset PYTHONPATH
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

cd "$WS"
echo "[colcon-check] workspace $WS"
echo "[colcon-check] colcon build --base-paths src src/loadopt_ros/srv_defs ${COLCON_ARGS:-}"
# shellcheck disable=SC2086
colcon --log-base log build --base-paths src src/loadopt_ros/srv_defs ${COLCON_ARGS:-} \
  --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
  --event-handlers console_cohesion- summary+ 2>&1 | tail -n 20
test -x install/loadopt_ros/lib/loadopt_ros/loadopt_node || { echo "[colcon-check] error: lib/loadopt_ros/loadopt_node missing (ros2 run looks there)"; exit 1; }
test -x install/loadopt_ros/lib/loadopt_ros/loadopt || { echo "[colcon-check] error: lib/loadopt_ros/loadopt missing"; exit 1; }
test -f install/loadopt_ros/share/loadopt_ros/config/yumi_right.yaml || { echo "[colcon-check] error: config not installed"; exit 1; }
test -f install/loadopt_ros/share/loadopt_ros/robots/yumi_right.urdf || { echo "[colcon-check] error: robots not installed"; exit 1; }
# the installed packages work from the workspace's own setup script, away from the source tree
set +u
# shellcheck disable=SC1091
source install/setup.bash
set -u
cd /
WS="$WS" COLCON_ARGS="${COLCON_ARGS:-}" python - <<'PY'
import os
import loadopt_ros, loadopt_interfaces
from loadopt_interfaces.srv import ComputeBestConfiguration
from loadopt_ros.robots import model_info
info = model_info("yumi_right")
ws = os.path.realpath(os.environ["WS"])
# a plain build imports the installed copy; --symlink-install the workspace's build/ (colcon's
# develop mode), which links back to src/: either way the workspace's, not this repository's
symlinked = "--symlink-install" in os.environ["COLCON_ARGS"]
where = ("/install/", "/build/") if symlinked else ("/install/",)
assert any(w in loadopt_ros.__file__ for w in where), loadopt_ros.__file__
assert os.path.realpath(loadopt_ros.__file__).startswith(ws), loadopt_ros.__file__
assert os.path.realpath(str(info.urdf_path)).startswith(ws), info.urdf_path
assert symlinked or "/install/" in str(info.urdf_path), info.urdf_path
print("[colcon-check] imports from", loadopt_ros.__file__, "and", loadopt_interfaces.__file__)
print("[colcon-check] shipped model from", info.urdf_path)
PY
echo "[colcon-check] ok"

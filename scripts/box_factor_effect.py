"""How far coal's box support factor moves pair distances (loadopt_ros/collision/box_support.py).

    python scripts/box_factor_effect.py

Two new processes compute the self pairs' distances of examples/yumi_push.yaml (yumi_right, 122
pairs) at one configuration (the first distance q of the solve in
test_collision_coal_native's history test): one as usual (the factor pinned on import to
BOX_INFLATE), one that first asks coal about a rotated box with a generic direction before
importing loadopt_ros (the factor of GJK's instance then 1, and a warning says so). Prints the
factors of each process and the pairs whose distance differs, with the difference (m).
"""

import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
Q0 = (  # float64 bytes, hex
    "c1af2b03ce14044069ef21507ef5dcbf8035eab611f2d2bf58fb5a651ac1ef3f2d211835fa22abbf2fbf81d0a9c5"
    "0040023df34131b30640"
)

CHILD = """
import json, sys
import numpy as np
if sys.argv[1] == "generic_first":
    import coal
    import pinocchio as pin
    R = pin.rpy.rpyToMatrix(0.3, -0.4, 0.5)
    far = coal.Transform3s(np.eye(3), np.array([1.0, 0.0, 0.0]))
    coal.distance(coal.Cylinder(0.05, 0.2), far, coal.Box(0.1, 0.1, 0.1),
                  coal.Transform3s(R, np.zeros(3)), coal.DistanceRequest(),
                  coal.DistanceResult())
sys.path.insert(0, "test")
from loadopt_ros.collision import box_inflation
from loadopt_ros.taskfile import task_from_dict
from test_study_common import REPO, base_task
model, base = task_from_dict(base_task(), str(REPO / "examples"))
ps = model.collision_model().self_pair_set(base.collision_margin)
d = ps.distances(np.frombuffer(bytes.fromhex(sys.argv[2]), float))
names = [f"{a}-{b}" for a, b in ps.names]
print(json.dumps({"factors": box_inflation(), "d": d.tolist(), "names": names}))
"""


def _run(mode: str) -> dict:
    run = subprocess.run(
        [sys.executable, "-c", CHILD, mode, Q0], cwd=ROOT, capture_output=True, text=True
    )
    if run.returncode != 0:
        sys.exit(run.stderr[-2000:])
    return json.loads(run.stdout.strip().splitlines()[-1])


def main() -> int:
    pinned, generic = _run("pinned"), _run("generic_first")
    print(f"factors: pinned {pinned['factors']}, generic first direction {generic['factors']}")
    n = 0
    for k, (a, b) in enumerate(zip(pinned["d"], generic["d"])):
        if a != b:
            n += 1
            print(f"pair {k:3d} {pinned['names'][k]:40s} {b - a:+.3e} m")
    print(f"{n} of {len(pinned['d'])} pair distances differ")
    return 0


if __name__ == "__main__":
    sys.exit(main())

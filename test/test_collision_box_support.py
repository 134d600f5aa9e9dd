"""coal's process-wide box support factor (loadopt_ros/collision/box_support.py), in new
processes: pinned to BOX_INFLATE when loadopt_ros.collision is imported, whatever box query
comes next (checked by coal's own Python distances against the closed forms of its box support
with that factor, and by reading the factor in libcoal); a process that queried a box before
the import is warned about."""

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# After the import, a box query whose first support direction has no zero component (the box
# second and rotated: its direction is R^T (1, 0, 0)), which would set the factor to 1 in a
# process that had not pinned it; then two queries whose answers show the factor: a box over a
# half-space (WithSweptSphere: 3 - 0.5 f) and a box beside another along -(1, 1, 1)
# (NoSweptSphere, GJK: sqrt(3) (1.5 - 0.5 f)).
_AFTER_IMPORT = """
import sys
import numpy as np
import coal
import pinocchio as pin
if sys.argv[1] == "before":
    import loadopt_ros.collision  # noqa: F401
    from loadopt_ros.collision import BOX_INFLATE, box_inflation
R = pin.rpy.rpyToMatrix(0.3, -0.4, 0.5)
far = coal.Transform3s(np.eye(3), np.array([1.0, 0.0, 0.0]))
coal.distance(coal.Cylinder(0.05, 0.2), far, coal.Box(0.1, 0.1, 0.1),
              coal.Transform3s(R, np.zeros(3)), coal.DistanceRequest(), coal.DistanceResult())
if sys.argv[1] == "after":
    from loadopt_ros.collision import BOX_INFLATE, box_inflation
box = coal.Box(1.0, 1.0, 1.0)
above = coal.Transform3s(np.eye(3), np.array([0.0, 0.0, 3.0]))
floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
d_plane = coal.distance(floor, coal.Transform3s(), box, above, coal.DistanceRequest(),
                        coal.DistanceResult())
req = coal.DistanceRequest()
req.gjk_tolerance = 1e-12
beside = coal.Transform3s(np.eye(3), np.array([-2.0, -2.0, -2.0]))
d_box = coal.distance(box, coal.Transform3s(), box, beside, req, coal.DistanceResult())
print(repr(BOX_INFLATE), repr(d_plane), repr(d_box), box_inflation())
"""


def _run(when):
    run = subprocess.run(
        [sys.executable, "-c", _AFTER_IMPORT, when],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout.strip().splitlines()[-1].split(" ", 3), run.stderr


def test_the_factor_is_pinned_on_import_whatever_box_query_comes_next():
    """Imported first: a box query with a generic first direction afterwards does not change
    the factor; coal's half-space and GJK box distances are the closed forms with BOX_INFLATE
    (exactly: the same products), and libcoal's two factors read BOX_INFLATE. Without the pin
    (coal alone) the same queries give 2.5 and sqrt(3), the factor 1."""
    (f, d_plane, d_box, found), err = _run("before")
    f = float(f)
    assert f == 1.0 + 1e-10
    assert float(d_plane) == 3.0 - 0.5 * f
    assert float(d_box) == pytest.approx(3**0.5 * (1.5 - 0.5 * f), rel=0, abs=1e-15)
    assert float(d_box) != pytest.approx(3**0.5, rel=0, abs=1e-12)  # the factor shows
    assert found == repr((f, f))
    assert "box support factors" not in err


def test_a_box_queried_before_the_import_is_warned_about():
    """A box queried through coal before loadopt_ros.collision is imported keeps the factor its
    first query gave (GJK's, NoSweptSphere: 1 here, the GJK box distance is sqrt(3); the
    half-space one, not asked before, is pinned): the import says so."""
    (f, d_plane, d_box, found), err = _run("after")
    f = float(f)
    assert float(d_box) == pytest.approx(3**0.5, rel=0, abs=1e-15)
    assert float(d_plane) == 3.0 - 0.5 * f
    assert found == repr((1.0, f))
    assert "coal's box support factors are (1.0, 1.0000000001), not 1.0000000001" in err

"""coal's box support function keeps a process-wide factor that its first call decides;
``pin_box_support`` decides it the same way in every process. ``box_inflation`` reads it.

coal 3.0 (``getShapeSupport(const Box*, ...)`` in src/narrowphase/support_functions.cpp, the
coal 3.0.3 of requirements.lock included) scales the box's half-sides on the negative side of the
support direction by ``inflate``, a function-local ``static const`` initialised from the
direction of the first call in the process: 1 + 1e-10 when that direction (in the box's frame)
has a zero component, 1 otherwise. Every later query with a box uses that value, so the signed
distances, witness points and collision answers of every pair with a box moved in their last
bits (2e-18 to 3e-12 m at 8 of yumi_right's 122 pairs, scripts/box_factor_effect.py; h 1e-10
for a box of half-side h over a half-space) with whichever box query the process happened to
make first. GJK's first direction is coal's default guess (1, 0, 0) in the frame of the
pair's first shape: zero components for a box first in its pair, a generic direction for a box
second in a rotated pair. A solve whose first box query was the compiled prefiltered collision
test's (a cylinder against the gripper's boxes) differed from the same solve after coal's
all-pairs test (which starts with yumi_body_0's box against a cylinder) or after another
model's collision manifold.

coal has two such factors, one per template instance of the support function: ``NoSweptSphere``
(GJK and EPA) and ``WithSweptSphere`` (the half-space and plane functions). ``pin_box_support``
makes the first call of each with a direction that has zero components (a box first in its
pair, from coal's default guess, and a box over a half-space with normal z), so that both are
``BOX_INFLATE`` = 1 + 1e-10, the value coal's default start gives. It runs when
``loadopt_ros.collision`` is imported, before any geometry of a model is queried; a process that
queried a box through coal before that import keeps what its first query gave, which
``pin_box_support`` reports as a warning (its answers may then differ in their last bits from
another process's). test/test_collision_coal_native.py checks the factors and the distances of
the pairs that differed, in new processes after different first queries.
"""

import ctypes
import logging
from typing import Optional, Tuple

import coal
import numpy as np

BOX_INFLATE = 1.0 + 1e-10  # coal's factor when its first box direction has a zero component

# coal::details::getShapeSupport<k>(Box const*, Vec3s const&, Vec3s&, int&, ShapeSupportData&)
# ::inflate (k = 0: NoSweptSphere, 1: WithSweptSphere) and its guard variable, in libcoal.so
_SYMBOL = (
    "N4coal7details15getShapeSupportILi{k}EEEvPKNS_3BoxERKN5Eigen6MatrixIdLi3ELi1ELi0ELi3ELi1EEE"
    "RS7_RiRNS0_16ShapeSupportDataEE7inflate"
)
_log = logging.getLogger(__name__)

Inflation = Tuple[Optional[float], Optional[float]]


def _libcoal() -> Optional[ctypes.CDLL]:
    """The libcoal.so this process has loaded (through the coal and pin wheels), or None."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as f:
            paths = [line.split()[-1] for line in f if "libcoal" in line and ".so" in line]
    except OSError:
        return None
    return ctypes.CDLL(paths[0]) if paths else None


def box_inflation() -> Optional[Inflation]:
    """Returns coal's two box factors (NoSweptSphere, WithSweptSphere): each the value its
    first call set, or None while that instance has not been called in this process; None
    when the loaded libcoal has no such factors (another coal build: nothing to pin)."""
    lib = _libcoal()
    if lib is None:
        return None
    out = []
    for k in (0, 1):
        name = _SYMBOL.format(k=k)
        try:
            guard = ctypes.c_uint8.in_dll(lib, "_ZGVZ" + name).value
            value = ctypes.c_double.in_dll(lib, "_ZZ" + name).value
        except ValueError:  # the symbol is not in this libcoal
            return None
        out.append(value if guard else None)
    return out[0], out[1]


def pin_box_support() -> Optional[Inflation]:
    """Makes coal's first box support calls of both instances with directions that have zero
    components (a no-op once they are set) and returns ``box_inflation()``; logs a warning when
    a factor is not ``BOX_INFLATE`` (a box was queried through coal before this ran)."""
    box = coal.Box(1.0, 1.0, 1.0)
    here = coal.Transform3s()
    beside = coal.Transform3s(np.eye(3), np.array([3.0, 0.0, 0.0]))
    # GJK from coal's default guess (1, 0, 0), both boxes unrotated: NoSweptSphere
    coal.distance(box, here, box, beside, coal.DistanceRequest(), coal.DistanceResult())
    floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
    above = coal.Transform3s(np.eye(3), np.array([0.0, 0.0, 3.0]))
    # the half-space function asks the box's support along -z: WithSweptSphere
    coal.distance(floor, here, box, above, coal.DistanceRequest(), coal.DistanceResult())
    found = box_inflation()
    if found is not None and found != (BOX_INFLATE, BOX_INFLATE):
        _log.warning(
            "coal's box support factors are %s, not %r: a box was queried through coal in this "
            "process before loadopt_ros.collision was imported; distances of pairs with a box "
            "may differ in their last bits from another process's",
            found,
            BOX_INFLATE,
        )
    return found


pin_box_support()  # on import, before any model's geometry is queried (the docstring)

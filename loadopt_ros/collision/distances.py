"""Signed distances of the active pairs and their gradients: ``PairSet``, ``Clearance``.

Conventions: see the package docstring (``loadopt_ros.collision``).
"""

import importlib
import os
from typing import TYPE_CHECKING, Any, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin

from ..arrays import ArrayLike, Matrix, NDArray, Vector
from .broadphase import MotionBounds, SphereBounds

if TYPE_CHECKING:
    from .robot import Robot


CUTOFF = 0.05  # m
SLACK = 1e-5  # m: admissibility tolerance on d >= margin (the refinement's SLSQP accuracy)
GJK_TOLERANCE = 1e-9  # m: coal's GJK/EPA tolerance for the exact distances
# ``PairSet.collides``' sphere prefilter in Python (the compiled one, ``PairQueries.collides``, is
# taken for every set): coal's all-pairs test costs ~0.1 us a pair plus GJK on the close ones,
# the prefilter ~15 us plus coal on its candidates. On the solver bench's own
# traces (3,420 tests): yumi's 378 pairs 42 -> 19 us a test, the Panda's 82 25 -> 22 us, and
# ur5e_track's 86 (half of its tests collide: the all-pairs call stops early) 14 -> 24 us.
PREFILTER_PAIRS = 200
PREFILTER_GUARD = 1e-4  # m: beyond coal's GJK tolerance on a security-margin collision test

try:  # the compiled rows and bounds (native/src/collision_rows.cpp), by the module's computed
    # name as in loadopt_ros/_native_ik.py (the extension is no .py file of the layer graph)
    _NATIVE: Any = importlib.import_module(__name__.split(".")[0] + "._native")
except Exception:  # not built: numpy
    _NATIVE = None
_PAIR_ROWS: Any = getattr(_NATIVE, "pair_rows", None)  # None: built before it had them
_SPHERE_BOUNDS: Any = getattr(_NATIVE, "sphere_bounds", None)


def _pair_rows() -> Any:
    """``loadopt_ros._native.pair_rows``, or None for the numpy rows of ``PairSet._rows``: the
    extension not built (or built before it had them) or ``LOADOPT_NATIVE=0``, the switch of
    the compiled IK. Both give the same rows within a few ulps (sums in another order)."""
    return None if os.environ.get("LOADOPT_NATIVE", "1") == "0" else _PAIR_ROWS


def _motion_native() -> Any:
    """``loadopt_ros._native`` when it has the motion bound's ``near_pairs`` and ``keep_far``
    (the same selection as ``PairSet._near_pairs`` / ``_keep_far`` in numpy, the bound summed
    in another order), or None, as ``_pair_rows``."""
    if os.environ.get("LOADOPT_NATIVE", "1") == "0" or not hasattr(_NATIVE, "keep_far"):
        return None
    return _NATIVE


def _coal_native() -> Any:
    """``loadopt_ros._native`` when it has the compiled pair queries ``coal_distances``,
    ``coal_first_collision`` and ``coal_closest`` (native/src/collision_coal.cpp: pinocchio's
    own computeDistance / computeCollision on the same GeometryModel and GeometryData, one call
    per iterate instead of a Python loop over the pairs; the same bits), or None for the Python
    loops, as ``_pair_rows``."""
    if os.environ.get("LOADOPT_NATIVE", "1") == "0" or not hasattr(_NATIVE, "coal_distances"):
        return None
    return _NATIVE


def _sphere_bounds() -> Any:
    """``loadopt_ros._native.sphere_bounds`` for ``SphereBounds.__call__``, or None (numpy), as
    ``_pair_rows``."""
    return None if os.environ.get("LOADOPT_NATIVE", "1") == "0" else _SPHERE_BOUNDS


class Clearance(NamedTuple):
    """The smallest signed distance at a configuration and the pair that has it."""

    distance: float  # m (< 0: penetration)
    name_a: str  # link
    name_b: str  # link, or the obstacle id

    def text(self) -> str:
        """Returns "a with b, d mm" (the distance in mm)."""
        return f"{self.name_a} with {self.name_b}, {1000 * self.distance:.1f} mm"


# ------------------------------------------------------------------ obstacles


_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])  # (a x b)_i = a_i+1 b_i+2 - a_i+2 b_i+1


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a x b over the last axis (3) of arrays that broadcast: the same products and differences
    as the formula, in 7 array operations (np.take of the components; slices and a stack cost
    about twice as much here, np.cross more)."""
    take = np.take
    return take(a, _NEXT, -1) * take(b, _PREV, -1) - take(a, _PREV, -1) * take(b, _NEXT, -1)


class PairSet:
    """Signed distances of a fixed list of geometry pairs, with their gradients and a collision
    test (own pinocchio Data and GeometryData: the model's ``data`` is shared). Units: m.

    ``margin`` is the task's collision margin; ``margins`` (one per pair) the margin each pair is
    held to: ``margin`` for every pair unless given (the automatic rule's close pairs that can
    interpenetrate keep ``pair_rule.REDUCED_MARGIN``, ``CollisionModel.self_pair_set``)."""

    _key: Optional[bytes]  # the q of the cached distances
    _guesses: Optional[Any]  # a GeometryData holding coal's first requests (``fresh``)
    _jac: Optional[Matrix]  # the Jacobian at the cached q, once asked for
    _value: Optional[Vector]  # ``value`` at the cached q, once asked for
    _near_idx: NDArray[np.intp]  # the pairs given exact distances at the cached q
    _W: Optional[NDArray[np.float64]]  # their witness data (``_exact``)

    def __init__(
        self,
        model: "Robot",
        geom: Any,
        pairs: Sequence[Tuple[int, int]],
        names: Sequence[Tuple[str, str]],
        margin: float,
        margins: Optional[Sequence[float]] = None,
    ) -> None:
        self.model, self.geom, self.names = model, geom, names
        self.pairs = list(pairs)
        geom.removeAllCollisionPairs()
        for i, j in self.pairs:
            geom.addCollisionPair(pin.CollisionPair(i, j))
        self._spheres(geom)
        self._setup(margin, None, margins)

    def sibling(self, margin: float, margins: Optional[Sequence[float]] = None) -> "PairSet":
        """Returns a PairSet of the same pairs with its own Data, GeometryData and caches (the
        GeometryModel and the broad phase's arrays are shared, read-only): what
        ``CollisionModel.self_pair_set`` hands out for each solve, without rebuilding them."""
        out = PairSet.__new__(PairSet)
        out.model, out.geom, out.names, out.pairs = self.model, self.geom, self.names, self.pairs
        out._joint, out._support, out._I, out._J = self._joint, self._support, self._I, self._J
        out._S1, out._S2 = self._S1, self._S2
        out._bounds, out._motion = self._bounds, self._motion
        out._setup(margin, self, margins)
        return out

    def _setup(
        self,
        margin: float,
        template: Optional["PairSet"] = None,
        margins: Optional[Sequence[float]] = None,
    ) -> None:
        """Own pinocchio Data and GeometryData, coal's requests for ``margin`` (m); copied from
        ``template`` (a PairSet of the same pairs and margin) when given: one C++ vector copy
        instead of a Python loop over every pair."""
        self.margin = float(margin)
        n = len(self.pairs)
        self.margins = np.full(n, self.margin) if margins is None else np.array(margins, float)
        if self.margins.shape != (n,):
            raise ValueError(f"PairSet: {self.margins.size} margins for {n} pairs")
        model, geom = self.model, self.geom
        self.data = model.pin_model.createData()
        self.gdata = pin.GeometryData(geom)
        if template is not None and np.array_equal(template.margins, self.margins):
            self.gdata.collisionRequests = template.gdata.collisionRequests
            self.gdata.distanceRequests = template.gdata.distanceRequests
        else:
            for req, m in zip(self.gdata.collisionRequests, self.margins.tolist()):
                req.security_margin = m - SLACK
                req.enable_contact = False
            for req in self.gdata.distanceRequests:
                req.gjk_tolerance = GJK_TOLERANCE  # the default 1e-6 leaves gradients too noisy
        self._key = None
        self._guesses = None
        self._switches()
        self._forget_far()

    def _switches(self) -> None:
        """The compiled parts to use (each None: the numpy / Python path), as switched now by
        LOADOPT_NATIVE; ``_queries``: the compiled distance step when every part of it is."""
        self._native_rows, self._native_bounds = _pair_rows(), _sphere_bounds()
        self._native_motion, self._native_coal = _motion_native(), _coal_native()
        self._native_placements = getattr(self._native_coal, "joint_homogeneous", None)
        self._queries = None
        self._limit = self.margins - (SLACK - PREFILTER_GUARD)  # the prefilter's bound
        steps: Any = getattr(self._native_coal, "PairQueries", None)
        native = (steps, self._native_bounds, self._native_motion)
        if all(x is not None for x in native):
            m = self._motion
            thr = self.margins + CUTOFF
            self._queries = steps(
                self.geom, self._bounds, thr, m.L, m.usable_f, self._S1, self._S2
            )

    def _forget_far(self) -> None:
        """Forgets the exact distances kept of the pairs beyond the cutoff (``distances``)."""
        self._qref = np.zeros((len(self.pairs), self.model.pin_model.nv))
        self._dref = np.full(len(self.pairs), -np.inf)

    def fresh(self) -> "PairSet":
        """Returns this PairSet with coal's warm starts as new (returns self). coal starts GJK from
        the result its request kept from the pair's previous query, so a distance moves in its last
        bits with the queries before it; a PairSet kept for the next solve starts every solve from
        the same guesses, so that a solve's answer depends on its inputs only (a study worker, a
        replay and a node that solved other requests before give the same bits). The requests
        (guesses included) are kept as whole vectors in a spare GeometryData and copied back in
        C++ (0.8 ms -> 5 us per solve for yumi's 378 pairs, against a Python loop over them)."""
        if self._guesses is None:  # first solve: the requests as they are now, kept aside
            self._guesses = pin.GeometryData(self.geom)
            self._guesses.collisionRequests = self.gdata.collisionRequests
            self._guesses.distanceRequests = self.gdata.distanceRequests
        else:  # the kept requests back: two C++ vector copies, no Python loop over the pairs
            self.gdata.collisionRequests = self._guesses.collisionRequests
            self.gdata.distanceRequests = self._guesses.distanceRequests
        self._key = None  # no distances cached from the previous solve either
        self._switches()
        self._forget_far()
        return self

    def _spheres(self, geom: Any) -> None:
        """The broad phase (``broadphase.SphereBounds``) and the pair index arrays."""
        m = self.model.pin_model
        self._joint = np.array([o.parentJoint for o in geom.geometryObjects], dtype=int)
        self._support = np.zeros((m.njoints, m.nv))  # joint -> its supporting joints' columns
        for j in range(1, m.njoints):
            self._support[j, [k - 1 for k in m.supports[j] if k > 0]] = 1.0
        self._I = np.array([i for i, _ in self.pairs], dtype=int)
        self._J = np.array([j for _, j in self.pairs], dtype=int)
        self._bounds = SphereBounds(geom, self._I, self._J)
        b = self._bounds
        self._motion = MotionBounds(m, self._joint, b.centres, b.radii, self._I, self._J)
        support = self._support[self._joint]  # geometry -> its body's supporting joints' columns
        self._S1, self._S2 = support[self._I], support[self._J]

    def __len__(self) -> int:
        return len(self.pairs)

    def collides(self, q: ArrayLike) -> bool:
        """Returns whether some pair is closer than its margin - SLACK: coal's collision test with
        the margin as security margin, every pair in one C++ call that stops at the first hit;
        with the compiled sphere bounds and at least ``PREFILTER_PAIRS`` pairs, coal's test of
        only the pairs whose sphere bound is below margin - SLACK + ``PREFILTER_GUARD`` (the
        others cannot be that close), closest bound first, stopping at the first hit: the same
        answer (test_collision_native_rows against the all-pairs call). With the compiled
        distance step (``PairQueries``) the prefilter is one compiled call and is taken for every
        set: on the solver bench's traces 2-4x faster than coal's all-pairs call for the Panda's
        82 pairs and ur5e_track's 86 too (``bench.collision_calls``; the same answers,
        test_collision_coal_native). Which pairs coal is asked about does not change later
        answers: coal's box support factor is pinned at import (``box_support``)."""
        m = self.model
        if self._queries is not None:  # the prefilter below in one compiled call
            qp = m.to_pinocchio(q)  # the placements at qp, in the same call
            return bool(
                self._queries.collides(m.pin_model, self.data, self.gdata, qp, self._limit)
            )
        if self._native_bounds is None or len(self.pairs) < PREFILTER_PAIRS:
            return bool(
                pin.computeCollisions(
                    m.pin_model, self.data, self.geom, self.gdata, m.to_pinocchio(q), True
                )
            )
        bound = self._lower_bounds(q)
        cand = np.flatnonzero(bound < self._limit)
        geom, gdata = self.geom, self.gdata
        order = cand[np.argsort(bound[cand], kind="stable")]
        if self._native_coal is not None:
            return bool(self._native_coal.coal_first_collision(geom, gdata, order) >= 0)
        for k in order.tolist():
            if pin.computeCollision(geom, gdata, k):
                return True
        return False

    def _lower_bounds(self, q: ArrayLike) -> Vector:
        """Sphere lower bounds of every pair's distance at q (m; -inf for unbounded shapes);
        leaves the joint and geometry placements at q."""
        m, d = self.model.pin_model, self.data
        pin.forwardKinematics(m, d, self.model.to_pinocchio(q))
        pin.updateGeometryPlacements(m, d, self.geom, self.gdata)
        return self._bounds(d, self._native_bounds, self._native_placements)

    def distances(self, q: ArrayLike) -> Vector:
        """Returns the signed distance of every pair whose broad-phase bound is below its margin +
        CUTOFF (m), and a lower bound (>= its margin + CUTOFF) for the others; computed once per q.
        The lower bound is the sphere bound, or for a pair whose exact distance was beyond the
        cutoff at an earlier q of this solve that distance less how far the joints moved since
        (``MotionBounds``) when that is larger: such a pair needs no exact distance until the
        joints have moved enough (2-5 of every 7 exact distances the sphere bound asks for on
        the solver bench are beyond the cutoff)."""
        key = np.asarray(q, dtype=float).tobytes()
        if key != self._key:
            m, data, gdata = self.model.pin_model, self.data, self.gdata
            qp, qv = self.model.to_pinocchio(q), np.ascontiguousarray(q, dtype=float)
            if self._queries is not None:  # the placements and steps below in one compiled call
                d, near, self._W = self._queries.step(
                    m, data, gdata, qp, qv, self._qref, self._dref
                )
            else:
                pin.forwardKinematics(m, data, qp)
                pin.updateGeometryPlacements(m, data, self.geom, gdata)
                d = self._bounds(data, self._native_bounds, self._native_placements)
                near = self._near_pairs(d, self.margins + CUTOFF, qv)
                self._exact(d, near)
                self._keep_far(qv, d, near)
            self._near, self._near_idx = near.tolist(), near
            self._d, self._jac, self._value, self._key = d, None, None, key
        return self._d

    def _exact(self, d: Vector, near: NDArray[np.intp]) -> None:
        """coal's distances of the pairs ``near`` into d, with their witness data (pairs x (n,
        p2, p1) x 3, m) kept in ``_W`` by the compiled queries (None: ``_rows`` reads them from
        the GeometryData's distance results)."""
        geom, gdata = self.geom, self.gdata
        if self._native_coal is not None:
            d[near], self._W = self._native_coal.coal_distances(geom, gdata, near)
            return
        self._W = None
        for k in near.tolist():
            d[k] = pin.computeDistance(geom, gdata, k).min_distance

    def _near_pairs(self, d: Vector, thr: Vector, q: Vector) -> NDArray[np.intp]:
        """The pairs (ascending) whose sphere bound d is below thr and that the motion bound
        does not prove at or beyond it; d of the pairs it proves far becomes that bound (>= thr
        > the sphere bound)."""
        native = self._native_motion
        if native is not None:
            return native.near_pairs(d, thr, self._motion.L, q, self._qref, self._dref)
        cand = np.flatnonzero(d < thr)
        lb = self._motion.lower(q, self._qref, self._dref, cand)  # of the candidates only
        far = lb >= thr[cand]
        d[cand[far]] = lb[far]
        return cand[~far]

    def _keep_far(self, q: Vector, d: Vector, near: NDArray[np.intp]) -> None:
        """Keeps (q, d) of the pairs ``near`` just computed exactly that are beyond the cutoff
        (``distances``)."""
        native = self._native_motion
        if native is not None:
            thr = self.margins + CUTOFF
            native.keep_far(near, d, thr, self._motion.usable_f, q, self._qref, self._dref)
            return
        kept = near[(d[near] >= self.margins[near] + CUTOFF) & self._motion.usable[near]]
        if kept.size:
            self._qref[kept] = q
            self._dref[kept] = d[kept]

    def within(self, q: ArrayLike, band: float) -> NDArray[np.intp]:
        """Returns the indices (sorted) of the pairs whose ``distances`` at q (exact within the
        cutoff, else the broad-phase lower bound) are below their margin + CUTOFF + ``band``
        (m)."""
        return np.flatnonzero(self.distances(q) < self.margins + (CUTOFF + band))

    def value(self, q: ArrayLike) -> Vector:
        """Returns min(d, margin + CUTOFF) - margin per pair, each with its own margin (>= 0
        where admissible); computed once per q, as ``distances`` (the array is kept: SLSQP asks
        for it again at the same iterate, for the values and the row selection)."""
        d = self.distances(q)
        if self._value is None:
            self._value = np.minimum(d, self.margins + CUTOFF) - self.margins
        return self._value

    def jacobian(self, q: ArrayLike) -> Matrix:
        """Returns d value / d q (pairs x n): n . (J_p2 - J_p1) within the cutoff, 0 beyond."""
        d = self.distances(q)
        if self._jac is None and self._queries is not None and self._W is not None:
            m = self.model  # the lines below in one compiled call, after the joint Jacobians
            pin.computeJointJacobians(m.pin_model, self.data, m.to_pinocchio(q))
            self._jac = self._queries.jacobian(self.data.J, d, self._near_idx, self._W, m.nq)
        elif self._jac is None:
            m = self.model
            J = np.zeros((len(self.pairs), m.nq))
            idx = self._near_idx
            sel = d[idx] < self.margins[idx] + CUTOFF
            if sel.any():
                W = None if self._W is None else self._W[sel]
                J[idx[sel]] = self._rows(q, idx[sel], W)
            self._jac = J
        return self._jac

    def _rows(
        self,
        q: ArrayLike,
        near: "Sequence[int] | NDArray[np.intp]",
        W: Optional[NDArray[np.float64]] = None,
    ) -> Matrix:
        """n . (J_p2 - J_p1) for the pairs ``near``, from their witness data W (pairs x (n, p2,
        p1) x 3; read from the GeometryData's distance results when not given). With
        pinocchio's WORLD-frame joint Jacobian (linear part: velocity of the body point at the
        world origin) the velocity of a body point p is v + w x p, so n . v_p = n . v + (p x n)
        . w, over the columns of the body's supporting joints."""
        m = self.model
        pin.computeJointJacobians(m.pin_model, self.data, m.to_pinocchio(q))
        Jw = self.data.J
        if W is None:
            results = self.gdata.distanceResults
            out: List[Any] = []
            for k in np.asarray(near).tolist():  # boost.python indexes by int only
                r = results[k]
                out += (r.normal, r.getNearestPoint2(), r.getNearestPoint1())
            W = np.concatenate(out).reshape(-1, 3, 3)  # pairs x (n, p2, p1) x 3
        idx = np.asarray(near, dtype=np.int64)
        if self._native_rows is not None:
            return self._native_rows(W, Jw, self._S1, self._S2, idx)
        N = W[:, 0]
        nv = N.dot(Jw[:3])
        # (p2 x n, p1 x n) . w of every pair in one product: pairs x 2 x nv
        A = _cross(W[:, 1:], N[:, None, :]).reshape(-1, 3).dot(Jw[3:])
        A = A.reshape(len(near), 2, -1)
        row2 = (nv + A[:, 0]) * self._S2[idx]
        row1 = (nv + A[:, 1]) * self._S1[idx]
        return row2 - row1

    def closest(self, q: ArrayLike) -> Optional[Clearance]:
        """Returns the ``Clearance`` of the pair with the smallest signed distance at q (None
        without pairs): exact distances in the order of the broad-phase bounds, until the next
        bound is not below the smallest distance found (every pair left has a larger distance)."""
        if not self.pairs:
            return None
        bound = self._lower_bounds(q)
        geom, gdata = self.geom, self.gdata
        order = np.argsort(bound, kind="stable")
        self._key = None
        if self._native_coal is not None:
            best_k, best = self._native_coal.coal_closest(geom, gdata, order, bound)
            return Clearance(float(best), *self.names[best_k])
        best, best_k = np.inf, -1
        for k in order.tolist():
            if bound[k] >= best:
                break
            d = pin.computeDistance(geom, gdata, k).min_distance
            if d < best:
                best, best_k = d, k
        return Clearance(float(best), *self.names[best_k])


# ------------------------------------------------------------------ reports

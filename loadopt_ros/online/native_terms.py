"""The follow cycle's kinematic terms at q: one compiled call where the extension runs.

A follow cycle starts from the load terms at q (``statics.load_terms`` with
``gravity_pass=False``: G, dG, J^T w and its derivative, tau, the TCP pose and Jacobian) and the
task error and its Jacobian there (``TaskManifold.error_and_jacobian``). In Python these are
about twenty pinocchio and numpy calls; ``_native.FollowTerms`` (native/src/follow_terms.cpp,
the same formulas in C++ over pinocchio's C++ API) gives all of them from one call. A cycle
after the follow loop's sleep costs by the calls it makes (cold caches), so one call for twenty
is what lowers the node's CPU per cycle. With the held rows set (``set_held``: n - 1 held
components, the follower's usual case) the same call also gives the cycle's first steps on them
(``held``): the null direction of descent.null_direction by one LU solve with its lower bound of
sigma_min, ||Jf||_F, and the pose correction -gain Jf^T (Jf Jf^T + damping I)^-1 e_f with its
Cholesky factor (follower.py takes them where the lower bound decides, as it does in Python);
from that call's e, Je and factor, ``linear_reprojection`` gives correction.py's at-rest
first-order re-projection in one more call (None where the correction pushes a joint past its
limit: the Python active set takes that cycle).

``CycleTerms.at`` takes the compiled call where ``_native_ik`` allows compiled kinematics for
the model (the extension built, ``LOADOPT_NATIVE`` not ``0``, the plain layout, the compiled
kinematics checked against pinocchio's Python ones) and the compiled terms agree with the
Python ones at a check configuration within ``CHECK_TOL`` (relative to the terms' size;
otherwise once a warning); everywhere else, and for arguments of the wrong size (whose error the
Python path words), the Python path. Both give the same terms within 1e-9
(test/test_follow_native_terms.py checks both against pinocchio-Python and finite differences).
Units: statics.py (loads N m | N, wrench in base axes) and manifold.py (e in m, rad).
"""

import logging
import math
from typing import TYPE_CHECKING, Any, List, Optional, Tuple

import numpy as np

from .. import _native_ik
from ..statics import LoadTerms, load_terms

from .descent import COS_MIN, null_direction, spd_solve_factor

if TYPE_CHECKING:
    from ..manifold import TaskManifold
    from ..model import RobotModel

_log = logging.getLogger(__name__)

CHECK_TOL = 1e-9  # compiled vs Python terms at the check configuration, relative to their size
Terms = Tuple[LoadTerms, np.ndarray, np.ndarray]  # (load terms, e (6), Je (6 x n)) at q


def compiled_terms(model: "RobotModel") -> Optional[Any]:
    """A ``_native.FollowTerms`` of ``model`` (computing in its thread's pinocchio Data of the
    model), or None where the Python path runs (see the module docstring)."""
    if not _native_ik.enabled() or not model.plain_layout:
        return None
    native: Any = _native_ik._native
    if not hasattr(native, "FollowTerms"):  # an extension built before follow_terms.cpp
        return None
    kin = _native_ik._model_kinematics(model)
    if kin is None:
        return None
    return native.FollowTerms(kin, np.ascontiguousarray(model.ancestor, dtype=float))


class CycleTerms:
    """The terms of one follow session's cycles on (model, its task manifold ``man``, whose
    target ``at`` reads each time)."""

    def __init__(self, model: "RobotModel", man: "TaskManifold") -> None:
        self.model, self.man = model, man
        self._shape_q = (model.nq,)
        native = compiled_terms(model)
        if native is not None:
            err = self._difference(native)
            if not err <= CHECK_TOL:
                _log.warning(
                    "compiled follow terms disabled for this model: they differ from the "
                    "Python ones by %.3g (relative; tolerance %.1g)",
                    err,
                    CHECK_TOL,
                )
                native = None
        self.native = native  # None: the Python path
        # (t or None, lower, ||Jf||_F, dq_t or None, the upper Cholesky factor or None) of the
        # last ``at`` with held rows set (None: none set, or the Python path)
        self.held: Optional[tuple] = None

    def at(self, q: np.ndarray, w: np.ndarray) -> Terms:
        """(load terms, e, Je) at q (rad | m, float array) for the wrench w (6, N and N m)."""
        native, man = self.native, self.man
        if native is None or q.shape != self._shape_q or w.shape != (6,):
            self.held = None
            return self.python(q, w)
        t = native.terms(q, w, man.p_target, man._RtT)
        self.held = t[11]
        return LoadTerms(*t[:9]), t[9], t[10]

    def set_held(self, fixed: np.ndarray, damping: float, gain: float) -> None:
        """The held rows (pose components, n - 1 of them; others: no held outputs) and the pose
        correction's damping and gain of ``held``; checked once against the Python formulas at
        the check configuration (off, with a warning, where they differ by more than
        CHECK_TOL)."""
        native = self.native
        if native is None or len(fixed) != self.model.nq - 1:
            return
        if not (hasattr(native, "set_held") and hasattr(native, "linear_reprojection")):
            return  # an extension built before these: the terms only
        native.set_held([int(k) for k in fixed], COS_MIN, float(damping), float(gain))
        err = self._held_difference(fixed, damping, gain)
        if not err <= CHECK_TOL:
            _log.warning(
                "compiled held-row steps disabled for this model: they differ from the Python "
                "ones by %.3g (relative; tolerance %.1g)",
                err,
                CHECK_TOL,
            )
            native.set_held([], COS_MIN, 0.0, 1.0)
            self.held = None

    def python(self, q: np.ndarray, w: np.ndarray) -> Terms:
        """``at`` by the Python path (the fallback and the reference)."""
        terms = load_terms(self.model, q, w, gravity_pass=False)  # G from the derivatives' pass
        e, Je, _ = self.man.error_and_jacobian(terms.p, terms.R, terms.J)
        return terms, e, Je

    def _held_difference(self, fixed: np.ndarray, damping: float, gain: float) -> float:
        """The largest difference of ``held`` from descent.null_direction and the damped
        least-squares solve at the check configuration (inf where one of them fails)."""
        q, w = self._check_point()
        _, e, Je = self.at(q, w)
        held = self.held
        assert held is not None
        t, lower, top, dq, U = held
        Jf, ef = Je[fixed], e[fixed]
        m = Jf.shape[0]
        ref = null_direction(Jf, np.hstack((np.zeros((m, 1)), np.eye(m))))
        A = Jf.dot(Jf.T)
        A.flat[:: m + 1] += damping
        x, factor = spd_solve_factor(A, ef)
        if (ref is None) != (t is None) or (factor is None) != (dq is None):
            return math.inf  # one of them failed where the other did not
        pairs: List[Tuple[Any, Any]] = [(top, math.sqrt(np.vdot(Jf, Jf)))]
        if ref is not None:
            pairs += [(t, ref[0]), (lower, ref[1])]
        if factor is not None:
            pairs += [(dq, -gain * Jf.T.dot(x)), (np.triu(U), np.triu(factor))]
        return max(_relative(a, b) for a, b in pairs)

    def _check_point(self) -> Tuple[np.ndarray, np.ndarray]:
        """A fixed configuration inside the limits and a fixed wrench."""
        model = self.model
        lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
        hi = np.where(np.isfinite(model.upper), model.upper, 1.0)
        q = lo + (hi - lo) * np.linspace(0.35, 0.65, model.nq)
        return q, np.array([3.0, -2.0, 5.0, 0.4, -0.3, 0.2])

    def _difference(self, native: Any) -> float:
        """The largest difference between the compiled and the Python terms at a fixed
        configuration inside the limits and a fixed wrench, relative to max(1, their size)."""
        q, w = self._check_point()
        t = native.terms(q, w, self.man.p_target, self.man._RtT)
        ref, e, Je = self.python(q, w)
        return max(_relative(a, b) for a, b in zip(t, (*ref, e, Je)))


def _relative(a: Any, b: Any) -> float:
    """max |a - b| relative to max(1, max |b|)."""
    b = np.asarray(b, dtype=float)
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    return float(np.abs(np.asarray(a, dtype=float) - b).max(initial=0.0)) / scale

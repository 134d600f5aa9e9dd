"""The follow cycle's kinematic terms at q: one compiled call where the extension runs.

A follow cycle starts from the load terms at q (``statics.load_terms`` with
``gravity_pass=False``: G, dG, J^T w and its derivative, tau, the TCP pose and Jacobian) and the
task error and its Jacobian there (``TaskManifold.error_and_jacobian``). In Python these are
about twenty pinocchio and numpy calls; ``_native.FollowTerms`` (native/src/follow_terms.cpp,
the same formulas in C++ over pinocchio's C++ API) gives all of them from one call. A cycle
after the follow loop's sleep costs by the calls it makes (cold caches), so one call for twenty
is what lowers the node's CPU per cycle.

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
from typing import TYPE_CHECKING, Any, Optional, Tuple

import numpy as np

from .. import _native_ik
from ..statics import LoadTerms, load_terms

if TYPE_CHECKING:
    from ..manifold import TaskManifold
    from ..model import RobotModel

_log = logging.getLogger(__name__)

CHECK_TOL = 1e-9  # compiled vs Python terms at the check configuration, relative to their size
Terms = Tuple[LoadTerms, np.ndarray, np.ndarray]  # (load terms, e (6), Je (6 x n)) at q


def compiled_terms(model: "RobotModel") -> Optional[Any]:
    """A ``_native.FollowTerms`` of ``model`` (its own pinocchio Data), or None where the Python
    path runs (see the module docstring)."""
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

    def at(self, q: np.ndarray, w: np.ndarray) -> Terms:
        """(load terms, e, Je) at q (rad | m, float array) for the wrench w (6, N and N m)."""
        native, man = self.native, self.man
        if native is None or q.shape != self._shape_q or w.shape != (6,):
            return self.python(q, w)
        t = native.terms(q, w, man.p_target, man._RtT)
        return LoadTerms(*t[:9]), t[9], t[10]

    def python(self, q: np.ndarray, w: np.ndarray) -> Terms:
        """``at`` by the Python path (the fallback and the reference)."""
        terms = load_terms(self.model, q, w, gravity_pass=False)  # G from the derivatives' pass
        e, Je, _ = self.man.error_and_jacobian(terms.p, terms.R, terms.J)
        return terms, e, Je

    def _difference(self, native: Any) -> float:
        """The largest difference between the compiled and the Python terms at a fixed
        configuration inside the limits and a fixed wrench, relative to max(1, their size)."""
        model = self.model
        lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
        hi = np.where(np.isfinite(model.upper), model.upper, 1.0)
        q = lo + (hi - lo) * np.linspace(0.35, 0.65, model.nq)
        w = np.array([3.0, -2.0, 5.0, 0.4, -0.3, 0.2])
        t = native.terms(q, w, self.man.p_target, self.man._RtT)
        ref, e, Je = self.python(q, w)
        err = 0.0
        for a, b in zip(t, (*ref, e, Je)):
            b = np.asarray(b)
            scale = max(1.0, float(np.abs(b).max(initial=0.0)))
            err = max(err, float(np.abs(np.asarray(a) - b).max(initial=0.0)) / scale)
        return err

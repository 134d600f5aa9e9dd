"""The load terms at the refinement's SLSQP iterates, compiled where the extension is built.

``loadopt_ros._native.RefineTerms`` (native/src/refine_terms.cpp, pybind11 over pinocchio's C++
API, built with the compiled IK by scripts/bootstrap.sh) computes ``statics.load_terms`` (G, dG,
a, da, tau, dtau, the TCP pose and Jacobian; statics.py owns the formulas, conventions and
units) in one call instead of ~40 numpy and pinocchio calls. ``terms_function`` gives the
refinement the compiled one, and ``statics.load_terms`` itself where

- the extension is missing, or ``LOADOPT_NATIVE`` is ``0`` (``_native_ik.enabled``);
- the model is not of the plain layout, or its compiled kinematics failed their check
  (``_native_ik``), or the compiled terms differ from ``statics.load_terms`` at a check
  configuration by more than ``_CHECK_TOL`` relative (then once a warning).

The two agree to rounding (~1e-15 relative: other summation orders), not bit for bit; the
answers agree within the solve log's replay tolerance (test/test_native_terms.py checks the
compiled terms against finite differences of tau and of the TCP pose, and against Python).
"""

import logging
import weakref
from typing import TYPE_CHECKING, Any, Callable, Optional

import numpy as np

from .. import _native_ik
from ..arrays import Vector
from ..statics import LoadTerms, load_terms

if TYPE_CHECKING:
    from ..model import RobotModel

_log = logging.getLogger(__name__)
_CHECK_TOL = 1e-9  # relative (to max(1, |value|)): compiled vs Python terms at the check point
_kernels: "weakref.WeakKeyDictionary[RobotModel, Any]" = weakref.WeakKeyDictionary()


def terms_function(model: "RobotModel", wrench: Vector) -> Callable[[Vector], LoadTerms]:
    """Returns q -> ``LoadTerms`` at q (rad | m) for ``wrench`` (N, N m; statics.py's w): the
    compiled terms where available (module docstring), else ``statics.load_terms``."""
    w = np.asarray(wrench, dtype=float).ravel()
    kern = _kernel(model) if w.size == 6 else None
    if kern is None:
        return lambda q: load_terms(model, q, w)
    F, M = model.R_base @ w[:3], model.R_base @ w[3:]

    def compiled(q: Vector) -> LoadTerms:
        if not np.all(np.isfinite(q)) or np.shape(q) != (model.nq,):
            return load_terms(model, q, w)  # its error names the bad value
        G, dG, a, da, tau, dtau, p, R, J = kern.compute(q, F, M)
        return LoadTerms(G=G, dG=dG, a=a, da=da, tau=tau, dtau=dtau, p=p, R=R, J=J)

    return compiled


def native_in_use(model: "RobotModel") -> bool:
    """Whether ``terms_function`` gives the compiled terms for ``model``."""
    return _kernel(model) is not None


def _kernel(model: "RobotModel") -> Optional[Any]:
    """The compiled terms of ``model`` (one per model, cached), None where Python runs."""
    if not _native_ik.enabled() or not model.plain_layout:
        return None
    if model in _kernels:
        return _kernels[model]
    kern = None
    kin = _native_ik.model_kinematics(model)
    if kin is not None:
        try:
            kern = _native_ik.module().RefineTerms(kin, np.asarray(model.ancestor, dtype=float))
            err = _check(model, kern)
            if err > _CHECK_TOL:
                _log.warning(
                    "compiled load terms disabled for this model: they differ from "
                    "statics.load_terms by %.3g relative (tolerance %.1g)",
                    err,
                    _CHECK_TOL,
                )
                kern = None
        except (RuntimeError, ValueError) as exc:
            _log.warning("compiled load terms disabled for this model: %s", exc)
            kern = None
    _kernels[model] = kern
    return kern


def _check(model: "RobotModel", kern: Any) -> float:
    """The largest relative difference between the compiled and the Python terms at a fixed
    configuration inside the limits, for a wrench with every component nonzero."""
    lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
    hi = np.where(np.isfinite(model.upper), model.upper, 1.0)
    q = lo + (hi - lo) * np.linspace(0.7, 0.3, model.nq)
    w = np.array([11.0, -23.0, 37.0, 1.3, -2.9, 0.7])
    ref = load_terms(model, q, w)
    got = kern.compute(q, model.R_base @ w[:3], model.R_base @ w[3:])
    names = ("G", "dG", "a", "da", "tau", "dtau", "p", "R", "J")
    err = 0.0
    for name, value in zip(names, got):
        r = np.asarray(getattr(ref, name))
        err = max(err, float(np.max(np.abs(value - r) / np.maximum(1.0, np.abs(r)))))
    return err

"""The load terms at the refinement's SLSQP iterates, compiled where the extension is built.

``loadopt_ros._native.RefineTerms`` (native/src/refine_terms.cpp, pybind11 over pinocchio's C++
API, built with the compiled IK by scripts/bootstrap.sh) computes ``statics.load_terms`` (G, dG,
a, da, tau, dtau, the TCP pose and Jacobian; statics.py owns the formulas, conventions and
units) and the task error with its Jacobian (``manifold.pose_error``, ``pose_error_jacobian``)
in one call instead of ~50 numpy and pinocchio calls. ``iterate_function`` gives the refinement
the compiled one, and the Python functions where

- the extension is missing, or ``LOADOPT_NATIVE`` is ``0`` (``_native_ik.enabled``);
- the model is not of the plain layout, or its compiled kinematics failed their check
  (``_native_ik``), or the compiled terms differ from ``statics.load_terms`` at a check
  configuration by more than ``_CHECK_TOL`` relative (then once a warning).

``refine_iterate`` gives the refinement's SLSQP loop ``RefineIterate`` (the same terms, then the
objective's smooth form with its gradient, the held rows of e with de/dq and the epigraph rows of
``max`` / ``force``, written straight into SLSQP's arrays: one compiled call per iterate and one
per derivative request instead of ~15 Python calls; search/refine.py ``_Evaluations``). Its
epigraph rows and held rows are those of objectives.py and manifold.py bit for bit (the same
operations), the ``rms`` objective's sums are in index order (numpy leaves theirs to the BLAS
kernel: the same value within rounding).

The two agree to rounding (~1e-15 relative: other summation orders), not bit for bit; the
answers agree within the solve log's replay tolerance (test/test_native_terms.py checks the
compiled terms against finite differences of tau and of the TCP pose, and against Python).
"""

import logging
import weakref
from typing import TYPE_CHECKING, Any, Callable, Optional, Tuple

import numpy as np

from .. import _native_ik
from ..arrays import Matrix, NDArray, Vector
from ..manifold import pose_error, pose_error_jacobian
from ..statics import LoadTerms, load_terms

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..objectives import SmoothForm

_log = logging.getLogger(__name__)
_CHECK_TOL = 1e-9  # relative (to max(1, |value|)): compiled vs Python terms at the check point
_kernels: "weakref.WeakKeyDictionary[RobotModel, Any]" = weakref.WeakKeyDictionary()


Iterate = Tuple[LoadTerms, Vector, Matrix]  # the load terms, the task error e (6) and de/dq


def iterate_function(
    model: "RobotModel", wrench: Vector, p_target: Vector, R_target: Matrix
) -> Callable[[Vector], Iterate]:
    """Returns q -> (``LoadTerms``, e, de/dq) at q (rad | m) for ``wrench`` (N, N m; statics.py's
    w) and the target pose (p* (m), R*; base axes; e as ``manifold.pose_error``, de/dq as
    ``manifold.pose_error_jacobian``): compiled where available (module docstring), else
    ``statics.load_terms`` and the manifold's functions."""
    w = np.asarray(wrench, dtype=float).ravel()
    p_t, R_t = np.asarray(p_target, dtype=float), np.asarray(R_target, dtype=float)
    kern = _kernel(model) if w.size == 6 else None

    def python(q: Vector) -> Iterate:
        t = load_terms(model, q, w)
        return t, pose_error(t.p, t.R, p_t, R_t), pose_error_jacobian(t.R, t.J, R_t)

    if kern is None:
        return python
    F, M, R_t_T = model.R_base @ w[:3], model.R_base @ w[3:], np.ascontiguousarray(R_t.T)
    n = model.nq

    def compiled(q: Vector) -> Iterate:
        if q.shape != (n,) or not np.isfinite(q).all():
            return python(q)  # statics.load_terms' checks and NaN terms
        G, dG, a, da, tau, dtau, p, R, J, e, Je = kern.compute(q, F, M, p_t, R_t_T)
        return LoadTerms(G=G, dG=dG, a=a, da=da, tau=tau, dtau=dtau, p=p, R=R, J=J), e, Je

    return compiled


def terms_function(model: "RobotModel", wrench: Vector) -> Callable[[Vector], LoadTerms]:
    """Returns q -> ``LoadTerms`` at q (rad | m) for ``wrench``: ``iterate_function``'s terms."""
    f = iterate_function(model, wrench, np.zeros(3), np.eye(3))
    return lambda q: f(np.asarray(q, dtype=float))[0]


OBJECTIVE_CODES = {"rms": 0, "max": 1, "force": 2}  # RefineIterate's objective numbers
_iterates: "weakref.WeakKeyDictionary[RobotModel, Any]" = weakref.WeakKeyDictionary()
# model -> the settings its iterate was last configured with (bytes of each), but the rms scale
_configured: "weakref.WeakKeyDictionary[RobotModel, Tuple[Any, ...]]" = weakref.WeakKeyDictionary()


def refine_iterate(
    model: "RobotModel",
    wrench: Vector,
    p_target: Vector,
    R_target: Matrix,
    held: "NDArray[np.intp]",
    objective: str,
    form: "SmoothForm",
    weights: Vector,
) -> Optional[Any]:
    """Returns the model's compiled SLSQP iterate (``loadopt_ros._native.RefineIterate``,
    native/src/refine_terms.hpp: the load terms and task error as ``iterate_function``, then the
    objective's smooth form ``form`` (f, df/dx), the ``held`` rows of e with de/dq and the
    epigraph rows written straight into SLSQP's arrays) configured for this refinement, the
    epigraph rows right after the held ones (``RefineIterate.configure``'s ``epigraph_row``
    moves them); None where ``iterate_function`` would give the Python terms or the objective
    has no compiled form. One per model: configured anew for each refinement (only its rms
    scale where the rest is the last refinement's)."""
    w = np.asarray(wrench, dtype=float).ravel()
    code = OBJECTIVE_CODES.get(objective)
    if code is None or w.size != 6 or (code != 0) != (form.rows is not None):
        return None
    if _kernel(model) is None:  # the compiled terms and their check (module docstring)
        return None
    it = _iterates.get(model)
    if it is None:
        kin = _native_ik.model_kinematics(model)
        it = _native_ik.module().RefineIterate(kin, np.asarray(model.ancestor, dtype=float))
        _iterates[model] = it
    rows, n = form.rows, model.nq
    p_t, R_t = np.asarray(p_target, dtype=float), np.asarray(R_target, dtype=float)
    if rows is None:
        sel, k, T = np.zeros(0, dtype=np.intp), np.zeros(0), np.zeros(0)
    else:
        sel = np.arange(n) if rows.sel is None else rows.sel
        k, T = rows.k, rows.T
    weights = np.asarray(weights, dtype=float)
    key = tuple(np.asarray(v).tobytes() for v in (w, p_t, R_t, held, sel, k, T, weights)) + (code,)
    if _configured.get(model) == key:  # the same problem as the last refinement's
        if code == 0:
            it.set_scale(float(form.scale))
        return it
    it.configure(
        model.R_base @ w[:3], model.R_base @ w[3:], p_t, np.ascontiguousarray(R_t.T),
        [int(h) for h in held], code, [int(i) for i in sel], np.asarray(k, dtype=float),
        np.asarray(T, dtype=float), weights, float(form.scale), len(held),
    )  # fmt: skip
    _configured[model] = key
    return it


def iterate_terms(it: Any) -> Iterate:
    """Returns (``LoadTerms``, e, de/dq) of a ``refine_iterate`` kernel's last computed x."""
    G, dG, a, da, tau, dtau, p, R, J, e, Je = it.terms()
    return LoadTerms(G=G, dG=dG, a=a, da=da, tau=tau, dtau=dtau, p=p, R=R, J=J), e, Je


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
    p_t, R_t = np.array([0.1, -0.2, 0.3]), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0, 0, 1]])
    ref = load_terms(model, q, w)
    want = [np.asarray(v) for v in ref] + [
        pose_error(ref.p, ref.R, p_t, R_t),
        pose_error_jacobian(ref.R, ref.J, R_t),
    ]
    got = kern.compute(q, model.R_base @ w[:3], model.R_base @ w[3:], p_t, R_t.T.copy())
    err = 0.0
    for value, r in zip(got, want):
        err = max(err, float(np.max(np.abs(value - r) / np.maximum(1.0, np.abs(r)))))
    return err

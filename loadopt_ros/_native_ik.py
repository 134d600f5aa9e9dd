"""The compiled IK kernel and the switch between it and the Python IK.

``loadopt_ros._native`` is a C++ extension (``native/``, pybind11 over pinocchio's C++ API from
the ``pin`` wheel) that scripts/bootstrap.sh builds into this folder. It runs the iteration of
``TaskManifold.project_many`` (loadopt_ros/manifold.py owns the algorithm, the conventions and
the units) seed by seed in C++: the same error, damping, active set, step-length rule, clamp and
stall rule, the held rows and the bounded free components' pull-back. The Python iteration stays
as the fallback and is used when

- the extension is missing or does not import (a plain ``pip install`` or a colcon build of the
  package does not build it): never an error, ``native_error()`` says why;
- the environment variable ``LOADOPT_NATIVE`` is ``0`` (read when a ``TaskManifold`` is made);
- the model is not of the plain layout (continuous joints, whose pinocchio configuration is
  cos/sin pairs), or the compiled model disagrees with pinocchio's Python one at a check
  configuration (then once a warning).

The kernels run without the GIL and compute in a pinocchio Data of their model's per thread
(``Kinematics``; one Data of a 7-joint arm is ~100 KB, and a path keeps a manifold per
waypoint): manifolds may project in parallel threads, one manifold from one thread at a time (as
in Python, where a model's Data is shared). Both give the same answers within the solve log's
replay tolerance (test/test_native_ik.py checks native against Python, and both against
pinocchio's forward kinematics).

``trace_kernel`` is the same switch for the compiled steps of a self-motion trace
(``_native.TraceKernel``; loadopt_ros/search/tracing.py owns the algorithm), with one more check
per model: the compiled gravity loads against pinocchio's Python ones.
"""

import importlib
import logging
import os
import weakref
from typing import TYPE_CHECKING, Any, Optional, Tuple

import numpy as np

from .arrays import ArrayLike, Vector

if TYPE_CHECKING:
    from .model import RobotModel

_log = logging.getLogger(__name__)

_native: Any = None
try:  # pinocchio first: it loads the libraries the extension links to
    import pinocchio as pin

    # The compiled module by its computed name: it is no .py file of the layer graph
    # (scripts/import_layers.py), which would read a literal one as an import of the package
    # facade; it imports nothing of the package.
    _native = importlib.import_module(__name__.rpartition(".")[0] + "._native")
    _IMPORT_ERROR = ""
except Exception as exc:  # any import failure leaves the Python IK in charge
    _native = None
    _IMPORT_ERROR = f"{type(exc).__name__}: {exc}"

ENV_SWITCH = "LOADOPT_NATIVE"  # "0": the Python IK even when the extension is built
_CHECK_TOL = 1e-9  # m | rad: compiled vs Python kinematics at the check configuration
_kinematics: "weakref.WeakKeyDictionary[RobotModel, Any]" = weakref.WeakKeyDictionary()


def available() -> bool:
    """Whether the compiled extension imported (regardless of ``LOADOPT_NATIVE``)."""
    return _native is not None


def native_error() -> str:
    """Why the extension did not import ("" when it did)."""
    return _IMPORT_ERROR


def enabled() -> bool:
    """Whether new manifolds use the compiled IK: built, and ``LOADOPT_NATIVE`` is not ``0``."""
    return _native is not None and os.environ.get(ENV_SWITCH, "1").strip() != "0"


def kernel(
    model: "RobotModel",
    fixed: ArrayLike,
    bounded: ArrayLike,
    tol: Vector,
    box: Tuple[Vector, Vector, Vector, Vector],
) -> Optional[Any]:
    """The compiled IK (``_native.IkKernel``) of one task on ``model``: the held components
    ``fixed`` and the bounded free ones ``bounded`` (0..5) with their tolerances ``tol`` (m |
    rad), ``box`` = (lo, hi, lo_in, hi_in) the joint box (rad | m) and the active set's "at a
    limit" thresholds. None where the Python IK runs (see the module docstring)."""
    if not enabled() or not model.plain_layout:
        return None
    kin = _model_kinematics(model)
    if kin is None:
        return None
    lo, hi, lo_in, hi_in = (np.asarray(v, dtype=float) for v in box)
    return _native.IkKernel(
        kin,
        np.asarray(fixed, dtype=int).tolist(),
        np.asarray(bounded, dtype=int).tolist(),
        np.asarray(tol, dtype=float),
        lo,
        hi,
        lo_in,
        hi_in,
    )


_OBJECTIVES = {"rms": 0, "max": 1, "force": 2}  # the compiled costs (native/src/trace_kernel.cpp)
_gravity_ok: "weakref.WeakKeyDictionary[RobotModel, bool]" = weakref.WeakKeyDictionary()


def trace_kernel(
    model: "RobotModel",
    fixed: ArrayLike,
    box: Tuple[Vector, Vector],
    periodic: ArrayLike,
    wrench: Vector,
    weights: Vector,
    tau_max: Vector,
    objective: str,
) -> Optional[Any]:
    """The compiled self-motion steps (``_native.TraceKernel``, loadopt_ros/search/tracing.py
    owns the algorithm) of one task on ``model``: held components ``fixed`` (n - 1 of them),
    ``box`` = (box_lo, box_hi) the joint box (rad | m; periodic joints unbounded), ``periodic``
    the joints compared modulo a turn, ``wrench`` (base axes; N, N m), the objective's
    ``weights``, ``tau_max`` and name. None where the Python trace runs: as ``kernel``, and for
    another number of held rows or an objective without a compiled cost."""
    fixed = np.asarray(fixed, dtype=int)
    if not enabled() or not model.plain_layout or fixed.size != model.nq - 1:
        return None
    kin = _model_kinematics(model)
    if kin is None or objective not in _OBJECTIVES or not _gravity_agrees(model, kin):
        return None
    return _native.TraceKernel(
        kin,
        fixed.tolist(),
        np.asarray(box[0], dtype=float),
        np.asarray(box[1], dtype=float),
        [bool(v) for v in np.asarray(periodic)],
        np.asarray(wrench, dtype=float),
        np.asarray(weights, dtype=float),
        np.asarray(tau_max, dtype=float),
        _OBJECTIVES[objective],
    )


def _gravity_agrees(model: "RobotModel", kin: Any) -> bool:
    """Whether the compiled gravity loads equal pinocchio's Python ones (within 1e-9 of their
    rms, N m | N) at the check configuration of ``_check`` (once per model)."""
    if model not in _gravity_ok:
        lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
        hi = np.where(np.isfinite(model.upper), model.upper, 1.0)
        q = lo + (hi - lo) * np.linspace(0.3, 0.7, model.nq)
        n = model.nq
        inf = np.full(n, np.inf)
        probe = _native.TraceKernel(
            kin, list(range(n - 1)), -inf, inf, [False] * n, np.zeros(6), np.ones(n), inf, 0
        )
        G = pin.computeGeneralizedGravity(model.pin_model, model.data, q)
        err = abs(probe.cost(q, np.zeros((6, n))) - float(np.sqrt(G.dot(G))))
        _gravity_ok[model] = bool(err <= _CHECK_TOL * max(1.0, float(np.abs(G).max())))
        if not _gravity_ok[model]:
            _log.warning(
                "compiled trace disabled for this model: gravity loads differ by %.3g", err
            )
    return _gravity_ok[model]


def _model_kinematics(model: "RobotModel") -> Optional[Any]:
    """The compiled kinematics of ``model`` (one per model, cached), None if it fails its
    check."""
    if model in _kinematics:
        return _kinematics[model]
    kin = None
    try:
        kin = _native.Kinematics(
            model.pin_model.saveToString(),
            int(model.tcp_id),
            np.asarray(model.R_base, dtype=float),
            np.asarray(model.oMb.translation, dtype=float),
        )
        err = _check(model, kin)
        if err > _CHECK_TOL:
            _log.warning(
                "compiled IK disabled for this model: its kinematics differ from pinocchio's "
                "by %.3g (tolerance %.1g)",
                err,
                _CHECK_TOL,
            )
            kin = None
    except (RuntimeError, ValueError) as exc:
        _log.warning("compiled IK disabled for this model: %s", exc)
        kin = None
    _kinematics[model] = kin
    return kin


def _check(model: "RobotModel", kin: Any) -> float:
    """The largest difference (m | rad) between the compiled and the Python TCP pose and
    Jacobian at a fixed configuration inside the limits."""
    lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
    hi = np.where(np.isfinite(model.upper), model.upper, 1.0)
    q = lo + (hi - lo) * np.linspace(0.3, 0.7, model.nq)
    probe = _native.IkKernel(kin, [], [], np.zeros(0), lo, hi, lo, hi)
    e, _, J = probe.error_jacobian(q, np.zeros(3), np.eye(3))
    p, R, Jp = model.kinematics(q)
    return max(
        float(np.abs(e[:3] - p).max()),
        float(np.abs(e[3:] - pin.log3(R)).max()),
        float(np.abs(J - Jp).max()),
    )


def model_kinematics(model: "RobotModel") -> Optional[Any]:
    """The compiled kinematics of ``model`` (shared by its compiled kernels; None if the model
    failed its check or the extension is missing): search/native_terms.py uses it."""
    return _model_kinematics(model) if _native is not None else None


def module() -> Any:
    """The compiled extension module (None when it did not import)."""
    return _native

"""SLSQP's iteration driven directly: the same steps as ``scipy.optimize.minimize(method="SLSQP")``
with less of scipy's per-call wrapping.

``scipy.optimize.minimize`` wraps the objective in a ``ScalarFunction`` (array copies and
comparisons per call) and each constraint in a dict whose ``fun`` and ``jac`` it calls one by
one, stacking the rows into SLSQP's arrays; on the free-axis solves of the solver bench that
wrapping was ~20 % of a solve's CPU time (cProfile). ``run`` calls scipy's compiled SLSQP step
(``scipy.optimize._slsqplib.slsqp``, the routine ``minimize`` itself loops over) with the
objective value and gradient, the constraint values d and their Jacobian C filled in place by
one ``Iterate`` object per SLSQP run. It passes the compiled step the same arrays, in the same
order (equality rows first), at the same points as ``minimize`` does, so it returns the same x
bit for bit (test/test_slsqp_loop.py checks it against ``minimize``).

The compiled step is a private scipy function, and ``run`` repeats the loop of one scipy
release's ``_minimize_slsqp``: ``available()`` is False when the step does not import, when scipy
is another minor release than the one the loop was checked against (``CHECKED_SCIPY``, the
version requirements.lock pins), or when ``LOADOPT_SLSQP_LOOP`` is ``0``; the refinement then
calls ``minimize`` (search/refine.py).
"""

import functools
import os
from typing import Any, Callable, List, Optional, Tuple

import numpy as np
import scipy

from ..arrays import Matrix, Vector

try:  # the routine scipy 1.16+'s _minimize_slsqp loops over
    from scipy.optimize._slsqplib import slsqp as _step
except ImportError:  # pragma: no cover - another scipy
    _step = None

ENV_SWITCH = "LOADOPT_SLSQP_LOOP"  # "0": scipy.optimize.minimize even where the step imports
CHECKED_SCIPY = (1, 17)  # the scipy minor release whose _minimize_slsqp loop run repeats


def _scipy_minor(version: str) -> Tuple[int, ...]:
    """Returns (major, minor) of a scipy version string ("1.17.1" -> (1, 17))."""
    parts = version.split(".")[:2]
    return tuple(int("".join(ch for ch in p if ch.isdigit()) or 0) for p in parts)


@functools.lru_cache(maxsize=4)
def _minor_of(version: str) -> Tuple[int, ...]:
    """``_scipy_minor``, once per version string (``available`` is asked every refinement)."""
    return _scipy_minor(version)


def available() -> bool:
    """Whether ``run`` can be used: the compiled step imported, scipy is the checked release and
    ``LOADOPT_SLSQP_LOOP`` is not ``0``."""
    if _step is None or _minor_of(scipy.__version__) != CHECKED_SCIPY:
        return False
    return os.environ.get(ENV_SWITCH, "1").strip() != "0"


class Iterate:
    """What one SLSQP run evaluates at an iterate x: ``value(x)`` the objective f(x),
    ``gradient(x)`` df/dx, ``fill_values(x, d)`` the constraint values into d (m; equality rows
    first) and ``fill_jacobian(x, C)`` their Jacobian into C (m x len(x), every entry written).
    ``m_eq`` and ``m`` are the numbers of equality and of all constraint rows."""

    m_eq = 0
    m = 0

    def value(self, x: Vector) -> float:
        """Returns f(x)."""
        raise NotImplementedError

    def gradient(self, x: Vector) -> Vector:
        """Returns df/dx (len(x))."""
        raise NotImplementedError

    def fill_values(self, x: Vector, d: Vector) -> None:
        """Returns None; writes the constraint values at x into d."""
        raise NotImplementedError

    def fill_jacobian(self, x: Vector, C: Matrix) -> None:
        """Returns None; writes the constraint Jacobian at x into C."""
        raise NotImplementedError

    def values_at(self, x: Vector, d: Vector) -> float:
        """Returns f(x), the constraint values at x written into d (``value``, ``fill_values``;
        an Iterate may do both in one step)."""
        fx = self.value(x)
        if self.m:
            self.fill_values(x, d)
        return fx

    def derivatives_at(self, x: Vector, C: Matrix) -> Vector:
        """Returns df/dx, the constraint Jacobian at x written into C (``gradient``,
        ``fill_jacobian``)."""
        g = self.gradient(x)
        if self.m:
            self.fill_jacobian(x, C)
        return g


Bound = Tuple[Optional[float], Optional[float]]
Stop = Callable[[Vector], bool]  # after each major iteration: True ends the run at that x


BoundArrays = Tuple[Vector, Vector, Vector, Vector]  # lo, hi (+-inf for none), xl, xu (NaN)


def bound_arrays(bounds: List[Bound], n: int) -> BoundArrays:
    """(lo, hi, xl, xu): the bounds with +-inf for none (for the start's clip) and with NaN for
    none (the compiled step's convention), as ``_minimize_slsqp`` builds them."""
    if not bounds:
        lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    else:
        b = np.array([(np.nan if a is None else a, np.nan if c is None else c) for a, c in bounds])
        if b.shape[0] != n:
            raise IndexError("SLSQP: the bounds do not match x0")
        lo = np.where(np.isnan(b[:, 0]), -np.inf, b[:, 0])
        hi = np.where(np.isnan(b[:, 1]), np.inf, b[:, 1])
        if np.any(lo > hi):
            raise ValueError("SLSQP: a lower bound above its upper bound")
    xl = np.where(np.isfinite(lo), lo, np.nan)
    xu = np.where(np.isfinite(hi), hi, np.nan)
    return lo, hi, xl, xu


def _state(ftol: float, maxiter: int, m: int, meq: int, n: int) -> dict:
    """The compiled step's state, initialised as ``_minimize_slsqp`` does."""
    state: dict = dict.fromkeys(("alpha", "f0", "gs", "h1", "h2", "h3", "h4", "t", "t0"), 0.0)
    state.update(acc=ftol, tol=10.0 * ftol, itermax=int(maxiter), m=m, meq=meq, mode=0, n=n)
    state.update(exact=0, inconsistent=0, reset=0, iter=0, line=0)
    return state


def _buffer_size(n: int, m: int, meq: int) -> int:
    """The compiled step's work space (``_minimize_slsqp``'s bound)."""
    size = n * (n + 1) // 2 + 3 * m * n - (m + 5 * n + 7) * meq + 9 * m + 8 * n * n + 35 * n
    size += meq * meq + 28
    if m - meq == 0:
        size += 2 * n * (n + 1)
    return max(size, 1)


def run(
    it: Iterate,
    x0: Vector,
    bounds: List[Bound],
    maxiter: int,
    ftol: float,
    stop: Optional[Stop] = None,
    arrays: Optional[BoundArrays] = None,
) -> Tuple[Vector, int]:
    """Returns (x, exit mode) of SLSQP from x0 (the exit modes of ``scipy.optimize.minimize``'s
    SLSQP: 0 converged, 9 iteration limit, ...; -2: ended by ``stop``). ``bounds``: (lo, hi) per
    variable, None for none; ``arrays``: ``bound_arrays(bounds, len(x0))`` if the caller has
    them (refinements with the same bounds); ``stop(x)``: asked after each major iteration."""
    assert _step is not None, "slsqp_loop.run without the compiled step (see available())"
    x = np.asarray(x0, dtype=float).ravel().copy()
    n, m, meq = x.size, it.m, it.m_eq
    lo, hi, xl, xu = bound_arrays(bounds, n) if arrays is None else arrays
    if lo.size != n:
        raise IndexError("SLSQP: the bounds do not match x0")
    xl, xu = xl.copy(), xu.copy()  # the step's own (it is given writeable arrays)
    if np.all(lo == hi):
        raise ValueError("SLSQP: every variable is fixed by its bounds")
    x = np.clip(x, lo, hi)
    state = _state(ftol, maxiter, m, meq, n)
    indices = np.zeros(max(m + 2 * n + 2, 1), dtype=np.int32)
    buffer = np.zeros(_buffer_size(n, m, meq), dtype=np.float64)
    mult = np.zeros(max(1, m + 2 * n + 2), dtype=np.float64)
    C = np.zeros((max(1, m), n), dtype=np.float64, order="F")
    d = np.zeros(max(1, m), dtype=np.float64)
    fx = it.values_at(x, d)
    g = it.derivatives_at(x, C)
    iter_prev = 0
    while True:
        _step(state, fx, g, C, d, x, mult, xl, xu, buffer, indices)
        mode = state["mode"]
        if mode == 1:
            fx = it.values_at(x, d)
        elif mode == -1:
            g = it.derivatives_at(x, C)
        if state["iter"] > iter_prev and stop is not None and stop(np.copy(x)):
            return x, -2
        if abs(mode) != 1:
            return x, int(mode)
        iter_prev = state["iter"]


def minimize_reference(
    fun: Callable[[Vector], Tuple[float, Vector]],
    x0: Vector,
    constraints: List[dict],
    bounds: List[Bound],
    maxiter: int,
    ftol: float,
) -> Any:
    """``scipy.optimize.minimize`` with SLSQP and ``jac=True`` (the fallback, and the reference
    of the tests)."""
    from scipy.optimize import minimize

    return minimize(
        fun,
        x0,
        jac=True,
        method="SLSQP",
        constraints=constraints,
        bounds=bounds,
        options={"maxiter": maxiter, "ftol": ftol},
    )

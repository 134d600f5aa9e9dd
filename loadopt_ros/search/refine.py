"""Local refinement: SLSQP on the smooth form of the objective, analytic gradients.

The held task rows are equality constraints; every constraint of the manifold
(``loadopt_ros.constraints``) enters as SLSQP bounds (box constraints) or as inequalities
``c(q) >= 0`` with their Jacobians; the objective's epigraph constraints (``max``, ``force``) come
last. Which rows SLSQP sees and how they are written into its arrays: ``search/slsqp_rows.py``.
The result is projected back onto the manifold (IK) and evaluated.
"""

import weakref
from typing import TYPE_CHECKING, Any, Callable, Dict, List, NamedTuple, Optional, Tuple

import numpy as np
from scipy.optimize import minimize

from .. import objectives
from ..arrays import Matrix, NDArray, Vector
from ..constraints import Constraint, Point
from . import native_terms, slsqp_loop
from .problem import Problem, wrapped_diff
from .slsqp_rows import RESOLVES, Blocks, Rows, grown_rows, row_constraints, row_value, start_rows

if TYPE_CHECKING:
    from ..manifold import TaskManifold
    from ..statics import LoadTerms


class Refined(NamedTuple):
    """A refinement's result."""

    q: Vector  # configuration after SLSQP and the IK polish (rad | m)
    cost: float  # objective value there
    ok: bool  # admissible


class BasinStop:
    """``refine``'s ``stop``: ends a refinement once its iterate comes within ``radius`` (rad | m,
    joint-space norm, periodic joints wrapped) of a configuration in ``known`` (the results of
    the solve's earlier refinements) whose cost is no higher than the iterate's: it is
    descending into a basin already found, whose point is kept and refined further by the
    search anyway (search/driver.py). ``fired`` says whether it ended the last refinement it was
    asked about."""

    def __init__(self, prob: Problem, radius: float) -> None:
        self.prob, self.radius = prob, float(radius)
        self.known: List[Vector] = []
        self._Q = np.zeros((0, prob.n))
        self._C = np.zeros(0)
        self.fired = False
        self.cost_at: Optional[Callable[[Vector], float]] = None  # set by refine per run

    def add(self, q: Vector, cost: float) -> None:
        """Returns None; ``q`` (rad | m) of cost ``cost`` is a known basin from now on."""
        self.known.append(np.array(q, dtype=float))
        self._Q = np.array(self.known)
        self._C = np.append(self._C, float(cost))

    def reset(self) -> "BasinStop":
        """Returns itself, ``fired`` cleared (before a refinement)."""
        self.fired = False
        return self

    def __call__(self, x: Vector) -> bool:
        if self.radius <= 0.0 or not self.known:
            return False
        d = wrapped_diff(self.prob.man, self._Q, x[: self.prob.n])
        near = np.einsum("ij,ij->i", d, d) < self.radius * self.radius
        if not near.any():
            return False
        c = self.cost_at(x) if self.cost_at is not None else -np.inf
        self.fired = bool(np.any(self._C[near] <= c))
        return self.fired


class _Evaluations:
    """The load terms, task error and its Jacobian at the SLSQP iterate, computed once per x (SLSQP
    asks for objective and constraints at the same x), and the epigraph constraints per x.

    With ``form`` and the compiled terms (``native_terms.refine_iterate``) a finite x is computed
    by the compiled iterate ``kernel``, which also writes the objective, held and epigraph rows
    (``native`` says it holds x; the ``Point`` is then made only when asked for); otherwise
    ``native_terms.iterate_function``."""

    def __init__(self, prob: Problem, form: Optional[objectives.SmoothForm] = None) -> None:
        self.prob = prob
        man = prob.man
        self._iterate: Optional[Callable[[Vector], native_terms.Iterate]] = None  # made if needed
        self.kernel = None
        if form is not None:
            self.kernel = native_terms.refine_iterate(
                prob.model, prob.w, man.p_target, man.R_target, man.fixed, prob.objective,
                form, prob.weights,
            )  # fmt: skip
        self._nx = -1 if form is None else form.x0.size
        self.native = False
        self._point: Optional[Point] = None
        self._terms: Optional["LoadTerms"] = None  # the compiled iterate's, once asked for
        self._key: Optional[bytes] = None
        self._epi_key: Optional[bytes] = None

    def fresh(self, x: Vector) -> bool:
        """Returns ``native`` at x, the terms at x computed first where x is new (one evaluation,
        after a look at the clock: every SLSQP iterate; one iteration with many pairs costs 0.1
        s)."""
        key = x.tobytes()
        if key != self._key:
            prob = self.prob
            prob.check_time()
            kern = self.kernel
            self._terms = None
            if kern is not None and x.size == self._nx and kern.compute(x):  # finite x
                self.native, self._point = True, None
            else:
                q = x[: prob.n]
                if self._iterate is None:
                    man = prob.man
                    self._iterate = native_terms.iterate_function(
                        prob.model, prob.w, man.p_target, man.R_target
                    )
                t, e, Je = self._iterate(q)
                self.native, self._point = False, Point(q, e, t.J, Je, t)
            prob.evaluations += 1
            self._key = key
        return self.native

    def at(self, x: Vector) -> Point:
        """Returns the ``Point`` at the iterate x (q = x[:n], with e, J and Je; with the load
        terms where Python computed them, ``terms`` gives them in any case)."""
        self.fresh(x)
        if self._point is None:  # the constraints' rows need no load terms
            assert self.kernel is not None
            e, J, Je = self.kernel.error_terms()
            self._point = Point(x[: self.prob.n], e, J, Je, None)
        return self._point

    def objective(self, form: objectives.SmoothForm, x: Vector) -> Tuple[float, Vector]:
        """Returns (f, df/dx) of the smooth form at x (the compiled iterate's where it holds
        x)."""
        if self.fresh(x):
            assert self.kernel is not None
            f, g = self.kernel.objective()
            return float(f), g
        return form.fun(x, self.terms(x))

    def terms(self, x: Vector) -> "LoadTerms":
        """Returns the load terms at the iterate x."""
        terms = self.at(x).terms
        if terms is None:  # the compiled iterate's, fetched once per x
            if self._terms is None:
                self._terms = native_terms.iterate_terms(self.kernel)[0]
            terms = self._terms
        return terms

    def error(self, x: Vector) -> Tuple[Vector, Matrix]:
        """Returns the task error (6; m, rad) and its Jacobian de/dq (6 x n) at the iterate x."""
        point = self.at(x)
        assert point.e is not None and point.Je is not None
        return point.e, point.Je

    def epigraph(self, form: objectives.SmoothForm, x: Vector) -> objectives.Epigraph:
        """Returns the objective's epigraph rows at x (computed once per x)."""
        assert form.epigraph is not None
        key = x.tobytes()
        if key != self._epi_key:
            self._epi = form.epigraph(x, self.terms(x))
            self._epi_key = key
        return self._epi


def _padded(jac: Matrix, extra: int) -> Matrix:
    """d c / d q padded with zero columns for the objective's extra SLSQP variables."""
    return np.hstack((jac, np.zeros((jac.shape[0], extra)))) if extra else jac


def _slsqp_constraints(
    prob: Problem, ev: _Evaluations, form: objectives.SmoothForm, extra: int, rows: Rows
) -> List[Dict[str, Any]]:
    """SLSQP's constraint list: held task rows (eq), manifold constraints (ineq; their ``rows``),
    epigraph."""
    man = prob.man
    cons: List[Dict[str, Any]] = []
    if man.fixed.size:
        held = man.fixed
        cons.append(
            {
                "type": "eq",
                "fun": lambda x: ev.error(x)[0][held],
                "jac": lambda x: _padded(ev.error(x)[1][held], extra),
            }
        )
    for c, keep in zip(row_constraints(man), rows):
        if keep is not None:
            kept: NDArray[np.intp] = keep

            def kept_fun(x: Vector, c: Constraint = c, keep: NDArray[np.intp] = kept) -> Vector:
                return row_value(c, ev.at(x))[keep]

            def kept_jac(x: Vector, c: Constraint = c, keep: NDArray[np.intp] = kept) -> Matrix:
                return _padded(c.jacobian(ev.at(x))[keep], extra)

            if kept.size:
                cons.append({"type": "ineq", "fun": kept_fun, "jac": kept_jac})
            continue

        def fun(x: Vector, c: Constraint = c) -> Vector:
            return row_value(c, ev.at(x))

        def jac(x: Vector, c: Constraint = c) -> Matrix:
            return _padded(c.jacobian(ev.at(x)), extra)

        cons.append({"type": "ineq", "fun": fun, "jac": jac})
    if form.epigraph is not None:
        cons.append(
            {
                "type": "ineq",
                "fun": lambda x: ev.epigraph(form, x)[0],
                "jac": lambda x: np.hstack(
                    (ev.epigraph(form, x)[1], ev.epigraph(form, x)[2][:, None])
                ),
            }
        )
    return cons


def _slsqp_bounds(
    man: "TaskManifold",
    form: objectives.SmoothForm,
    box: Optional[Tuple[Vector, Vector]] = None,
) -> List[objectives.Bound]:
    """Box bounds of q (the intersection of every box constraint and of ``box``) and of the extra
    variables."""
    lo, hi = np.full(man.model.nq, -np.inf), np.full(man.model.nq, np.inf)
    if box is not None:
        lo, hi = np.maximum(lo, box[0]), np.minimum(hi, box[1])
    for c in man.constraints:
        box = c.bounds()
        if box is not None:
            lo, hi = np.maximum(lo, box[0]), np.minimum(hi, box[1])
    q_bounds = [
        (a if np.isfinite(a) else None, b if np.isfinite(b) else None) for a, b in zip(lo, hi)
    ]
    return q_bounds + list(form.extra_bounds)


class _Bounds(NamedTuple):
    """SLSQP's bounds of one refinement: the list (``_slsqp_bounds``) and its arrays."""

    bounds: List[objectives.Bound]
    arrays: Optional[slsqp_loop.BoundArrays]  # lo, hi (+-inf for none), xl, xu (NaN for none);
    # None for bounds SLSQP refuses (its error then ends the run: _slsqp_once)


# manifold -> {the objective's extra bounds: _Bounds}: without a ``box`` the bounds of every
# refinement of a manifold are the same (its box constraints' constant limits)
_BoundsMemo = Dict[Tuple[objectives.Bound, ...], "_Bounds"]
_BOUNDS: "weakref.WeakKeyDictionary[TaskManifold, _BoundsMemo]" = weakref.WeakKeyDictionary()


def _bounds_of(
    man: "TaskManifold", form: objectives.SmoothForm, box: Optional[Tuple[Vector, Vector]]
) -> _Bounds:
    """Returns the ``_Bounds`` of ``_slsqp_bounds(man, form, box)`` (made once per manifold and
    objective form where ``box`` is None)."""
    key = tuple(form.extra_bounds)
    memo = _BOUNDS.setdefault(man, {}) if box is None else {}
    hit = memo.get(key)
    if hit is None:
        bounds = _slsqp_bounds(man, form, box)
        try:
            arrays: Optional[slsqp_loop.BoundArrays] = slsqp_loop.bound_arrays(bounds, len(bounds))
        except ValueError:
            arrays = None
        hit = memo[key] = _Bounds(bounds, arrays)
    return hit


def refine(
    prob: Problem,
    q0: Vector,
    maxiter: int = 60,
    box: Optional[Tuple[Vector, Vector]] = None,
    stop: Optional[BasinStop] = None,
) -> Refined:
    """Returns the ``Refined`` point (q in rad | m, cost, admissible) of SLSQP from q0 on the
    smooth form of the objective, analytic gradients, then the IK polish.
    ``maxiter``: SLSQP iterations; ``box``: optional extra bounds (lo, hi) on q (rad | m, n each;
    the path refinement's neighbour steps), in q0's representation of the periodic joints. With
    ``box`` q0 is taken as it is (the path's real values, multi-turn joints within their limits);
    without, multi-turn joints are first moved into their range (``to_box``). ``stop``: ends
    SLSQP early when it returns True after an iteration (``BasinStop``; ``stop.fired`` then)."""
    man = prob.man
    if box is None:
        q0 = man.to_box(q0)  # SLSQP keeps the box bounds: periodic joints far from them
    c_start, _, _, _ = prob.evaluate(q0)
    form = objectives.get(prob.objective).smooth_form(q0, c_start, prob.weights, prob.tau_max)
    ev = _Evaluations(prob, form)
    if stop is not None:  # the cost at the iterate (its load terms are those SLSQP just asked for)
        stop.cost_at = lambda x: prob.cost_of(ev.terms(x).G, ev.terms(x).a)
    x = _slsqp(prob, ev, form, _bounds_of(man, form, box), maxiter, stop)
    prob.check_time()
    q = man.project(x[: prob.n]).q
    c, _, _, ok = prob.evaluate(q)
    return Refined(q, c, ok)


def _slsqp_once(
    prob: Problem,
    ev: _Evaluations,
    form: objectives.SmoothForm,
    bounds: _Bounds,
    rows: Rows,
    start: Vector,
    maxiter: int,
    stop: Optional[BasinStop] = None,
) -> Vector:
    """One SLSQP run from ``start`` with the constraint ``rows``: SLSQP's answer x, or the start
    when SLSQP fails. Through ``slsqp_loop.run`` where it is available, else
    ``scipy.optimize.minimize`` (the same x bit for bit)."""
    extra = form.x0.size - prob.n
    try:
        if slsqp_loop.available():
            arrays = bounds.arrays or slsqp_loop.bound_arrays(bounds.bounds, start.size)
            it = Blocks(prob, ev, form, rows, np.clip(start, arrays[0], arrays[1]))
            return slsqp_loop.run(it, start, bounds.bounds, maxiter, 1e-12, stop, arrays)[0]

        def callback(intermediate_result: Any) -> None:
            if stop is not None and stop(intermediate_result.x):
                raise StopIteration

        res = minimize(
            lambda x: ev.objective(form, x),
            start,
            jac=True,
            method="SLSQP",
            constraints=_slsqp_constraints(prob, ev, form, extra, rows),
            bounds=bounds.bounds,
            options={"maxiter": maxiter, "ftol": 1e-12},
            callback=callback if stop is not None else None,
        )
        x: Vector = res.x
        return x
    except (ValueError, np.linalg.LinAlgError):
        return start


def _slsqp(
    prob: Problem,
    ev: _Evaluations,
    form: objectives.SmoothForm,
    bounds: _Bounds,
    maxiter: int,
    stop: Optional[BasinStop] = None,
) -> Vector:
    """Returns SLSQP's answer x from ``form.x0`` (its start itself when SLSQP fails): first with
    the ``slsqp_rows.start_rows``; when a pair left out ends below its margin + ``TRIGGER``
    (``grown_rows``: such pairs are rows of the later refinements of the solve, too), again from
    that answer with the rows grown (at most ``RESOLVES`` times, then with every row). The
    answer's admissibility is checked on every pair afterwards (``prob.evaluate``) in any case."""
    rows = start_rows(prob, ev, form.x0)
    start = form.x0
    for attempt in range(RESOLVES + 2):
        x = _slsqp_once(prob, ev, form, bounds, rows, start, maxiter, stop)
        if stop is not None and stop.fired:
            return x
        grown = grown_rows(prob, ev, x, rows)
        if grown is None:
            return x
        rows = grown if attempt < RESOLVES else [None] * len(rows)
        start = x
    return x

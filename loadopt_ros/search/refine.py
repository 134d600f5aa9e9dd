"""Local refinement: SLSQP on the smooth form of the objective, analytic gradients.

The held task rows are equality constraints; every constraint of the manifold
(``loadopt_ros.constraints``) enters as SLSQP bounds (box constraints) or as inequalities
``c(q) >= 0`` with their Jacobians; the objective's epigraph constraints (``max``, ``force``) come
last. The result is projected back onto the manifold (IK) and evaluated.
"""

from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize

from .. import objectives
from ..constraints import Point
from ..manifold import pose_error_jacobian
from ..statics import load_terms


class Refined(NamedTuple):
    """A refinement's result."""

    q: np.ndarray  # configuration after SLSQP and the IK polish (rad | m)
    cost: float  # objective value there
    ok: bool  # admissible


class _Evaluations:
    """The load terms, task error and its Jacobian at the SLSQP iterate, computed once per x (SLSQP
    asks for objective and constraints at the same x), and the epigraph constraints per x."""

    def __init__(self, prob):
        self.prob = prob
        self._key = None
        self._epi_key = None

    def at(self, x) -> Point:
        key = x.tobytes()
        if key != self._key:
            prob, man = self.prob, self.prob.man
            prob.check_time()  # every SLSQP iterate: one iteration with many pairs costs 0.1 s
            q = x[: prob.n]
            t = load_terms(prob.model, q, prob.w)
            e = man.error(t.p, t.R)
            self._point = Point(q, e, t.J, pose_error_jacobian(t.R, t.J, man.R_target), t)
            prob.evaluations += 1
            self._key = key
        return self._point

    def epigraph(self, form, x):
        key = x.tobytes()
        if key != self._epi_key:
            self._epi = form.epigraph(x, self.at(x).terms)
            self._epi_key = key
        return self._epi


def _padded(jac, extra):
    """d c / d q padded with zero columns for the objective's extra SLSQP variables."""
    return np.hstack((jac, np.zeros((jac.shape[0], extra)))) if extra else jac


MAX_ROWS = 1000  # inequality rows one constraint gives SLSQP (the closest pairs at the start)


def _rows(c, ev, x0):
    """Row indices of constraint ``c`` SLSQP sees: all, or for a constraint of more than
    ``MAX_ROWS`` rows (thousands of collision pairs) the ``MAX_ROWS`` smallest at ``x0``. One
    SLSQP iteration costs O(rows n^2): 0.8 s with 43,000 pairs and 64 joints, not interruptible.
    The rows left out are not lost: the refined point's admissibility is checked on every pair
    (``prob.evaluate``)."""
    value = c.value(ev.at(x0))
    if value is None or len(value) <= MAX_ROWS:
        return None
    return np.sort(np.argsort(value, kind="stable")[:MAX_ROWS])


def _slsqp_constraints(prob, ev, form, extra):
    """SLSQP's constraint list: held task rows (eq), manifold constraints (ineq; ``_rows``),
    epigraph."""
    man, cons = prob.man, []
    if man.fixed.size:
        rows = man.fixed
        cons.append(
            {
                "type": "eq",
                "fun": lambda x: ev.at(x).e[rows],
                "jac": lambda x: _padded(ev.at(x).Je[rows], extra),
            }
        )
    for c in man.constraints:
        if c.bounds() is not None:
            continue
        keep = _rows(c, ev, form.x0)
        if keep is not None:

            def fun(x, c=c, keep=keep):
                return c.value(ev.at(x))[keep]

            def jac(x, c=c, keep=keep):
                return _padded(c.jacobian(ev.at(x))[keep], extra)

            cons.append({"type": "ineq", "fun": fun, "jac": jac})
            continue

        def fun(x, c=c):
            return c.value(ev.at(x))

        def jac(x, c=c):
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


def _slsqp_bounds(man, form, box=None):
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


def refine(prob, q0, maxiter=60, box=None) -> Refined:
    """SLSQP from q0 on the smooth form of the objective, analytic gradients; then the IK polish.
    ``maxiter``: SLSQP iterations; ``box``: optional extra bounds (lo, hi) on q (rad | m, n each;
    the path refinement's neighbour steps), in q0's representation of the periodic joints. With
    ``box`` q0 is taken as it is (the path's real values, multi-turn joints within their limits);
    without, multi-turn joints are first moved into their range (``to_box``)."""
    man = prob.man
    if box is None:
        q0 = man.to_box(q0)  # SLSQP keeps the box bounds: periodic joints far from them
    c_start, _, _, _ = prob.evaluate(q0)
    form = objectives.get(prob.objective).smooth_form(q0, c_start, prob.weights, prob.tau_max)
    extra = form.x0.size - q0.size
    ev = _Evaluations(prob)
    try:
        res = minimize(
            lambda x: form.fun(x, ev.at(x).terms),
            form.x0,
            jac=True,
            method="SLSQP",
            constraints=_slsqp_constraints(prob, ev, form, extra),
            bounds=_slsqp_bounds(man, form, box),
            options={"maxiter": maxiter, "ftol": 1e-12},
        )
        x = res.x
    except (ValueError, np.linalg.LinAlgError):
        x = form.x0
    prob.check_time()
    q = man.project(x[: prob.n]).q
    c, _, _, ok = prob.evaluate(q)
    return Refined(q, c, ok)

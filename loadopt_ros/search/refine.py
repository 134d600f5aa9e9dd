"""Local refinement: SLSQP on the smooth form of the objective, analytic gradients.

The held task rows are equality constraints, the joint box (limits minus zeta1) is SLSQP's bounds,
and every other constraint of the manifold (``loadopt_ros.constraints``) enters as an inequality
``c(q) >= 0`` with its Jacobian.
"""

import numpy as np
from scipy.optimize import minimize

from .. import objectives
from ..manifold import pose_error_jacobian


def refine(prob, q0, maxiter=60):
    """SLSQP from q0 on the smooth form of the objective, analytic gradients; then Newton polish.
    Returns (q, cost, admissible)."""
    man, n, obj = prob.man, prob.n, prob.objective
    W, T = prob.weights, prob.tau_max
    cache = {}

    def terms(x):
        key = x.tobytes()
        if key not in cache:
            from ..statics import load_terms

            q = x[:n]
            tr = load_terms(prob.model, q, prob.w)
            e = man.error(tr["p"], tr["R"])
            tr["e"] = e
            tr["Je"] = pose_error_jacobian(tr["R"], tr["J"], man.R_target)
            prob.evaluations += 1
            cache.clear()
            cache[key] = tr
        return cache[key]

    q0 = man.to_box(q0)  # SLSQP keeps the box bounds: periodic joints far from them
    c_start, _, _, _ = prob.evaluate(q0)
    if obj == "rms":
        scale = max(c_start, 1e-6) ** 2
        x0 = q0.copy()

        def fun(x):
            tr = terms(x)
            f, g = objectives.rms_squared_gradient(tr["tau"], tr["dtau"], W)
            return f / scale, g / scale
    else:
        x0 = np.append(q0, c_start if obj == "max" else -c_start)
        sgn = 1.0 if obj == "max" else -1.0

        def fun(x):
            g = np.zeros(n + 1)
            g[n] = sgn
            return sgn * x[n], g

    extra = 0 if obj == "rms" else 1
    cons = []
    if man.fixed.size:
        cons.append(
            {
                "type": "eq",
                "fun": lambda x: terms(x)["e"][man.fixed],
                "jac": lambda x: np.hstack(
                    (terms(x)["Je"][man.fixed], np.zeros((man.fixed.size, extra)))
                ),
            }
        )
    if man.bounded.size:
        b, tol = man.bounded, man.tol[man.bounded]
        cons.append(
            {
                "type": "ineq",
                "fun": lambda x: np.concatenate((tol - terms(x)["e"][b], tol + terms(x)["e"][b])),
                "jac": lambda x: np.hstack(
                    (
                        np.vstack((-terms(x)["Je"][b], terms(x)["Je"][b])),
                        np.zeros((2 * b.size, extra)),
                    )
                ),
            }
        )
    if obj != "rms":

        def epi(x):
            tr = terms(x)
            if "epi" not in tr or tr["epi_t"] != x[n]:
                tr["epi"] = objectives.epigraph_constraints(
                    obj, tr["G"], tr["dG"], tr["a"], tr["da"], x[n], W, T
                )
                tr["epi_t"] = x[n]
            return tr["epi"]

        cons.append(
            {
                "type": "ineq",
                "fun": lambda x: epi(x)[0],
                "jac": lambda x: np.hstack((epi(x)[1], epi(x)[2][:, None])),
            }
        )
    if man.zeta2 > 0:
        from ..statics import jacobian_derivative

        def sig(x):
            J, dJ = jacobian_derivative(prob.model, x[:n])
            U, s, Vt = np.linalg.svd(J)
            k = min(J.shape) - 1
            grad = np.einsum("a,aik,i->k", U[:, k], dJ, Vt[k])
            return s[k] - man.zeta2, np.append(grad, np.zeros(extra))

        cons.append(
            {
                "type": "ineq",
                "fun": lambda x: np.array([sig(x)[0]]),
                "jac": lambda x: sig(x)[1][None, :],
            }
        )
    lo = [v if np.isfinite(v) else None for v in man.lo]
    hi = [v if np.isfinite(v) else None for v in man.hi]
    bounds = list(zip(lo, hi)) + ([(0.0, None)] if obj == "force" else [(None, None)] * extra)
    try:
        res = minimize(
            fun,
            x0,
            jac=True,
            method="SLSQP",
            constraints=cons,
            bounds=bounds,
            options={"maxiter": maxiter, "ftol": 1e-12},
        )
        x = res.x
    except (ValueError, np.linalg.LinAlgError):
        x = x0
    prob.check_time()
    q, e, J, ok = man.project(x[:n])
    c, e, J, ok = prob.evaluate(q)
    return q, c, ok

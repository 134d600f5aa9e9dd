"""The objectives (objectives.py) against direct computations: the costs from their definitions,
the force scale by bisection, gradients and epigraph forms by finite differences."""

import numpy as np
import pytest

from loadopt_ros import objectives
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.task import OBJECTIVES

RNG = np.random.default_rng(7)


def _case(n=6):
    G = RNG.normal(scale=3.0, size=n)
    a = RNG.normal(scale=2.0, size=n)
    W = RNG.uniform(0.2, 2.0, size=n)
    T = np.abs(G) + RNG.uniform(2.0, 8.0, size=n)  # gravity alone within every limit
    return G, a, W, T


def _force_scale_by_bisection(G, a, W, T):
    sel = W > 0

    def feasible(s):
        return np.all(np.abs(G[sel] + s * a[sel]) <= T[sel])

    lo, hi = 0.0, 1.0
    while feasible(hi):
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


def test_costs_match_their_definitions():
    for _ in range(20):
        G, a, W, T = _case()
        tau = G + a
        assert objectives.cost("rms", G, a, W, T) == pytest.approx(np.sqrt(np.sum(W * tau**2)))
        assert objectives.cost("max", G, a, W, T) == pytest.approx(np.max(W * np.abs(tau) / T))
        s = _force_scale_by_bisection(G, a, W, T)
        assert objectives.cost("force", G, a, W, T) == pytest.approx(-s, rel=1e-9)


def test_force_scale_is_negative_when_gravity_alone_exceeds_a_limit():
    G, a, W, T = _case()
    T[2] = 0.5 * abs(G[2])  # joint 2 overloaded by gravity alone
    s = objectives.force_scale(G, a, W, T)
    assert s < 0
    # the more overloaded, the lower
    T2 = T.copy()
    T2[2] = 0.25 * abs(G[2])
    assert objectives.force_scale(G, a, W, T2) < s


def test_force_scale_ignores_unweighted_and_unlimited_joints():
    G, a, W, T = _case()
    W0 = W.copy()
    W0[0] = 0.0
    T0 = T.copy()
    T0[0] = 1e-9  # would bind at once if it counted
    assert objectives.force_scale(G, a, W0, T0) == pytest.approx(
        _force_scale_by_bisection(G, a, W0, T), rel=1e-9
    )


def test_rms_squared_gradient_by_finite_differences():
    n = 6
    D = RNG.normal(size=(n, n))
    tau0 = RNG.normal(size=n)
    W = RNG.uniform(0.1, 2.0, size=n)
    q = RNG.normal(size=n)

    def f(x):
        tau = tau0 + D @ x
        return float(np.sum(W * tau**2))

    val, grad = objectives.rms_squared_gradient(tau0 + D @ q, D, W)
    h = 1e-6
    fd = np.array([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(n)])
    assert val == pytest.approx(f(q))
    assert np.allclose(grad, fd, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", ["max", "force"])
def test_epigraph_is_tight_at_the_cost_and_its_derivatives_match(name):
    n = 5
    G, a, W, T = _case(n)
    dG, da = RNG.normal(size=(n, n)), RNG.normal(size=(n, n))
    c = objectives.cost(name, G, a, W, T)
    t = c if name == "max" else -c
    cons, dq, dt = objectives.epigraph_constraints(name, G, dG, a, da, t, W, T)
    assert cons.min() == pytest.approx(0.0, abs=1e-12)  # the binding joint
    # slightly better than the cost is infeasible
    worse_t = t - 1e-6 if name == "max" else t + 1e-6
    assert objectives.epigraph_constraints(name, G, dG, a, da, worse_t, W, T)[0].min() < 0
    # d c / d t by finite differences (the constraints are affine in t)
    h = 1e-6
    c_plus = objectives.epigraph_constraints(name, G, dG, a, da, t + h, W, T)[0]
    assert np.allclose((c_plus - cons) / h, dt, atol=1e-6)
    # d c / d q: G and a move with q as G + dG dq, a + da dq
    dqv = RNG.normal(size=n) * 1e-6
    c_q = objectives.epigraph_constraints(name, G + dG @ dqv, dG, a + da @ dqv, da, t, W, T)[0]
    assert np.allclose(c_q - cons, dq @ dqv, atol=1e-9)


@pytest.mark.parametrize("name", ["max", "force"])
@pytest.mark.parametrize("zero", [False, True])
def test_epigraph_rows_reused_are_the_docstring_rows(name, zero):
    """``EpigraphRows`` (the selection made once, evaluated many times) gives the rows of the
    docstring's formulas, written out here joint by joint, with and without unweighted joints."""
    n = 6
    G, a, W, T = _case(n)
    if zero:
        W = W.copy()
        W[[1, 4]] = 0.0
    rows = objectives.EpigraphRows(name, W, T)
    for _ in range(3):
        dG, da = RNG.normal(size=(n, n)), RNG.normal(size=(n, n))
        t = float(RNG.uniform(0.5, 2.0))
        c, dq, dt = rows(G, dG, a, da, t)
        want_c, want_dq, want_dt = [], [], []
        for sign in (-1.0, 1.0):
            for i in range(n):
                if W[i] <= 0:
                    continue
                if name == "max":
                    k = W[i] / T[i]
                    want_c.append(t + sign * k * (G[i] + a[i]))
                    want_dq.append(sign * k * (dG[i] + da[i]))
                    want_dt.append(1.0)
                else:
                    want_c.append(1.0 + sign * (G[i] + t * a[i]) / T[i])
                    want_dq.append(sign * (dG[i] + t * da[i]) / T[i])
                    want_dt.append(sign * a[i] / T[i])
        assert np.allclose(c, want_c, rtol=1e-14, atol=1e-14)
        assert np.allclose(dq, want_dq, rtol=1e-14, atol=1e-14)
        assert np.allclose(dt, want_dt, rtol=1e-14, atol=1e-14)
        ref = objectives.epigraph_constraints(name, G, dG, a, da, t, W, T)
        assert all(np.array_equal(x, y) for x, y in zip((c, dq, dt), ref))


def test_registry_names_and_errors():
    assert OBJECTIVES == objectives.NAMES == ("rms", "max", "force")
    for name in objectives.NAMES:
        assert objectives.get(name).name == name
    with pytest.raises(InvalidTask, match=r"'fast' is not one of \['rms', 'max', 'force'\]"):
        objectives.get("fast")


@pytest.mark.parametrize("name", ["rms", "max", "force"])
def test_smooth_form_starts_at_the_cost(name):
    n = 4
    G, a, W, T = _case(n)
    q0 = RNG.normal(size=n)
    c = objectives.cost(name, G, a, W, T)
    form = objectives.get(name).smooth_form(q0, c, W, T)
    assert np.array_equal(form.x0[:n], q0)
    if name == "rms":
        assert form.x0.size == n and form.epigraph is None
    else:
        # the epigraph variable starts at the cost: feasible and tight
        from collections import namedtuple

        terms = namedtuple("T", "G dG a da")(G, np.zeros((n, n)), a, np.zeros((n, n)))
        cons = form.epigraph(form.x0, terms)[0]
        assert cons.min() == pytest.approx(0.0, abs=1e-12)
        assert len(form.extra_bounds) == 1


def test_check_objective_names_what_is_missing():
    names = ["j1", "j2", "j3"]
    W, T = np.ones(3), np.array([10.0, np.inf, 5.0])
    with pytest.raises(InvalidTask, match=r"\['j2'\] have none"):
        objectives.check_objective("max", W, T, names, np.ones(6))
    objectives.check_objective("rms", W, T, names, np.ones(6))  # rms needs no limits
    with pytest.raises(InvalidTask, match="all zero"):
        objectives.check_objective("rms", np.zeros(3), T, names, np.ones(6))
    with pytest.raises(InvalidTask, match="nonzero wrench"):
        objectives.check_objective("force", np.array([1.0, 0.0, 1.0]), T, names, np.zeros(6))

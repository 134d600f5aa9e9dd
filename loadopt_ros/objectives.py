"""The three objectives over the joint loads tau = G + a, a = J^T w (see statics.py).

Lower cost is better for all three (so the search compares one number):

- ``rms``   cost = sqrt(tau^T Lambda tau), Lambda = diag(lambda) (N m | N; the method's eq. 1).
- ``max``   cost = max_i lambda_i |tau_i| / tau_max_i (dimensionless utilisation; eq. 2).
- ``force`` cost = -s(q), s(q) = the largest s >= 0 with |G_i + s a_i| <= tau_max_i for every joint
            with lambda_i > 0 (how many times w the tool can push within all effort limits).
            Joint i allows s <= U_i = (tau_max_i - sign(a_i) G_i) / |a_i| (U_i = inf if
            a_i = 0), so s(q) = min_i U_i when gravity alone is within every limit. When gravity
            alone exceeds a limit no s is feasible; then
            s(q) := min(min_i U_i, 0) - max_i (|G_i| - tau_max_i) / tau_max_i (negative,
            so such configurations rank below every feasible one).

``max`` and ``force`` need a finite effort limit on every weighted joint (model.py: an unknown
limit is ``inf``); ``check_objective`` says so by name. Gradients are exact where the cost is
smooth; the search handles the nonsmooth ``max``/``force`` by their epigraph forms
(``epigraph_constraints``).

Each objective is an ``Objective`` in ``REGISTRY`` (name -> instance); ``get(name)`` returns it.
Adding an objective: one subclass here (cost, its smooth SLSQP form, a message) and one entry in
``REGISTRY``; the task, the node and the CLI take their list of names from ``NAMES``.
"""

from typing import TYPE_CHECKING, Any, Callable, List, NamedTuple, Optional, Sequence

import numpy as np

from .arrays import ArrayLike, Matrix, NDArray, Vector
from .exceptions import InvalidTask

if TYPE_CHECKING:
    from .statics import LoadTerms


def rms(tau: Vector, weights: Vector) -> float:
    """Returns sqrt(tau^T Lambda tau) (N m | N), Lambda = diag(weights)."""
    return float(np.sqrt(weights.dot(tau * tau)))


def rms_squared_gradient(tau: Vector, dtau: Matrix, weights: Vector) -> tuple[float, Vector]:
    """Returns (tau^T Lambda tau ((N m)^2), its gradient 2 tau^T Lambda dtau/dq (n; per rad |
    m))."""
    lt = weights * tau
    return float(np.dot(lt, tau)), 2.0 * lt @ dtau


def max_utilization(tau: Vector, weights: Vector, tau_max: Vector) -> float:
    """Returns max_i lambda_i |tau_i| / tau_max_i (dimensionless)."""
    return float(np.max(weights * np.abs(tau) / tau_max))


def force_scale(G: Vector, a: Vector, weights: Vector, tau_max: Vector) -> float:
    """Returns s(q) of the module docstring (a multiple of w, dimensionless; may be negative when
    gravity alone exceeds a limit, inf without any limited weighted joint); joints without a known
    limit are ignored."""
    sel, T = _limited(weights, tau_max)
    if T.size == 0:
        return float("inf")
    G, a = G[sel], a[sel]
    abs_a = np.abs(a)
    pushes = abs_a > 1e-12
    # the quotient only where |a| > 1e-12 (elsewhere inf): no division by zero to silence
    U = np.where(pushes, (T - np.sign(a) * G) / np.where(pushes, abs_a, 1.0), np.inf)
    s = float(np.min(U))
    over = float(np.max((np.abs(G) - T) / T))
    if over > 0:
        return min(s, 0.0) - over
    return s


# the last (weights, tau_max) bytes and their _limited, swapped as one tuple (thread-safe)
_LIMITED: List[Any] = [(None, None)]


def _limited(weights: Vector, tau_max: Vector) -> tuple[NDArray[np.bool_], Vector]:
    """(mask, tau_max[mask]) of the weighted joints with a known limit (the last ones kept:
    a search asks with the same ones many times)."""
    key = (weights.tobytes(), tau_max.tobytes())
    memo = _LIMITED[0]
    if memo[0] != key:
        sel = (weights > 0) & np.isfinite(tau_max)
        memo = _LIMITED[0] = (key, (sel, tau_max[sel]))
    out: tuple[NDArray[np.bool_], Vector] = memo[1]
    return out


def cost(objective: str, G: Vector, a: Vector, weights: Vector, tau_max: Vector) -> float:
    """Returns the cost of the objective named ``objective`` (its unit: module docstring)."""
    return get(objective).cost(G, a, weights, tau_max)


def epigraph_constraints(
    objective: str,
    G: Vector,
    dG: Matrix,
    a: Vector,
    da: Matrix,
    t: float,
    weights: Vector,
    tau_max: Vector,
) -> "Epigraph":
    """Returns the smooth inequality constraints c >= 0 of the epigraph form (dimensionless), with
    d c / d q (per rad | m) and d c / d t, as an ``Epigraph``.

    ``max``:   minimise t  s.t.  t -+ lambda_i tau_i / tau_max_i >= 0.
    ``force``: minimise -t s.t.  1 -+ (G_i + t a_i) / tau_max_i >= 0   (t = s).
    Only weighted joints enter."""
    return EpigraphRows(objective, weights, tau_max)(G, dG, a, da, t)


class EpigraphRows:
    """``epigraph_constraints`` of one objective, weights and limits, their selection of the
    weighted joints made once (the refinement evaluates it at every SLSQP iterate); the same
    operations in the same order, so the same numbers bit for bit."""

    def __init__(self, objective: str, weights: Vector, tau_max: Vector) -> None:
        self.objective = objective
        sel = np.flatnonzero(weights > 0)
        self.sel = None if sel.size == len(weights) else sel  # None: every joint
        self.T = tau_max[sel]
        self.T_col = self.T[:, None]
        self.k = weights[sel] / self.T
        self.k_col = self.k[:, None]
        self.ones = np.ones(2 * sel.size)

    def _pick(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        return v if self.sel is None else v[self.sel]

    def __call__(self, G: Vector, dG: Matrix, a: Vector, da: Matrix, t: float) -> "Epigraph":
        """Returns the ``Epigraph`` rows at the load terms (G, dG, a, da) and t."""
        if self.objective == "max":
            tau = self._pick(G + a)
            dtau = self._pick(dG + da)
            k = self.k
            c = np.concatenate((t - k * tau, t + k * tau))
            kd = self.k_col * dtau
            return Epigraph(c, np.vstack((-kd, kd)), self.ones.copy())
        tau = self._pick(G + t * a) / self.T
        dtau = self._pick(dG + t * da) / self.T_col
        c = np.concatenate((1.0 - tau, 1.0 + tau))
        a_T = self._pick(a) / self.T
        return Epigraph(c, np.vstack((-dtau, dtau)), np.concatenate((-a_T, a_T)))


Bound = tuple[Optional[float], Optional[float]]


class Epigraph(NamedTuple):
    """The epigraph rows c >= 0 and their derivatives (a tuple: ``c, dq, dt = ...``)."""

    c: Vector  # constraint values (dimensionless)
    dq: Matrix  # d c / d q (rows x n)
    dt: Vector  # d c / d t


class SmoothForm(NamedTuple):
    """An objective's smooth form for SLSQP over x = [q; extra variables]."""

    x0: Vector  # SLSQP start (n + n_extra)
    fun: Callable[[Vector, "LoadTerms"], tuple[float, Vector]]  # (x, terms) -> (f, df/dx)
    epigraph: Optional[Callable[[Vector, "LoadTerms"], Epigraph]]  # (x, terms) -> c >= 0, or None
    extra_bounds: List[Bound]  # SLSQP bounds of the extra variables
    scale: float = 1.0  # rms: f = tau^T Lambda tau / scale ((N m)^2 / (N m)^2); else 1
    rows: Optional["EpigraphRows"] = None  # the epigraph rows ``epigraph`` evaluates, or None


class Objective:
    """One objective: ``cost`` (lower is better), its smooth form, the result message."""

    name = ""
    needs_limits = False  # every weighted joint needs a finite effort limit

    def cost(self, G: Vector, a: Vector, weights: Vector, tau_max: Vector) -> float:
        """Returns the cost at tau = G + a (lower is better; unit: module docstring)."""
        raise NotImplementedError

    def smooth_form(
        self, q0: Vector, c_start: float, weights: Vector, tau_max: Vector
    ) -> SmoothForm:
        """Returns the SLSQP form started at q0 (rad | m) whose cost at the start is c_start."""
        raise NotImplementedError

    def summary(self, cost: float, initial: float) -> str:
        """Returns the result line's objective part, e.g. ``rms cost 10.9 (start 11.9)``."""
        return f"{self.name} cost {cost:.6g} (start {initial:.6g})"


class Rms(Objective):
    """sqrt(tau^T Lambda tau) (N m | N); SLSQP minimises tau^T Lambda tau / c_start^2."""

    name = "rms"

    def cost(self, G: Vector, a: Vector, weights: Vector, tau_max: Vector) -> float:
        return rms(G + a, weights)

    def smooth_form(
        self, q0: Vector, c_start: float, weights: Vector, tau_max: Vector
    ) -> SmoothForm:
        scale = max(c_start, 1e-6) ** 2

        def fun(x: Vector, terms: "LoadTerms") -> tuple[float, Vector]:
            f, g = rms_squared_gradient(terms.tau, terms.dtau, weights)
            return f / scale, g / scale

        return SmoothForm(q0.copy(), fun, None, [], scale)


class _Epigraph(Objective):
    """Nonsmooth objectives minimised as sign * t over x = [q; t] with epigraph constraints."""

    needs_limits = True
    sign = 1.0
    _memo: Optional[tuple[tuple[bytes, bytes], EpigraphRows]] = None

    def smooth_form(
        self, q0: Vector, c_start: float, weights: Vector, tau_max: Vector
    ) -> SmoothForm:
        n = q0.size

        def fun(x: Vector, terms: "LoadTerms") -> tuple[float, Vector]:
            g = np.zeros(n + 1)
            g[n] = self.sign
            return self.sign * x[n], g

        rows = self._rows(weights, tau_max)

        def epigraph(x: Vector, terms: "LoadTerms") -> Epigraph:
            t = terms
            return rows(t.G, t.dG, t.a, t.da, x[n])

        x0 = np.append(q0, self.sign * c_start)
        return SmoothForm(x0, fun, epigraph, self.t_bounds(), 1.0, rows)

    def _rows(self, weights: Vector, tau_max: Vector) -> EpigraphRows:
        """Returns the ``EpigraphRows`` of these weights and limits (the last ones kept: a search
        refines with the same ones many times; they are never changed in place)."""
        key = (weights.tobytes(), tau_max.tobytes())
        memo = self._memo
        if memo is not None and memo[0] == key:
            return memo[1]
        rows = EpigraphRows(self.name, weights, tau_max)
        self._memo = (key, rows)
        return rows

    def t_bounds(self) -> List[Bound]:
        """Returns the SLSQP bound of t (dimensionless; None: unbounded)."""
        return [(None, None)]


class MaxUtilisation(_Epigraph):
    """max_i lambda_i |tau_i| / tau_max_i (dimensionless); minimise t >= every term."""

    name = "max"

    def cost(self, G: Vector, a: Vector, weights: Vector, tau_max: Vector) -> float:
        return max_utilization(G + a, weights, tau_max)


class ForceCapability(_Epigraph):
    """-s(q), s the force scale (dimensionless multiple of w); maximise s = t >= 0."""

    name = "force"
    sign = -1.0

    def cost(self, G: Vector, a: Vector, weights: Vector, tau_max: Vector) -> float:
        return -force_scale(G, a, weights, tau_max)

    def t_bounds(self) -> List[Bound]:
        return [(0.0, None)]

    def summary(self, cost: float, initial: float) -> str:
        return f"force scale {-cost:.6g} (start {-initial:.6g})"


REGISTRY = {o.name: o for o in (Rms(), MaxUtilisation(), ForceCapability())}
NAMES = tuple(REGISTRY)


def get(name: str) -> Objective:
    """Returns the registered objective ``name``; InvalidTask naming the valid ones otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise InvalidTask(f"objective {name!r} is not one of {list(NAMES)}") from None


def check_objective(
    objective: str,
    weights: Vector,
    tau_max: Vector,
    joint_names: Sequence[str],
    wrench: ArrayLike,
) -> None:
    """Returns None; raises InvalidTask unless ``objective`` can run with these weights (1),
    effort limits (N m | N) and wrench (N, N m)."""
    obj = get(objective)
    if obj.needs_limits:
        bad = [
            joint_names[i]
            for i in range(len(weights))
            if weights[i] > 0 and not np.isfinite(tau_max[i])
        ]
        if bad:
            raise InvalidTask(
                f"objective {objective!r} needs an effort limit for every weighted joint; {bad} "
                f"have none (missing or zero in the URDF): give effort_limits or set their "
                f"joint_weights to 0"
            )
    if not np.any(np.asarray(weights) > 0):
        raise InvalidTask(f"joint_weights {list(weights)} are all zero: no joint to protect")
    if objective == "force" and not np.any(np.asarray(wrench) != 0):
        raise InvalidTask("objective 'force' needs a nonzero wrench (it scales w)")

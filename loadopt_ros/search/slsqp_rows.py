"""The constraint rows of a refinement's SLSQP problem (search/refine.py runs it).

Which rows of the manifold's constraints with rows (not boxes) SLSQP sees: every row of most
constraints, but of a distance constraint (``constraints.PairDistances``) only the pairs within
margin + CUTOFF + ``BAND`` at the start (``start_rows``; a pair beyond has the constant value
CUTOFF and a zero row there, and each row costs SLSQP O(rows n^2) per iteration), at most
``MAX_ROWS`` per constraint (``capped``); when a pair left out ends below its margin +
``TRIGGER`` at SLSQP's answer, the rows grown by the pairs near it (``grown_rows``, at most
``RESOLVES`` times). ``Blocks`` writes the objective and the rows (held task rows, these rows,
the epigraph rows) into SLSQP's arrays at an iterate (``slsqp_loop.Iterate``). Units: rows in
the constraints' own (m for distances, rad, ...), x = (q (rad | m), the objective's extra
variables).
"""

from typing import TYPE_CHECKING, Any, Callable, List, Optional, Protocol, Tuple

import numpy as np

from .. import objectives
from ..arrays import Matrix, NDArray, Vector
from ..constraints import Constraint, Point
from ..constraints.pair_distances import PairDistances
from . import slsqp_loop
from .problem import Problem

if TYPE_CHECKING:
    from ..manifold import TaskManifold


class Evaluations(Protocol):
    """What the rows read of the refinement's evaluations at an iterate x (``refine._Evaluations``
    satisfies it): the terms at x computed once per x."""

    kernel: Any  # the compiled iterate (``native_terms.refine_iterate``) or None

    def fresh(self, x: Vector) -> bool:
        """Returns whether the compiled iterate holds x, x evaluated first where it is new."""
        ...

    def at(self, x: Vector) -> Point:
        """Returns the constraints' ``Point`` at x."""
        ...

    def objective(self, form: objectives.SmoothForm, x: Vector) -> Tuple[float, Vector]:
        """Returns (f, df/dx) of the smooth form at x."""
        ...

    def error(self, x: Vector) -> Tuple[Vector, Matrix]:
        """Returns the task error (6; m, rad) and de/dq (6 x n) at x."""
        ...

    def epigraph(self, form: objectives.SmoothForm, x: Vector) -> objectives.Epigraph:
        """Returns the objective's epigraph rows at x."""
        ...


def row_value(c: Constraint, point: Point) -> Vector:
    """c(q) of a constraint with rows (not a box)."""
    value = c.value(point)
    assert value is not None
    return value


MAX_ROWS = 1000  # inequality rows one constraint gives SLSQP (the closest pairs at the start)
# m: pairs within their margin + CUTOFF + BAND at the start are SLSQP rows. 0.05 gave 2-3x
# fewer rows per SLSQP run on the quick solver bench's free-axis tasks, but a fixture solve
# (test/data/ur5e_track.mcap solve 3) then replayed differently under OPENBLAS_CORETYPE=Sandybridge
# (cost 6e-7 relative lower, a wrist joint 1.6e-4 rad away): which pairs become rows decided
# on the last bits of a distance, so 0.2 stays
BAND = 0.2
TRIGGER = 0.0  # m: a pair left out that ends below its margin + TRIGGER asks for a re-solve
RESOLVES = 2  # re-solves with the rows grown; then one with every row

Rows = List[Optional[NDArray[np.intp]]]  # per row constraint: the rows SLSQP sees (None: all)


def row_constraints(man: "TaskManifold") -> List[Constraint]:
    """The manifold's constraints with rows (not boxes), in their order."""
    return [c for c in man.constraints if c.bounds() is None]


def capped(
    c: Constraint, point: Point, keep: Optional[NDArray[np.intp]]
) -> Optional[NDArray[np.intp]]:
    """``keep`` (None: every row), or for more than ``MAX_ROWS`` rows the ``MAX_ROWS`` smallest
    at ``point``. One SLSQP iteration costs O(rows n^2): 0.8 s with 43,000 pairs and 64 joints,
    not interruptible."""
    value = row_value(c, point)
    if (len(value) if keep is None else len(keep)) <= MAX_ROWS:
        return keep
    return np.sort(np.argsort(value, kind="stable")[:MAX_ROWS])


def start_rows(prob: Problem, ev: Evaluations, x0: Vector) -> Rows:
    """The rows SLSQP sees first, per row constraint: for the distance constraints the pairs
    within margin + CUTOFF + ``BAND`` at x0 (``Constraint.rows_near``; the others are the constant
    CUTOFF with a zero Jacobian there: 80-97 % of the pairs of the solver bench's free-axis
    solves, each an SLSQP row costing O(n^2) per iteration), every row of the others."""
    cons = row_constraints(prob.man)
    if not cons:
        ev.fresh(x0)  # evaluated as with rows (the run's first iterate)
        return []
    point = ev.at(x0)
    return [capped(c, point, c.rows_near(point, BAND)) for c in cons]


def grown_rows(prob: Problem, ev: Evaluations, x: Vector, rows: Rows) -> Optional[Rows]:
    """None when no row left out of ``rows`` matters at SLSQP's answer x (every pair left out is
    beyond its margin + ``TRIGGER``: x is then a stationary point of the problem with every row,
    the rows left out inactive there), else the rows grown by the pairs within margin + CUTOFF +
    ``BAND`` at x."""
    if not rows:
        ev.fresh(x)  # evaluated as with rows
        return None
    point, grown, needed = ev.at(x), list(rows), False
    for k, c in enumerate(row_constraints(prob.man)):
        keep = rows[k]
        if keep is None:
            continue
        value = row_value(c, point)
        left = np.ones(len(value), dtype=bool)  # the rows left out of keep, in index order
        left[keep] = False
        out = np.flatnonzero(left)
        if out.size and np.min(value[out]) < TRIGGER:
            c.want_rows(out[value[out] < TRIGGER])  # and in later refinements
            near = c.rows_near(point, BAND)
            grown[k] = capped(c, point, None if near is None else np.union1d(keep, near))
            needed = True
    return grown if needed else None


_Block = Tuple[Any, Any, int, int]  # values(x), jacobian(x) -> (dq, dt or None), rows r0:r1


def _block_sizes(
    prob: Problem, form: objectives.SmoothForm, blocks: List[Tuple[Any, Any]], x0: Vector
) -> List[int]:
    """The rows of each of ``Blocks``' blocks: the held task rows and the epigraph rows (two per
    weighted joint) by their count, the manifold constraints' by their values at x0."""
    held, epi = prob.man.fixed.size > 0, form.epigraph is not None
    sizes = [len(values(x0)) for values, _ in blocks[int(held) : len(blocks) - int(epi)]]
    if held:
        sizes.insert(0, int(prob.man.fixed.size))
    if epi:
        rows = form.rows
        if rows is None:
            sizes.append(len(blocks[-1][0](x0)))
        else:
            sizes.append(2 * (prob.n if rows.sel is None else int(rows.sel.size)))
    return sizes


def _rows_point(ev: Evaluations, c: Constraint, n: int) -> Callable[[Vector], Point]:
    """x -> the ``Point`` the rows of c are evaluated at in ``Blocks``: for a distance
    constraint (``PairDistances``, which reads q only) q = x[:n] without the task error and
    Jacobians (the compiled iterate's ``error_terms`` are not fetched for it; ``Blocks`` has
    evaluated x first in any case), else ``ev.at``."""
    if isinstance(c, PairDistances):
        return lambda x: Point(x[:n], None, None)
    return ev.at


class Blocks(slsqp_loop.Iterate):
    """The refinement's SLSQP problem at an iterate for ``slsqp_loop.run``: the objective's
    smooth form, then the rows of ``refine._slsqp_constraints`` in its order (held task rows, the
    manifold constraints' ``rows``, the epigraph), each block written into SLSQP's arrays."""

    def __init__(
        self,
        prob: Problem,
        ev: Evaluations,
        form: objectives.SmoothForm,
        rows: Rows,
        x0: Vector,
    ) -> None:
        self.ev, self.form, self.n = ev, form, prob.n
        self._fg_key: Optional[bytes] = None
        blocks: List[Tuple[Any, Any]] = []  # (values(x), jacobian(x) -> (dq, dt or None))
        man = prob.man
        if man.fixed.size:
            held = man.fixed
            blocks.append((lambda x: ev.error(x)[0][held], lambda x: (ev.error(x)[1][held], None)))
        for c, keep in zip(row_constraints(man), rows):
            at = _rows_point(ev, c, prob.n)
            if keep is None:
                blocks.append(
                    (
                        lambda x, c=c, at=at: row_value(c, at(x)),
                        lambda x, c=c, at=at: (c.jacobian(at(x)), None),
                    )
                )
            elif keep.size:
                blocks.append(
                    (
                        lambda x, c=c, k=keep, at=at: row_value(c, at(x))[k],
                        lambda x, c=c, k=keep, at=at: (c.jacobian(at(x))[k], None),
                    )
                )
        if form.epigraph is not None:
            blocks.append(
                (
                    lambda x: ev.epigraph(form, x)[0],
                    lambda x: (ev.epigraph(form, x)[1], ev.epigraph(form, x)[2]),
                )
            )
        sizes = _block_sizes(prob, form, blocks, x0)
        starts = np.cumsum([0] + sizes)
        self.blocks = [(v, j, int(r), int(r) + k) for (v, j), k, r in zip(blocks, sizes, starts)]
        self.m_eq = sizes[0] if man.fixed.size else 0
        self.m = int(sum(sizes))
        # with the compiled iterate: the Python blocks are the manifold constraints' rows only
        self._python = self.blocks[(1 if man.fixed.size else 0) :]
        if form.epigraph is not None:
            self._python = self._python[:-1]
            if ev.kernel is not None:
                ev.kernel.set_epigraph_row(self.blocks[-1][2])

    def _fg(self, x: Vector) -> Tuple[float, Vector]:
        key = x.tobytes()
        if key != self._fg_key:
            self._f, self._g = self.ev.objective(self.form, x)
            self._fg_key = key
        return self._f, self._g

    def value(self, x: Vector) -> float:
        return float(self._fg(x)[0])

    def gradient(self, x: Vector) -> Vector:
        return np.asarray(self._fg(x)[1], dtype=float)

    def fill_values(self, x: Vector, d: Vector) -> None:
        for values, _, r0, r1 in self.blocks:
            if r1 > r0:
                d[r0:r1] = values(x)

    def fill_jacobian(self, x: Vector, C: Matrix) -> None:
        self._fill_jacobian(x, C, self.blocks)

    def _fill_jacobian(self, x: Vector, C: Matrix, blocks: List[_Block]) -> None:
        n = self.n
        for _, jacobian, r0, r1 in blocks:
            if r1 > r0:
                dq, dt = jacobian(x)
                C[r0:r1, :n] = dq
                C[r0:r1, n:] = 0.0 if dt is None else dt[:, None]

    def values_at(self, x: Vector, d: Vector) -> float:
        """f(x), the rows into d: the compiled iterate's objective, held and epigraph rows and
        the Python blocks' where it holds x (``Evaluations.fresh``), else every block's."""
        if not self.ev.fresh(x):
            return super().values_at(x, d)
        assert self.ev.kernel is not None
        f = float(self.ev.kernel.values(d))
        for values, _, r0, r1 in self._python:
            if r1 > r0:
                d[r0:r1] = values(x)
        return f

    def derivatives_at(self, x: Vector, C: Matrix) -> Vector:
        """df/dx, the rows' Jacobian into C (as ``values_at``)."""
        if not self.ev.fresh(x):
            return super().derivatives_at(x, C)
        assert self.ev.kernel is not None
        g: Vector = self.ev.kernel.derivatives(C)
        self._fill_jacobian(x, C, self._python)
        return g

"""The last stage of every cycle: the command a position-controlled robot takes.

Whatever the cycle wants (a follow step, a resynchronisation to joint_states, a branch switch, a
jump of the target, a hold after a stream loss, the stop after a cancel), the command sent is
``CommandLimiter.limit(q_prev, d_prev, q_wanted)``: from the previous command q_prev and the
previous command step d_prev = q_prev - q_prev2 (rad | m per cycle; 0 at the first command: the
robot is taken to be at rest), per joint i,

    |d_i| <= v_i dt                  (the velocity limits, settings.joint_velocities)
    |d_i - d_prev_i| <= a_i dt^2     (the acceleration limits, settings.joint_accelerations)
    d_i <= s_up_i, -d_i <= s_down_i  (braking: the joint can still stop inside its limits)

with d = q_cmd - q_prev. The wanted step d* = q_wanted - q_prev is approached along the segment
d_prev + s (d* - d_prev), s in [0, 1] the largest that keeps every joint inside (the direction of
the change is kept, so the pose drifts least); a joint whose box does not hold d_prev (only
after a change of the limits) is clipped into its box. The braking bound for a joint with room r
to its position limit (lo, hi: the cycle's joint limits) is the largest step s with s + s^2 /
(2 a dt^2) + s / 2 <= r (the step, then a stop at a dt^2 per cycle). Where braking and the
acceleration bound disagree (a joint that came too fast towards a limit: only after a limit
change) the position limit wins.

Approach (``approach``): a cycle's step aims at an equilibrium (the pose reached, the load at its
optimum) that lies ``r`` away (rad | m, the cycle's unlimited step); a step that the robot could
not stop from before reaching it overshoots, and a deadbeat correction with an acceleration
limit rings. So the wanted step d* is scaled to at most sigma ||r|| (Euclidean), sigma the
largest step (as a fraction of r) from which a stop at the path acceleration A = min_i a_i dt^2
/ |r_i| still ends within r: sigma = A (sqrt(2.25 + 2 / A) - 1.5) (the braking formula above
with room 1).

A hold is ``limit(q_prev, d_prev, q_prev)``: the robot brakes at the acceleration limit to a
stop, never stops dead (``stopped`` says when it has).
"""

import math
from typing import List, Optional, Tuple

import numpy as np

from ..arrays import ArrayLike

STOPPED = 1e-12  # rad | m per cycle: a step below this is a stop
REGULARISE = 1e-4  # m^2 per rad^2: the joint-space term of the pose-weighted projection


class CommandLimiter:
    """The step limits of one session: velocity (rad/s | m/s), acceleration (rad/s^2 | m/s^2),
    joint limits (rad | m, +-inf for none), the cycle time dt (s)."""

    def __init__(
        self, vmax: ArrayLike, amax: ArrayLike, lo: ArrayLike, hi: ArrayLike, dt: float
    ) -> None:
        self.vdt = np.asarray(vmax, dtype=float) * dt
        self.adt2 = np.asarray(amax, dtype=float) * dt * dt
        self.lo, self.hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        self._neg_vdt = -self.vdt
        # both braking bounds in one pass: room [hi - q; q - lo] = [hi; -lo] - [q; -q]
        self._a2 = np.concatenate((self.adt2, self.adt2))
        self._hi_neg_lo = np.concatenate((self.hi, -self.lo))
        self._signs = np.concatenate((np.ones(self.vdt.size), -np.ones(self.vdt.size)))
        # the same limits as plain floats: a cycle's box in scalars over the joints (the same
        # IEEE operations as the arrays', so the same bits, without a numpy call per operation);
        # a zero a dt^2 (an underflow) keeps the array path and its inf / nan arithmetic
        self._rows = list(
            zip(self.vdt.tolist(), self.adt2.tolist(), self.lo.tolist(), self.hi.tolist())
        )
        self._adt2_list = self.adt2.tolist()
        self._scalar = all(a > 0.0 for a in self._adt2_list)

    def _braking(self, q_prev: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(up, down): the largest step towards the upper / lower limit that can still stop
        before it (inf for an unbounded joint: the formula gives inf without a floating-point
        warning)."""
        a, n = self._a2, q_prev.size
        room = self._hi_neg_lo - np.concatenate((q_prev, q_prev)) * self._signs
        s = a * (np.sqrt(2.25 + 2.0 * np.maximum(room, 0.0) / a) - 1.5)
        return s[:n], s[n:]

    def box(self, q_prev: np.ndarray, d_prev: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the bounds on this cycle's step d (rad | m)."""
        if self._scalar:
            lo_list, hi_list = self._box_floats(q_prev.tolist(), d_prev.tolist())
            return np.array(lo_list), np.array(hi_list)
        return self._box_arrays(q_prev, d_prev)

    def _box_floats(self, q_prev: List[float], d_prev: List[float]) -> Tuple[List[float], ...]:
        """``box`` in plain floats, joint by joint (the braking formula of ``_braking``; every
        a dt^2 > 0)."""
        sqrt = math.sqrt
        los, his = [], []
        for (v, a, qlo, qhi), q, dp in zip(self._rows, q_prev, d_prev):
            room_up, room_down = qhi - q, q - qlo  # q - lo: the bits of -lo - (-q)
            up = a * (sqrt(2.25 + 2.0 * (room_up if room_up > 0.0 else 0.0) / a) - 1.5)
            down = a * (sqrt(2.25 + 2.0 * (room_down if room_down > 0.0 else 0.0) / a) - 1.5)
            lo, hi = max(-v, dp - a, -down), min(v, dp + a, up)
            if lo > hi:  # too fast towards a limit: the position limit wins
                lo = max(-v, -down)
                hi = max(min(v, up), lo)
            los.append(lo)
            his.append(hi)
        return los, his

    def _box_arrays(self, q_prev: np.ndarray, d_prev: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """``box`` in arrays (also for a zero a dt^2)."""
        up, down = self._braking(q_prev)
        lo = np.maximum(np.maximum(self._neg_vdt, d_prev - self.adt2), -down)
        hi = np.minimum(np.minimum(self.vdt, d_prev + self.adt2), up)
        # a joint whose bounds cross (too fast towards a limit): the position limit wins
        bad = lo > hi
        if bad.any():
            lo = np.where(bad, np.maximum(self._neg_vdt, -down), lo)
            hi = np.where(bad, np.minimum(self.vdt, up), hi)
            return lo, np.maximum(hi, lo)
        return lo, hi

    def approach(self, want: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """The wanted step ``want`` scaled so that the robot can still stop within
        ``remaining`` (module docstring; rad | m)."""
        want, r = np.asarray(want, dtype=float), np.abs(np.asarray(remaining, dtype=float))
        nw, nr = math.sqrt(want.dot(want)), math.sqrt(r.dot(r))  # np.linalg.norm's formula
        if nw == 0.0 or nr == 0.0:
            return want if nr > 0.0 else np.zeros_like(want)
        # min over the moving joints of a dt^2 / |r| (plain floats: the same divisions)
        A = min([a / ri for a, ri in zip(self._adt2_list, r.tolist()) if ri > 0.0])
        # A = 0 (an a dt^2 that underflowed): the arrays' 0 * inf = nan, and min(1, nan) = 1
        sigma = A * (math.sqrt(2.25 + 2.0 / A) - 1.5) if A > 0.0 else math.nan
        return want * min(1.0, sigma * nr / nw)

    def limit(
        self,
        q_prev: ArrayLike,
        d_prev: ArrayLike,
        q_wanted: ArrayLike,
        J: Optional[np.ndarray] = None,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(q_cmd, d): the command next to q_wanted that the limits allow, and its step. With
        J (k x n, the held rows of the task Jacobian) "next to" is measured by the pose: d
        minimises |J (d - d*)|^2 + REGULARISE |d - d*|^2 in the box (``box_qp``), so that a
        step the box cuts keeps the pose and gives up self-motion first."""
        q_prev = np.asarray(q_prev, dtype=float)
        d_prev = np.asarray(d_prev, dtype=float)
        want = np.asarray(q_wanted, dtype=float) - q_prev
        if self._scalar:
            lo_list, hi_list = self._box_floats(q_prev.tolist(), d_prev.tolist())
            if all([lo <= w <= hi for lo, w, hi in zip(lo_list, want.tolist(), hi_list)]):
                return q_prev + want, want
            lo, hi = np.array(lo_list), np.array(hi_list)
        else:
            lo, hi = self._box_arrays(q_prev, d_prev)
            if ((want >= lo) & (want <= hi)).all():
                return q_prev + want, want
        if J is not None and np.size(J):
            H = J.T @ J + REGULARISE * np.eye(want.size)
            d = box_qp(H, want, lo, hi)
            return q_prev + d, d
        inside = (d_prev >= lo) & (d_prev <= hi)
        change = want - d_prev
        s = 1.0
        for sel, bound in ((change > 0, hi), (change < 0, lo)):
            sel = sel & inside
            if sel.any():
                s = min(s, float(np.min((bound[sel] - d_prev[sel]) / change[sel])))
        d = np.clip(d_prev + max(s, 0.0) * change, lo, hi)
        return q_prev + d, d

    @staticmethod
    def stopped(d: ArrayLike) -> bool:
        return bool(np.all(np.abs(np.asarray(d, dtype=float)) <= STOPPED))


def box_qp(
    H: np.ndarray, target: np.ndarray, lo: np.ndarray, hi: np.ndarray, iterations: int = 20
) -> np.ndarray:
    """x in [lo, hi] minimising (x - target)^T H (x - target) (H positive definite): an active
    set on the bounds (a bound is released when the gradient points inside); always feasible."""
    x = np.clip(target, lo, hi)
    n = x.size
    at_lo, at_hi = x <= lo, x >= hi
    for _ in range(iterations):
        free = ~(at_lo | at_hi)
        x_new = x.copy()
        if free.any():
            fixed = ~free
            rhs = H[np.ix_(free, free)] @ target[free]
            if fixed.any():
                rhs -= H[np.ix_(free, fixed)] @ (x[fixed] - target[fixed])
            x_new[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        out_lo, out_hi = free & (x_new < lo), free & (x_new > hi)
        if out_lo.any() or out_hi.any():
            x = np.clip(x_new, lo, hi)
            at_lo, at_hi = at_lo | out_lo, at_hi | out_hi
            continue
        x = x_new
        grad = H @ (x - target)
        release = (at_lo & (grad < 0)) | (at_hi & (grad > 0))
        if not release.any():
            break
        k = int(np.argmax(np.abs(np.where(release, grad, 0.0))))
        at_lo[k] = at_hi[k] = False
    return np.clip(x, lo, hi) if n else x

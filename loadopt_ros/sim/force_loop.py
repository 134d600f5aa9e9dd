"""The F/T reading in the task's convention, and the admittance force loop along the press axis.

Admittance (d = the unit direction the tool pushes, base axes; f = w_F . d the measured force
along it, N; F*(t) the target, ramped 0 -> ``force_target`` over ``ramp_time`` from the first
instant f exceeds ``contact_force``):

    before contact: ds/dt = ``approach_speed``
    in contact:     ds/dt = clip(k_a (F*(t) - f), -v_max, v_max)

(k_a = ``force_gain``, m/s per N; v_max = ``force_max_speed``)

s (m) is the TCP reference's offset along d from the task's TCP position. The joint reference
follows it through MuJoCo's TCP Jacobian J (6 x n_free, world axes, [linear; angular]):
dr = J^T (J J^T + lambda^2 I)^-1 [d ds; 0] (damped least squares, lambda = ``DAMPING``), so the
orientation is held and only the press axis moves; the joints that are not free keep their
reference.
"""

import mujoco
import numpy as np

from .mjmodel import FT_SITE, SimRobot
from .settings import SimSettings

DAMPING = 1e-3  # lambda of the damped least squares (m | rad)


def ft_wrench(sim: SimRobot) -> np.ndarray:
    """The F/T sensor's reading as the wrench the tool exerts on its environment (N, N m), base
    axes, about the TCP (statics.py's convention). MuJoCo's force / torque sensors give, in the
    site's axes, the wrench the parent body (the TCP link) exerts on the site's body (the tip);
    the tip is massless, so at every instant that wrench is the one the tip hands on to the
    surface: the tool's push w itself (the sign is checked against ``contact_wrench`` by
    test/test_sim.py)."""
    m, d = sim.model, sim.data
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, FT_SITE)
    R_site = d.site_xmat[sid].reshape(3, 3)
    f = R_site @ d.sensordata[sim.force_adr : sim.force_adr + 3]
    t = R_site @ d.sensordata[sim.torque_adr : sim.torque_adr + 3]
    Rb = sim.base_rotation()
    return np.concatenate([Rb.T @ f, Rb.T @ t])


def contact_wrench(sim: SimRobot) -> np.ndarray:
    """The wrench the tool exerts on the surface (N, N m; base axes, about the TCP) summed from
    MuJoCo's contact list (``mj_contactForce``): the independent check of ``ft_wrench``."""
    m, d = sim.model, sim.data
    total = np.zeros(6)
    p_tcp = sim.tcp_position()
    buf = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if sim.tip_geom not in (c.geom1, c.geom2):
            continue
        mujoco.mj_contactForce(m, d, i, buf)
        # contact frame rows: the normal (from geom1 to geom2) and two tangents, world axes;
        # the force in that frame is the one geom1 exerts on geom2 (a positive normal force
        # pushes geom2 away from geom1)
        f_world = c.frame.reshape(3, 3).T @ buf[:3]
        if c.geom2 == sim.tip_geom:  # then it is the surface's push on the tip: turn it round
            f_world = -f_world
        total[:3] += f_world
        total[3:] += np.cross(c.pos - p_tcp, f_world)
    Rb = sim.base_rotation()
    return np.concatenate([Rb.T @ total[:3], Rb.T @ total[3:]])


class ForceLoop:
    """Admittance along d (module docstring). ``step`` returns the new joint reference."""

    def __init__(self, sim: SimRobot, settings: SimSettings, direction_base: np.ndarray) -> None:
        self.sim = sim
        self.settings = settings
        d = np.asarray(direction_base, dtype=float)
        self.d_base = d / np.linalg.norm(d)
        self.offset = 0.0  # s, m
        self.contact_time = None  # s, when f first exceeded contact_force (None: not yet)

    def force(self) -> float:
        """f: the measured force along d (N)."""
        return float(ft_wrench(self.sim)[:3] @ self.d_base)

    def target(self, t: float) -> float:
        """F*(t) (N): 0 before contact, then the ramp to ``force_target``."""
        s = self.settings
        if self.contact_time is None:
            return 0.0
        return s.force_target * min(1.0, (t - self.contact_time) / s.ramp_time)

    def step(self, reference: np.ndarray, t: float) -> np.ndarray:
        """One step at time t (s): the offset moves by ds, the reference (``joint_names``)
        by dr."""
        s = self.settings
        f = self.force()
        if self.contact_time is None and f > s.contact_force:
            self.contact_time = t
        if self.contact_time is None:
            speed = s.approach_speed
        else:
            err = self.target(t) - f
            speed = float(np.clip(s.force_gain * err, -s.force_max_speed, s.force_max_speed))
        ds = speed * s.timestep
        self.offset += ds
        return reference + self.joint_step(ds)

    def jacobian(self) -> np.ndarray:
        """MuJoCo's TCP Jacobian (6 x n_free; world axes, [linear; angular]) at the current
        state."""
        sim = self.sim
        m, d = sim.model, sim.data
        jp = np.zeros((3, m.nv))
        jr = np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, sim.tcp_body)
        free = sim.dof_adr[: sim.n_free]
        return np.vstack([jp[:, free], jr[:, free]])

    def contact_load(self) -> np.ndarray:
        """h = J^T w_ft (N m | N, ``joint_names``; zeros off the free joints): the joint load of
        the measured wrench, the servos' feed-forward."""
        sim = self.sim
        w = ft_wrench(sim)
        Rb = sim.base_rotation()
        out = np.zeros(len(sim.joint_names))
        out[: sim.n_free] = self.jacobian().T @ np.concatenate([Rb @ w[:3], Rb @ w[3:]])
        return out

    def joint_step(self, ds: float) -> np.ndarray:
        """dr for a TCP move of ds (m) along d (``joint_names`` order; zeros off the free
        joints)."""
        sim = self.sim
        J = self.jacobian()
        twist = np.concatenate([sim.base_rotation() @ self.d_base * ds, np.zeros(3)])
        JJt = J @ J.T + DAMPING**2 * np.eye(6)
        out = np.zeros(len(sim.joint_names))
        out[: sim.n_free] = J.T @ np.linalg.solve(JJt, twist)
        return out

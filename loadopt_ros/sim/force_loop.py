"""The F/T reading in the task's convention, and the admittance force loop along the press axis.

Admittance (d = the unit direction the tool pushes, base axes; f = w_F . d the measured force
along it, N; F*(t) the target, ramped 0 -> ``force_target`` over ``ramp_time``):

    ds/dt = clip(k_a (F*(t) - f), -v_max, v_max)     (k_a = ``force_gain``, m/s per N)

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
    axes, about the TCP (statics.py's convention). MuJoCo's force / torque sensors give the
    force and moment the tip body exerts on its parent (the TCP body) in the site's axes: that
    is the environment's push on the tip handed on; the tool exerts its opposite... handed on
    unchanged, since the tip is massless (sign checked against ``mj_contactForce`` by
    test/test_sim.py)."""
    m, d = sim.model, sim.data
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, FT_SITE)
    R_site = d.site_xmat[sid].reshape(3, 3)
    f = R_site @ d.sensordata[sim.force_adr : sim.force_adr + 3]
    t = R_site @ d.sensordata[sim.torque_adr : sim.torque_adr + 3]
    Rb = sim.base_rotation()
    return np.concatenate([Rb.T @ f, Rb.T @ t]) * SENSOR_SIGN


SENSOR_SIGN = 1.0  # MuJoCo's sensor gives the force on the parent, which the tool exerts (see above)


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
        frame = c.frame.reshape(3, 3)  # rows: the contact frame's axes (world)
        f_world = frame.T @ buf[:3]  # the force geom1 exerts on geom2... as MuJoCo defines it
        if c.geom2 == sim.tip_geom:  # make it the force the tip exerts on the surface
            f_world = -f_world
        # mj_contactForce gives the force of geom2 on geom1 along the normal from geom1 to geom2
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
        self.target = 0.0  # N, F*(t) of the last step

    def force(self) -> float:
        """f: the measured force along d (N)."""
        return float(ft_wrench(self.sim)[:3] @ self.d_base)

    def step(self, reference: np.ndarray, target: float) -> np.ndarray:
        """One step of the loop: the offset moves by ds, the reference (``joint_names``) by dr."""
        s = self.settings
        self.target = target
        speed = np.clip(s.force_gain * (target - self.force()), -s.force_max_speed, s.force_max_speed)
        ds = float(speed) * s.timestep
        self.offset += ds
        return reference + self.joint_step(ds)

    def jacobian(self) -> np.ndarray:
        """MuJoCo's TCP Jacobian (6 x n_free; world axes, [linear; angular]) at the current state."""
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
        """dr for a TCP move of ds (m) along d (``joint_names`` order; zeros off the free joints)."""
        sim = self.sim
        J = self.jacobian()
        twist = np.concatenate([sim.base_rotation() @ self.d_base * ds, np.zeros(3)])
        JJt = J @ J.T + DAMPING**2 * np.eye(6)
        out = np.zeros(len(sim.joint_names))
        out[: sim.n_free] = J.T @ np.linalg.solve(JJt, twist)
        return out

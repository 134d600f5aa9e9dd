"""Joint position servos with gravity feed-forward, on MuJoCo ``position`` actuators.

Actuator force of joint i (N m | N), computed by MuJoCo (the velocity term implicitly):

    u_i = kp_i (c_i - q_i) - kv_i qd_i,   clipped to +-effort_i (the effort limit),
    c_i = r_i + (b_i(q, qd) + h_i + kv_i v_i) / kp_i,

with r_i the reference (rad | m), c_i the position the actuator is given (``data.ctrl``),
b = MuJoCo's own bias forces (gravity + Coriolis, ``data.qfrc_bias``) and h = J^T w_ft the
contact load of the F/T sensor's wrench through MuJoCo's TCP Jacobian (``force_loop``) and
v the reference's velocity (a moving reference; 0 at rest): the
feed-forward a robot controller computes from its own model and its sensor, so that at rest in
steady contact the servo error is 0. No integral term: in contact, an integral and the force
loop would both integrate the same error and oscillate. Gains: kp_i = m_i w^2, kv_i = 2 zeta m_i w,
w = 2 pi f, with m_i the diagonal of MuJoCo's joint-space inertia at the start posture (armature
included): every joint alone is a critically damped second-order system of bandwidth f.
"""

from typing import Optional

import mujoco
import numpy as np

from .mjmodel import SimRobot
from .settings import SimSettings


class JointServos:
    """The servos of every joint of a ``SimRobot`` (``joint_names`` order)."""

    def __init__(self, sim: SimRobot, settings: SimSettings) -> None:
        self.sim = sim
        self.settings = settings
        n = len(sim.joint_names)
        self.kp = np.zeros(n)
        self.kv = np.zeros(n)
        self.effort = np.array(
            [
                sim.model.actuator_forcerange[a, 1]
                if sim.model.actuator_forcelimited[a]
                else np.inf
                for a in sim.actuators
            ]
        )

    def set_gains(self) -> None:
        """kp, kv from the inertia at the robot's current posture (module docstring)."""
        sim, s = self.sim, self.settings
        full = np.zeros((sim.model.nv, sim.model.nv))
        mujoco.mj_fullM(sim.model, full, sim.data.qM)
        m = full[sim.dof_adr, sim.dof_adr]
        w = 2 * np.pi * s.servo_bandwidth
        self.kp = m * w * w
        self.kv = 2 * s.servo_damping * m * w
        for i, a in enumerate(sim.actuators):
            sim.model.actuator_gainprm[a, 0] = self.kp[i]
            sim.model.actuator_biasprm[a, :3] = [0.0, -self.kp[i], -self.kv[i]]

    def command(
        self,
        reference: np.ndarray,
        contact: Optional[np.ndarray] = None,
        velocity: Optional[np.ndarray] = None,
    ) -> None:
        """Sets ``data.ctrl`` for one step towards ``reference`` (rad | m, ``joint_names``);
        ``contact``: h, the contact load to feed forward (N m | N); ``velocity``: the
        reference's velocity v_r (rad/s | m/s), fed forward so that the damping acts on the
        velocity error: u = kp (r - q) + kv (v_r - qd) + b + h."""
        sim = self.sim
        bias = sim.data.qfrc_bias[sim.dof_adr]
        if contact is not None:
            bias = bias + contact
        if velocity is not None:
            bias = bias + self.kv * velocity
        sim.data.ctrl[sim.actuators] = reference + bias / self.kp

    def torques(self) -> np.ndarray:
        """The actuators' forces MuJoCo applied in the last step (N m | N, ``joint_names``):
        ``data.actuator_force``, measured, not predicted."""
        return self.sim.data.actuator_force[self.sim.actuators].copy()

"""SimSettings: every number of the simulated robot, its servos, the surface and the force loop.

Units: s, m, N, rad, Hz. Defaults are what ``loadopt sim`` and docs/sim.md use.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class SimSettings:
    """The simulation's settings (units in the field comments).

    Servo gains per joint i (``servo.py``): kp_i = m_i (2 pi f)^2, kv_i = 2 zeta m_i (2 pi f),
    with m_i the joint's diagonal inertia at the start posture (MuJoCo's mass matrix, plus the
    armature) and f = ``servo_bandwidth``, plus the feed-forward of MuJoCo's own gravity and
    Coriolis forces and of the measured contact load.
    """

    timestep: float = 0.001  # s, MuJoCo's step (implicitfast integrator)
    servo_bandwidth: float = 15.0  # Hz, f of the joint servos
    servo_damping: float = 1.0  # -, zeta of the joint servos
    armature: float = 0.0  # kg m^2 | kg, rotor inertia added to every joint (the URDFs: none)
    tip_radius: float = 0.01  # m, the tool tip sphere
    surface_size: float = 0.15  # m, half side of the square surface
    surface_thickness: float = 0.02  # m, half thickness of the surface box
    friction: float = 0.0  # -, tip-surface friction coefficient; 0: frictionless (condim 1)
    contact_timeconst: float = 0.005  # s, MuJoCo solref time constant of the tip contact
    force_target: float = 30.0  # N, the contact force the force loop brings the tool to
    force_gain: float = 0.001  # m/s per N: admittance, TCP reference speed per N of force error
    force_max_speed: float = 0.05  # m/s, largest speed of the TCP reference along the axis
    standoff: float = 0.003  # m, the tip starts this far from the surface
    approach_speed: float = 0.005  # m/s, the TCP reference's speed to the surface before contact
    contact_force: float = 1.0  # N, a measured force above this is contact: the ramp starts
    ramp_time: float = 0.5  # s, the force target ramps 0 -> force_target over this time
    hold_time: float = 1.5  # s, then held
    average_time: float = 0.3  # s, the steady-contact figures: means over the last this much
    move_speed: float = 0.5  # -, the move's peak speed, fraction of the velocity limits
    min_move_time: float = 0.5  # s, the shortest move (a tiny move is not a jerk)
    settle_time: float = 0.5  # s, at rest before the press
    # how a path's points are sampled (a JointTrajectoryController's interpolation): "cubic"
    # (positions and velocities, the default) or "quintic" (with the timing's accelerations)
    sampling: str = "cubic"

    def check(self) -> "SimSettings":
        """Returns self; raises ValueError naming the first bad value."""
        positive = (
            "timestep",
            "servo_bandwidth",
            "servo_damping",
            "tip_radius",
            "surface_size",
            "surface_thickness",
            "contact_timeconst",
            "force_target",
            "force_gain",
            "force_max_speed",
            "ramp_time",
            "hold_time",
            "average_time",
            "move_speed",
            "approach_speed",
            "contact_force",
        )
        for name in positive:
            v = getattr(self, name)
            if not (v > 0 and v < float("inf")):
                raise ValueError(f"sim setting {name} must be > 0 and finite, got {v!r}")
        for name in ("armature", "friction", "standoff", "settle_time", "min_move_time"):
            v = getattr(self, name)
            if not (v >= 0 and v < float("inf")):
                raise ValueError(f"sim setting {name} must be >= 0 and finite, got {v!r}")
        if self.average_time > self.hold_time:
            raise ValueError(
                f"sim setting average_time ({self.average_time}) must be at most hold_time "
                f"({self.hold_time})"
            )
        if self.sampling not in ("cubic", "quintic"):
            raise ValueError(
                f"sim setting sampling must be cubic or quintic, got {self.sampling!r}"
            )
        if self.move_speed > 1:
            raise ValueError(f"sim setting move_speed must be at most 1, got {self.move_speed}")
        if self.contact_timeconst < 2 * self.timestep:
            raise ValueError(
                f"sim setting contact_timeconst ({self.contact_timeconst} s) must be at least "
                f"2 x timestep ({2 * self.timestep} s), MuJoCo's stability rule"
            )
        return self

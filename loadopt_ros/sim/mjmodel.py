"""The MuJoCo model of a project robot: its URDF through MuJoCo's importer, plus servos, the tool
tip, the F/T sensor and the surface (conventions: ``loadopt_ros.sim`` docstring).

``build(robot, settings, surface)`` returns a ``SimRobot``: the compiled ``MjModel``, its
``MjData`` and the indices a run reads (joint addresses in the project's joint order, the
actuators, the sensor, the tip and the surface).
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, List, NamedTuple, Optional

import mujoco
import numpy as np

from ..collision.mesh_paths import collision_urdf
from ..exceptions import ModelError
from ..robot_xml import add_child, parse_urdf, to_text
from ..rotations import quat_z_onto
from .settings import SimSettings

if TYPE_CHECKING:
    from ..model import RobotModel

TIP_BODY = "loadopt_tip"
FT_SITE = "loadopt_ft"
SURFACE = "loadopt_surface"


class Surface(NamedTuple):
    """A flat surface: its face passes through ``point`` (m, world; the face's centre) with
    outward unit ``normal`` (pointing towards the tool, world axes); ``half_size`` (m): half its
    side (None: ``SimSettings.surface_size``)."""

    point: np.ndarray
    normal: np.ndarray
    half_size: Optional[float] = None


@dataclass
class SimRobot:
    """A compiled simulated robot. Index arrays follow ``joint_names`` (every joint MuJoCo has:
    the project's free joints first, in model order, then the locked and held ones)."""

    model: "mujoco.MjModel"
    data: "mujoco.MjData"
    joint_names: List[str]
    n_free: int  # the first n_free joints are the project model's free joints
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuators: np.ndarray  # actuator id of each joint
    held: Dict[str, float]  # joint -> value (rad | m) of the joints that are not free
    tcp_body: int
    base_body: int
    tip_geom: int
    surface_geom: int
    force_adr: int  # sensordata address of the 3 force values
    torque_adr: int  # ... of the 3 torque values

    def q(self) -> np.ndarray:
        """Positions of ``joint_names`` (rad | m)."""
        return self.data.qpos[self.qpos_adr].copy()

    def qd(self) -> np.ndarray:
        """Velocities of ``joint_names`` (rad/s | m/s)."""
        return self.data.qvel[self.dof_adr].copy()

    def set_q(self, q: np.ndarray) -> None:
        """Puts the robot at rest at q (``joint_names`` order) and recomputes everything."""
        self.data.qpos[self.qpos_adr] = q
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def base_rotation(self) -> np.ndarray:
        """World <- base rotation (3 x 3) of the project's base frame."""
        return self.data.xmat[self.base_body].reshape(3, 3).copy()

    def tcp_position(self) -> np.ndarray:
        """The TCP's position (m, world)."""
        return self.data.xpos[self.tcp_body].copy()

    def place_surface(self, point: np.ndarray, normal: np.ndarray, thickness: float) -> None:
        """Moves the surface so that its face passes through ``point`` (m, world) with outward
        unit ``normal`` (world axes; ``thickness``: the box's half thickness, m); takes effect
        at the next step (the surface is a mocap body)."""
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        mocap = self.model.body_mocapid[self.model.geom_bodyid[self.surface_geom]]
        self.data.mocap_pos[mocap] = np.asarray(point, dtype=float) - thickness * n
        self.data.mocap_quat[mocap] = quat_z_onto(n)

    def surface_contact(self, on: bool) -> None:
        """Switches the surface's contacts on or off (off while the robot moves to its press
        posture: see docs/sim.md "Runs")."""
        bit = 1 if on else 0
        self.model.geom_contype[self.surface_geom] = bit
        self.model.geom_conaffinity[self.surface_geom] = bit


def mujoco_urdf(robot: "RobotModel") -> str:
    """The robot's URDF as MuJoCo's importer gets it: ``<collision>`` meshes replaced by the files
    ``collision.mesh_paths`` finds (refused with its one ``ModelError`` when missing), every
    ``<visual>`` dropped (MuJoCo cannot read DAE, and visuals carry no physics), and a
    ``<mujoco><compiler/>`` element keeping every link a body (``fusestatic="false"``: the TCP
    frame stays a body) and mesh paths as given."""
    xml, _ = collision_urdf(robot.urdf_xml, robot.urdf_dir, robot.package_dirs)
    root = parse_urdf(xml)
    for link in root.iter("link"):
        for vis in list(link.findall("visual")):
            link.remove(vis)
    for old in list(root.findall("mujoco")):
        root.remove(old)
    mj = add_child(root, "mujoco")
    add_child(
        mj,
        "compiler",
        dict(fusestatic="false", discardvisual="true", strippath="false", balanceinertia="false"),
    )
    return to_text(root)


def _add_tip(spec, robot: "RobotModel", s: SimSettings) -> None:
    try:
        tcp = spec.body(robot.tcp_frame)
    except Exception:
        tcp = None
    if tcp is None:
        raise ModelError(
            f"the TCP frame {robot.tcp_frame!r} is no link of the URDF: the simulator needs the "
            "TCP as a link (a body in MuJoCo)"
        )
    tip = tcp.add_body(name=TIP_BODY)
    if robot.payload_mass > 0:
        tip.mass = robot.payload_mass
        tip.ipos = list(robot.payload_com)
        tip.inertia = [1e-6, 1e-6, 1e-6]
        tip.explicitinertial = True
    tip.add_geom(
        name="loadopt_tip_geom",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[s.tip_radius, 0, 0],
        density=0.0,
        contype=1,
        conaffinity=1,
        condim=1 if s.friction == 0 else 3,
        friction=[max(s.friction, 0.0), 0.005, 0.0001],
        solref=[s.contact_timeconst, 1.0],
    )
    tip.add_site(name=FT_SITE)
    spec.add_sensor(
        name="loadopt_ft_force",
        type=mujoco.mjtSensor.mjSENS_FORCE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=FT_SITE,
    )
    spec.add_sensor(
        name="loadopt_ft_torque",
        type=mujoco.mjtSensor.mjSENS_TORQUE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=FT_SITE,
    )


def _add_surface(spec, surface: Surface, s: SimSettings) -> None:
    n = np.asarray(surface.normal, dtype=float)
    n = n / np.linalg.norm(n)
    # the box's +z face is the surface: its centre lies half a thickness behind the face
    centre = np.asarray(surface.point, dtype=float) - s.surface_thickness * n
    half = surface.half_size if surface.half_size is not None else s.surface_size
    # a mocap body: fixed in the world, but placeable between steps (place_surface); MuJoCo
    # never recomputes a world geom's placement after compiling
    body = spec.worldbody.add_body(
        name=SURFACE + "_body", mocap=True, pos=centre.tolist(), quat=quat_z_onto(n).tolist()
    )
    body.add_geom(
        name=SURFACE,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half, half, s.surface_thickness],
        contype=1,
        conaffinity=1,
        condim=1 if s.friction == 0 else 3,
        friction=[max(s.friction, 0.0), 0.005, 0.0001],
        solref=[s.contact_timeconst, 1.0],
        rgba=[0.6, 0.6, 0.7, 1.0],
    )


def _joint_order(robot: "RobotModel", spec_joints: List[str]) -> List[str]:
    missing = [j for j in robot.joint_names if j not in spec_joints]
    if missing:
        raise ModelError(f"MuJoCo's model of the URDF has no joint {missing[0]!r}")
    return list(robot.joint_names) + [j for j in spec_joints if j not in robot.joint_names]


def _held_values(robot: "RobotModel", names: List[str]) -> Dict[str, float]:
    held = {**robot.held_joints, **robot.locked_joints}
    return {j: float(held.get(j, 0.0)) for j in names[robot.nq :]}


def build(robot: "RobotModel", settings: SimSettings, surface: Surface) -> SimRobot:
    """The simulated robot (module docstring). Raises ``ModelError`` naming what MuJoCo refused."""
    settings.check()
    try:
        spec = mujoco.MjSpec.from_string(mujoco_urdf(robot))
    except Exception as exc:
        raise ModelError(f"MuJoCo cannot read the URDF: {exc}") from None
    spec.option.timestep = settings.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -9.81 if robot.gravity else 0.0]
    for g in spec.geoms:  # only the tool tip touches the world
        g.contype, g.conaffinity = 0, 0
    _add_tip(spec, robot, settings)
    _add_surface(spec, surface, settings)
    names = _joint_order(robot, [j.name for j in spec.joints])
    for name in names:
        spec.joint(name).armature = settings.armature
        act = spec.add_actuator(name=f"servo_{name}", target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=1.0, kv=0.0)  # gains: servo.set_gains at the start posture
    try:
        model = spec.compile()
    except Exception as exc:
        raise ModelError(f"MuJoCo cannot compile the robot: {exc}") from None
    return _indexed(robot, model, names)


def _indexed(robot: "RobotModel", model, names: List[str]) -> SimRobot:
    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    aid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"servo_{n}") for n in names]
    effort = list(robot.effort_limit) + [np.inf] * (len(names) - robot.nq)
    for a, e in zip(aid, effort):
        if np.isfinite(e) and e > 0:
            model.actuator_forcelimited[a] = 1
            model.actuator_forcerange[a] = [-e, e]
    sensor = {model.sensor(i).name: int(model.sensor_adr[i]) for i in range(model.nsensor)}
    body = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    geom = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
    if body(robot.base_frame) < 0:
        raise ModelError(f"the base frame {robot.base_frame!r} is no body of MuJoCo's model")
    return SimRobot(
        model=model,
        data=mujoco.MjData(model),
        joint_names=names,
        n_free=robot.nq,
        qpos_adr=np.array([model.jnt_qposadr[j] for j in jid]),
        dof_adr=np.array([model.jnt_dofadr[j] for j in jid]),
        actuators=np.array(aid),
        held=_held_values(robot, names),
        tcp_body=body(robot.tcp_frame),
        base_body=body(robot.base_frame),
        tip_geom=geom("loadopt_tip_geom"),
        surface_geom=geom(SURFACE),
        force_adr=sensor["loadopt_ft_force"],
        torque_adr=sensor["loadopt_ft_torque"],
    )

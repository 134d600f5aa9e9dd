"""Ghost markers of the answers: ``~/best_configuration_markers`` and ``~/best_path_markers``.

Both are ``visualization_msgs/MarkerArray``, published latched (reliable, transient local, depth
1) after every answer that has a configuration, in the model's base frame with the
``marker_frame_prefix`` parameter in front (default "": the ghost overlays the real robot's base;
``loadopt/`` with the ``frame_prefix`` recipe of the README). Every array starts with a
DELETEALL, so a ghost of an earlier, different model does not linger.

- **Configuration ghost** (namespace ``configuration``): every ``<visual>`` of the URDF at the
  proposed configuration, locked joints at their values: meshes as MESH_RESOURCE with a URI
  RViz can load (``collision.mesh_paths.mesh_uri``: ``package://`` of a package in the ament
  index as given, else ``file://`` and the file found for relative, absolute and other
  ``package://`` paths) and its scale, boxes, cylinders and spheres as CUBE, CYLINDER and SPHERE.
- **Colour = utilisation** |tau_i| / tau_max_i (a fraction of the effort limit) of the joint
  that moves the link (the nearest revolute / continuous / prismatic joint at or above it):
  ``utilisation_colour``: green (0) -> yellow (0.5) -> red (>= 1), RGB = (min(1, 2u),
  min(1, 2 (1 - u)), 0); grey for links no free joint moves (the base, locked joints) and for a
  joint without an effort limit (NaN). Alpha ``GHOST_ALPHA``.
- **Path** (``~/best_path_markers``): the TCP trace (namespace ``path_trace``, a LINE_STRIP
  through the TCP positions of every waypoint, each vertex coloured by that waypoint's largest
  utilisation), and ghosts (namespace ``waypoint_<k>``, k from 1) of at most ``MAX_PATH_GHOSTS``
  waypoints: the first, the worst (largest utilisation) and the last, each with a text label.

Bounded: a URDF has at most ``urdf_bounds.MAX_VISUALS`` (1024) ``<visual>`` elements, counted
before the model is built, so a ghost has at most 1025 markers, a path's at most 3 x 1024 + 5;
they are built and published off the answering thread (``GhostPublisher``).
"""

import math
import threading
from functools import lru_cache, partial
from typing import TYPE_CHECKING, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..collision.mesh_paths import mesh_uri
from ..arrays import ArrayLike, Floats, Matrix
from ..rotations import matrix_to_quat
from ..urdf_tree import UrdfTree, Visual

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time
    from rclpy.node import Node
    from rclpy.publisher import Publisher
    from rclpy.qos import QoSProfile

    from ..model import RobotModel

Waypoints = Union[Matrix, Sequence[Floats]]  # a path's configurations, k x n (rad | m)
# a marker builder: (model, q or qs, utilization, prefix, stamp) -> MarkerArray
Builder = Callable[..., MarkerArray]
Offer = Tuple["RobotModel", np.ndarray, Optional[ArrayLike], str]  # a builder's arguments

GHOST_ALPHA = 0.6
NO_LOAD_GREY = (0.6, 0.6, 0.6)
MAX_PATH_GHOSTS = 3  # first, worst, last
TRACE_WIDTH = 0.005  # m, the LINE_STRIP's line width
LABEL_HEIGHT = 0.03  # m, the waypoint labels' text height
MAX_PREFIX_CHARS = 128
_KIND = {"box": Marker.CUBE, "cylinder": Marker.CYLINDER, "sphere": Marker.SPHERE}


def frame_prefix_problem(prefix: str) -> str:
    """Why ``prefix`` cannot prefix a frame id ("" when it can): at most 128 characters of
    letters, digits, ``_`` and ``/``, not starting with ``/`` (tf2 refuses a leading slash)."""
    if len(prefix) > MAX_PREFIX_CHARS:
        return f"marker_frame_prefix has {len(prefix)} characters: at most {MAX_PREFIX_CHARS}"
    bad = sorted({c for c in prefix if not (c.isascii() and (c.isalnum() or c in "_/"))})
    if bad or prefix.startswith("/"):
        return (
            f"marker_frame_prefix {prefix[:32]!r}: only letters, digits, '_' and '/' (not "
            "first), e.g. 'loadopt/'"
        )
    return ""


@lru_cache(maxsize=4)
def tree_of(urdf_xml: str) -> UrdfTree:
    """The URDF tree of a model's URDF (cached: the same text for every solve of a model)."""
    return UrdfTree.from_urdf(urdf_xml)


def utilisation_colour(u: float, alpha: float = GHOST_ALPHA) -> ColorRGBA:
    """Green (u = 0) -> yellow (0.5) -> red (u >= 1); grey for NaN (module docstring)."""
    alpha = float(alpha)  # an int would be sent as 0 (rosidl reads the field as a C double)
    if u is None or not math.isfinite(u):
        return ColorRGBA(r=NO_LOAD_GREY[0], g=NO_LOAD_GREY[1], b=NO_LOAD_GREY[2], a=alpha)
    u = min(max(float(u), 0.0), 1.0)
    return ColorRGBA(r=min(1.0, 2.0 * u), g=min(1.0, 2.0 * (1.0 - u)), b=0.0, a=alpha)


def _pose(marker: Marker, T: np.ndarray) -> None:
    p, q = marker.pose.position, marker.pose.orientation
    p.x, p.y, p.z = (float(v) for v in T[:3, 3])
    q.x, q.y, q.z, q.w = matrix_to_quat(T[:3, :3])


def _visual_marker(
    vis: Visual,
    T: np.ndarray,
    colour: ColorRGBA,
    urdf_dir: Optional[str] = None,
    package_dirs: Sequence[str] = (),
) -> Marker:
    m = Marker()
    if vis.kind == "mesh":
        m.type = Marker.MESH_RESOURCE
        m.mesh_resource = mesh_uri(vis.filename, urdf_dir, package_dirs)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in vis.size)
    else:
        m.type = _KIND[vis.kind]
        if vis.kind == "box":
            m.scale.x, m.scale.y, m.scale.z = (float(v) for v in vis.size)
        elif vis.kind == "cylinder":
            m.scale.x = m.scale.y = 2.0 * vis.size[0]
            m.scale.z = float(vis.size[1])
        else:
            m.scale.x = m.scale.y = m.scale.z = 2.0 * vis.size[0]
    _pose(m, T)
    m.color = colour
    return m


def ghost(
    model: "RobotModel",
    q: Floats,
    utilization: ArrayLike,
    ns: str,
    frame_id: str,
    stamp: "Time",
) -> List[Marker]:
    """The markers of one configuration ``q`` (free joints, model order, rad | m) of the
    solver's RobotModel ``model``; ``utilization`` per free joint (a fraction, NaN: no limit)."""
    tree = tree_of(model.urdf_xml)
    values = dict(model.locked_joints, **{n: float(v) for n, v in zip(model.joint_names, q)})
    poses = tree.link_poses(values)
    base = poses.get(model.base_frame, np.eye(4))
    to_base = np.linalg.inv(base)
    util = dict(zip(model.joint_names, [float(u) for u in np.ravel(utilization)]))
    out: List[Marker] = []
    for vis in tree.visuals:
        colour = utilisation_colour(util.get(tree.moving_joint_of(vis.link), math.nan))
        T = to_base @ poses[vis.link] @ vis.origin
        m = _visual_marker(vis, T, colour, model.urdf_dir, model.package_dirs)
        m.header.frame_id, m.header.stamp, m.ns, m.id = frame_id, stamp, ns, len(out)
        out.append(m)
    return out


def base_frame_id(model: "RobotModel", prefix: str) -> str:
    """The markers' frame: the prefix and the model's base frame (the URDF root if the base
    frame is not a link of the URDF)."""
    tree = tree_of(model.urdf_xml)
    base = model.base_frame if model.base_frame in tree.links else tree.root
    return prefix + base


def _delete_all(frame_id: str, stamp: "Time") -> Marker:
    m = Marker(action=Marker.DELETEALL)
    m.header.frame_id, m.header.stamp = frame_id, stamp
    return m


def configuration_markers(
    model: "RobotModel", q: Floats, utilization: ArrayLike, prefix: str, stamp: "Time"
) -> MarkerArray:
    """``~/best_configuration_markers``: DELETEALL, then the ghost of ``q``."""
    frame_id = base_frame_id(model, prefix)
    markers = [_delete_all(frame_id, stamp)]
    markers += ghost(model, q, utilization, "configuration", frame_id, stamp)
    return MarkerArray(markers=markers)


def chosen_waypoints(utilization: np.ndarray) -> List[int]:
    """0-based indices of the ghosted waypoints: first, worst (largest utilisation; NaN
    ignored), last; each once, in order, at most ``MAX_PATH_GHOSTS``."""
    k = len(utilization)
    if k == 0:
        return []
    worst = _row_max(utilization)
    finite = [i for i in range(k) if math.isfinite(worst[i])]
    chosen = {0, k - 1}
    if finite:
        chosen.add(max(finite, key=lambda i: worst[i]))
    return sorted(chosen)[:MAX_PATH_GHOSTS]


def _row_max(utilization: np.ndarray) -> List[float]:
    rows = []
    for row in np.atleast_2d(np.asarray(utilization, dtype=float)):
        finite = row[np.isfinite(row)]
        rows.append(float(finite.max()) if finite.size else math.nan)
    return rows


def tcp_points(model: "RobotModel", qs: Waypoints) -> np.ndarray:
    """The TCP position (m, base frame) of every waypoint, by the solver's forward kinematics
    (uses the model's pinocchio Data: call it in the thread that owns the model)."""
    return np.array([model.fk(np.asarray(q, dtype=float))[0] for q in qs]).reshape(-1, 3)


def path_markers(
    model: "RobotModel",
    qs: Waypoints,
    utilization: ArrayLike,
    prefix: str,
    stamp: "Time",
    tcp: Optional[np.ndarray] = None,
) -> MarkerArray:
    """``~/best_path_markers`` of a path's waypoints ``qs`` (k x n, rad | m) and their
    ``utilization`` (k x n fractions): DELETEALL, the TCP trace, the chosen waypoints' ghosts.
    ``tcp``: the waypoints' TCP positions (``tcp_points``; computed here when None)."""
    tcp = tcp_points(model, qs) if tcp is None else tcp
    frame_id = base_frame_id(model, prefix)
    markers = [_delete_all(frame_id, stamp)]
    util = np.atleast_2d(np.asarray(utilization, dtype=float))
    worst = _row_max(util)
    trace = Marker(type=Marker.LINE_STRIP, ns="path_trace", id=0)
    trace.header.frame_id, trace.header.stamp = frame_id, stamp
    trace.pose.orientation.w = 1.0
    trace.scale.x = TRACE_WIDTH
    for p, u in zip(tcp, worst):
        trace.points.append(Point(x=float(p[0]), y=float(p[1]), z=float(p[2])))
        trace.colors.append(utilisation_colour(u, 1.0))
    trace.color = utilisation_colour(max([u for u in worst if math.isfinite(u)], default=0), 1.0)
    markers.append(trace)
    for i in chosen_waypoints(util):
        ns = f"waypoint_{i + 1}"
        markers += ghost(model, qs[i], util[i], ns, frame_id, stamp)
        markers.append(_label(tcp[i], worst[i], ns, i, frame_id, stamp))
    return MarkerArray(markers=markers)


def _label(p: np.ndarray, worst: float, ns: str, i: int, frame_id: str, stamp: "Time") -> Marker:
    m = Marker(type=Marker.TEXT_VIEW_FACING, ns=ns, id=100000)
    m.header.frame_id, m.header.stamp = frame_id, stamp
    m.pose.position.x, m.pose.position.y = float(p[0]), float(p[1])
    m.pose.position.z = float(p[2]) + 2 * LABEL_HEIGHT
    m.pose.orientation.w = 1.0
    m.scale.z = LABEL_HEIGHT
    m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    u = f"{worst:.3f}" if math.isfinite(worst) else "-"
    m.text = f"waypoint {i + 1}: max utilisation {u}"
    return m


class GhostPublisher:
    """The two latched MarkerArray publishers of ``node`` (``qos``: reliable, transient local,
    depth 1). An answer's markers are built only while someone subscribes (building the yumi
    ghost takes a few ms, which a solve's response should not wait for when nobody looks); the
    latest answer's inputs are kept and published within ``FLUSH_S`` when a subscriber appears,
    so a late RViz still gets the last ghost. Never raises into a solve: a failure is a warning
    in the node's log."""

    FLUSH_S = 0.5

    def __init__(self, node: "Node", qos: "QoSProfile") -> None:
        self.node = node
        self.configuration_pub = node.create_publisher(
            MarkerArray, "~/best_configuration_markers", qos
        )
        self.path_pub = node.create_publisher(MarkerArray, "~/best_path_markers", qos)
        self._pending: Dict[
            "Publisher", Tuple[Builder, Offer]
        ] = {}  # publisher -> (builder, arguments) of its latest unpublished answer
        self._lock = threading.Lock()
        self._publishing = threading.Lock()  # answers go out in the order they were offered
        self._timer = node.create_timer(self.FLUSH_S, self.flush)

    def configuration(
        self, model: "RobotModel", q: ArrayLike, utilization: Optional[ArrayLike], prefix: str
    ) -> None:
        """The ghost of a solve's configuration ``q`` on ``~/best_configuration_markers``
        (the ghost reads the model's URDF and attributes only, never its pinocchio Data)."""
        q = np.array(q, dtype=float)
        self._offer(self.configuration_pub, configuration_markers, (model, q, utilization, prefix))

    def path(
        self,
        model: "RobotModel",
        qs: Waypoints,
        utilization: Optional[ArrayLike],
        prefix: str,
    ) -> None:
        """The trace and chosen ghosts of a path's waypoints on ``~/best_path_markers``; the TCP
        positions are computed here, in the thread that owns ``model``."""
        try:
            tcp = tcp_points(model, qs)
        except Exception as exc:  # noqa: BLE001 - a ghost never fails an answer
            self.node.get_logger().warning(f"path markers not built: {exc}")
            return
        args = (model, np.array(qs, dtype=float), utilization, prefix)
        self._offer(self.path_pub, partial(path_markers, tcp=tcp), args)

    def _offer(self, pub: "Publisher", build: Builder, args: Offer) -> None:
        """Keep the answer's inputs; with a subscriber, build and publish them in a thread of
        their own, so that marker building never holds an answer back (a ghost has at most
        ``urdf_bounds.MAX_VISUALS`` markers)."""
        with self._lock:
            self._pending[pub] = (build, args)
        if pub.get_subscription_count() > 0:
            threading.Thread(target=self.flush, name="loadopt-markers", daemon=True).start()

    def flush(self) -> None:
        """Publish every kept answer whose topic has a subscriber now."""
        with self._publishing:
            with self._lock:
                ready = [
                    (p, v) for p, v in self._pending.items() if p.get_subscription_count() > 0
                ]
                for p, _v in ready:
                    del self._pending[p]
            for pub, (build, args) in ready:
                self._publish(pub, build, *args)

    def _publish(
        self,
        pub: "Publisher",
        build: Builder,
        model: "RobotModel",
        q: np.ndarray,
        utilization: Optional[ArrayLike],
        prefix: str,
    ) -> None:
        try:
            util = np.full(np.shape(q), math.nan) if utilization is None else utilization
            pub.publish(build(model, q, util, prefix, self.node.get_clock().now().to_msg()))
        except Exception as exc:  # noqa: BLE001 - a ghost never fails an answer
            self.node.get_logger().warning(f"markers not published: {type(exc).__name__}: {exc}")

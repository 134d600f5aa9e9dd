"""The way of a request through ``loadopt_ros/ros/``: which of its modules one request enters, in
order, from its entry into ``ros/`` until the solver is called, and how often it comes back to a
module it had left ("returns").

    python scripts/request_way.py            # the three ways and their returns
    python scripts/request_way.py --verbose  # also every function entered

Three requests are followed in-process (no DDS, no node process): a ComputeBestConfiguration
request from ``ros/solving.py:solve_request``, a ComputeBestPath goal from
``ros/path_action.py:PathAction._solve`` and a Follow goal from
``ros/follow_setup.py:session_for_goal``, each on the shipped ``yumi_right`` with the node's
default parameters. ``sys.setprofile`` records every Python frame entered; a frame counts for the
module its code belongs to (``f_globals['__name__']``), generator expressions and comprehensions
for the function they stand in. The recording stops at the solver: ``search.solve``,
``path.solve_path`` or ``online.FollowSession`` (the follow session's start).

The node itself is a stand-in object here (no rclpy node is made); its methods count as frames
of the module the real ``LoadoptNode`` method of the same name lives in (``ros/node.py``), so a
request that asks the node twice on its way shows that return too.

A return is an entry into a ``ros/`` module that the request had already left for another
``ros/`` module: the way ``solving -> conversions -> cell -> conversions`` has one return.
``test/test_request_way.py`` asserts 0 returns for each of the three.
"""

import argparse
import sys
import time
import types
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Tuple

ROS = "loadopt_ros.ros."
INLINE = {"<genexpr>", "<listcomp>", "<dictcomp>", "<setcomp>"}


class Way(NamedTuple):
    """One request's way: the ``ros/`` modules in the order entered (consecutive repeats
    merged), the functions entered (module, name) and whether the solver was reached."""

    modules: List[str]
    functions: List[Tuple[str, str]]
    reached: bool

    @property
    def returns(self) -> int:
        """Entries into a module already left for another ``ros/`` module."""
        return len(self.modules) - len(set(self.modules))


def _solver_codes() -> set:
    from loadopt_ros.online.session import FollowSession
    from loadopt_ros.path.solver import solve_path
    from loadopt_ros.search.driver import solve

    return {solve.__code__, solve_path.__code__, FollowSession.__init__.__code__}


def trace(run: Callable[[], Any], labels: Optional[Dict[Any, str]] = None) -> Way:
    """The way of ``run()`` through ``ros/`` up to the solver (``labels``: code object -> module
    name for frames of stand-ins)."""
    stops, labels = _solver_codes(), labels or {}
    modules: List[str] = []
    functions: List[Tuple[str, str]] = []
    reached = [False]

    def profile(frame, event, arg):  # noqa: ANN001 - sys.setprofile's signature
        if event != "call" or reached[0]:
            return
        code = frame.f_code
        if code in stops:
            reached[0] = True
            return
        if code.co_name in INLINE:
            return
        module = labels.get(code) or str(frame.f_globals.get("__name__", ""))
        if not module.startswith(ROS):
            return
        name = module[len(ROS) :]
        functions.append((name, code.co_name))
        if not modules or modules[-1] != name:
            modules.append(name)

    sys.setprofile(profile)
    try:
        run()
    finally:
        sys.setprofile(None)
    return Way(modules, functions, reached[0])


class _Clock:
    def now(self) -> Any:
        from rclpy.time import Time

        return Time(nanoseconds=time.time_ns())


class NodeStandIn:
    """What the request's way asks of ``LoadoptNode``: the latest joint_states, a solver slot,
    the clock, the proposal and ghost publishers (which do nothing here)."""

    closing = False
    _topic_description = ""
    _topic_semantic = ""

    def __init__(self, joint_state: Any) -> None:
        self._joint_state = joint_state
        self.ghosts = types.SimpleNamespace(configuration=lambda *a: None, path=lambda *a: None)

    def latest_joint_state(self) -> Tuple[Any, float]:
        return self._joint_state, 0.01

    def wait_for_solver(self, deadline: float) -> bool:
        return True

    def release_solver(self) -> None:
        return None

    def get_clock(self) -> _Clock:
        return _Clock()

    def publish_proposal(self, msg: Any) -> None:
        return None


def node_labels() -> Dict[Any, str]:
    """The stand-in's methods -> the module of the LoadoptNode method of the same name (rclpy's
    ``get_clock`` stays rclpy's)."""
    from loadopt_ros.ros.node import LoadoptNode

    out = {}
    for name, fn in vars(NodeStandIn).items():
        real = getattr(LoadoptNode, name, None)
        if callable(fn) and real is not None and hasattr(fn, "__code__"):
            out[fn.__code__] = str(getattr(real, "__module__", ""))
    return out


def serving_state(**given: Any) -> Any:
    """The node's default parameters on ``yumi_right`` (``given``: other values), its model and
    one worker."""
    from loadopt_ros.node_parameters import PARAMETERS
    from loadopt_ros.ros.serving import ServingState, try_model, with_pool

    values = {name: spec.default for name, spec in PARAMETERS.items()}
    values.update({"log_enabled": False, "time_budget": 0.2, "path_time_budget": 2.0, **given})
    serving, error = try_model(values, "", 0)
    if serving is None:
        raise SystemExit(f"the model could not be built: {error}")
    return with_pool(ServingState(serving, "", None, None, "", values, ()))


def _joint_state(model: Any, q: Any) -> Any:
    from sensor_msgs.msg import JointState

    return JointState(name=list(model.joint_names), position=[float(v) for v in q])


def _start(model: Any) -> Any:
    return model.neutral()


def service_way(state: Any) -> Way:
    """A request with a start, weights by name and an obstacle of its own (collision on)."""
    from loadopt_ros.collision import Obstacle
    from loadopt_ros.ros.requests import request_message
    from loadopt_ros.ros.solving import RequestContext, solve_request
    from loadopt_interfaces.srv import ComputeBestConfiguration

    model = state.serving.model
    q = _start(model)
    p, quat = model.tcp_pose(q)
    names = list(model.joint_names)
    box = Obstacle(id="box", shape="box", dimensions=(0.1, 0.1, 0.1), position=(1.0, 0.0, 0.0))
    req = request_message(
        p, quat, (0.0, 0.0, -5.0, 0.0, 0.0, 0.0), initial=(names, q),
        joint_weights=[1.0] * len(names), joint_weight_names=names,
        obstacles=[box], collision=True, time_budget=0.2,
    )  # fmt: skip
    node = NodeStandIn(_joint_state(model, q))
    response = ComputeBestConfiguration.Response()
    ctx = RequestContext(arrival=time.monotonic())
    ctx.joint_state, ctx.joint_state_age = node.latest_joint_state()  # as the node does
    return trace(lambda: solve_request(node, req, response, state, ctx), node_labels())


def path_way(state: Any) -> Way:
    """A goal of two waypoints near the start's TCP pose, the start from joint_states."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    from loadopt_interfaces.action import ComputeBestPath
    from loadopt_ros.ros.path_action import Accepted, PathAction

    model = state.serving.model
    q = _start(model)
    goal = ComputeBestPath.Goal()
    for dz in (0.0, 0.01):
        p, quat = model.tcp_pose(q)
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
        ps.pose.position.z += dz
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        goal.waypoints.append(ps)
    goal.wrenches = [WrenchStamped()]
    goal.time_budget = 2.0
    node = NodeStandIn(_joint_state(model, q))
    action = PathAction.__new__(PathAction)  # its action server is not made here
    action.node = node
    msg, age = node.latest_joint_state()
    acc = Accepted(state, time.monotonic(), time.time_ns(), msg, age)
    handle = types.SimpleNamespace(
        request=goal, is_cancel_requested=False, publish_feedback=lambda fb: None
    )
    result = ComputeBestPath.Result()
    return trace(lambda: action._solve(handle, acc, result), node_labels())


def follow_way(state: Any) -> Way:
    """A Follow goal with its defaults (every pose component held), the robot at the start."""
    from loadopt_interfaces.action import Follow
    from loadopt_ros.ros.follow_setup import session_for_goal

    model = state.serving.model
    node = NodeStandIn(_joint_state(model, _start(model)))
    action = types.SimpleNamespace(_models={}, node=node)
    goal = Follow.Goal()
    goal.velocity_scale = 1.0
    return trace(lambda: session_for_goal(action, goal, state), node_labels())


WAYS = {"service": service_way, "path": path_way, "follow": follow_way}


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--verbose", action="store_true", help="every function entered")
    args = parser.parse_args(argv)
    state = serving_state()
    total = 0
    for name, way_of in WAYS.items():
        way = way_of(state)
        total += way.returns
        reached = "" if way.reached else " (the solver was NOT reached)"
        print(f"{name}: {way.returns} returns, {len(way.modules)} entries{reached}")
        print("  " + " -> ".join(way.modules))
        if args.verbose:
            for module, fn in way.functions:
                print(f"    {module}.{fn}")
    print(f"total: {total} returns")
    return 0


if __name__ == "__main__":
    sys.exit(main())

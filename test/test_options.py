"""The task options are declared once (loadopt_ros/options.py) and reach every front end from
there: LoadTask and the path template, task and path files, the node's parameter table, the
service request, the path goal and the Follow goal. Each test walks ``options.OPTIONS``, so an
option added to the declaration is checked by them without a new line here."""

import numpy as np
import pytest

from loadopt_interfaces.action import ComputeBestPath, Follow
from loadopt_interfaces.srv import ComputeBestConfiguration

from loadopt_ros import options
from loadopt_ros.collision import Obstacle
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.path import Waypoint, path_task
from loadopt_ros.path.pathfile import path_from_dict, path_to_dict
from loadopt_ros.robots import load_parameters
from loadopt_ros.ros import params, task_options
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.ros.requests import request_message
from loadopt_ros.task import LoadTask
from loadopt_ros.taskfile import task_from_dict, task_to_dict

# a value other than the default for every option (a new option needs one here: the first test
# fails until it has)
OTHER = {
    "objective": "max",
    "zeta1": 0.02,
    "zeta2": 0.001,
    "time_budget": 2.5,
    "collision": False,
    "collision_margin": 0.02,
    "obstacles": (Obstacle("box", "box", (0.1, 0.2, 0.3), (1.0, 0.0, 0.2)),),
    "arm_angle_limits": (-1.0, 0.5),
    "joint_weights": np.array([1.0, 2.0, 0.5, 1.0, 1.0, 3.0, 1.0]),
    "max_alternatives": 3,
}
# a refused value for every option, and words of its refusal
BAD = {
    "objective": ("fastest", "is not one of"),
    "zeta1": (-0.1, "zeta1 is -0.1: must be finite and >= 0"),
    "zeta2": (float("nan"), "zeta2 is nan"),
    "time_budget": (0.0, "time_budget is 0: must be > 0 s"),
    "collision": ("yes", "collision is 'yes': must be true or false"),
    "collision_margin": (1.5, "collision_margin is 1.5: must be within [0, 1] m"),
    "obstacles": (("table",), "obstacles[0] must be an Obstacle"),
    "arm_angle_limits": ((0.1, 0.2), "rad wide: at least 0.2 rad"),
    "joint_weights": ([1.0, -1.0], "joint_weights[1] is -1.0: weights must be >= 0"),
    "max_alternatives": (17, "max_alternatives is 17: must be an integer 0..16"),
}


@pytest.fixture(scope="module")
def yumi():
    return model_from_parameters(load_parameters("yumi_right"))


def _task(model, **kw):
    p, quat = model.tcp_pose(model.neutral())
    return LoadTask(position=p, orientation=quat, wrench=[0, 0, -5.0, 0, 0, 0], **kw)


def _same(a, b):
    if a is None or b is None:
        return a is b
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a, float), np.asarray(b, float))
    if isinstance(a, tuple) and a and isinstance(a[0], float):
        return np.allclose(a, b, rtol=0, atol=1e-15)
    return a == b


def test_every_option_has_a_test_value_a_unit_and_a_known_request_rule():
    assert set(OTHER) == set(options.NAMES) == set(BAD)
    for opt in options.OPTIONS:
        assert opt.unit and opt.text, opt.name
        assert opt.request in task_options.RULES, opt.name
        assert not _same(OTHER[opt.name], options.default(opt.name)), opt.name


def test_loadtask_and_the_path_template_take_each_option_and_check_it(yumi):
    for name, value in OTHER.items():
        assert _same(getattr(_task(yumi, **{name: value}), name), value), name
        assert _same(getattr(_task(yumi), name), options.default(name)), name
    for name, (value, words) in BAD.items():
        with pytest.raises(InvalidTask) as exc:
            _task(yumi, **{name: value})
        assert words in str(exc.value), (name, str(exc.value))
    p, quat = yumi.tcp_pose(yumi.neutral())
    wps = [Waypoint(p, quat)]
    for opt in options.scoped(options.PATH):
        pt = path_task(wps, wrench=np.zeros(6), **{opt.name: OTHER[opt.name]})
        assert _same(getattr(pt.template, opt.name), OTHER[opt.name]), opt.name
        assert _same(getattr(pt.tasks[0], opt.name), OTHER[opt.name]), opt.name
    assert path_task(wps, wrench=np.zeros(6)).template.time_budget == options.PATH_TIME_BUDGET
    with pytest.raises(InvalidTask, match="max_alternatives"):
        path_task(wps, wrench=np.zeros(6), max_alternatives=2)


def test_task_and_path_files_write_and_read_back_every_option(yumi):
    task = _task(yumi, **OTHER)
    d = task_to_dict(yumi, task)
    for name in options.NAMES:
        assert name in d, name
    _, back = task_from_dict(d)
    for name, value in OTHER.items():
        assert _same(getattr(back, name), value), name
    p, quat = yumi.tcp_pose(yumi.neutral())
    path_opts = {k: v for k, v in OTHER.items() if options.BY_NAME[k].path}
    pt = path_task([Waypoint(p, quat)], wrench=np.zeros(6), **path_opts)
    pd = path_to_dict(yumi, pt)
    assert set(path_opts) <= set(pd) and "max_alternatives" not in pd
    _, pback = path_from_dict(pd)
    for name, value in path_opts.items():
        assert _same(getattr(pback.template, name), value), name
    # defaults: a file without the option's key gets the option's default (in its scope)
    bare = {k: v for k, v in d.items() if k not in options.NAMES}
    _, t0 = task_from_dict(bare)
    for name in options.NAMES:
        assert _same(getattr(t0, name), options.default(name)), name


def test_the_node_declares_each_option_parameter_with_its_default_and_range():
    for opt, p in options.node_parameters():
        spec = params.PARAMETERS[p.name]
        assert spec.default == options.parameter_default(opt, p), p.name
        assert (spec.lo, spec.hi) == (p.lo, p.hi), p.name
        assert p.name in params.SOLVE_PARAMETERS, p.name
    # the task option defaults are the node's defaults (a request that sets nothing solves the
    # task a task file without the key would)
    for opt in options.OPTIONS:
        for p in opt.node:
            if p.default is None:
                assert params.PARAMETERS[p.name].default == options.default(opt.name, p.scope)


def test_each_request_field_is_in_the_service_and_the_path_goal():
    req = ComputeBestConfiguration.Request.get_fields_and_field_types()
    goal = ComputeBestPath.Goal.get_fields_and_field_types()
    follow = Follow.Goal.get_fields_and_field_types()
    for opt in options.OPTIONS:
        if opt.request == "node":  # no field: the node parameter applies
            assert opt.name not in req and opt.node, opt.name
            continue
        assert opt.name in req, opt.name
        assert (opt.name in goal) == opt.path, opt.name
        if opt.name in follow:
            assert follow[opt.name] == req[opt.name], opt.name


def test_service_and_goal_carry_every_option_there_and_back(yumi):
    """to_request then from_request gives back each option a request can set; an untouched
    field gives the node's value."""
    values = {name: spec.default for name, spec in params.PARAMETERS.items()}
    values.update(zeta1=0.03, zeta2=0.002)
    names = list(yumi.joint_names)
    task = _task(yumi, **OTHER)
    for scope, msg in (
        (options.TASK, ComputeBestConfiguration.Request()),
        (options.PATH, ComputeBestPath.Goal()),
    ):
        task_options.to_request(msg, task, scope)
        d = task_options.Defaults(values, scope, names)
        got = task_options.from_request(msg, d)
        assert set(got) == set(o.name for o in options.scoped(scope))
        for opt in options.scoped(scope):
            want = values[opt.name] if opt.request == "node" else OTHER[opt.name]
            assert _same(got[opt.name], want), (scope, opt.name, got[opt.name])
        empty = type(msg)()
        got = task_options.from_request(empty, d)
        for opt in options.scoped(scope):
            p = task_options.parameter(opt, scope) if opt.node else None
            want = values[p.name] if p else options.default(opt.name, scope)
            if opt.request == "limits":
                want = None  # the node's [] = no bound
            assert _same(got[opt.name], want), (scope, opt.name)


def test_a_request_gives_the_same_loadtask_options_as_its_task(yumi):
    from loadopt_ros.ros import conversions
    from loadopt_ros.ros.requests import request_from_task

    values = {name: spec.default for name, spec in params.PARAMETERS.items()}
    task = _task(yumi, **OTHER)
    req = request_from_task(task, yumi.joint_names, geometry=True)
    back, _ = conversions.request_to_task(
        req, yumi, defaults=task_options.Defaults(values), q_start=None
    )
    for name, value in OTHER.items():
        want = values[name] if options.BY_NAME[name].request == "node" else value
        assert _same(getattr(back, name), want), name
    plain = request_message(task.position, task.orientation)
    assert plain.max_alternatives == 0 and plain.collision == 0

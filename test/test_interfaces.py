"""The interface package and the solver agree: every ``result.Status`` has its ``STATUS_*``
constant in ComputeBestConfiguration.srv with the same number, and no constant is extra."""

from loadopt_interfaces.srv import ComputeBestConfiguration

from loadopt_ros.result import Status


def test_status_constants_match_result_status():
    resp = ComputeBestConfiguration.Response
    constants = {
        n[len("STATUS_") :]: getattr(resp, n) for n in dir(resp) if n.startswith("STATUS_")
    }
    assert constants == {s.name: int(s) for s in Status}


def test_request_and_path_goal_share_the_geometry_fields():
    """``ros.task_options.request_geometry`` reads both: the four
    fields have the same types and defaults
    in the service request and the path action's goal, and the switch's constants agree."""
    from loadopt_interfaces.action import ComputeBestPath

    req, goal = ComputeBestConfiguration.Request, ComputeBestPath.Goal
    fields = ("collision", "collision_margin", "obstacles", "arm_angle_limits")
    req_types, goal_types = req.get_fields_and_field_types(), goal.get_fields_and_field_types()
    for name in fields:
        assert req_types[name] == goal_types[name], name
    assert req_types["obstacles"] == "sequence<loadopt_interfaces/Obstacle>"
    assert req().collision_margin == goal().collision_margin == -1.0
    for name in ("COLLISION_DEFAULT", "COLLISION_ON", "COLLISION_OFF"):
        assert getattr(req, name) == getattr(goal, name), name
    assert (req.COLLISION_DEFAULT, req.COLLISION_ON, req.COLLISION_OFF) == (0, 1, 2)

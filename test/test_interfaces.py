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

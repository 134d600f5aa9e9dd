"""The way of a request through ros/: each module entered at most once on the way to the solver
(scripts/request_way.py traces a service request, a path goal and a Follow goal in-process)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))

import request_way  # noqa: E402


@pytest.fixture(scope="module")
def state():
    return request_way.serving_state()


def test_a_return_is_counted():
    """The count itself: a module entered again after another ros/ module is one return;
    repeats in a row and frames outside ros/ are not."""

    def inner():
        return 1

    def outer():
        return inner() + inner()

    labels = {outer.__code__: "loadopt_ros.ros.a", inner.__code__: "loadopt_ros.ros.b"}
    way = request_way.trace(outer, labels)
    assert way.modules == ["a", "b"] and way.returns == 0

    def again():
        return inner() + outer()

    labels[again.__code__] = "loadopt_ros.ros.a"
    way = request_way.trace(again, labels)
    assert way.modules == ["a", "b", "a", "b"] and way.returns == 2
    assert not way.reached


@pytest.mark.parametrize("name", sorted(request_way.WAYS))
def test_each_ros_module_once(state, name):
    way = request_way.WAYS[name](state)
    assert way.reached, f"{name}: the solver was not reached: {way.modules}"
    assert way.returns == 0, f"{name}: {way.returns} returns: {' -> '.join(way.modules)}"

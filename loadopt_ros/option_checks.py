"""The readers, writers and validators of the task options (``loadopt_ros/options.py`` declares
each option with them).

A validator takes a value and returns it normalised, or raises InvalidTask naming the option;
a reader takes a file's value and its key and returns the constructor's (``UNSET``: the file
leaves the default); a writer returns the file's value (``OMIT``: the key is left out).
"""

import math
from typing import Any, Callable, List, Optional, Tuple

import numpy as np

from . import objectives, rules
from .arrays import Vector
from .collision.obstacles import MAX_OBSTACLES, Obstacle, obstacle_from_dict
from .exceptions import InvalidTask

MAX_ALTERNATIVES = 16  # the most alternatives one task may ask for
OMIT = object()  # a writer's answer: the file leaves the key out (the value is the default)
UNSET = object()  # a reader's answer: the file leaves the option at its default


def finite_number(v: Any, where: str) -> float:
    """Returns ``v`` as a float if it is a finite number (not a bool); else InvalidTask naming
    ``where``."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise InvalidTask(f"{where} is {v!r}: must be a finite number")
    return float(v)


def file_list(v: Any, where: str, length: Optional[int] = None, flags: bool = False) -> Any:
    """Returns a file's list of finite numbers (0/1/true/false with ``flags``) named ``where``,
    as a list; None stays None. InvalidTask naming the bad entry."""
    if v is None:
        return None
    if not isinstance(v, (list, tuple)):
        raise InvalidTask(f"{where} must be a list, got {v!r}")
    if length is not None and len(v) != length:
        raise InvalidTask(f"{where} must have {length} values, got {len(v)}: {list(v)}")
    for i, x in enumerate(v):
        if not (flags and isinstance(x, bool)):
            finite_number(x, f"{where}[{i}]")
    return list(v)


def vector(name: str, value: Any, length: Optional[int] = None) -> Vector:
    """Returns ``value`` as a float vector (of ``length`` values when given); InvalidTask naming
    ``name`` for a non-number, a wrong length or a non-finite entry."""
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidTask(f"{name} must be a list of numbers, got {value!r}") from None
    if length is not None and arr.size != length:
        raise InvalidTask(f"{name} must have {length} values, got {arr.size}: {arr.tolist()}")
    bad = [i for i, v in enumerate(arr) if not np.isfinite(v)]
    if bad:
        raise InvalidTask(f"{name}[{bad[0]}] is {arr[bad[0]]}: every value must be finite")
    return arr


def floats(a: Any) -> List[float]:
    return [float(x) for x in np.asarray(a, dtype=float).ravel()]


def as_is(v: Any, key: str) -> Any:
    return v


def unless_none(v: Any, key: str) -> Any:
    return UNSET if v is None else v


def number_or_unset(v: Any, key: str) -> Any:
    return UNSET if v is None else finite_number(v, key)


def list_or_unset(length: Optional[int]) -> Callable[[Any, str], Any]:
    def read(v: Any, key: str) -> Any:
        got = file_list(v, key, length)
        return UNSET if got is None else got

    return read


def non_negative(name: str) -> Callable[[Any], float]:
    def check(v: Any) -> float:
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise InvalidTask(f"{name} must be a number, got {v!r}") from None
        if not np.isfinite(v) or v < 0:
            raise InvalidTask(f"{name} is {v}: must be finite and >= 0")
        return v

    return check


def check_budget(v: Any) -> float:
    v = non_negative("time_budget")(v)
    if v == 0:
        raise InvalidTask("time_budget is 0: must be > 0 s")
    return v


def objective_names() -> Tuple[str, ...]:
    """Returns the registered objectives' names, read at call time (``objectives.REGISTRY``: an
    objective registered after import is accepted by tasks, files and studies alike)."""
    return tuple(objectives.REGISTRY)


def check_objective(v: Any) -> str:
    """Returns ``v`` if it names a registered objective (``objective_names``); InvalidTask
    otherwise."""
    names = objective_names()
    if not isinstance(v, str) or v not in names:
        echo = repr(rules.cut_text(v)) if isinstance(v, str) else repr(v)
        raise InvalidTask(f"objective {echo} is not one of {list(names)}")
    return v


def check_weights(v: Any) -> Optional[Vector]:
    if v is None:
        return None
    w = vector("joint_weights", v)
    if np.any(w < 0):
        i = int(np.argmax(w < 0))
        raise InvalidTask(f"joint_weights[{i}] is {w[i]}: weights must be >= 0")
    return w


def check_switch(v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise InvalidTask(f"collision is {v!r}: must be true or false")
    return bool(v)


def check_margin(m: Any) -> float:
    if isinstance(m, bool) or not isinstance(m, (int, float, np.floating)):
        raise InvalidTask(f"collision_margin must be a number (m), got {m!r}")
    if not np.isfinite(m) or not 0 <= m <= 1.0:
        raise InvalidTask(f"collision_margin is {m}: must be within [0, 1] m")
    return float(m)


def check_obstacles(v: Any) -> Tuple[Any, ...]:
    obs = tuple(v or ())
    if len(obs) > MAX_OBSTACLES:
        raise InvalidTask(f"{len(obs)} obstacles: at most {MAX_OBSTACLES}")
    for i, ob in enumerate(obs):
        if not isinstance(ob, Obstacle):
            raise InvalidTask(f"obstacles[{i}] must be an Obstacle, got {ob!r}")
    ids = [ob.id for ob in obs]
    dup = sorted({x for x in ids if ids.count(x) > 1})
    if dup:
        raise InvalidTask(f"obstacle id {dup[0]!r} is used twice: ids must be unique")
    return obs


def read_obstacles(v: Any, key: str) -> Any:
    if v is None:
        return UNSET
    if not isinstance(v, (list, tuple)):
        raise InvalidTask(f"obstacles must be a list of mappings, got {v!r}")
    return tuple(obstacle_from_dict(o, i) for i, o in enumerate(v))


def check_arm_angle(v: Any) -> Optional[Tuple[float, float]]:
    if v is None:
        return None
    lim = vector("arm_angle_limits", v, 2)
    return rules.arm_angle_range(lim[0], lim[1])


def check_count(v: Any) -> int:
    """``v`` as an int in 0..MAX_ALTERNATIVES (bools and fractions are refused)."""
    most = MAX_ALTERNATIVES
    if isinstance(v, bool) or not isinstance(v, (int, np.integer, float, np.floating)):
        raise InvalidTask(f"max_alternatives must be an integer 0..{most}, got {v!r}")
    if not float(v).is_integer() or not 0 <= v <= most:
        raise InvalidTask(f"max_alternatives is {v!r}: must be an integer 0..{most}")
    return int(v)


def write_list_or_omit(v: Any) -> Any:
    return OMIT if v is None else floats(v)

"""The node's parameters as ROS declares them, and the validators of the values a peer sets.

The table itself (names, defaults, ranges, descriptions, which parameters rebuild the model or
reopen the log) is plain core data, ``loadopt_ros/node_parameters.py``; ``PARAMETERS`` here is
that table with each type tag turned into its ROS parameter type (``Spec.ptype``; the
descriptors are ``param_types``). Model parameters rebuild the robot model
(``build_serving_model``), log parameters reopen the log, the rest are checked by
``check_values``. Every value a DDS peer can set is checked here *before* it is used: types
(an integer is accepted for a double), ranges, the URDF's size and joint count (before pinocchio
sees it), loads that stay finite, a ``zeta1`` that leaves every joint a range, a writable
``log_dir`` (``param_files.probe_log_dir``). No rclpy here except the parameter type constants.
Where the model comes from (URDF, SRDF, the cell file) and how it is built is
``loadopt_ros/model_parameters.py`` (``model_source`` serves it); what messages echo of a value
is ``echo``.
"""

import copy
import math
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Protocol, Tuple

from rcl_interfaces.msg import ParameterType

from .. import node_parameters, paramfile, rules
from ..exceptions import InvalidTask
from ..node_parameters import (  # noqa: F401 (re-exported: the node's groups of parameters)
    CHOICES,
    LOG_PARAMETERS,
    MAX_NAME_LIST,
    MODEL_PARAMETERS,
    SOLVE_PARAMETERS,
    Param,
)
from .markers import frame_prefix_problem
from ..echo import plain, shown


class Valued(Protocol):
    """What ``raw_values`` reads of a parameter: rclpy's Parameter, a parameter file's value."""

    @property
    def value(self) -> object:
        """The plain Python value (None: not set)."""
        ...


NODE_NAME = paramfile.NODE_NAME
P = ParameterType
# the core's type tags (node_parameters.KINDS) as ROS parameter types
TYPES: Dict[str, int] = {
    "double": P.PARAMETER_DOUBLE,
    "integer": P.PARAMETER_INTEGER,
    "bool": P.PARAMETER_BOOL,
    "string": P.PARAMETER_STRING,
    "double_array": P.PARAMETER_DOUBLE_ARRAY,
    "string_array": P.PARAMETER_STRING_ARRAY,
}


class Spec(NamedTuple):
    """One parameter as the node declares it: ROS type, default, description (with units),
    inclusive range (numbers), and whether it is fixed at start-up (``read_only``)."""

    ptype: int
    default: object
    text: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    read_only: bool = False


def spec(param: Param) -> Spec:
    """Returns the ROS form of a parameter of the core's table (its tag as a ParameterType)."""
    return Spec(TYPES[param.kind], param.default, param.text, param.lo, param.hi, param.read_only)


PARAMETERS: Dict[str, Spec] = {name: spec(p) for name, p in node_parameters.PARAMETERS.items()}


def raw_values(params: Mapping[str, Valued]) -> Dict[str, object]:
    """{name: plain Python value} of rclpy Parameter objects (empty byte arrays -> []). An unset
    value (PARAMETER_NOT_SET, None: what rcl makes of a parameter file's empty array ``[]``, as
    ``ros2 param dump`` writes it) is the parameter's default."""
    out: Dict[str, object] = {}
    for name, p in params.items():
        v = p.value
        if v is None and name in PARAMETERS:
            v = copy.deepcopy(PARAMETERS[name].default)
        if isinstance(v, (bytes, bytearray)) or (
            isinstance(v, (list, tuple)) and v and isinstance(v[0], bytes)
        ):
            v = []
        elif hasattr(v, "tolist"):
            v = v.tolist()
        elif isinstance(v, tuple):
            v = list(v)
        out[name] = v
    return out


def _number(name: str, v: object, spec: Spec) -> Tuple[object, str]:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return v, f"{name} is {plain(v)!r}: must be a number"
    if spec.ptype == P.PARAMETER_INTEGER and not isinstance(v, int):
        return v, f"{name} is {v}: must be an integer"
    x = float(v)
    lo, hi = spec.lo, spec.hi
    if not math.isfinite(x) or (lo is not None and hi is not None and not lo <= x <= hi):
        return v, f"{name} is {v}: must be finite and within [{spec.lo:g}, {spec.hi:g}]"
    return (int(v) if spec.ptype == P.PARAMETER_INTEGER else x), ""


def _array(name: str, v: object, spec: Spec) -> Tuple[object, str]:
    if not isinstance(v, (list, tuple)):
        return v, f"{name} is {plain(v)!r}: must be a list"
    if len(v) > MAX_NAME_LIST:
        return v, f"{name} has {len(v)} entries: at most {MAX_NAME_LIST}"
    if spec.ptype == P.PARAMETER_STRING_ARRAY:
        bad = [x for x in v if not isinstance(x, str)]
        return list(v), (f"{name}: {shown(bad)} are not strings" if bad else "")
    out = []
    for i, x in enumerate(v):
        val, problem = _number(f"{name}[{i}]", x, spec._replace(ptype=P.PARAMETER_DOUBLE))
        if problem:
            return v, problem
        out.append(val)
    return out, ""


def coerce(name: str, v: object) -> Tuple[object, str]:
    """(value of the declared kind, problem text or ""): integers become floats for double
    parameters, ranges and types are checked."""
    spec = PARAMETERS[name]
    if spec.ptype in (P.PARAMETER_DOUBLE, P.PARAMETER_INTEGER):
        return _number(name, v, spec)
    if spec.ptype in (P.PARAMETER_DOUBLE_ARRAY, P.PARAMETER_STRING_ARRAY):
        return _array(name, v, spec)
    if spec.ptype == P.PARAMETER_BOOL and not isinstance(v, bool):
        return v, f"{name} is {plain(v)!r}: must be true or false"
    if spec.ptype == P.PARAMETER_STRING and not isinstance(v, str):
        return v, f"{name} is {plain(v)!r}: must be a string"
    if name in CHOICES and v not in CHOICES[name]:
        return v, f"{name} {plain(v)!r} is not one of {list(CHOICES[name])}"
    return v, ""


def check_values(values: Dict[str, object]) -> Tuple[Dict[str, Any], List[str]]:
    """(coerced values, problems): every parameter's type, range and choice, and the shape of
    arm_angle_limits."""
    out, problems, typed = {}, [], set()
    for name, v in values.items():
        if name not in PARAMETERS:
            continue
        out[name], problem = coerce(name, v)
        if problem:
            problems.append(problem)
        else:
            typed.add(name)
    lim = out.get("arm_angle_limits")
    if isinstance(lim, list) and lim and not (len(lim) == 2 and lim[0] < lim[1]):
        problems.append(
            f"arm_angle_limits is {shown(lim)}: must be empty or [min, max] rad with min < max"
        )
    elif isinstance(lim, list) and lim and "arm_angle_limits" in typed:
        try:
            rules.arm_angle_range(lim[0], lim[1], shown=shown)
        except InvalidTask as e:
            problems.append(str(e))
    prefix = out.get("marker_frame_prefix")
    if isinstance(prefix, str) and frame_prefix_problem(prefix):
        problems.append(frame_prefix_problem(prefix))
    return out, problems

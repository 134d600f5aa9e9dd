"""The node's parameters as the ROS parameter services show them: one static type each.

Every parameter of ``params.PARAMETERS`` is declared statically typed (``dynamic_typing``
false, ``type`` its ``Spec.ptype``), so that ``describe_parameters`` (``ros2 param describe``)
names its real type and a set of another type cannot change it:

- an empty array default is declared with its array type (rclpy would infer a byte array from
  ``[]``);
- an integer set on a double parameter (``ros2 param set /loadopt_node time_budget 2``, ``-p
  time_budget:=2``) is taken as that double, an integer array on a double array likewise, and
  an empty array of any element type (``ros2 param set ... effort_limits "[]"``) as the
  parameter's own empty array (``retyped``, the node's pre-set callback; start-up overrides go
  through the same conversion before the parameters are declared);
- any other type is refused by rclpy's type check, its reason naming the parameter and the
  value (``named_type_refusal``: "Wrong parameter type: time_budget is 'fast'
  ('Type.STRING'), expected 'Type.DOUBLE'"), the parameter unchanged;
- the choice parameters (``params.CHOICES``) list their values in the descriptor's
  ``additional_constraints``, ranges are ``floating_point_range`` / ``integer_range``.
"""

import array
from typing import Any, Dict, List, Optional

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..rules import cut_text
from .params import CHOICES, PARAMETERS, P

_ARRAYS = (
    P.PARAMETER_BYTE_ARRAY,
    P.PARAMETER_BOOL_ARRAY,
    P.PARAMETER_INTEGER_ARRAY,
    P.PARAMETER_DOUBLE_ARRAY,
    P.PARAMETER_STRING_ARRAY,
)


def descriptor(name: str) -> ParameterDescriptor:
    """The descriptor of parameter ``name``: description, static type, range, read-only, the
    allowed values of a choice parameter in ``additional_constraints``."""
    spec = PARAMETERS[name]
    desc = ParameterDescriptor(
        name=name, description=spec.text, read_only=spec.read_only, type=spec.ptype
    )
    desc.dynamic_typing = False
    if name in CHOICES:
        desc.additional_constraints = "one of: " + ", ".join(CHOICES[name])
    lo, hi = spec.lo, spec.hi
    if lo is not None and hi is not None and spec.ptype == P.PARAMETER_INTEGER:
        desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
    elif lo is not None and hi is not None and spec.ptype == P.PARAMETER_DOUBLE:
        desc.floating_point_range = [
            FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
        ]
    return desc


def typed(name: str, value: Any) -> Parameter:
    """A Parameter of ``name``'s declared type holding ``value`` (a plain Python value)."""
    return Parameter(name, Parameter.Type(PARAMETERS[name].ptype), value)


def retyped_one(param: Parameter) -> Parameter:
    """``param`` in its parameter's declared type when the value converts without loss (module
    docstring); else ``param`` itself (rclpy then refuses the type)."""
    spec = PARAMETERS.get(param.name)
    if spec is None or param.type_.value == spec.ptype:
        return param
    kind, value = param.type_.value, param.value
    if spec.ptype == P.PARAMETER_DOUBLE and kind == P.PARAMETER_INTEGER:
        return typed(param.name, float(value))
    if spec.ptype in _ARRAYS and kind in _ARRAYS and len(value) == 0:
        return typed(param.name, [])
    if spec.ptype == P.PARAMETER_DOUBLE_ARRAY and kind == P.PARAMETER_INTEGER_ARRAY:
        return typed(param.name, [float(x) for x in value])
    return param


def retyped(params: List[Parameter]) -> List[Parameter]:
    """The node's pre-set parameters callback: every parameter through ``retyped_one``."""
    return [retyped_one(p) for p in params]


def retype_overrides(overrides: Dict[str, Parameter]) -> None:
    """Convert the start-up values (``-p``, ``--params-file``: rclpy's override table, name ->
    Parameter) in place, before the parameters are declared (rclpy runs no pre-set callback
    for a declaration)."""
    for name, param in list(overrides.items()):
        if name in PARAMETERS and param.type_ != Parameter.Type.NOT_SET:
            overrides[name] = retyped_one(param)


def default_value(name: str) -> Any:
    """The value ``name`` is declared with: its default, or its type for an empty array (a
    statically typed parameter without a value, set to its typed default right after)."""
    spec = PARAMETERS[name]
    if isinstance(spec.default, (list, tuple, array.array)) and not spec.default:
        return Parameter.Type(spec.ptype)
    return spec.default


def fill_unset(node: Node) -> None:
    """Give every parameter of ``node`` that is declared but unset its typed default: through
    ``set_parameters`` (a parameter event, the pre-set callback) for the writable ones; a
    read-only one (``mesh_roots``) is stored as rclpy's declaration stores a value (its
    ``_parameters`` table: rclpy has no public way to give a statically typed read-only
    parameter an empty array, which it would type as bytes)."""
    unset = [n for n in PARAMETERS if node.get_parameter_or(n).type_ == Parameter.Type.NOT_SET]
    writable = [typed(n, PARAMETERS[n].default) for n in unset if not PARAMETERS[n].read_only]
    if writable:
        node.set_parameters(writable)
    for n in unset:
        if PARAMETERS[n].read_only:
            node._parameters[n] = typed(n, PARAMETERS[n].default)


def named_type_refusal(param: Parameter, result: SetParametersResult) -> SetParametersResult:
    """``result`` of rclpy's descriptor check, a type refusal ("Wrong parameter type, expected
    ...", which names neither) rewritten to name the parameter and its value (cut to the text
    bound: any peer may set a long value). The text still starts "Wrong parameter type", which
    rclpy's declare_parameter reads to raise its type exception."""
    if result.successful or not result.reason.startswith("Wrong parameter type"):
        return result
    spec = PARAMETERS.get(param.name)
    expected = Parameter.Type(spec.ptype) if spec is not None else "its declared type"
    value = cut_text(repr(param.value))
    return SetParametersResult(
        successful=False,
        reason=f"Wrong parameter type: {param.name} is {value} ('{param.type_}'), expected "
        f"'{expected}'",
    )


class NamedTypeRefusals(Node):
    """A node whose parameter type refusals name the parameter and its value: rclpy's
    descriptor check (type, range, read-only) with ``named_type_refusal`` applied."""

    def _apply_descriptor(
        self,
        parameter: Parameter,
        descriptor: Optional[ParameterDescriptor] = None,
        check_read_only: bool = True,
    ) -> SetParametersResult:
        result = super()._apply_descriptor(parameter, descriptor, check_read_only)
        return named_type_refusal(parameter, result)

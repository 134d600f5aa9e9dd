"""The model one request (or path goal) solves on: the serving model, or a variant of it for
another joint selection or other held values (``loadopt_ros.groups``).

- Joint selection: the request's ``group`` (empty: the node's ``group`` parameter, the serving
  model's). Another group needs a model with other free joints.
- Held values: the joints the model holds (off the chain / group) take their latest
  ``joint_states`` value (any age: a held joint is not moving; without a message, or for a joint
  the message lacks, the model's own value, 0 clipped into the limits). They move bodies and
  masses (a torso joint below an arm changes the arm's gravity loads, a head moves its collision
  geometry), so a value that differs from the model's by more than ``HELD_STEP`` needs a model
  built at that value. Values are quantised to ``HELD_STEP`` (1e-4 rad | m), so joint_states noise
  does not rebuild a model each request, and the logged task holds the exact values solved with
  (``robot.held_joints``: its replay builds the same model). Continuous held joints (wheels)
  keep their model value: a wheel's angle moves only the wheel about its own axle.

Variants are cached per worker model (each worker solves on its own model, one request at a
time, so the cache needs no lock): a least-recently-used cache of ``MAX_VARIANTS`` models keyed
by (group, quantised held values). The serving state is rebuilt on a parameter change, and its
caches with it. The first request on a new variant also builds its collision geometry (within
its time budget). ``default_joint_weights`` (one per free joint of the serving model) apply to a
variant of the same free joints only; another group's request gives its own weights or gets 1.
"""

from collections import OrderedDict
from typing import Any, Callable, Dict, Hashable, List, Optional, Protocol, Sequence, Tuple
from typing import TypeVar

import numpy as np

from .model import RobotModel

T = TypeVar("T")


class JointState(Protocol):
    """What is read of a joint_states message (``sensor_msgs/JointState``): names and positions
    (rad | m), in the same order."""

    @property
    def name(self) -> Sequence[str]: ...

    @property
    def position(self) -> Sequence[float]: ...


class Serving(Protocol):
    """What ``default_weights`` reads of the node's serving model (``ros/model_source.py``
    ServingModel): its model and its default joint weights (None: all 1)."""

    @property
    def model(self) -> RobotModel: ...

    @property
    def default_weights(self) -> Optional[np.ndarray]: ...


HELD_STEP = 1e-4  # rad | m: held values are quantised to this step
MAX_VARIANTS = 4  # models per worker model (a model with collision geometry can be large)


def held_from_joint_states(model: RobotModel, msg: Optional[JointState]) -> Dict[str, float]:
    """{name: value} of the model's held (non-continuous) joints that ``msg`` (a JointState or
    None) gives with a finite position, quantised to HELD_STEP."""
    if msg is None or not model.held_joints:
        return {}
    pos = dict(zip(msg.name, msg.position)) if len(msg.name) == len(msg.position) else {}
    out: Dict[str, float] = {}
    for name in model.held_joints:
        v = pos.get(name)
        if v is None or not np.isfinite(v) or _is_continuous(model, name):
            continue
        out[name] = round(float(v) / HELD_STEP) * HELD_STEP
    return out


def _is_continuous(model: RobotModel, name: str) -> bool:
    """A held continuous joint (URDF type continuous), read from the URDF text once."""
    kinds = model.__dict__.get("_held_kinds")
    if kinds is None:
        import pinocchio as pin

        m = pin.buildModelFromXML(model.build_args["urdf"])
        kinds = {m.names[j]: m.joints[j].nq == 2 for j in range(1, m.njoints)}
        model.__dict__["_held_kinds"] = kinds
    return kinds.get(name, False)


def _cache(model: RobotModel) -> "OrderedDict[Hashable, Any]":
    return model.__dict__.setdefault("_variants", OrderedDict())


def _cached(model: RobotModel, key: Hashable, build: Callable[[], T]) -> Tuple[T, bool]:
    cache = _cache(model)
    if key in cache:
        cache.move_to_end(key)
        return cache[key], True
    out = build()
    cache[key] = out
    while len(cache) > MAX_VARIANTS:
        cache.popitem(last=False)
    return out, False


def model_for(
    model: RobotModel, group: Optional[str], msg: Optional[JointState]
) -> Tuple[RobotModel, Optional[str]]:
    """(the model to solve on, a note for the message or None) for a request with ``group``
    (empty: the model's) and the latest joint_states ``msg`` (or None)."""
    group = (group or "").strip() or model.group
    notes: List[str] = []
    base = model
    if group != model.group:
        base, _ = _cached(model, (group, ()), lambda: model.reselect(group, None))
        notes.append(f"group {group!r}: {len(base.joint_names)} free joints")
    held = held_from_joint_states(base, msg)
    if any(abs(v - base.held_joints[n]) > 0.5 * HELD_STEP for n, v in held.items()):
        values = {**base.held_joints, **held}
        key = (group, tuple(sorted(values.items())))
        base, _ = _cached(model, key, lambda: model.reselect(group, values))
        notes.append("held joints at their joint_states values")
    return base, ("; ".join(notes) or None)


def default_weights(serving: Serving, model: RobotModel) -> Optional[np.ndarray]:
    """The node's default joint weights when ``model`` has the serving model's free joints,
    else None (all 1)."""
    if list(model.joint_names) == list(serving.model.joint_names):
        return serving.default_weights
    return None

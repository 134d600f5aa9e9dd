"""Pairs closer than the margin in every configuration: values that would refuse every request.

An SRDF that disables no pair (adjacent links touch at their joint), a ``collision_margin`` of a
metre, or a cell obstacle the base stands in without ``touch_links`` leave no configuration
admissible: every later request would end NO_ADMISSIBLE_CONFIGURATION or UNREACHABLE. The node
checks for them when such a value is set (``always_closer``) and refuses it naming the pair.

The test: ``SAMPLES`` configurations drawn uniformly within the model's joint limits (its free
joints; continuous ones over [-pi, pi]; seed ``SAMPLE_SEED``, the same every run and on every
CPU); a pair is *always closer* when it is closer than the margin (coal's collision test with the
margin as security margin) in every one of them. A pair is dropped at its first free sample, so
after the first samples only the few pairs still closer are tested.
"""

from typing import TYPE_CHECKING, Any, Optional, Protocol, Sequence, Tuple, Union

import numpy as np
import pinocchio as pin

from ..arrays import Matrix
from .distances import SLACK
from .robot import Robot

if TYPE_CHECKING:
    from .geometry import CollisionModel
    from .obstacles import Obstacle

SAMPLES = 100
SAMPLE_SEED = 20


class CheckedRobot(Robot, Protocol):
    """A ``Robot`` that also has its collision model (``RobotModel.collision_model``)."""

    def collision_model(self) -> Optional["CollisionModel"]:
        """The collision model (None: no ``<collision>`` elements)."""
        ...


def _samples(model: "Robot") -> Matrix:
    """SAMPLES configurations (our q, one value per free joint) within the joint limits."""
    lo = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, np.pi)
    return np.random.default_rng(SAMPLE_SEED).uniform(lo, hi, (SAMPLES, model.nq))


def _closer_everywhere(
    model: "Robot",
    geom: Any,
    pairs: Sequence[Tuple[int, int]],
    margin: Union[float, Sequence[float]],
) -> Optional[int]:
    """Index into ``pairs`` (geometry index pairs of ``geom``) of one pair closer than ``margin``
    (m; one for all, or one per pair) at every sample, None if each pair has a sample where it
    is not."""
    if isinstance(margin, (int, float)):
        margins = [float(margin)] * len(pairs)
    else:
        margins = [float(m) for m in margin]
    live = list(range(len(pairs)))
    data = model.pin_model.createData()
    for q in _samples(model):
        gm = geom.copy()
        gm.removeAllCollisionPairs()
        for k in live:
            gm.addCollisionPair(pin.CollisionPair(*pairs[k]))
        gdata = pin.GeometryData(gm)
        for req, k in zip(gdata.collisionRequests, live):
            req.security_margin = margins[k] - SLACK
            req.enable_contact = False
        pin.computeCollisions(model.pin_model, data, gm, gdata, model.to_pinocchio(q), False)
        live = [k for k, r in zip(live, gdata.collisionResults) if r.isCollision()]
        if not live:
            return None
    return live[0]


def always_closer(
    model: "CheckedRobot", margin: float, obstacles: Sequence["Obstacle"] = ()
) -> Optional[Tuple[str, str]]:
    """Returns (link, link or obstacle id) of a checked pair closer than ``margin`` (m) in every
    sampled configuration of ``model`` (a RobotModel), self pairs first, then the ``obstacles``'
    pairs; None when there is none (or the model has no collision geometry)."""
    cm = model.collision_model()
    if cm is None:
        return None
    pairs = cm.self_pairs_at(margin) if hasattr(cm, "self_pairs_at") else cm.self_pairs
    own = cm.self_margins_at(margin) if hasattr(cm, "self_margins_at") else margin
    k = _closer_everywhere(model, cm.geom, pairs, own) if pairs else None
    if k is not None:
        i, j = pairs[k]
        return cm.links[i], cm.links[j]
    if obstacles:
        ps = cm.obstacle_pair_set(obstacles, margin)
        if len(ps):
            k = _closer_everywhere(model, ps.geom, ps.pairs, margin)
            if k is not None:
                return ps.names[k]
    return None

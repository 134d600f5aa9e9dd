"""The cell's static obstacles: ``Obstacle`` and its task-file form (``obstacle_from_dict``).

Conventions: see the package docstring (``loadopt_ros.collision``).
"""

import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple


from .. import rules
from ..exceptions import InvalidTask

SHAPES = ("box", "sphere", "cylinder", "plane")
MAX_OBSTACLES = 256  # obstacles per task, and touch_links per obstacle
MAX_SIZE = 1000.0  # m: bound on obstacle dimensions and positions (any DDS peer may send them)


def _floats(what: str, v: Any, n: Optional[int] = None) -> Tuple[float, ...]:
    try:
        arr = [float(x) for x in v]
    except (TypeError, ValueError):
        raise InvalidTask(f"{what} must be a list of numbers, got {v!r}") from None
    if n is not None and len(arr) != n:
        raise InvalidTask(f"{what} must have {n} values, got {len(arr)}: {arr}")
    if not all(math.isfinite(x) for x in arr):
        raise InvalidTask(f"{what} is {arr}: every value must be finite")
    return tuple(arr)


_DIMS = {"box": 3, "sphere": 1, "cylinder": 2}


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle of the cell. ``dimensions``: box (x, y, z) full side lengths (m); sphere
    (r,); cylinder (r, h), axis along the pose's z; plane (nx, ny, nz, d): the solid half-space
    n . x <= d in the pose's axes, or () for the pose's x-y plane with the solid below it (-z).
    ``position`` (m) and ``orientation`` (x, y, z, w) place it in ``frame`` ("" = the model's base
    frame); ``touch_links`` may touch it (no pair with it)."""

    id: str
    shape: str
    dimensions: Tuple[float, ...]
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    frame: str = ""
    touch_links: Tuple[str, ...] = ()

    def __post_init__(self) -> None:
        where = f"obstacle {self.id!r}"
        if not isinstance(self.id, str) or not self.id or len(self.id) > 128:
            raise InvalidTask(f"obstacle id {self.id!r} must be a non-empty string (<= 128)")
        if self.shape not in SHAPES:
            raise InvalidTask(f"{where}: shape {self.shape!r} is not one of {list(SHAPES)}")
        dims = _floats(f"{where} dimensions", self.dimensions)
        if self.shape == "plane":
            _check_plane(where, dims)
        else:
            n = _DIMS[self.shape]
            if len(dims) != n or min(dims) <= 0:
                raise InvalidTask(
                    f"{where}: {self.shape} dimensions {list(dims)} must be {n} values > 0 (m)"
                )
        if max((abs(x) for x in dims), default=0.0) > MAX_SIZE:
            raise InvalidTask(f"{where}: dimensions {list(dims)} exceed {MAX_SIZE:g} m")
        quat = _floats(f"{where} orientation", self.orientation, 4)
        # this sum, not rules.quaternion_norm, divides below: the logged orientation keeps its bits
        norm = math.sqrt(sum(c * c for c in quat))
        if not rules.is_unit_norm(norm):
            raise InvalidTask(f"{where}: orientation {list(quat)} is not a unit quaternion")
        if not isinstance(self.frame, str):
            raise InvalidTask(f"{where}: frame {self.frame!r} must be a string")
        links = tuple(self.touch_links)
        if not all(isinstance(x, str) for x in links):
            raise InvalidTask(f"{where}: touch_links {list(links)} must be link names")
        object.__setattr__(self, "dimensions", dims)
        position = _floats(f"{where} position", self.position, 3)
        if max(abs(x) for x in position) > MAX_SIZE or len(links) > MAX_OBSTACLES:
            raise InvalidTask(
                f"{where}: position {list(position)} beyond {MAX_SIZE:g} m or more than "
                f"{MAX_OBSTACLES} touch_links"
            )
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "orientation", tuple(c / norm for c in quat))
        object.__setattr__(self, "touch_links", links)

    def to_dict(self) -> Dict[str, Any]:
        """Returns the task-file mapping (``obstacle_from_dict`` reads it back)."""
        return {
            "id": self.id,
            "shape": self.shape,
            "dimensions": list(self.dimensions),
            "pose": {"position": list(self.position), "orientation": list(self.orientation)},
            "frame": self.frame,
            "touch_links": list(self.touch_links),
        }


def _check_plane(where: str, dims: Tuple[float, ...]) -> None:
    if len(dims) == 0:
        return
    if len(dims) != 4 or math.sqrt(sum(c * c for c in dims[:3])) < 1e-9:
        raise InvalidTask(
            f"{where}: plane dimensions {list(dims)} must be [nx, ny, nz, d] with a non-zero "
            "normal, or [] (the pose's x-y plane)"
        )


OBSTACLE_KEYS = ("id", "shape", "dimensions", "pose", "frame", "touch_links")


def obstacle_from_dict(d: Any, index: int = 0) -> Obstacle:
    """Returns the ``Obstacle`` of a task-file mapping (keys ``OBSTACLE_KEYS``)."""
    where = f"obstacles[{index}]"
    if not isinstance(d, dict):
        raise InvalidTask(f"{where} must be a mapping, got {d!r}")
    extra = [k for k in d if k not in OBSTACLE_KEYS]
    if extra:
        raise InvalidTask(f"unknown key {extra[0]!r} in {where}; allowed {list(OBSTACLE_KEYS)}")
    for key in ("id", "shape"):
        if key not in d:
            raise InvalidTask(f"{where}.{key} is missing")
    pose = d.get("pose") or {}
    if not isinstance(pose, dict) or any(k not in ("position", "orientation") for k in pose):
        raise InvalidTask(f"{where}.pose must be a mapping of position and orientation")
    touch = d.get("touch_links") or []
    if not isinstance(touch, (list, tuple)):
        raise InvalidTask(f"{where}.touch_links must be a list of link names, got {touch!r}")
    dims = d.get("dimensions", [])
    if not isinstance(dims, (list, tuple)):
        raise InvalidTask(f"{where}.dimensions must be a list, got {dims!r}")
    return Obstacle(
        id=d["id"],
        shape=d["shape"],
        dimensions=tuple(dims),
        position=tuple(pose.get("position", (0.0, 0.0, 0.0))),
        orientation=tuple(pose.get("orientation", (0.0, 0.0, 0.0, 1.0))),
        frame=d.get("frame", "") or "",
        touch_links=tuple(touch),
    )

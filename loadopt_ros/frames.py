"""Frame geometry: a pose or a wrench given in any frame of the model, expressed in its base frame.

A front end (the node's requests and path goals, a task or path file, the CLI) may give a pose
or a wrench in a link or fixed frame of the model; the solver's task is in base-frame axes
(``loadopt_ros/task.py``). A frame that moves with the robot is taken at the start configuration
(the neutral one without a start): ``Frames.moving`` lists those looked up, so that the front
end can say so. Only the model's own frames are known: no TF, no other tree.

- A pose (position m, quaternion x y z w) in frame F with transform (R, p) of F in the base
  frame: position R x + p, rotation R R_pose.
- A wrench [F, M] (N, N m) in the axes of F: [R F, R M] (same point of application). The TCP
  frame's axes are those of the desired pose, not of the start.
"""

import difflib
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin

from .exceptions import InvalidTask
from .frame_ids import frame_id
from .model import RobotModel


def model_frames(model: RobotModel) -> List[str]:
    """The frames a pose or wrench may name: the model's links and added frames (not
    pinocchio's ``universe`` or its joint frames)."""
    kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    return [f.name for f in model.pin_model.frames if f.type in kinds and f.name != "universe"]


def frame_rotation_translation(
    model: RobotModel, frame: str, q: Optional[np.ndarray]
) -> Tuple[np.ndarray, np.ndarray]:
    """(R 3 x 3, p (3,) m) of ``frame`` in the base frame at q (neutral if q is None)."""
    qq = model.neutral() if q is None else q
    p, quat = model.frame_pose(qq, frame)
    R = pin.Quaternion(np.array(quat)).toRotationMatrix()
    return R, p


def frame_is_fixed(model: RobotModel, frame: str) -> bool:
    """True if ``frame`` does not move with any free joint (fixed to the base)."""
    m = model.pin_model
    fid = frame_id(m, frame)
    return m.frames[fid].parentJoint == 0


def frames_for_message(model: RobotModel, names: Sequence[str], wrong: str) -> List[str]:
    """``names`` in the order a refusal of the frame ``wrong`` lists them, the likely ones
    first (a bounded message may show only its first few): the TCP and base frames, the names
    closest to ``wrong`` (difflib), then the others in model order."""
    close = difflib.get_close_matches(str(wrong), list(names), n=len(names), cutoff=0.6)
    first = [f for f in (model.tcp_frame, model.base_frame, *close) if f in names]
    return list(dict.fromkeys(first + list(names)))


def _listed(values: Sequence) -> str:
    return str(list(values))


class Frames:
    """Frame lookups of one request, goal or file: ``transform`` gives (R, p) of a model frame
    in the base frame at the start configuration (the neutral one without a start), once per
    frame; ``moving`` lists the frames looked up that move with the robot. ``shown`` writes the
    values a refusal echoes (a front end may bound them)."""

    def __init__(
        self, model: RobotModel, q_start: Optional[np.ndarray], shown: Callable = _listed
    ):
        self.model, self.q_start = model, q_start
        self.names = model_frames(model)
        self.base = model.base_frame
        self.shown = shown
        self._cache: Dict[str, Tuple[np.ndarray, np.ndarray]] = {}
        self.moving: List[str] = []

    def transform(self, frame: str, where: str) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(R, p m) of ``frame``, or None for the base frame itself ("" or its name);
        InvalidTask naming ``where`` for a frame the model does not have (TF is not
        consulted)."""
        if frame in ("", self.base):
            return None
        if frame not in self._cache:
            if frame not in self.names:
                raise InvalidTask(
                    f"{where} {self.shown([frame])[1:-1]} is not a frame of the model (TF is "
                    f"not consulted); use '' or {self.base!r}, or one of "
                    f"{self.shown(frames_for_message(self.model, self.names, frame))}"
                )
            self._cache[frame] = frame_rotation_translation(self.model, frame, self.q_start)
            if not frame_is_fixed(self.model, frame):
                self.moving.append(frame)
        return self._cache[frame]

    def is_moving(self, frame: str) -> bool:
        """True if ``frame`` was looked up and moves with the robot."""
        return frame in self.moving


def pose_in_base(
    position: np.ndarray, quat: np.ndarray, frame: str, frames: Frames, where: str
) -> Tuple[np.ndarray, np.ndarray]:
    """(position m, quaternion x y z w) of a pose given in ``frame``, in the base frame."""
    tf = frames.transform(frame, where)
    if tf is None:
        return position, quat
    R, p = tf
    Rq = R @ pin.Quaternion(np.asarray(quat)).toRotationMatrix()
    return R @ position + p, np.array(pin.Quaternion(Rq).coeffs())


def wrench_in_base(
    w: np.ndarray, frame: str, frames: Frames, quat: np.ndarray, where: str
) -> np.ndarray:
    """A wrench [F, M] (N, N m) given in the axes of ``frame``, in base axes: "" or the base as
    is, the TCP frame in the TCP axes at the desired pose ``quat`` (x y z w, base frame), any
    other model frame in its axes at the start configuration."""
    if frame in ("", frames.base):
        return w
    if frame == frames.model.tcp_frame:
        R = pin.Quaternion(np.asarray(quat)).toRotationMatrix()
    else:
        R, _ = frames.transform(frame, where)
    return np.concatenate([R @ w[:3], R @ w[3:]])

"""The one lookup of a frame by name in a pinocchio model (the model, the groups, collision)."""

from typing import Any

import pinocchio as pin


def frame_id(model: Any, name: str) -> int:
    """Returns the id of frame ``name`` of a pinocchio model: the link (BODY frame) of that name
    when a joint has the same name too (Z1's ``gripperStator``), else the one frame of that
    name."""
    if model.existFrame(name, pin.BODY):
        return model.getFrameId(name, pin.BODY)
    return model.getFrameId(name)

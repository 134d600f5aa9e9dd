"""Shared helpers of the solver tests (robots under test; no assertions here)."""

import importlib.metadata
import os

import numpy as np

from loadopt_ros.model import RobotModel

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
PANDA_LOCKED = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}


def erd_file(rel: str) -> str:
    """A file of the PyPI package example-robot-data (pinned), e.g.
    ``tiago_description/robots/tiago_no_hand.urdf``, found through its file list."""
    for f in importlib.metadata.files("example-robot-data"):
        if str(f).endswith("robots/" + rel):
            return str(f.locate())
    raise FileNotFoundError(f"example-robot-data has no {rel}")


def panda_urdf() -> str:
    """panda.urdf shipped by the PyPI package example-robot-data, found through its file list."""
    return erd_file("panda_description/urdf/panda.urdf")


def shipped(name, **kw) -> RobotModel:
    from loadopt_ros import robots

    info = robots.model_info(name)
    return RobotModel.from_urdf(
        str(info.urdf_path), info.tcp_frame, info.base_frame, info.locked_joints, **kw
    )


def panda(**kw) -> RobotModel:
    return RobotModel.from_urdf(panda_urdf(), "panda_hand_tcp", locked_joints=PANDA_LOCKED, **kw)


def panda_srdf() -> str:
    """panda.srdf beside panda.urdf in example-robot-data."""
    return panda_urdf().replace("urdf/panda.urdf", "srdf/panda.srdf")


def collision_models() -> dict:
    """The collision tests' three robots: yumi (two arms), ur5e_track, the Panda with its SRDF."""
    return {
        "yumi": shipped("yumi"),
        "ur5e_track": shipped("ur5e_track"),
        "panda": panda(srdf=panda_srdf()),
    }


def rrc(**kw) -> RobotModel:
    return RobotModel.from_urdf(
        os.path.join(DATA, "solver_rrc.urdf"), "tool", base_frame="base", **kw
    )


def random_q(model, rng, margin=0.1):
    lo = np.where(np.isfinite(model.lower), model.lower + margin, -np.pi)
    hi = np.where(np.isfinite(model.upper), model.upper - margin, np.pi)
    return rng.uniform(lo, hi)

"""The Franka Panda of example-robot-data (pinned in requirements.lock): where its URDF is.

Shared by the solver, collision and online benches (below all of them: it imports none).
"""

import importlib.metadata


def panda_urdf():
    """Returns the path of example-robot-data's ``panda.urdf`` (its meshes and SRDF beside it);
    FileNotFoundError if the installed package does not ship it."""
    for f in importlib.metadata.files("example-robot-data"):
        if str(f).endswith("panda_description/urdf/panda.urdf"):
            return str(f.locate())
    raise FileNotFoundError("example-robot-data does not ship panda.urdf")

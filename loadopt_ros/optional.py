"""The optional Python packages: which feature needs which, found or not, one clear error.

The solver itself needs numpy, scipy and pinocchio only. The other packages are needed by one
feature each (``OPTIONAL``: import name -> (distribution, feature)); a workspace where one is
missing keeps everything else working:

- at start-up the node warns once per missing package (``missing`` / ``warning``), naming the
  feature that is off and the pinned version to install (``requirements.lock``);
- the feature itself raises ``MissingDependency`` (a ``LoadoptError``: the CLI's exit code 2
  with its one line, the node's INVALID_INPUT / the action's error result with its text, never
  "internal error") through ``require``.

A package counts as missing when ``importlib.util.find_spec`` does not find it (nothing is
imported to check).
"""

import importlib.util
from typing import Dict, List, Sequence, Tuple

from .exceptions import LoadoptError

OPTIONAL: Dict[str, Tuple[str, str]] = {
    "toppra": ("toppra", "the timing of joint paths (ComputeBestPath, loadopt path --timed)"),
    "rosbags": ("rosbags", "the MCAP solve log (its CDR encoding) and loadopt replay / export"),
    "mcap": ("mcap", "the MCAP solve log"),
    "mcap_ros2": ("mcap-ros2-support", "the MCAP solve log's follow records and their replay"),
    "ray": ("ray", "loadopt study (studies on Ray)"),
    "pyarrow": ("pyarrow", "loadopt study's Parquet output and loadopt study plot"),
    "matplotlib": ("matplotlib", "loadopt study plot and loadopt sim --plots"),
    "mujoco": ("mujoco", "the simulated robot (loadopt sim, loadopt_sim_robot; docs/sim.md)"),
}
NODE_OPTIONAL = ("toppra", "rosbags", "mcap", "mcap_ros2")  # what the node's features use


class MissingDependency(LoadoptError, ImportError):
    """A feature was used whose optional package is not installed (an ImportError too, so
    that code which already handles a failed import handles it)."""


def found(name: str) -> bool:
    """True if the module ``name`` can be imported (found on the path; not imported)."""
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def missing(names: Sequence[str] = tuple(OPTIONAL)) -> List[str]:
    """The modules of ``names`` (keys of ``OPTIONAL``) that are not installed, in that order."""
    return [n for n in names if not found(n)]


def _install_hint(name: str) -> str:
    dist = OPTIONAL[name][0]
    return f"pip install {dist} (the version pinned in loadopt_ros's requirements.lock)"


def warning(name: str) -> str:
    """The one start-up warning of a missing module ``name``."""
    return (
        f"{OPTIONAL[name][0]} is not installed: {OPTIONAL[name][1]} is off; {_install_hint(name)}"
    )


def require(name: str) -> None:
    """Raise ``MissingDependency`` naming the feature and the install line if ``name`` (a key
    of ``OPTIONAL``) is not installed."""
    if not found(name):
        raise MissingDependency(
            f"{OPTIONAL[name][1]} needs {OPTIONAL[name][0]}, which is not installed: "
            f"{_install_hint(name)}"
        )

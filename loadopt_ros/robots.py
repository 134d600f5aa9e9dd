"""The shipped robot models: ``robots/<name>.urdf`` with the node parameter file
``config/<name>.yaml``.

The registry below holds only each model's name and one-line description. Everything a request
needs (base and TCP frame, locked joints, default joint weights) is read from the model's
parameter file, ``loadopt_node: ros__parameters:`` (``paramfile``, the one reader of parameter
files), so the node and the library cannot disagree.
Figures and their sources: ``robots/README.md``.

Where the files are: ``robots/`` and ``config/`` next to the ``loadopt_ros`` package in a source
tree; when installed by colcon (ament_python) they are in ``share/loadopt_ros/{robots,config}``,
found with ``ament_index_python`` if it can be imported.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Union

from .exceptions import ModelError
from .paramfile import parameters_from_file

PACKAGE = "loadopt_ros"

# name -> description. URDF robots/<name>.urdf, parameters config/<name>.yaml.
_MODELS: Dict[str, str] = {
    "yumi_right": "ABB YuMi IRB 14000 right arm: 7 revolute joints, fixed servo gripper, TCP "
    "yumi_tcp_r "
    "(kinematics published; masses, inertias, effort limits estimated)",
    "yumi": "ABB YuMi IRB 14000, both arms (14 revolute joints); the default request uses the "
    "right arm "
    "with the left arm locked",
    "gantry": "Cartesian gantry x-y-z plus a z quill: 4 prismatic joints (project design); its "
    "joint "
    "loads do not depend on the configuration",
    "ur5e_track": "UR5e (published DH, masses, COMs, torque ratings) on a 2 m linear track: 1 "
    "prismatic "
    "+ 6 revolute joints, redundant (track is a project design)",
}

# The source tree root: <root>/loadopt_ros/robots.py -> <root>/robots, <root>/config.
_SOURCE_ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class ShippedModel:
    """One robot model and the defaults a request on it uses.

    ``base_frame`` / ``tcp_frame`` are frame names of the URDF (None for a user URDF that does not
    say). ``locked_joints`` maps joint name -> position (rad or m) held fixed.
    ``default_joint_weights``
    has one weight per free joint in model order, or None for all 1.
    """

    name: str
    urdf_path: Path
    base_frame: Optional[str] = None
    tcp_frame: Optional[str] = None
    locked_joints: Dict[str, float] = field(default_factory=dict)
    default_joint_weights: Optional[List[float]] = None
    description: str = ""


def model_names() -> List[str]:
    """Names of the shipped models, sorted."""
    return sorted(_MODELS)


def _share_dir() -> Optional[Path]:
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE))
    except Exception:  # PackageNotFoundError (a LookupError subclass in Jazzy), or a broken index
        return None


def _data_dir(sub: str) -> Path:
    source = _SOURCE_ROOT / sub
    if source.is_dir():
        return source
    share = _share_dir()
    if share is not None and (share / sub).is_dir():
        return share / sub
    raise ModelError(
        f"cannot find the shipped {sub}/ folder: not at {source} (source tree) and "
        + (
            f"not under {share}"
            if share
            else f"ament_index_python not importable or no {PACKAGE} share directory"
        )
    )


def robots_dir() -> Path:
    """The folder holding the shipped ``<name>.urdf`` files."""
    return _data_dir("robots")


def config_dir() -> Path:
    """The folder holding the shipped ``<name>.yaml`` node parameter files."""
    return _data_dir("config")


def _check_name(name: str) -> None:
    if name not in _MODELS:
        raise ModelError(f"{name!r} is not a shipped robot model; valid names: {model_names()}")


def load_parameters(name: str) -> dict:
    """The ``ros__parameters`` of ``config/<name>.yaml`` as a flat dict (dotted names, e.g.
    ``locked_joints.names``)."""
    _check_name(name)
    return parameters_from_file(config_dir() / f"{name}.yaml", what=f"of model {name!r}")


def model_info(name: str) -> ShippedModel:
    """The shipped model ``name``; raises ModelError (listing the valid names) for an unknown
    one."""
    params = load_parameters(name)
    names = list(params.get("locked_joints.names", []))
    positions = [float(v) for v in params.get("locked_joints.positions", [])]
    if len(names) != len(positions):
        raise ModelError(
            f"config/{name}.yaml: locked_joints.names has {len(names)} entries but "
            f"locked_joints.positions has {len(positions)}"
        )
    weights = params.get("default_joint_weights")
    urdf_path = robots_dir() / f"{name}.urdf"
    if not urdf_path.is_file():
        raise ModelError(f"model {name!r}: URDF {urdf_path} is missing")
    return ShippedModel(
        name=name,
        urdf_path=urdf_path,
        base_frame=params.get("base_frame"),
        tcp_frame=params.get("tcp_frame"),
        locked_joints=dict(zip(names, positions)),
        default_joint_weights=[float(w) for w in weights] if weights else None,
        description=_MODELS[name],
    )


def resolve_model(name_or_path: Union[str, Path]) -> ShippedModel:
    """A shipped model by name, or a user URDF by path (frames None, nothing locked)."""
    if isinstance(name_or_path, str) and name_or_path in _MODELS:
        return model_info(name_or_path)
    path = Path(name_or_path).expanduser()
    if path.suffix.lower() == ".urdf" and path.is_file():
        return ShippedModel(
            name=path.stem, urdf_path=path.resolve(), description=f"user URDF {path}"
        )
    raise ModelError(
        f"{str(name_or_path)!r} is neither a shipped robot model nor an existing .urdf file; "
        f"valid names: {model_names()}"
    )

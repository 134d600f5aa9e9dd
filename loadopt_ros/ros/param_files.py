"""The node's parameter files and its log folder, checked the way the node reads them.

``parameters_from_yaml`` reads a ROS 2 parameter file as rcl does (the values ``params`` then
checks); ``probe_log_dir`` tells whether the log folder can be written before the log is opened.
"""

import os
import tempfile
from typing import Dict, NamedTuple, Tuple

from .params import NODE_NAME, raw_values
from ..echo import plain


def probe_log_dir(log_dir: str) -> str:
    """ "" if ``log_dir`` is (or can be made) a folder this process can create files in, else the
    reason, naming the value. Creates the folder and one temporary file, removed at once."""
    where = f"log_dir {plain(log_dir, 256)!r}"
    if os.path.lexists(log_dir) and not os.path.isdir(log_dir):
        return f"{where} is not a folder"
    try:
        os.makedirs(log_dir, exist_ok=True)
    except OSError as exc:
        return f"{where} cannot be created: {exc.strerror or exc}"
    if not os.path.isdir(log_dir):
        return f"{where} is not a folder"
    if not os.access(log_dir, os.W_OK | os.X_OK):
        return f"{where} is not writable"
    try:
        with tempfile.TemporaryFile(dir=log_dir, prefix=".loadopt-probe-") as f:
            f.write(b"x")
    except OSError as exc:
        return f"{where} is not writable: {exc.strerror or exc}"
    return ""


def parameters_from_yaml(path: str) -> Tuple[Dict[str, object], str]:
    """(flat parameter values, namespace) of a ROS 2 parameter file, read the way rcl reads it
    (``rclpy.parameter.parameter_dict_from_yaml_file``: every node entry of the file, ``/**``
    first). The namespace is that of the file's ``/<ns>/loadopt_node`` entry ("" if none), as
    ``ros2 param dump`` writes it (found by ``paramfile``, the one reader of parameter files), so
    that a node started in it gets the file's values."""
    from rclpy.parameter import parameter_dict_from_yaml_file, parameter_value_to_python

    from .. import paramfile

    msgs = parameter_dict_from_yaml_file(str(path), use_wildcard=True)
    values = {name: parameter_value_to_python(m.value) for name, m in msgs.items()}
    keys = paramfile.namespaced_keys(paramfile.load_document(path))
    namespace = ""
    if keys and "*" not in keys[0]:
        namespace = keys[0][: -len(NODE_NAME) - 1]
    return raw_values({k: _Value(v) for k, v in values.items()}), namespace


class _Value(NamedTuple):
    value: object

"""The node's ROS 2 parameter files (``--params-file``, the shipped ``config/<name>.yaml``): the
one reader of their YAML, for the library, the CLI and the node.

A parameter file maps node names to ``ros__parameters``; the node's entry may be keyed
``loadopt_node``, ``/loadopt_node``, ``/**/loadopt_node``, ``/**`` or ``/<namespace>/loadopt_node``
(as ``ros2 param dump`` writes it). The file is read through ``yamltext`` (a regular UTF-8 file
of at most ``yamltext.MAX_FILE_BYTES``, aliases refused, nesting bounded). The node itself takes
the values as rcl parses them (``ros/param_files.py``), with the namespace of the entry found
here. A solve log's model record carries the node's parameters in the same form
(``first_entry_parameters``).
"""

from pathlib import Path
from typing import Any, Dict, List, Union

import yaml

from . import yamltext
from .exceptions import ModelError

NODE_NAME = "loadopt_node"
NODE_KEYS = (NODE_NAME, "/" + NODE_NAME, "/**/" + NODE_NAME, "/**")

PathLike = Union[str, Path]


def load_document(path: PathLike) -> Any:
    """Returns the YAML value of the parameter file ``path`` (``yamltext``: bounded read, aliases
    refused). Raises OSError (missing, special, too large, not UTF-8) or ``yaml.YAMLError``."""
    return yamltext.load(yamltext.read_text(path))


def namespaced_keys(doc: Any) -> List[str]:
    """Returns the keys of a parameter file's mapping that name the node under a namespace
    (``/<ns>/loadopt_node``, ``/**/loadopt_node``), in file order; [] for a document that is not
    a mapping."""
    if not isinstance(doc, dict):
        return []
    return [str(k) for k in doc if str(k).endswith("/" + NODE_NAME)]


def parameters_from_file(path: PathLike, what: str = "") -> Dict[str, Any]:
    """Returns the node's ``ros__parameters`` in a ROS 2 parameter file, flat (dotted names, e.g.
    ``locked_joints.names``); the entry keyed as the module docstring says. Raises ModelError
    naming ``path`` and ``what`` (no entry for the node, not YAML, unreadable)."""
    try:
        doc = load_document(path)
        keys = [*NODE_KEYS, *namespaced_keys(doc)]
        key = next(k for k in keys if isinstance(doc, dict) and k in doc)
        params = doc[key]["ros__parameters"]
    except StopIteration:
        raise ModelError(
            f"parameter file {path} {what} has no entry for the node (one of {list(NODE_KEYS)})"
        ) from None
    except yaml.YAMLError as exc:
        raise ModelError(
            f"parameter file {path} {what} is not valid YAML: {yamltext.describe_error(exc)}"
        ) from None
    except (OSError, KeyError, TypeError) as exc:
        raise ModelError(f"parameter file {path} {what} is unreadable: {exc}") from None
    return flatten(params)


def first_entry_parameters(text: str) -> Dict[str, Any]:
    """Returns the ``ros__parameters`` mapping (nested) of the first node entry of parameter-file
    text (a solve log's model record, ``solve_log.reader``), {} when there is none. The text is
    read by ``yamltext.load`` (aliases refused, nesting bounded): raises ``yaml.YAMLError``."""
    doc = yamltext.load(text) or {}
    inner: Any = next(iter(doc.values()), {}) if doc else {}
    return dict((inner or {}).get("ros__parameters", {}))


def flatten(tree: Dict[str, Any], prefix: str = "") -> Dict[str, Any]:
    """Returns a nested parameter mapping flat: {"a": {"b": 1}} -> {"a.b": 1}."""
    flat: Dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat

"""URDF and SRDF text as element trees: the one place the package parses robot XML.

Every module that needs a URDF's or an SRDF's elements gets them here (``urdf_tree``,
``groups``, ``collision.srdf``, ``collision.mesh_paths``, ``collision.pair_rule``,
``sim.mjmodel``); pinocchio parses the URDF for the kinematics and dynamics itself. The streaming
size count that runs before any of them (entities, joints, links, visuals, collisions) is
``urdf_bounds.count_urdf``.

- ``parse_urdf``: the standard library's ElementTree over URDF text that has already passed
  ``urdf_bounds`` (the node, the CLI and the library count a URDF before they build from it).
- ``parse_srdf``: an SRDF given as XML text or as a path: a file is read through
  ``urdf_bounds.read_bounded`` (a regular UTF-8 file of at most ``MAX_SRDF_BYTES`` = 4 MiB, the
  URDF's bound), a DOCTYPE or ENTITY declaration is refused before parsing (no expansion), and
  the root element must be ``<robot>``. Every refusal is a ``ModelError``; names from the file are
  cut to a bounded length (``cut``).
"""

import os
import re
import xml.etree.ElementTree as ET
from typing import Any, Dict, Optional

from .exceptions import ModelError
from .urdf_bounds import MAX_URDF_BYTES, read_bounded

Element = ET.Element
MAX_SRDF_BYTES = MAX_URDF_BYTES  # an SRDF file larger than this is refused


def cut(text: Any, limit: int = 64) -> str:
    """Returns a name from a URDF or SRDF for a message: at most ``limit`` characters."""
    text = str(text)
    return text if len(text) <= limit else text[:limit] + f"…({len(text) - limit} more characters)"


def parse_urdf(xml: str) -> ET.Element:
    """Returns the ``<robot>`` element of URDF text. Raises ValueError ("URDF is not XML: ...")
    for text that is not well-formed XML."""
    try:
        return ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ValueError(f"URDF is not XML: {exc}") from None


def _srdf_text(srdf: Any) -> str:
    """The text of an SRDF given as XML text or as a path (module docstring)."""
    if not isinstance(srdf, str) or not srdf.strip():
        raise ModelError(f"srdf must be an SRDF XML string or a file path, got {cut(repr(srdf))}")
    if srdf.lstrip().startswith("<"):
        return srdf
    if not os.path.isfile(srdf):
        raise ModelError(f"SRDF file {cut(srdf, 256)!r} does not exist")
    what = f"SRDF file {cut(srdf, 256)!r}"
    try:
        return read_bounded(srdf, MAX_SRDF_BYTES, what).decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{what} is not UTF-8 text") from None


def parse_srdf(srdf: Any) -> ET.Element:
    """Returns the ``<robot>`` element of an SRDF (XML text or a path; module docstring).
    Raises ModelError (not text or a path, a missing or unreadable file, entities, not XML, a
    root other than ``<robot>``)."""
    text = _srdf_text(srdf)
    if re.search(r"<!(DOCTYPE|ENTITY)", text):
        raise ModelError("the SRDF declares a DOCTYPE or ENTITY: not allowed (no expansion)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the SRDF could not be parsed: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"the SRDF's root element is <{cut(root.tag)}>, expected <robot>")
    return root


def add_child(parent: ET.Element, tag: str, attrib: Optional[Dict[str, str]] = None) -> ET.Element:
    """Returns a new element ``<tag attrib>`` appended to ``parent``."""
    return ET.SubElement(parent, tag, dict(attrib or {}))


def to_text(root: ET.Element) -> str:
    """Returns the XML text of an element tree (no declaration)."""
    return ET.tostring(root, encoding="unicode")

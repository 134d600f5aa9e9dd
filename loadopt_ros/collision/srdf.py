"""SRDF files (MoveIt's format): the ``disable_collisions`` pairs read, and the automatic rule's
pairs written as SRDF text (``srdf_text``; the automatic rule's file: ``auto_srdf.py``).

Only ``<disable_collisions link1= link2= reason=/>`` is read (any reason; other elements such as
groups are ignored here); entity declarations are refused (no expansion).
"""

import os
import re
import xml.etree.ElementTree as ET
from typing import Any, Dict, List, Optional, Tuple, cast
from xml.sax.saxutils import quoteattr

from ..exceptions import ModelError


def cut(text: Any, limit: int = 64) -> str:
    """Returns a name from a URDF or SRDF for a message: at most ``limit`` characters."""
    text = str(text)
    return text if len(text) <= limit else text[:limit] + f"…({len(text) - limit} more characters)"


def _srdf_root(srdf: Any) -> ET.Element:
    if not isinstance(srdf, str) or not srdf.strip():
        raise ModelError(f"srdf must be an SRDF XML string or a file path, got {cut(repr(srdf))}")
    text = srdf
    if not srdf.lstrip().startswith("<"):
        from ..urdf_bounds import MAX_URDF_BYTES, read_bounded

        if not os.path.isfile(srdf):
            raise ModelError(f"SRDF file {cut(srdf, 256)!r} does not exist")
        what = f"SRDF file {cut(srdf, 256)!r}"
        try:
            text = read_bounded(srdf, MAX_URDF_BYTES, what).decode("utf-8")
        except UnicodeDecodeError:
            raise ModelError(f"{what} is not UTF-8 text") from None
    if re.search(r"<!(DOCTYPE|ENTITY)", text):
        raise ModelError("the SRDF declares a DOCTYPE or ENTITY: not allowed (no expansion)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the SRDF could not be parsed: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"the SRDF's root element is <{cut(root.tag)}>, expected <robot>")
    return root


def read_srdf_reasons(srdf: str) -> Dict[Tuple[str, str], str]:
    """Returns {(link1, link2) sorted: reason} of an SRDF's ``disable_collisions`` (XML string or a
    path; a missing reason is ""). A malformed SRDF is a ``ModelError``."""
    out: Dict[Tuple[str, str], str] = {}
    for el in _srdf_root(srdf).iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise ModelError(
                f"SRDF disable_collisions without link1/link2: {cut(repr(el.attrib), 200)}"
            )
        out[cast(Tuple[str, str], tuple(sorted((a, b))))] = el.get("reason") or ""
    return out


def read_srdf(srdf: str) -> List[Tuple[str, str]]:
    """Returns the ``disable_collisions`` pairs (link1, link2) of an SRDF (XML string or a path),
    sorted pairs in file order. Entity declarations are refused; a malformed SRDF is a
    ``ModelError``."""
    return list(read_srdf_reasons(srdf))


def robot_name(urdf_xml: str) -> str:
    """The ``name`` of the URDF's ``<robot>`` (MoveIt matches the SRDF's against it)."""
    try:
        return ET.fromstring(urdf_xml).get("name") or "robot"
    except ET.ParseError:
        return "robot"


def srdf_text(
    name: str,
    reasons: Dict[Tuple[str, str], str],
    header: str = "",
    notes: Optional[Dict[Tuple[str, str], str]] = None,
) -> str:
    """An SRDF in MoveIt's format: ``<robot name=name>`` with one ``<disable_collisions link1=
    link2= reason=/>`` per pair of ``reasons`` (sorted), ``header`` as a comment at the top and
    ``notes[pair]`` as a comment after its entry."""
    notes = notes or {}
    lines = ['<?xml version="1.0"?>']
    if header:
        lines.append(f"<!-- {_comment(header)} -->")
    lines.append(f"<robot name={quoteattr(name)}>")
    for (a, b), reason in sorted(reasons.items()):
        entry = (
            f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} "
            f"reason={quoteattr(reason)}/>"
        )
        note = notes.get((a, b))
        lines.append(entry + (f"  <!-- {_comment(note)} -->" if note else ""))
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _comment(text: str) -> str:
    """Text safe inside an XML comment (no "--")."""
    return text.replace("--", "- -").rstrip("-")

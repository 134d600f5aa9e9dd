"""SRDF files (MoveIt's format): the ``disable_collisions`` pairs read, and the automatic rule's
pairs written as SRDF text (``srdf_text``; the automatic rule's file: ``auto_srdf.py``).

Only ``<disable_collisions link1= link2= reason=/>`` is read (any reason; other elements such as
groups are ignored here), through ``robot_xml.parse_srdf`` (the one SRDF reader: a bounded file
read, entity declarations refused, no expansion).
"""

from typing import Dict, List, Optional, Tuple, cast
from xml.sax.saxutils import quoteattr

from ..exceptions import ModelError
from ..robot_xml import cut, parse_srdf, parse_urdf


def read_srdf_reasons(srdf: str) -> Dict[Tuple[str, str], str]:
    """Returns {(link1, link2) sorted: reason} of an SRDF's ``disable_collisions`` (XML string or a
    path; a missing reason is ""). A malformed SRDF is a ``ModelError``."""
    out: Dict[Tuple[str, str], str] = {}
    for el in parse_srdf(srdf).iter("disable_collisions"):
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
        return parse_urdf(urdf_xml).get("name") or "robot"
    except ValueError:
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

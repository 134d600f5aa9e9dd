"""SRDF files (MoveIt's format): the ``disable_collisions`` pairs read, and the automatic rule's
pairs written (``srdf_text``: what ``loadopt srdf`` and ``scripts/make_srdf.py`` write).

Only ``<disable_collisions link1= link2= reason=/>`` is read (any reason; other elements such as
groups are ignored here), through ``robot_xml.parse_srdf`` (the one SRDF reader: a bounded file
read, entity declarations refused, no expansion).
"""

import os
from typing import Callable, Dict, List, Optional, Sequence, Tuple, cast
from xml.sax.saxutils import quoteattr

from ..exceptions import ModelError
from ..robot_xml import cut, parse_srdf, parse_urdf
from .pair_rule import ALWAYS_FRACTION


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


def auto_srdf(
    urdf: str,
    margin: float,
    samples: Optional[int] = None,
    seed: Optional[int] = None,
    never: bool = False,
    package_dirs: Sequence[str] = (),
    generator: str = "loadopt srdf",
    progress: Optional[Callable[[int, int], None]] = None,
    max_pairs: Optional[int] = None,
    reduced_out: Optional[dict] = None,
) -> Tuple[str, dict, int]:
    """Returns (the SRDF text of the automatic rule, {pair: reason}, the number of link pairs it
    keeps checked) for a URDF (a path, or XML text whose relative meshes are then looked up in
    ``package_dirs`` only) at collision margin ``margin`` (m): every pair ``collision.pair_rule``
    disables, with its reason, and for a sampled pair its distance range as a comment.
    ``samples``/``seed``: the rule's sample (default ``pair_rule.SAMPLES``, ``SAMPLE_SEED``). A
    URDF without collision geometry gives an SRDF without pairs. The node's bounds hold before any
    work: the file's size (``urdf_bounds``: 4 MiB), its joints, links, visuals and collisions
    (``urdf_bounds.count_urdf``) and the pairs the sample would measure (``max_pairs``, default
    the node's ``max_collision_pairs``). ``progress``: called during the sample
    (``pair_rule.pair_distances``). ``reduced_out``: a dict that gets {pair: (its margin, its
    distances' text)} of the checked pairs held to a smaller margin (``PairRule.reduced``).
    Raises ModelError (a bad URDF, a missing mesh, a bound)."""
    import pinocchio as pin

    from ..urdf_bounds import count_urdf, read_urdf
    from . import pair_rule as pr
    from .geometry import _check_pair_bound, load_geometry
    from .meshfiles import DEFAULT

    samples = pr.SAMPLES if samples is None else int(samples)
    seed = pr.SAMPLE_SEED if seed is None else int(seed)
    if urdf.lstrip().startswith("<"):
        xml, urdf_dir = urdf, None
        count_urdf(xml, "the URDF")
    else:
        xml = read_urdf(urdf, f"the URDF {cut(urdf, 256)!r}")
        urdf_dir = os.path.dirname(os.path.abspath(urdf))
    try:
        full = pin.buildModelFromXML(xml)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError on bad XML
        raise ModelError(f"the URDF could not be parsed: {exc}") from None
    geom, meshes = load_geometry(full, xml, urdf_dir, package_dirs)
    bound = DEFAULT.max_pairs if max_pairs is None else int(max_pairs)
    _check_pair_bound(geom, bound, bound)
    reasons, notes, checked, reduced = {}, {}, 0, {}
    if geom.ngeoms:
        rule = pr.compute_rule(full, geom, xml, samples, seed, meshes, progress)
        reasons = rule.reasons(margin, never)
        notes = {p: rule.stats[p].text() for p in reasons if p in rule.stats}
        checked = sum(1 for p in rule.stats if p not in reasons)
        reduced = {p: (m, rule.stats[p].text()) for p, m in rule.reduced(margin).items()}
    if reduced_out is not None:
        reduced_out.update(reduced)
    header = (
        f"generated by {generator} (loadopt_ros.collision.pair_rule) at collision_margin "
        f"{margin:g} m: Adjacent links; Default: in collision at the default configuration; "
        f"Always: in collision in >= {100 * pr.ALWAYS_FRACTION:g} % of {samples} configurations "
        f"(uniform within the joint limits, seed {seed}); Margin: closer than the margin "
        f"(+ {1000 * pr.TOLERANCE:g} mm) in >= {100 * pr.ALWAYS_FRACTION:g} % of them and in "
        "collision in none"
        + ("; Never: never closer than the margin in the sample" if never else "")
        + ". Distances are signed (m; < 0 penetrating), over the convex hulls of the meshes."
        + reduced_text(reduced)
    )
    return srdf_text(robot_name(xml), reasons, header, notes), reasons, checked


def reduced_text(reduced: Dict[Tuple[str, str], Tuple[float, str]]) -> str:
    """The SRDF header's sentence on the checked pairs held to a smaller margin than the
    collision margin (``pair_rule.PairRule.reduced``: close, but can interpenetrate): each pair,
    its margin and its sampled distances; "" when there are none."""
    if not reduced:
        return ""
    items = "; ".join(
        f"{a} / {b} at {1000 * m:g} mm ({text})" for (a, b), (m, text) in sorted(reduced.items())
    )
    return (
        f" Checked at a smaller margin (closer than the margin in >= "
        f"{100 * ALWAYS_FRACTION:g} % of the sample but in collision in some of it, so not "
        f"disabled; an SRDF has no per-pair margin: given back as the SRDF, these pairs are "
        f"checked at the full margin): {items}."
    )

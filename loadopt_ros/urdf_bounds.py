"""A URDF's size counted before anything builds from it: the one streaming pass (expat) that the
node (``model_parameters.py``) and the CLI verbs (``loadopt srdf``, task files) run first, and the
node's checks of a URDF text (``check_urdf_text``: bytes, XML, joints) and of a ``robot_model``
file (``read_urdf_file``: one refusal text for every reason).

Counted under ``<robot>``: ``<joint>`` elements (at most ``max_joints``, the node's read-only
parameter, default 64), ``<link>`` elements (at most ``max_joints + 1``: a tree of n joints has
n + 1 links), ``<visual>`` elements (at most ``MAX_VISUALS`` = 1024: the ghost's markers, one per
visual) and ``<collision>`` elements (at most ``MAX_COLLISIONS`` = 1024). XML entity declarations
(a DOCTYPE with ``<!ENTITY``: the billion laughs, external entities such as ``file:///etc/passwd``)
are refused at the declaration, before anything is expanded or fetched. The pass stops at the
first bound passed, so a 4 MB URDF of 60,000 visuals is refused after reading only its first
1025. Files are read only as regular files of at most ``max_bytes`` (``read_bounded``, over
``boundedfile``: the size from ``fstat`` before any byte is read, ``O_NONBLOCK``: a FIFO never
blocks).
"""

from typing import Any, Dict, List, NamedTuple, NoReturn
from xml.parsers import expat

from . import boundedfile
from .echo import plain
from .exceptions import ModelError

MAX_URDF_BYTES = 4 * 2**20  # the node's max_urdf_bytes default
MAX_JOINTS = 64  # the node's max_joints default
MAX_VISUALS = 1024  # <visual> elements (markers of a ghost)
MAX_COLLISIONS = 1024  # <collision> elements


class UrdfCounts(NamedTuple):
    """Elements directly under ``<robot>`` (joints, links) and anywhere below (visuals,
    collisions) of one URDF."""

    joints: int
    links: int
    visuals: int
    collisions: int


class _Refused(Exception):
    pass


def count_urdf(xml: str, source: str, max_joints: int = MAX_JOINTS) -> UrdfCounts:
    """Returns the counts of ``xml`` (URDF text) after one expat pass that stops at the first
    bound passed (module docstring). Raises ModelError naming ``source`` and the bound: for
    entities, for more than ``max_joints`` joints, ``max_joints + 1`` links, ``MAX_VISUALS``
    visuals or ``MAX_COLLISIONS`` collisions, and for XML that is not well formed."""
    bounds = {
        "joint": (max_joints, f"max_joints {max_joints} joints"),
        "link": (
            max_joints + 1,
            f"{max_joints + 1} links (max_joints {max_joints} joints join at most "
            f"{max_joints + 1})",
        ),
        "visual": (MAX_VISUALS, f"MAX_VISUALS {MAX_VISUALS} <visual> elements"),
        "collision": (MAX_COLLISIONS, f"MAX_COLLISIONS {MAX_COLLISIONS} <collision> elements"),
    }
    counts: Dict[str, int] = dict.fromkeys(bounds, 0)
    stack: List[str] = []

    def start(name: str, _attrs: Any) -> None:
        if name in counts and stack and stack[0] == "robot":
            if name in ("visual", "collision") or len(stack) == 1:
                counts[name] += 1
                bound, what = bounds[name]
                if counts[name] > bound:
                    raise _Refused(f"{source} has more than {what}")
        stack.append(name)

    def refuse_entity(*_args: Any) -> NoReturn:
        raise _Refused(f"{source} declares XML entities, which a URDF does not need")

    parser = expat.ParserCreate()
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    parser.StartElementHandler = start
    parser.EndElementHandler = lambda _name: stack.pop()
    parser.EntityDeclHandler = refuse_entity
    parser.ExternalEntityRefHandler = lambda *_a: refuse_entity()
    try:
        parser.Parse(xml, True)
    except _Refused as exc:
        raise ModelError(str(exc)) from None
    except expat.ExpatError as exc:
        raise ModelError(f"{source} could not be parsed: not well-formed XML: {exc}") from None
    return UrdfCounts(counts["joint"], counts["link"], counts["visual"], counts["collision"])


def read_bounded(path: str, max_bytes: int, what: str) -> bytes:
    """Returns the bytes of the regular file ``path`` of 1 to ``max_bytes`` bytes
    (``boundedfile.read_bounded``: the size from ``fstat`` before anything is read, a 1 GB file
    costs nothing). Raises ModelError naming ``what`` (missing, unreadable, not a regular file,
    empty as /proc files report, too large)."""
    try:
        return boundedfile.read_bounded(path, max_bytes)
    except boundedfile.FileRefused as exc:
        if exc.kind == "special":
            raise ModelError(f"{what} is not a regular file") from None
        if exc.kind == "grew":
            raise ModelError(f"{what} has more than {max_bytes} bytes") from None
        raise ModelError(f"{what} has {exc.size} bytes: 1 to {max_bytes} allowed") from None
    except (OSError, ValueError) as exc:
        raise ModelError(f"cannot read {what}: {getattr(exc, 'strerror', None) or exc}") from None


def read_urdf(
    path: str, what: str, max_bytes: int = MAX_URDF_BYTES, max_joints: int = MAX_JOINTS
) -> str:
    """Returns the text of a URDF file after ``read_bounded`` and ``count_urdf`` (ModelError
    naming ``what`` otherwise, also for text that is not UTF-8)."""
    try:
        xml = read_bounded(path, max_bytes, what).decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{what} is not UTF-8 text") from None
    count_urdf(xml, what, max_joints)
    return xml


def check_urdf_text(xml: str, max_bytes: int, max_joints: int, source: str) -> None:
    """Refuse a URDF that is not XML, larger than ``max_bytes``, declares entities, or has more
    than ``max_joints`` ``<joint>`` elements under ``<robot>`` (or more links, visuals or
    collisions than ``urdf_bounds`` allows): a streaming expat count, before pinocchio builds
    anything. Raises ModelError naming ``source``."""
    if len(xml) > max_bytes or len(xml.encode("utf-8", "replace")) > max_bytes:
        raise ModelError(
            f"{source} is {len(xml)} characters: more than max_urdf_bytes {max_bytes}"
        )
    if not xml.lstrip().startswith("<"):
        raise ModelError(
            f"{source} is not URDF XML (it does not start with '<'): robot_description holds "
            "XML only; give a file path in robot_model"
        )
    if count_urdf(xml, source, max_joints).joints == 0:
        raise ModelError(f"{source}: no <robot> with <joint> elements found")


def read_urdf_file(path: str, max_bytes: int) -> str:
    """The text of a regular file of 1 to ``max_bytes`` bytes (files of /proc report 0 and are
    never read). One error text whether the file is missing, unreadable, not a regular file, too
    large or not URDF XML: a peer learns only whether a path holds a URDF."""
    refused = ModelError(
        f"robot_model {plain(path, 256)!r} is neither a shipped robot model nor a readable "
        f"regular URDF file of at most max_urdf_bytes {max_bytes}"
    )
    try:
        data = boundedfile.read_bounded(path, max_bytes)
        if not data.lstrip().startswith(b"<"):
            raise refused
        text = data.decode("utf-8")
        count_urdf(text, "robot_model", 2**31)  # well-formed XML, else the same refusal
        return text
    except (ModelError, OSError, ValueError):  # ValueError: a NUL byte, UnicodeDecodeError
        raise refused from None

"""What a message echoes of an input: plain numbers, at most ``MAX_SHOWN`` values, long texts
cut, no numpy reprs (any peer may send megabytes; a refusal repeats only a bounded part of it).

Every front end words its refusals with these: the node's requests, goals and parameters, the
task and cell files, the CLI.
"""

import re
from typing import Any, Iterable, List

from . import rules

MAX_SHOWN = 8  # values echoed in a message
MAX_MESSAGE = 4000  # characters of a response message


def duplicates(names: Iterable[Any]) -> List[Any]:
    """Returns the names that occur more than once, each once, in order of their second
    occurrence."""
    seen, dup = set(), []
    for n in names:
        if n in seen and n not in dup:
            dup.append(n)
        seen.add(n)
    return dup


def shown(values: Iterable[Any], limit: int = MAX_SHOWN) -> str:
    """Returns ``values`` for a message: plain Python numbers/strings (no numpy reprs), at most
    ``limit`` of them, then "…(N more)"."""
    items = list(values)
    head = [plain(v) for v in items[:limit]]
    text = ", ".join(repr(v) if isinstance(v, str) else str(v) for v in head)
    more = len(items) - limit
    return f"[{text}" + (f", …({more} more)]" if more > 0 else "]")


def plain(v: Any, text_limit: int = rules.TEXT_LIMIT) -> Any:
    """Returns a numpy scalar as a Python number, a string cut to ``text_limit`` characters,
    anything else as it is."""
    if isinstance(v, str):
        return rules.cut_text(v, text_limit)
    return v.item() if hasattr(v, "item") else v


_NUMPY_REPR = re.compile(r"np\.(?:float|int|uint|bool)\w*\(([^()]*)\)")


def bounded_message(text: str, limit: int = MAX_MESSAGE) -> str:
    """Returns ``text`` without numpy reprs (``np.float64(0.5)`` -> ``0.5``), cut to ``limit``
    characters, saying how many were left out."""
    text = re.sub(r"np\.(True|False)_", r"\1", _NUMPY_REPR.sub(r"\1", text))
    if len(text) <= limit:
        return text
    return text[:limit] + f"…({len(text) - limit} more characters)"

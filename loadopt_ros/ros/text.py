"""What a message echoes of an input: plain numbers, at most ``MAX_SHOWN`` values, long texts
cut (any DDS peer may send megabytes; an error message repeats only a bounded part of it)."""

from .. import rules

MAX_SHOWN = 8  # values echoed in a message


def duplicates(names) -> list:
    """The names that occur more than once, each once, in order of their second occurrence."""
    seen, dup = set(), []
    for n in names:
        if n in seen and n not in dup:
            dup.append(n)
        seen.add(n)
    return dup


def shown(values, limit: int = MAX_SHOWN) -> str:
    """``values`` for a message: plain Python numbers/strings (no numpy reprs), at most ``limit``
    of them, then "…(N more)"."""
    items = list(values)
    head = [plain(v) for v in items[:limit]]
    text = ", ".join(repr(v) if isinstance(v, str) else str(v) for v in head)
    more = len(items) - limit
    return f"[{text}" + (f", …({more} more)]" if more > 0 else "]")


def plain(v, text_limit: int = rules.TEXT_LIMIT):
    """A numpy scalar as a Python number; a string cut to ``text_limit`` characters."""
    if isinstance(v, str):
        return rules.cut_text(v, text_limit)
    return v.item() if hasattr(v, "item") else v

"""YAML from users: every task, path, study and cell file (and the parameter files' keys) is read
here, with aliases refused and errors that never quote the file.

A YAML alias (``*name``) repeats an anchored node: a few hundred bytes of nested aliases expand to
hundreds of millions of values (the "billion laughs"). No file of this project needs one, so an
alias is an error (``AliasRefused``) at the first one met, before anything is expanded. A parse
error's text is PyYAML's *problem* (what is wrong: "could not find expected ':'") and the line and
column; PyYAML's snippet of the file (the marked line) is never echoed, nor any part of the
problem text beyond ``MAX_PROBLEM`` characters.

Nesting is bounded too: a collection nested more than ``MAX_DEPTH`` (64) deep is refused
(``ShapeRefused``) when it is met, before the composer's recursion could overflow (a 100,000-deep
``[[[...`` made a RecursionError). ``check_shape`` counts a text's events in one streaming pass,
before anything is composed, against a depth, a per-collection entry bound and a total bound: a
file with far too many entries is refused after reading only as far as the bound
(``collision.cellfile``).
"""

from pathlib import Path
from typing import Any, Iterator, List, Union

import yaml

Text = Union[str, bytes]  # YAML or JSON text
MAX_PROBLEM = 120  # characters of PyYAML's problem text in an error message
MAX_DEPTH = 64  # collections nested in any user file
MAX_FILE_BYTES = 16 * 2**20  # a user file (task, path, study); a 5000-waypoint path is ~1 MB


class AliasRefused(yaml.YAMLError):
    """The text holds a YAML alias (``*name``); its 1-based line and column."""

    def __init__(self, line: int, column: int) -> None:
        super().__init__(f"a YAML alias (*name) at line {line}, column {column}: not allowed")
        self.line, self.column = line, column


class ShapeRefused(yaml.YAMLError):
    """The text nests deeper or holds more entries than allowed; ``what`` says which bound, at
    the 1-based line and column where it was passed."""

    def __init__(self, what: str, line: int, column: int) -> None:
        super().__init__(f"{what} at line {line}, column {column}")
        self.what, self.line, self.column = what, line, column


def _refuse(what: str, mark: Any) -> ShapeRefused:
    return ShapeRefused(what, mark.line + 1, mark.column + 1)


class _NoAliasLoader(yaml.SafeLoader):  # the pure-Python composer: compose_node overridable
    """SafeLoader that refuses an alias when it is composed (before any expansion) and a
    collection nested deeper than ``MAX_DEPTH``."""

    _depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise AliasRefused(mark.line + 1, mark.column + 1)
        if self.check_event(yaml.CollectionStartEvent):
            if self._depth >= MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _refuse(f"collections nested more than {MAX_DEPTH} deep", mark)
            self._depth += 1
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1
        return super().compose_node(parent, index)


def _events(text: Text) -> Iterator[Any]:
    """The parse events of ``text``: libyaml's parser when PyYAML has it (the same events,
    faster), else PyYAML's own; nothing is composed."""
    loader_class = getattr(yaml, "CSafeLoader", None) or yaml.SafeLoader
    loader = loader_class(text)
    try:
        while loader.check_event():
            yield loader.get_event()
    finally:
        loader.dispose()


def check_shape(text: Text, max_depth: int, max_entries: int, max_nodes: int) -> None:
    """Refuse ``text`` (str or bytes, YAML or JSON) that nests collections deeper than
    ``max_depth``, has a sequence or mapping with more than ``max_entries`` entries, or more than
    ``max_nodes`` values in all, counted in one streaming pass over its parse events: it stops at
    the first bound passed, so a huge file costs only as much as its first ``max_nodes`` values.
    Raises ``ShapeRefused`` (or a ``yaml.YAMLError`` for text that does not parse, or
    ``AliasRefused``)."""
    open_: List[
        List[int]
    ] = []  # per open collection: [values so far, values allowed] (a mapping: keys too)
    nodes = 0
    for ev in _events(text):
        if isinstance(ev, yaml.AliasEvent):
            raise AliasRefused(ev.start_mark.line + 1, ev.start_mark.column + 1)
        if isinstance(ev, yaml.CollectionEndEvent):
            open_.pop()
            continue
        if not isinstance(ev, (yaml.ScalarEvent, yaml.CollectionStartEvent)):
            continue
        nodes += 1
        if nodes > max_nodes:
            raise _refuse(f"more than {max_nodes} values", ev.start_mark)
        if open_:
            open_[-1][0] += 1
            if open_[-1][0] > open_[-1][1]:
                what = f"a list or mapping of more than {max_entries} entries"
                raise _refuse(what, ev.start_mark)
        if isinstance(ev, yaml.CollectionStartEvent):
            if len(open_) >= max_depth:
                raise _refuse(f"collections nested more than {max_depth} deep", ev.start_mark)
            per = 2 if isinstance(ev, yaml.MappingStartEvent) else 1
            open_.append([0, per * max_entries])


def read_text(path: Union[str, Path], max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` of at most ``max_bytes`` bytes
    (``boundedfile.read_bounded``: its size taken from ``fstat`` before anything is read, a 1 GB
    file costs nothing). Raises OSError, whose ``strerror`` says what is wrong (missing, not a
    regular file, too large, not UTF-8)."""
    import errno

    from .boundedfile import read_bounded

    data = read_bounded(path, max_bytes, expand_user=False)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise OSError(errno.EILSEQ, "not UTF-8 text") from None


def load(text: Text) -> Any:
    """The value of YAML (or JSON) ``text`` (str or bytes), aliases refused and nesting bounded
    (``MAX_DEPTH``). Raises ``yaml.YAMLError`` (``AliasRefused`` for an alias, ``ShapeRefused``
    for the nesting); ``describe_error`` gives its text."""
    loader = _NoAliasLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def describe_error(exc: yaml.YAMLError) -> str:
    """A bounded text of a YAML error without the file's content: the problem (cut to
    ``MAX_PROBLEM`` characters) and where (line, column)."""
    if isinstance(exc, (AliasRefused, ShapeRefused)):
        return str(exc)
    problem = str(getattr(exc, "problem", None) or type(exc).__name__)
    problem = " ".join(problem.split())
    if len(problem) > MAX_PROBLEM:
        problem = problem[:MAX_PROBLEM] + "…"
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return problem + where

"""YAML from users: every task, path, study and cell file (and the parameter files' keys) is read
here, with aliases refused and errors that never quote the file.

A YAML alias (``*name``) repeats an anchored node: a few hundred bytes of nested aliases expand to
hundreds of millions of values (the "billion laughs"). No file of this project needs one, so an
alias is an error (``AliasRefused``) at the first one met, before anything is expanded. A parse
error's text is PyYAML's *problem* (what is wrong: "could not find expected ':'") and the line and
column; PyYAML's snippet of the file (the marked line) is never echoed, nor any part of the
problem text beyond ``MAX_PROBLEM`` characters.
"""

from typing import Any

import yaml

MAX_PROBLEM = 120  # characters of PyYAML's problem text in an error message
_BASE = yaml.SafeLoader  # the pure-Python composer: compose_node can be overridden


class AliasRefused(yaml.YAMLError):
    """The text holds a YAML alias (``*name``); its 1-based line and column."""

    def __init__(self, line: int, column: int):
        super().__init__(f"a YAML alias (*name) at line {line}, column {column}: not allowed")
        self.line, self.column = line, column


class _NoAliasLoader(_BASE):
    """SafeLoader that refuses an alias when it is composed (before any expansion)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise AliasRefused(mark.line + 1, mark.column + 1)
        return super().compose_node(parent, index)


def load(text) -> Any:
    """The value of YAML (or JSON) ``text`` (str or bytes), aliases refused. Raises
    ``yaml.YAMLError`` (``AliasRefused`` for an alias); ``describe_error`` gives its text."""
    loader = _NoAliasLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def describe_error(exc: yaml.YAMLError) -> str:
    """A bounded text of a YAML error without the file's content: the problem (cut to
    ``MAX_PROBLEM`` characters) and where (line, column)."""
    if isinstance(exc, AliasRefused):
        return str(exc)
    problem = str(getattr(exc, "problem", None) or type(exc).__name__)
    problem = " ".join(problem.split())
    if len(problem) > MAX_PROBLEM:
        problem = problem[:MAX_PROBLEM] + "…"
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return problem + where

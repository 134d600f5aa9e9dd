"""Small validators for study files: each names the key path of a bad value (``StudyError``)."""

import math
from typing import Any, Dict, List, Sequence

import numpy as np

from .errors import StudyError

MAX_TASKS = 1_000_000  # tasks of one study (and elements of one sweep), counted before expanding
MAX_SHOWN = 80  # characters of a value echoed in a message

Raw = Any  # a value as YAML parsed it, before a validator here has checked it


def shown(v: object) -> str:
    """``repr(v)`` cut to ``MAX_SHOWN`` characters (a message never repeats a whole input)."""
    text = repr(v)
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN] + f"…({len(text)} characters)"


def at_most(n: int, where: str, limit: int = MAX_TASKS, what: str = "elements") -> int:
    """``n`` (a count computed from the file's numbers, before anything is expanded), or
    StudyError if it exceeds ``limit``."""
    if n > limit:
        raise StudyError(f"{where} makes {n} {what}: at most {limit}")
    return n


def mapping(v: Raw, where: str) -> Dict[str, Any]:
    if not isinstance(v, dict):
        raise StudyError(f"{where} must be a mapping, got {shown(v)}")
    return v


def no_unknown(d: Dict[str, Any], allowed: Sequence[str], where: str) -> None:
    extra = [k for k in d if k not in allowed]
    if extra:
        raise StudyError(f"unknown key {extra[0]!r} in {where}; allowed keys are {list(allowed)}")


def number(v: Raw, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise StudyError(f"{where} is {shown(v)}: must be a finite number")
    return float(v)


def count(v: Raw, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise StudyError(f"{where} is {shown(v)}: must be an integer >= 1")
    return v


def vector(v: Raw, n: int, where: str) -> np.ndarray:
    if not isinstance(v, (list, tuple)):
        raise StudyError(f"{where} must be a list of {n} numbers, got {shown(v)}")
    if len(v) != n:
        raise StudyError(f"{where} must have {n} values, got {len(v)}: {shown(list(v))}")
    return np.array([number(x, f"{where}[{i}]") for i, x in enumerate(v)], dtype=float)


def nonempty_list(v: Raw, where: str) -> List[Any]:
    if not isinstance(v, (list, tuple)) or len(v) == 0:
        raise StudyError(f"{where} must be a non-empty list, got {shown(v)}")
    return list(v)

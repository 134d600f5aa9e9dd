"""Small validators for study files: each names the key path of a bad value (``StudyError``)."""

import math

import numpy as np

from .errors import StudyError


def mapping(v, where) -> dict:
    if not isinstance(v, dict):
        raise StudyError(f"{where} must be a mapping, got {v!r}")
    return v


def no_unknown(d, allowed, where) -> None:
    extra = [k for k in d if k not in allowed]
    if extra:
        raise StudyError(f"unknown key {extra[0]!r} in {where}; allowed keys are {list(allowed)}")


def number(v, where) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise StudyError(f"{where} is {v!r}: must be a finite number")
    return float(v)


def count(v, where) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise StudyError(f"{where} is {v!r}: must be an integer >= 1")
    return v


def vector(v, n, where) -> np.ndarray:
    if not isinstance(v, (list, tuple)):
        raise StudyError(f"{where} must be a list of {n} numbers, got {v!r}")
    if len(v) != n:
        raise StudyError(f"{where} must have {n} values, got {len(v)}: {list(v)}")
    return np.array([number(x, f"{where}[{i}]") for i, x in enumerate(v)], dtype=float)


def nonempty_list(v, where) -> list:
    if not isinstance(v, (list, tuple)) or len(v) == 0:
        raise StudyError(f"{where} must be a non-empty list, got {v!r}")
    return list(v)

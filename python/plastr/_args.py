"""Argument checks for the Python layer, raising plastr's exceptions that name the
value (the Rust bindings do the same in rust/python/convert.rs)."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Dict, Mapping, Tuple

import numpy as np
import numpy.typing as npt

from .errors import InvalidTypeError, InvalidValueError


def real(value: Any, name: str, minimum: float = -math.inf, positive: bool = False, maximum: float = math.inf) -> float:
    """A finite real number (not bool, not text), ≥ ``minimum`` (> 0 with ``positive``),
    ≤ ``maximum``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidTypeError(f"{name} must be a real number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidValueError(f"{name} must be finite, got {v}")
    if v < minimum or (positive and v <= 0):
        raise InvalidValueError(f"{name} must be {'> 0' if positive else f'>= {minimum}'}, got {v}")
    if v > maximum:
        raise InvalidValueError(f"{name} must be <= {maximum}, got {v}")
    return v


def reals(value: Any, name: str, n: int) -> Tuple[float, ...]:
    """``n`` finite real numbers from a sequence or array."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise InvalidTypeError(f"{name} must be {n} real numbers, got {type(value).__name__}")
    if len(value) != n:
        raise InvalidValueError(f"{name} must be {n} real numbers, got {len(value)}")
    return tuple(real(v, name) for v in value)


def array(value: Any, name: str) -> npt.NDArray[np.float64]:
    """An array of real numbers as float64 (refusing text, objects, complex, ragged)."""
    try:
        a = np.asarray(value)
    except ValueError as e:
        raise InvalidValueError(f"{name} must be a rectangular array of real numbers: {e}") from None
    if a.dtype.kind not in "iuf":
        raise InvalidTypeError(
            f"{name} must be an array of real numbers, got {type(value).__name__} of dtype {a.dtype}"
        )
    return a.astype(np.float64, copy=False)


def pose(value: Any, name: str) -> npt.NDArray[np.float64]:
    """A finite 4×4 transform (the Rust side checks that its rotation is one)."""
    m = array(value, name)
    if m.shape != (4, 4):
        raise InvalidValueError(f"{name} must be a 4x4 transform, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise InvalidValueError(f"{name} must be finite")
    return m


def path(value: Any, name: str) -> str:
    if not isinstance(value, (str, os.PathLike)):
        raise InvalidTypeError(f"{name} must be a path, got {type(value).__name__}")
    return os.fspath(value)


#: The most depth frames one capture takes (a camera's and the simulated world's).
MAX_FRAMES = 1000


def frames(value: Any, name: str = "frames") -> int:
    """A count of depth frames to take at once: an int in 1..:data:`MAX_FRAMES`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidTypeError(f"{name} must be an int, got {type(value).__name__}")
    if not 1 <= value <= MAX_FRAMES:
        raise InvalidValueError(f"{name} must lie in 1..{MAX_FRAMES}, got {value}")
    return int(value)


def fields_of(cls: Any, doc: Any, what: str, article: str = "a") -> Dict[str, Any]:
    """``doc`` as the keyword arguments of dataclass ``cls`` (a JSON object's fields):
    InvalidTypeError if it is not a mapping, InvalidValueError naming the fields
    ``cls`` does not have (those left out keep their defaults)."""
    if not isinstance(doc, Mapping):
        raise InvalidTypeError(f"{article} {what} must be a dict, got {type(doc).__name__}")
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise InvalidValueError(f"unknown {what} fields {unknown}; the fields are {sorted(known)}")
    return dict(doc)

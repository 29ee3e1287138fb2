"""Field checks shared by the scene's sections and its animation: each returns the canonical
value or raises a SceneError at its key."""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

from ..errors import SceneError
from .expr import ExprError, parse

# Colours and intensities are bounded so that the largest product the lighting
# equation forms (material · light / ATT_MIN, see wgsl/lighting.wgsl) stays
# far below float32's 3.4e38.
MAX_COLOUR = 1e8


# --- field checks: each returns the canonical value or raises SceneError(key=...)

def number(value: Any, key: str, *, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False, hi_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # NumPy's scalars are Real too
        raise SceneError(f"expected a number, got {type(value).__name__} {value!r}", key=key)
    x = float(value)
    if not math.isfinite(x):
        raise SceneError(f"must be finite, got {value!r}", key=key)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise SceneError(f"must be {'>' if lo_open else '≥'} {lo:g}, got {value!r}", key=key)
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise SceneError(f"must be {'<' if hi_open else '≤'} {hi:g}, got {value!r}", key=key)
    return x


def integer(value: Any, key: str, *, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SceneError(f"expected an integer, got {type(value).__name__} {value!r}", key=key)
    if not lo <= value <= hi:
        raise SceneError(f"must be in [{lo}, {hi}], got {value}", key=key)
    return int(value)


def vec3(value: Any, key: str, *, nonzero: bool = False, lo: float | None = None,
          bound: float | None = None) -> tuple[float, float, float]:
    try:
        items = list(value)
    except TypeError:
        raise SceneError(f"expected a list of 3 numbers, got {type(value).__name__} {value!r}", key=key) from None
    if isinstance(value, (str, bytes)) or len(items) != 3:
        raise SceneError(f"expected a list of 3 numbers, got {value!r}", key=key)
    out = tuple(number(v, f"{key}[{i}]", lo=lo) for i, v in enumerate(items))
    if bound is not None and max(abs(v) for v in out) > bound:
        raise SceneError(f"components must be within ±{bound:g}, got {list(out)}", key=key)
    if nonzero and not any(out):
        raise SceneError("must not be the zero vector", key=key)
    return out  # type: ignore[return-value]


def colour(value: Any, key: str) -> tuple[float, float, float]:
    return vec3(value, key, bound=MAX_COLOUR)


def expression(value: Any, key: str, variables: tuple[str, ...]) -> str:
    if value is None:
        raise SceneError("is required", key=key)
    try:
        parse(value, variables)
    except ExprError as e:
        raise SceneError(f"{e} in {value!r}" if isinstance(value, str) else str(e), key=key) from None
    return value


def value_range(value: Any, key: str) -> tuple[float, float]:
    if value is None:
        raise SceneError("is required, as [start, end]", key=key)
    try:
        items = list(value)
    except TypeError:
        items = []
    if isinstance(value, (str, bytes)) or len(items) != 2:
        raise SceneError(f"expected [start, end], got {value!r}", key=key)
    a, b = number(items[0], f"{key}[0]"), number(items[1], f"{key}[1]")
    if a == b:
        raise SceneError(f"has zero width: [{a:g}, {b:g}]", key=key)
    return (a, b)


def choice(value: Any, key: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise SceneError(f"must be one of {', '.join(map(repr, choices))}, got {value!r}", key=key)
    return value


def boolean(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise SceneError(f"expected true or false, got {value!r}", key=key)
    return value


def given_keys(obj, default) -> frozenset[str]:
    """The keys of a table given: those the TOML file sets (``_explicit``, noted by the loader),
    or for a dataclass built in Python those unlike ``default``'s."""
    given = getattr(obj, "_explicit", None)
    if given is not None:
        return given
    return frozenset(f.name for f in dataclasses.fields(obj) if _differs(getattr(obj, f.name), getattr(default, f.name)))


def _differs(a, b) -> bool:
    try:
        return bool(a != b)
    except (TypeError, ValueError):  # an array
        return True

"""Strict checks of the values the review state's setters take (from the GUI, a script, a file).

The GUI edge (:mod:`app.inputs`) parses what a person typed into numbers; past it, a setter of
:class:`app.state.ReviewState` takes numbers only. These checks refuse anything else the same
way everywhere: a value of the wrong type (text such as "1.5", a bool, a complex number, None,
an object) raises ``TypeError``; a number that breaks its rule (not finite, the wrong shape, out
of its choices) raises ``ValueError``. Both name the value and the rule; nothing else escapes.
"""

from __future__ import annotations

import math
import numbers
import operator
from collections.abc import Sequence

import numpy as np


def real(name: str, value: object) -> float:
    """``value`` as a finite Python float.

    Raises:
        TypeError: not a real number (text, bool, complex, None, an array...).
        ValueError: NaN or infinite.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number; got {value!r} ({type(value).__name__})")
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range
        raise ValueError(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number; got {value!r}")
    return number


def reals(name: str, value: object, shape: Sequence[int]) -> np.ndarray:
    """``value`` (nested sequences or an array of real numbers) as a finite float array of
    exactly ``shape``.

    Raises:
        TypeError: an entry that is not a real number (text, bool, None, an object...).
        ValueError: another shape (ragged included), or a NaN or infinite entry.
    """
    if isinstance(value, (str, bytes, bytearray)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(
            f"{name} must be {_shape_words(shape)} numbers; got {value!r} ({type(value).__name__})"
        )
    try:
        array = np.asarray(value)
    except ValueError:  # ragged
        raise ValueError(f"{name} must be {_shape_words(shape)} numbers; got {value!r}") from None
    if array.dtype.kind not in "iuf":
        if array.size == 0 and array.shape != tuple(shape):
            raise ValueError(f"{name} must be {_shape_words(shape)} numbers; got {value!r}")
        raise TypeError(f"{name} must hold numbers only; got {value!r}")
    if array.shape != tuple(shape):
        raise ValueError(
            f"{name} must be {_shape_words(shape)} numbers; got shape {array.shape}: {value!r}"
        )
    try:
        array = array.astype(float)
    except OverflowError:  # pragma: no cover - numpy keeps huge ints as object dtype
        raise ValueError(f"{name} must be finite numbers; got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite numbers; got {value!r}")
    return array


def whole(name: str, value: object) -> int:
    """``value`` as an int (a Python or numpy integer; not a bool, not a float such as 0.0).

    Raises:
        TypeError: not an integer.
    """
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a whole number; got {value!r}")
    try:
        return operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise TypeError(
            f"{name} must be a whole number; got {value!r} ({type(value).__name__})"
        ) from None


def flag(name: str, value: object) -> bool:
    """``value`` as a bool (True / False, numpy's included; not 0, 1 or "yes").

    Raises:
        TypeError: not a bool.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False; got {value!r} ({type(value).__name__})")
    return bool(value)


def choice(name: str, value: object, choices: Sequence[str]) -> str:
    """``value`` if it is one of the strings ``choices``.

    Raises:
        TypeError: not a string.   ValueError: not one of ``choices``.
    """
    if not isinstance(value, str):
        raise TypeError(
            f"{name} must be one of {tuple(choices)}; got {value!r} ({type(value).__name__})"
        )
    if value not in choices:
        raise ValueError(f"{name} must be one of {tuple(choices)}; got {value!r}")
    return value


def _shape_words(shape: Sequence[int]) -> str:
    return " x ".join(str(n) for n in shape) if len(shape) > 1 else str(shape[0])


__all__ = ["choice", "flag", "real", "reals", "whole"]

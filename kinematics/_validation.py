"""Input checks shared by every model: a caller's mistake raises, with the value and the rule.

Two error channels run through the whole core (see ``kinematics/README.md``):

* a caller's mistake (wrong shape, non-finite number, invalid design) raises ``ValueError``
  (or ``TypeError`` for a wrong type) whose message names the argument, the offending value and
  the rule it breaks;
* a physically infeasible request (unreachable target, singular pose, a loop that cannot close)
  never raises: the result carries a ``status`` and a ``reason``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def as_float_array(name: str, value: object, trailing_shape: Sequence[int]) -> np.ndarray:
    """``value`` as a float64 array whose last dimensions are ``trailing_shape``; finite.

    Args:
        name: the argument's name, used in the error message.
        value: anything ``np.asarray`` accepts.
        trailing_shape: required trailing dimensions, e.g. ``(3,)`` for points ``(..., 3)``.

    Returns:
        ``(..., *trailing_shape)`` float64 array (a copy only when needed).

    Raises:
        ValueError: wrong trailing shape, or a NaN/inf entry (the first one is named).
        TypeError: not convertible to a float array.
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{name} must be an array of numbers; got {value!r}") from error
    trailing = tuple(trailing_shape)
    if array.ndim < len(trailing) or array.shape[array.ndim - len(trailing) :] != trailing:
        wanted = "(..., " + ", ".join(str(n) for n in trailing) + ")" if trailing else "()"
        raise ValueError(f"{name} must have shape {wanted}; got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad_index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite; entry {bad_index} is {array[bad_index]!r}")
    return array


def as_finite_scalar(name: str, value: object) -> float:
    """``value`` as a finite Python float, or ``ValueError`` naming it."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise TypeError(f"{name} must be a number; got {value!r}") from error
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite; got {number!r}")
    return number


def require_positive(name: str, value: float) -> None:
    """Raise ``ValueError`` unless ``value`` is a finite number > 0."""
    number = as_finite_scalar(name, value)
    if not number > 0.0:
        raise ValueError(f"{name} must be > 0; got {number!r}")


def require_in_range(
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    unit: str = "",
) -> None:
    """Raise ``ValueError`` unless ``low <= value <= high`` (inclusivity per side)."""
    number = as_finite_scalar(name, value)
    above_low = number >= low if low_inclusive else number > low
    below_high = number <= high if high_inclusive else number < high
    if not (above_low and below_high):
        left = "[" if low_inclusive else "("
        right = "]" if high_inclusive else ")"
        suffix = f" {unit}" if unit else ""
        raise ValueError(
            f"{name} must lie in {left}{low:g}, {high:g}{right}{suffix}; got {number!r}{suffix}"
        )

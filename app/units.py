"""The app's one unit boundary: core millimetres <-> scene metres, radians <-> GUI degrees.

The core (:mod:`kinematics`) works in mm and rad; viser's scene (camera defaults, grid) is in
metres and the GUI shows degrees. Every conversion in ``app/`` goes through these functions,
built on :data:`kinematics.conventions.M_PER_MM`.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.conventions import M_PER_MM


def mm_to_scene(points_mm: np.ndarray) -> np.ndarray:
    """Core lengths (mm) -> scene lengths (m). The one mm -> m conversion of the app."""
    return np.asarray(points_mm, dtype=float) * M_PER_MM


def scene_to_mm(points_m: np.ndarray) -> np.ndarray:
    """Scene lengths (m) -> core lengths (mm)."""
    return np.asarray(points_m, dtype=float) / M_PER_MM


def deg(angle_rad: float) -> float:
    """Core radians -> GUI degrees."""
    return math.degrees(float(angle_rad))


def rad(angle_deg: float) -> float:
    """GUI degrees -> core radians."""
    return math.radians(float(angle_deg))


def fixed(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals, never "-0.000" (a value that rounds to zero is
    shown unsigned)."""
    text = f"{float(value):.{decimals}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def fixed_deg(angle_rad: float, decimals: int = 1) -> str:
    """A core angle (rad) as GUI degrees text, e.g. "46.0°" (never "-0.0°")."""
    return f"{fixed(deg(angle_rad), decimals)}°"


def signed(value: float, decimals: int) -> str:
    """``value`` with an explicit sign ("+0.0145", "−0.0118"); zero is shown unsigned."""
    text = fixed(value, decimals)
    if float(text) == 0.0:
        return text
    return ("+" + text) if not text.startswith("-") else "−" + text[1:]

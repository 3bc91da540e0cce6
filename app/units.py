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

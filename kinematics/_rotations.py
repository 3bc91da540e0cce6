"""Right-handed rotation matrices about the frame axes, batched: ``(..., 3, 3)`` for angles
``(...)`` (rad). Shared by the paper's printed chains (route (a) and the literal equations)."""

from __future__ import annotations

import numpy as np


def rot_x(t: np.ndarray) -> np.ndarray:
    """Rot_x(t), right-handed, (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1),
                     np.stack([z, s, c], -1)], -2)  # fmt: skip


def rot_y(t: np.ndarray) -> np.ndarray:
    """Rot_y(t), right-handed, (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)  # fmt: skip


def rot_z(t: np.ndarray) -> np.ndarray:
    """Rot_z(t), right-handed, (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)  # fmt: skip

"""The Figure-11 picture for the GUI: f_i over theta2 x theta6, its f_i = 0 contour, a marker.

The map comes from :func:`kinematics.spherical_finger.stability_map` and is drawn by
:func:`kinematics.figures.draw_force_map`, the same drawing as the docs' figures (theta6 across,
theta2 up, radians). The (slow) matplotlib rendering is done once per design and force index;
the marker at the current pose is painted onto a copy of the pixels (fast), using the axes'
data -> pixel transform recorded at rendering time.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from kinematics.figures import draw_force_map
from kinematics.spherical_finger import StabilityMap, home_configuration

_MARKER_RGB = np.array([20, 20, 20], dtype=np.uint8)
_MARKER_HALF_PX = 7


@dataclass(frozen=True, eq=False)
class StabilityPicture:
    """A rendered map: pixels and the affine map from (theta6, theta2) in rad to pixels."""

    force_index: int  # 0-based
    pixels: np.ndarray  # (H, W, 3) uint8
    origin_px: np.ndarray  # (2,) (column, row) of theta6 = theta2 = 0
    px_per_rad: np.ndarray  # (2,) d(column)/d(theta6), d(row)/d(theta2)

    def marker_pixel(self, theta2: float, theta6: float) -> tuple[int, int] | None:
        """(column, row) of the pose (rad), clipped to the image; None if not finite."""
        col = self.origin_px[0] + self.px_per_rad[0] * theta6
        row = self.origin_px[1] + self.px_per_rad[1] * theta2
        if not (np.isfinite(col) and np.isfinite(row)):
            return None
        height, width = self.pixels.shape[:2]
        return int(np.rint(np.clip(col, 0, width - 1))), int(np.rint(np.clip(row, 0, height - 1)))

    def with_marker(self, theta2: float, theta6: float) -> np.ndarray:
        """(H, W, 3) uint8: the map with a cross at (theta2, theta6) rad (clipped to the frame)."""
        image = self.pixels.copy()
        pixel = self.marker_pixel(theta2, theta6)
        if pixel is None:
            return image
        col, row = pixel
        height, width = image.shape[:2]
        h = _MARKER_HALF_PX
        for d in (-1, 0, 1):
            r = np.clip(row + d, 0, height - 1)
            c = np.clip(col + d, 0, width - 1)
            image[r, max(col - h, 0) : min(col + h + 1, width)] = _MARKER_RGB
            image[max(row - h, 0) : min(row + h + 1, height), c] = _MARKER_RGB
        ring = (slice(max(row - 2, 0), row + 3), slice(max(col - 2, 0), col + 3))
        image[ring] = (255, 255, 255)
        return image


def render_stability_picture(
    stability: StabilityMap,
    force_index: int,
    home: np.ndarray | None = None,
    *,
    width_px: int = 420,
    height_px: int = 330,
) -> StabilityPicture:
    """Draw f_{force_index+1} over the grid with its zero contour (axes in radians, as the paper).

    ``home``: (4,) rad, the design's home pose (marked on the map); default Table 1's. Poses
    that cannot be assembled or are singular are left blank.
    """
    if force_index not in range(4):
        raise ValueError(f"force_index must be 0, 1, 2 or 3; got {force_index!r}")
    home = home_configuration() if home is None else np.asarray(home, dtype=float)
    dpi = 100
    figure = plt.figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    try:
        axes = figure.add_axes((0.15, 0.14, 0.68, 0.76))
        colour_axes = figure.add_axes((0.86, 0.14, 0.03, 0.76))
        image = draw_force_map(axes, stability, force_index, home)
        figure.colorbar(image, cax=colour_axes, label=f"f{force_index + 1} (N)")
        axes.set_title(f"f{force_index + 1} (theta1, theta7 at home); black: f = 0", fontsize=9)
        figure.canvas.draw()
        pixels = np.asarray(figure.canvas.buffer_rgba())[..., :3].copy()
        # data (theta6, theta2) -> display pixels (origin bottom-left) -> rows (origin top-left)
        p00 = axes.transData.transform((0.0, 0.0))
        p11 = axes.transData.transform((1.0, 1.0))
        height = pixels.shape[0]
        origin = np.array([p00[0], height - p00[1]])
        per_rad = np.array([p11[0] - p00[0], -(p11[1] - p00[1])])
    finally:
        plt.close(figure)
    return StabilityPicture(
        force_index=force_index, pixels=pixels, origin_px=origin, px_per_rad=per_rad
    )

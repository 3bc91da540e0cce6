"""Draw the placement of the three spatial fingers on the palm and the three grasp presets.

Run from the repository root::

    python assets/hand/draw_hand_layout.py            # writes assets/hand/hand_layout.png
    python assets/hand/draw_hand_layout.py --output /tmp/layout.png

Everything comes from :mod:`kinematics.hand` (``HandParams()``, :func:`grasp_configuration`,
:func:`hand_pose`): nothing is typed twice. Top row: top views (palm frame H, x right, y up) of
the neutral, cylindrical and spherical presets, in the manner of the paper's missing Figure 3:
each finger's links projected on the palm, and the line G_j I_j along the top view of finger j's
plane (the direction the normal of its distal phalanx points, towards which it closes), with
the paper's labels I_1, I_{j-0}, I_{j-1}, I_{j-2}. Bottom row: the same postures in 3D.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
if str(REPO) not in sys.path:  # allow `python assets/hand/draw_hand_layout.py` uninstalled
    sys.path.insert(0, str(REPO))

from kinematics.hand import (  # noqa: E402
    GRASP_NAMES,
    HandParams,
    finger_centres,
    grasp_configuration,
    hand_pose,
)
from kinematics.spherical_finger import POINT_NAMES  # noqa: E402
from kinematics.spherical_finger_model import finger_model  # noqa: E402

COLOURS = ("#1f77b4", "#d62728", "#2ca02c")  # fingers 1, 2, 3
#: polylines drawn per finger: (point names, line width, style)
SPHERICAL = [("O2", "O3", "O4", "O5", "O2")]  # cranks, coupler, ground: the spherical 4R
PHALANGES = [("O6", "O7", "tip")]
TRANSMISSION = [("P2", "P3", "P4", "P5"), ("P5", "P7", "P8"), ("P9", "P11")]
AXES = [("C", "O2"), ("C", "O3"), ("C", "O4"), ("C", "O5")]
LINE_LENGTH = 75.0  # mm, length of the drawn G_j I_j lines where they do not meet
#: the light "closing" ghost: each finger with theta6 and theta7 flexed by these (rad)
GHOST_FLEXION = (math.radians(45.0), math.radians(45.0))
#: the fingertip's path while closing: theta6 and theta7 flexed together from 0 to this (rad)
SWEEP_FLEXION = math.radians(90.0)


def _polylines(points: np.ndarray, chains) -> list[np.ndarray]:
    index = {name: i for i, name in enumerate(POINT_NAMES)}
    return [points[[index[n] for n in chain]] for chain in chains]


def _label_index(grasp: str) -> str:
    return {"neutral": "0", "cylindrical": "1", "spherical": "2"}[grasp]


def draw_top(ax, grasp: str, params: HandParams) -> None:
    q = grasp_configuration(grasp, params)
    pose = hand_pose(q, params)
    ghost_q = q.copy()
    ghost_q[:, 2] += GHOST_FLEXION[0]
    ghost_q[:, 3] += GHOST_FLEXION[1]
    ghost = hand_pose(ghost_q, params)
    sweep_q = np.repeat(q[None], 40, axis=0)
    flex = np.linspace(0.0, SWEEP_FLEXION, 40)
    sweep_q[:, :, 2] += flex[:, None]
    sweep_q[:, :, 3] += flex[:, None]
    sweep = hand_pose(sweep_q, params).fingertips
    centres = finger_centres(params)
    radius = finger_model(params.finger).radius
    ax.add_patch(plt.Circle((0, 0), params.palm_radius, color="#eeeeee", zorder=0))
    ax.add_patch(plt.Circle((0, 0), params.palm_radius, fill=False, color="#999999", lw=0.8))
    grasp_centre = np.array(params.grasp_centre)
    for i in range(3):
        colour = COLOURS[i]
        pts = pose.points[i]
        ax.add_patch(plt.Circle(centres[i, :2], radius, fill=False, ls=":", color=colour, lw=0.6))
        for line in _polylines(pts, TRANSMISSION):
            ax.plot(line[:, 0], line[:, 1], color="#aaaaaa", lw=0.6, zorder=1)
        for line in _polylines(pts, AXES):
            ax.plot(line[:, 0], line[:, 1], color=colour, lw=0.6, ls="--", zorder=2)
        for line in _polylines(pts, SPHERICAL):
            ax.plot(line[:, 0], line[:, 1], color=colour, lw=1.6, zorder=3)
        for line in _polylines(pts, PHALANGES):
            ax.plot(line[:, 0], line[:, 1], color=colour, lw=4.0, solid_capstyle="round", zorder=4)
        for line in _polylines(ghost.points[i], PHALANGES):
            ax.plot(line[:, 0], line[:, 1], color=colour, lw=3.0, alpha=0.35, zorder=4,
                    solid_capstyle="round")  # fmt: skip
        ax.plot(sweep[:, i, 0], sweep[:, i, 1], color=colour, lw=0.9, ls=":", zorder=4)
        # the finger plane's top view: through G_i, along its horizontal direction y_c x z
        normal = pose.plane_normals[i]
        direction = np.cross(normal, [0.0, 0.0, 1.0])[:2]
        direction /= np.linalg.norm(direction)
        g = centres[i, :2]
        if grasp == "spherical":
            end = grasp_centre.copy()
        else:
            end = g + LINE_LENGTH * direction
        ax.plot([g[0], end[0]], [g[1], end[1]], color=colour, lw=1.0, ls="-.", zorder=5)
        label = "$I_1$" if i == 0 else f"$I_{{{i + 1}-{_label_index(grasp)}}}$"
        offset = 6.0 * direction + np.array([0.0, 5.0 if i != 2 else -9.0])
        if not (grasp == "spherical" and i > 0):
            ax.annotate(label, end + offset, color=colour, fontsize=9, ha="center")
        ax.plot(*g, "o", color=colour, ms=6, zorder=6)
        ax.annotate(f"$G_{i + 1}$", g + np.array([-14.0, 6.0]), color=colour, fontsize=11,
                    weight="bold")  # fmt: skip
    if grasp == "spherical":
        ax.plot(*grasp_centre, "k+", ms=10, mew=1.5, zorder=7)
        ax.annotate("grasp centre\n($I_{2-2}$, $I_{3-2}$)", grasp_centre + np.array([4.0, -16.0]),
                    fontsize=8)  # fmt: skip
    if grasp == "cylindrical":
        ax.annotate("cylinder axis ↕ (y)", (params.palm_radius - 62, -params.palm_radius + 4),
                    fontsize=8)  # fmt: skip
    ax.arrow(-params.palm_radius + 5, -params.palm_radius + 5, 18, 0, head_width=3, color="k")
    ax.arrow(-params.palm_radius + 5, -params.palm_radius + 5, 0, 18, head_width=3, color="k")
    ax.annotate("x", (-params.palm_radius + 26, -params.palm_radius + 3), fontsize=8)
    ax.annotate("y", (-params.palm_radius + 2, -params.palm_radius + 26), fontsize=8)
    theta2 = ", ".join(f"{math.degrees(v):.2f}" for v in q[:, 1])
    turns = ", ".join(f"{math.degrees(v) + 0.0:+.0f}" for v in pose.plane_turns)
    ax.set_title(f"{grasp} (top view)\nθ2 of fingers 1, 2, 3 = {theta2} deg\n"
                 f"plane turns {turns} deg", fontsize=11)  # fmt: skip
    lim = params.palm_radius + 8
    ax.set_xlim(-lim, lim + 25)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(alpha=0.3)


def draw_3d(ax, grasp: str, params: HandParams) -> None:
    pose = hand_pose(grasp_configuration(grasp, params), params)
    t = np.linspace(0, 2 * math.pi, 90)
    r = params.palm_radius
    ax.plot(r * np.cos(t), r * np.sin(t), 0 * t, color="#999999", lw=0.8)
    for i in range(3):
        colour = COLOURS[i]
        pts = pose.points[i]
        for line in _polylines(pts, TRANSMISSION):
            ax.plot(*line.T, color="#999999", lw=0.7)
        for line in _polylines(pts, SPHERICAL):
            ax.plot(*line.T, color=colour, lw=1.5)
        for line in _polylines(pts, PHALANGES):
            ax.plot(*line.T, color=colour, lw=3.5)
        c = pts[POINT_NAMES.index("C")]
        ax.scatter(*c, color=colour, s=12)
    ax.set_title(f"{grasp} (3D)", fontsize=11)
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_zlim(-20, 2 * r - 20)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-60)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.tick_params(labelsize=6)


def draw(output: Path, params: HandParams | None = None) -> Path:
    params = HandParams() if params is None else params
    fig = plt.figure(figsize=(16.5, 12.5), dpi=100)
    grid = fig.add_gridspec(2, 3, height_ratios=(1.3, 1.0), hspace=0.22, wspace=0.12,
                            left=0.04, right=0.99, top=0.86, bottom=0.02)  # fmt: skip
    for column, grasp in enumerate(GRASP_NAMES):
        draw_top(fig.add_subplot(grid[0, column]), grasp, params)
        draw_3d(fig.add_subplot(grid[1, column], projection="3d"), grasp, params)
    fig.suptitle(
        "Hamon hand (kinematics.hand, HandParams()): finger centres G1, G2, G3 (point C of each "
        "finger) on a 60 mm circle, 120° apart; base yaws 0°, -150°, +150°.\n"
        "Each grasp is reached by theta2 only: the spherical mechanism turns the finger plane. "
        "Dash-dot: top view of each finger plane (line G_j I_j, the paper's Figure 3 notation).\n"
        "Light: the fingers half closed (theta6, theta7 + 45°); dotted: the fingertip's path as "
        "they close (theta6, theta7 + 0..90°). Grey: five-bar, RSSR and actuator.",
        fontsize=11,
    )
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output)
    plt.close(fig)
    return output


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=HERE / "hand_layout.png")
    args = parser.parse_args(argv)
    print(draw(args.output))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Figure files for the docs: the stability maps of the spatial finger (Figure 11 and more).

The only module of the core that uses matplotlib, imported lazily inside the functions (Agg
backend, files only). Command line::

    python -m kinematics.figures fig11 --out assets/figures/fig11_f1.png      # f1, as the paper
    python -m kinematics.figures fig11 --force 3 --out assets/figures/fig11_f3.png
    python -m kinematics.figures forces --out assets/figures/fig11_forces.png  # f1..f4, 2 x 2
    python -m kinematics.figures stable --out assets/figures/fig11_stable.png  # all f_i > 0

Options: ``--n`` grid points per axis (default 201), ``--theta2 LOW HIGH`` and ``--theta6 LOW
HIGH`` in rad (defaults: the 4R's working interval (-pi, 0) less 0.01 rad at each end, and
theta6 home +- pi/2), ``--f10`` in N, ``--theta1``, ``--theta7`` in rad (default: home, Eqs 1
and 4, as in the paper's Figure 11). Axes are in radians, like the paper.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from kinematics.spherical_finger import (
    SphericalFingerParams,
    StabilityMap,
    home_configuration,
    stability_map,
)

#: distance (rad) kept from the 4R's mode-change points theta2 = -pi and 0 in the default grid.
EDGE_MARGIN = 0.01


def default_grid(params: SphericalFingerParams, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Default (theta2s, theta6s), each (n,), rad.

    theta2 over (-pi, 0) less :data:`EDGE_MARGIN` at each end; theta6 over home +- pi/2.
    """
    home = home_configuration(params)
    theta2s = np.linspace(-math.pi + EDGE_MARGIN, -EDGE_MARGIN, n)
    theta6s = np.linspace(home[2] - math.pi / 2, home[2] + math.pi / 2, n)
    return theta2s, theta6s


def _colour_limit(values: np.ndarray) -> float:
    """Symmetric colour limit: the 98th percentile of |f| (the map grows fast near theta2 = -pi)."""
    finite = np.abs(values[np.isfinite(values)])
    return float(np.percentile(finite, 98)) if finite.size else 1.0


#: The colours of a force map, the same convention as the app's scene: green where f_i > 0 (the
#: phalanx pushes on the object: it holds), red where f_i < 0 (contact would be lost: it ejects),
#: white at 0. (RGB in [0, 1]; the scene's are app.colours.COLOUR_PUSHES / COLOUR_PULLS.)
HOLDS_RGB = (40 / 255, 170 / 255, 70 / 255)
EJECTS_RGB = (215 / 255, 45 / 255, 45 / 255)


def force_colour_map():
    """The red (ejects) - white - green (holds) matplotlib colour map of the force maps."""
    import matplotlib.colors as mcolors

    return mcolors.LinearSegmentedColormap.from_list(
        "ejects_holds", [EJECTS_RGB, (1.0, 1.0, 1.0), HOLDS_RGB]
    )


def draw_force_map(ax, smap: StabilityMap, index: int, home: np.ndarray, *, degrees=False):
    """Draw f_{index+1} of ``smap`` on matplotlib axes ``ax``: theta6 across, theta2 up (rad, or
    degrees with ``degrees=True``), red where f < 0 (ejects) and green where f > 0 (holds), the
    f = 0 contour in black, poses that are not ok (near singular, cannot assemble) blank, and
    the home pose marked; returns the image (for a colour bar). Used for the docs' figures and
    by the app's stability map."""
    import matplotlib.colors as mcolors

    scale = 180.0 / math.pi if degrees else 1.0
    unit = "deg" if degrees else "rad"
    values = np.where(smap.ok, smap.forces[..., index], np.nan)
    limit = _colour_limit(values)
    norm = mcolors.TwoSlopeNorm(vmin=-limit, vcenter=0.0, vmax=limit)
    t2, t6 = smap.theta2s * scale, smap.theta6s * scale
    extent = (t6[0], t6[-1], t2[0], t2[-1])
    image = ax.imshow(
        values,
        origin="lower",
        extent=extent,
        aspect="auto",
        cmap=force_colour_map(),
        norm=norm,
        interpolation="nearest",
    )
    if np.nanmin(values) < 0.0 < np.nanmax(values):
        ax.contour(t6, t2, values, levels=[0.0], colors="k", linewidths=1.5)
    ax.plot([home[2] * scale], [home[1] * scale], marker="o", color="k", markersize=5,
            linestyle="none")  # fmt: skip
    ax.annotate(
        "home", (home[2] * scale, home[1] * scale), textcoords="offset points", xytext=(6, 4),
        fontsize=8,
    )  # fmt: skip
    ax.set_xlabel(rf"$\theta_6$ [{unit}]")
    ax.set_ylabel(rf"$\theta_2$ [{unit}]")
    return image


def _title(smap: StabilityMap, params: SphericalFingerParams) -> str:
    home = home_configuration(params)
    at_home = abs(smap.theta1 - home[0]) < 1e-12 and abs(smap.theta7 - home[3]) < 1e-12
    note = " (home)" if at_home else ""
    return (
        rf"$\theta_1$ = {smap.theta1:.4f} rad, $\theta_7$ = {smap.theta7:.4f} rad{note}, "
        rf"$f_{{10}}$ = {smap.f10:g} N"
    )


def plot_force(smap: StabilityMap, index: int, out: Path, params: SphericalFingerParams) -> Path:
    """Write the map of f_{index+1} with its zero contour to ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 5.0), dpi=120)
    image = draw_force_map(ax, smap, index, home_configuration(params))
    fig.colorbar(image, ax=ax, label=rf"$f_{index + 1}$ [N] (black: $f_{index + 1}$ = 0)")
    ax.set_title(
        rf"Stability condition for $f_{index + 1}$" + "\n" + _title(smap, params), fontsize=9
    )
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def plot_forces(smap: StabilityMap, out: Path, params: SphericalFingerParams) -> Path:
    """Write the four maps f1..f4 (2 x 2) to ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10.0, 8.0), dpi=110)
    home = home_configuration(params)
    for index, ax in enumerate(axes.ravel()):
        image = draw_force_map(ax, smap, index, home)
        fig.colorbar(image, ax=ax, label=rf"$f_{index + 1}$ [N]")
        ax.set_title(rf"$f_{index + 1}$ (black: $f_{index + 1}$ = 0)", fontsize=10)
    fig.suptitle(
        "Contact forces of the spatial finger over "
        + r"$\theta_2 \times \theta_6$, "
        + _title(smap, params),
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def plot_stable(smap: StabilityMap, out: Path, params: SphericalFingerParams) -> Path:
    """Write the sign pattern of (f1..f4) and the stable set (all f_i > 0) to ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    count = np.sum(smap.forces > 0.0, axis=-1).astype(float)
    count[~smap.ok] = np.nan
    fig, ax = plt.subplots(figsize=(7.0, 5.0), dpi=120)
    extent = (smap.theta6s[0], smap.theta6s[-1], smap.theta2s[0], smap.theta2s[-1])
    colours = mcolors.ListedColormap(["#3b0f70", "#8c2981", "#de4968", "#fe9f6d", "#2ca02c"])
    image = ax.imshow(
        count,
        origin="lower",
        extent=extent,
        aspect="auto",
        cmap=colours,
        vmin=-0.5,
        vmax=4.5,
        interpolation="nearest",
    )
    for index, style in enumerate(("-", "--", ":", "-.")):
        values = smap.forces[..., index]
        if values.min() < 0.0 < values.max():
            contour = ax.contour(
                smap.theta6s,
                smap.theta2s,
                values,
                levels=[0.0],
                colors="w",
                linestyles=style,
                linewidths=1.2,
            )
            ax.clabel(contour, fmt={0.0: f"f{index + 1}=0"}, fontsize=7)
    home = home_configuration(params)
    ax.plot([home[2]], [home[1]], marker="o", color="w", markersize=5, linestyle="none")
    bar = fig.colorbar(image, ax=ax, ticks=range(5))
    bar.set_label("number of f_i > 0 (4 = stable grasp; white: status not ok)")
    share = float(np.mean(smap.stable))
    ax.set_title(
        f"Stable (all f_i > 0): {100 * share:.1f} % of the grid\n"
        + _title(smap, params)
        + "; zero contours f1 -, f2 --, f3 :, f4 -.",
        fontsize=8,
    )
    ax.set_xlabel(r"$\theta_6$ [rad]")
    ax.set_ylabel(r"$\theta_2$ [rad]")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(
        prog="python -m kinematics.figures",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("figure", choices=("fig11", "forces", "stable"))
    parser.add_argument("--out", type=Path, required=True, help="PNG file to write")
    parser.add_argument(
        "--force",
        type=int,
        default=1,
        choices=(1, 2, 3, 4),
        help="which f_i for fig11 (default 1, as in the paper)",
    )
    parser.add_argument("--n", type=int, default=201, help="grid points per axis")
    parser.add_argument("--theta2", type=float, nargs=2, metavar=("LOW", "HIGH"))
    parser.add_argument("--theta6", type=float, nargs=2, metavar=("LOW", "HIGH"))
    parser.add_argument("--f10", type=float, default=1.0, help="actuator tension, N")
    parser.add_argument("--theta1", type=float, help="rad (default: home, Eq 1)")
    parser.add_argument("--theta7", type=float, help="rad (default: home, Eq 4)")
    args = parser.parse_args(argv)
    if args.n < 2:
        parser.error(f"--n must be >= 2; got {args.n}")
    params = SphericalFingerParams()
    theta2s, theta6s = default_grid(params, args.n)
    if args.theta2:
        theta2s = np.linspace(*args.theta2, args.n)
    if args.theta6:
        theta6s = np.linspace(*args.theta6, args.n)
    smap = stability_map(
        theta2s, theta6s, params, f10=args.f10, theta1=args.theta1, theta7=args.theta7
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.figure == "fig11":
        plot_force(smap, args.force - 1, args.out, params)
    elif args.figure == "forces":
        plot_forces(smap, args.out, params)
    else:
        plot_stable(smap, args.out, params)
    print(f"wrote {args.out} ({args.n} x {args.n} grid; stable share {np.mean(smap.stable):.4f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

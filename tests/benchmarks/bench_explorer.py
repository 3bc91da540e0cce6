"""Benchmark of the Design explorer panel: sweeps as a person sees them, and the page meanwhile.

Run from the repository root::

    python tests/benchmarks/bench_explorer.py            # every default grid, grasp included
    python tests/benchmarks/bench_explorer.py --quick    # no grasp sweep, fewer slider moves

Prints, in one run, with the app serving in this process and one page connected (a websocket
client that receives every message, as a browser tab does):

1. for each measure at its default grid (c2 x a2 over the default ranges): the time from Run to
   the heatmap delivered to the page (the sweep on the page's worker thread, progress, the
   picture), beside the same ``design_sweep`` called directly in this run (the reference), and
   their ratio (the panel's overhead);
2. "Suggest a fix" for c2, a2, b2 (target 0.05): from the button to the suggestion shown;
3. the page's responsiveness: the time to handle one theta2 slider change (the callback:
   validate, recompute, scene and panels), median over N changes with no sweep running and
   while a stable-share sweep runs on the page's worker, and the ratio.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from app.design_explorer import DEFAULT_POINTS  # noqa: E402
from app.design_image import MEASURE_LABELS  # noqa: E402
from app.server import FingervizApp  # noqa: E402
from kinematics.design import design_sweep, field_range  # noqa: E402
from kinematics.grasp import GRASP_CASES  # noqa: E402
from kinematics.hand import HandParams  # noqa: E402
from kinematics.spherical_finger import SphericalFingerParams  # noqa: E402
from tests.conftest import PageClient, free_port  # noqa: E402


def direct(measure: str) -> float:
    p = SphericalFingerParams()
    n = DEFAULT_POINTS[measure]
    xs = np.linspace(*field_range(p, "c2"), n)
    ys = np.linspace(*field_range(p, "a2"), n)
    options = {}
    if measure == "grasp_score":
        options = {"objects": tuple(GRASP_CASES.values()), "hand": HandParams()}
    started = time.perf_counter()
    design_sweep(p, "c2", xs, "a2", ys, measure, **options)
    return time.perf_counter() - started


def in_panel(explorer, measure: str) -> float:
    explorer.measure.value = MEASURE_LABELS[measure]
    started = time.perf_counter()
    explorer.run_sweep()
    assert explorer.wait_idle(600)
    took = time.perf_counter() - started
    assert explorer.picture.sweep.measure == measure and not explorer.picture.sweep.cancelled
    return took


def slider_times(session, count: int) -> list[float]:
    slider = session.hand_panel.sliders["theta2"]
    values = np.round(np.linspace(slider.min + 5.0, slider.max - 5.0, count), 1)
    times = []
    for value in values:
        started = time.perf_counter()
        slider.value = float(value)
        times.append(time.perf_counter() - started)
        time.sleep(0.02)  # a person's drag: a change every 20 ms or so
    return times


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    measures = ["stable_share", "home_margin", "distal_ratio"]
    if not args.quick:
        measures.append("grasp_score")
    app = FingervizApp(port=free_port())
    try:
        with PageClient(app.url):
            (session,) = app.wait_for_sessions(1)
            explorer = session.hand_panel.explorer
            explorer.wait_idle()
            print("1. sweeps of c2 x a2 at the default grids (s)")
            print(f"   {'measure':<14} {'grid':>7} {'in the panel':>13} {'design_sweep':>13} "
                  f"{'ratio':>6}")  # fmt: skip
            for measure in measures:
                n = DEFAULT_POINTS[measure]
                reference = direct(measure)
                seen = in_panel(explorer, measure)
                print(f"   {measure:<14} {f'{n} x {n}':>7} {seen:>13.2f} {reference:>13.2f} "
                      f"{seen / reference:>6.2f}")  # fmt: skip
            explorer.fields_box.value = "c2, a2, b2"
            started = time.perf_counter()
            explorer.suggest()
            assert explorer.wait_idle(600)
            took = time.perf_counter() - started
            result = explorer.suggestion
            print(f"2. suggest a fix (c2, a2, b2; target 0.05): {took:.2f} s, status "
                  f"{result.status}, {result.evaluations} designs")  # fmt: skip
            count = 15 if args.quick else 40
            idle = slider_times(session, count)
            explorer.measure.value = MEASURE_LABELS["stable_share"]
            explorer.x_points.value = explorer.y_points.value = "25"
            explorer.run_sweep()
            busy = slider_times(session, count)
            still = explorer.sweeping
            explorer.cancel_sweep()
            explorer.wait_idle(60)
            a, b = 1e3 * statistics.median(idle), 1e3 * statistics.median(busy)
            print(f"3. theta2 change handled, median of {count}: {a:.1f} ms idle, {b:.1f} ms "
                  f"during a sweep ({b / a:.2f} x); 95th percentile "
                  f"{1e3 * float(np.percentile(idle, 95)):.1f} / "
                  f"{1e3 * float(np.percentile(busy, 95)):.1f} ms"
                  + ("" if still else "  (the sweep ended before the last change)"))  # fmt: skip
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())

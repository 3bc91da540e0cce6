"""Benchmark of the spatial finger's stability core (prints figures).

Run from the repository root::

    /work/venv/bin/python tests/benchmarks/bench_stability.py

Not a test module (pytest does not collect ``bench_*.py``). Timings are the best of several
repeats (the machine's load only ever adds time). Targets, printed as PASS / FAIL:

* one ``contact_forces`` call (the app calls it on every slider move, the grasp closing thousands
  of times): at most 30 times the per-cell time of a 201 x 201 ``stability_map`` measured in the
  same run (a ratio, so that the machine's load cancels), and at most 1 ms;
* a 201 x 201 ``stability_map`` (Figure 11): at most 1 s;
* and, for information, how the map's time grows with the grid size (51 .. 401), and
  ``finger_geometry`` for one pose.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # allow running the script without installing the package
    sys.path.insert(0, str(REPO))

from kinematics.figures import default_grid  # noqa: E402
from kinematics.spherical_finger import (  # noqa: E402
    SphericalFingerParams,
    contact_forces,
    finger_geometry,
    home_configuration,
    stability_map,
)

SEED = 20261213


def best_of(function, repeats: int, number: int, clock=time.perf_counter) -> float:
    """Best mean time (s) of ``number`` calls, over ``repeats`` repeats."""
    best = float("inf")
    for _ in range(repeats):
        start = clock()
        for _ in range(number):
            function()
        best = min(best, (clock() - start) / number)
    return best


def interleaved_ratio(single, grid, rounds: int = 9) -> tuple[float, float]:
    """(one call, one map cell) in CPU seconds of this process, each the best of ``rounds``
    rounds that alternate the two, so that the machine's load (2 shared cores) falls on both."""
    best_single = best_map = float("inf")
    for _ in range(rounds):
        best_single = min(best_single, best_of(single, 1, 200, time.process_time))
        best_map = min(best_map, best_of(grid, 1, 1, time.process_time))
    return best_single, best_map


def main() -> int:
    params = SphericalFingerParams()
    home = home_configuration(params)
    rng = np.random.default_rng(SEED)
    poses = home + rng.uniform(-0.5, 0.5, (200, 4))
    contact_forces(home, params)  # warm the design's cached constants
    failures = 0

    cycle = iter(np.tile(poses, (100, 1)))
    single = best_of(lambda: contact_forces(next(cycle), params), repeats=5, number=200)
    theta2s, theta6s = default_grid(params, 201)
    full = best_of(lambda: stability_map(theta2s, theta6s, params), repeats=3, number=1)
    cycle = iter(np.tile(poses, (1000, 1)))
    cpu_single, cpu_map = interleaved_ratio(
        lambda: contact_forces(next(cycle), params),
        lambda: stability_map(theta2s, theta6s, params),
    )
    per_cell = cpu_map / (theta2s.size * theta6s.size)
    ratio = cpu_single / per_cell
    verdict = "PASS" if single <= 1e-3 else "FAIL"
    failures += verdict == "FAIL"
    print(
        f"contact_forces, one pose:          {1e3 * single:8.3f} ms   (target <= 1 ms)  {verdict}"
    )
    verdict = "PASS" if full <= 1.0 else "FAIL"
    failures += verdict == "FAIL"
    print(f"stability_map, 201 x 201:          {full:8.3f} s    (target <= 1 s)   {verdict}")
    print(
        f"CPU time, interleaved: one call {1e6 * cpu_single:.1f} us, one map cell "
        f"{1e6 * per_cell:.2f} us"
    )
    verdict = "PASS" if ratio <= 30.0 else "FAIL"
    failures += verdict == "FAIL"
    print(f"one call / one map cell:           {ratio:8.1f} x    (target <= 30 x)  {verdict}")
    geometry = best_of(lambda: finger_geometry(home, params), repeats=5, number=100)
    print(f"finger_geometry, one pose:         {1e3 * geometry:8.3f} ms   (for information)")

    print("stability_map vs grid size (n x n):")
    print("     n   cells     time [s]   us per cell")
    for n in (51, 101, 201, 401):
        theta2s, theta6s = default_grid(params, n)
        seconds = best_of(
            lambda t2=theta2s, t6=theta6s: stability_map(t2, t6, params),
            repeats=3 if n <= 201 else 2,
            number=1,
        )
        print(f"  {n:4d}  {n * n:6d}   {seconds:10.4f}   {1e6 * seconds / (n * n):8.2f}")
    print("FAILURES:", failures)
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())

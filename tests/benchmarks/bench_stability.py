"""Benchmark of the spatial finger's stability core (prints figures).

Run from the repository root::

    /work/venv/bin/python tests/benchmarks/bench_stability.py

Not a test module (pytest does not collect ``bench_*.py``). Timings are the best of several
repeats (the machine's load only ever adds time). Targets, printed as PASS / FAIL:

* one ``contact_forces`` call (the app calls it on every slider move): at most 1 ms;
* a 201 x 201 ``stability_map`` (Figure 11): at most 1 s;
* and, for information, how the map's time grows with the grid size (51 .. 401).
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


def best_of(function, repeats: int, number: int) -> float:
    """Best mean time (s) of ``number`` calls, over ``repeats`` repeats."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            function()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def main() -> int:
    params = SphericalFingerParams()
    home = home_configuration(params)
    rng = np.random.default_rng(SEED)
    poses = home + rng.uniform(-0.5, 0.5, (200, 4))
    contact_forces(home, params)  # warm the design's cached constants
    failures = 0

    cycle = iter(np.tile(poses, (100, 1)))
    single = best_of(lambda: contact_forces(next(cycle), params), repeats=5, number=200)
    verdict = "PASS" if single <= 1e-3 else "FAIL"
    failures += verdict == "FAIL"
    print(
        f"contact_forces, one pose:          {1e3 * single:8.3f} ms   (target <= 1 ms)  {verdict}"
    )
    geometry = best_of(lambda: finger_geometry(home, params), repeats=5, number=100)
    print(f"finger_geometry, one pose:         {1e3 * geometry:8.3f} ms   (for information)")

    theta2s, theta6s = default_grid(params, 201)
    full = best_of(lambda: stability_map(theta2s, theta6s, params), repeats=3, number=1)
    verdict = "PASS" if full <= 1.0 else "FAIL"
    failures += verdict == "FAIL"
    print(f"stability_map, 201 x 201:          {full:8.3f} s    (target <= 1 s)   {verdict}")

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

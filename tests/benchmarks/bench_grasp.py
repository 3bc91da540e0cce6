"""Benchmark of the quasi-static grasp (prints figures).

Run from the repository root::

    /work/main/.venv/bin/python tests/benchmarks/bench_grasp.py

Not a test module (pytest does not collect ``bench_*.py``). The machine is shared (2 cores),
so every figure is CPU time of this process (``time.process_time``), and the closings are
interleaved with the reference call of the same run (one ``contact_forces`` call), as in
``bench_stability.py``: the load falls on both. Targets, printed as PASS / FAIL:

* one ``close_finger`` (100 steps) on a sphere: at most 300 ``contact_forces`` calls of the same
  run (median of 5 closings over the best per-call time of the reference);
* one ``close_hand``: at most 1 s (median of 5).

The sphere is the documented "sphere" case's ball, finger 1 closing on it from the spherical
preset with the default f10 = 1 N (its intermediate phalanx touches, the finger plane turns
until crank 1 touches too: an escape from an unstable equilibrium and 40 loaded steps); the
hand is the documented "sphere" case (f10 = 0.2 N), and, for information, the "cylinder" case.
Also printed: the model evaluations (``point_motion``) per closing.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # allow running the script without installing the package
    sys.path.insert(0, str(REPO))

import kinematics.grasp as grasp  # noqa: E402
from kinematics.grasp import close_finger, grasp_case  # noqa: E402
from kinematics.spherical_finger import contact_forces, home_configuration  # noqa: E402

ROUNDS = 5


def cpu(function, number: int = 1) -> float:
    start = time.process_time()
    for _ in range(number):
        function()
    return (time.process_time() - start) / number


def main() -> int:
    home = home_configuration()
    sphere = grasp_case("sphere")
    cylinder = grasp_case("cylinder")

    def finger() -> object:
        return close_finger(sphere.obj, 0, start=sphere.start, steps=100)

    def hand() -> object:
        return sphere.close()

    def hand_cylinder() -> object:
        return cylinder.close()

    contact_forces(home)  # warm the caches
    closing = finger()
    sphere.close()
    reference, fingers, hands, cylinders = [], [], [], []
    for _ in range(ROUNDS):
        reference.append(cpu(lambda: contact_forces(home), 200))
        fingers.append(cpu(finger))
        reference.append(cpu(lambda: contact_forces(home), 200))
        hands.append(cpu(hand))
        cylinders.append(cpu(hand_cylinder))
    call = min(reference)
    one_finger = statistics.median(fingers)
    one_hand = statistics.median(hands)
    ratio = one_finger / call
    failures = 0

    counts = []
    original = grasp._FingerFrame.__init__

    def counting(self, *args):
        original(self, *args)
        counts.append(self)

    grasp._FingerFrame.__init__ = counting
    try:
        counted = finger()
    finally:
        grasp._FingerFrame.__init__ = original
    loaded = int(counted.in_contact.any(axis=1).sum())

    print(f"contact_forces, one call (CPU, best):   {1e3 * call:8.3f} ms")
    print(
        f"close_finger, sphere, 100 steps:        {1e3 * one_finger:8.1f} ms (median of {ROUNDS};"
        f" {len(closing)} rows, {loaded} in contact, {counts[0].evaluations} point_motion calls)"
    )
    verdict = "PASS" if ratio <= 300.0 else "FAIL"
    failures += verdict == "FAIL"
    print(f"  = {ratio:6.0f} contact_forces calls      (target <= 300)  {verdict}")
    verdict = "PASS" if one_hand <= 1.0 else "FAIL"
    failures += verdict == "FAIL"
    print(f"close_hand, sphere case:                {one_hand:8.3f} s  (median of {ROUNDS}; "
          f"target <= 1 s)  {verdict}")  # fmt: skip
    print(f"close_hand, cylinder case:              {statistics.median(cylinders):8.3f} s  "
          "(for information)")  # fmt: skip
    print("FAILURES:", failures)
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())

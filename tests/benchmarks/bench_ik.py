"""Benchmark of the coupled finger's inverse kinematics: speed and accuracy (prints figures).

Run from the repository root::

    /work/venv/bin/python tests/benchmarks/bench_ik.py

Not a test module (no ``test_`` functions; pytest does not collect ``bench_*.py``). Targets are
tip positions of random joint vectors drawn uniformly within the limits of Table I (seeded), so
every one is reachable within the limits. Timings are the best of several repeats of a loop (the
machine's load only ever adds time). Targets the script checks, printed as PASS / FAIL:

* ``solve_ik`` at least 10x faster than ``solve_ik_paper`` per scalar target (same targets);
* ``solve_ik`` batched over 1e5 targets at most 2 us per target;
* ``solve_ik`` tip error at most 1e-9 mm on every target.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # allow running the script without installing the package
    sys.path.insert(0, str(REPO))

from kinematics.coupled_finger import (  # noqa: E402
    CoupledFingerParams,
    coupled_joint_vector,
    forward_kinematics,
    solve_ik,
    solve_ik_paper,
)
from kinematics.status import Status  # noqa: E402

SEED = 20240611
ACCURACY_TARGETS = 10_000
BATCH_TARGETS = 100_000
SCALAR_TARGETS = 300
REPEATS = 5


def random_reachable_targets(params: CoupledFingerParams, n: int, seed: int) -> np.ndarray:
    """``(n, 3)`` mm: tips of joint vectors uniform in q0 x q1 x effective-q2 limits."""
    rng = np.random.default_rng(seed)
    q012 = rng.uniform(
        [params.q0_limits[0], params.q1_limits[0], params.q2_range[0]],
        [params.q0_limits[1], params.q1_limits[1], params.q2_range[1]],
        size=(n, 3),
    )
    return forward_kinematics(coupled_joint_vector(q012, params), params)


def best_time_per_call(function, arguments: list, repeats: int = REPEATS) -> float:
    """Best (over ``repeats``) mean wall time of ``function(argument)`` over ``arguments``, s."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for argument in arguments:
            function(argument)
        best = min(best, (time.perf_counter() - start) / len(arguments))
    return best


def distribution(values: np.ndarray) -> str:
    return (
        f"median {np.median(values):.3g}, 99th percentile {np.percentile(values, 99):.3g}, "
        f"max {np.max(values):.3g} mm"
    )


def main() -> int:
    params = CoupledFingerParams()
    print("Coupled finger IK benchmark: Table I parameters (l4 = 28 mm), limits of Section V")
    print(f"numpy {np.__version__}, Python {sys.version.split()[0]}, seed {SEED}\n")

    targets = random_reachable_targets(params, ACCURACY_TARGETS, SEED)
    scalar_targets = list(targets[:SCALAR_TARGETS])

    # ---- speed -------------------------------------------------------------------------
    exact_scalar = best_time_per_call(lambda p: solve_ik(p, params), scalar_targets)
    paper_scalar = best_time_per_call(
        lambda p: solve_ik_paper(p, params), scalar_targets, repeats=3
    )
    batch = random_reachable_targets(params, BATCH_TARGETS, SEED + 1)
    batch_best = math.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        solve_ik(batch, params)
        batch_best = min(batch_best, time.perf_counter() - start)
    exact_batch = batch_best / BATCH_TARGETS
    ratio = paper_scalar / exact_scalar
    print("Speed (best of repeats, wall time per target)")
    print(f"  solve_ik, one target per call     : {exact_scalar * 1e6:8.2f} us")
    print(f"  solve_ik, batch of {BATCH_TARGETS:,} targets : {exact_batch * 1e6:8.2f} us")
    print(f"  solve_ik_paper, one target per call: {paper_scalar * 1e6:8.2f} us")
    print(f"  ratio paper / exact (scalar, same {SCALAR_TARGETS} targets): {ratio:.1f}x\n")

    # ---- accuracy ----------------------------------------------------------------------
    exact = solve_ik(targets, params)
    paper = solve_ik_paper(targets, params)
    stopped = paper.status != Status.NOT_CONVERGED.value
    q_paper = np.asarray(paper.q_paper)
    false_branch = stopped & ~(
        (q_paper[:, 1] > -math.pi)
        & (q_paper[:, 1] <= math.pi)
        & (q_paper[:, 3] > -math.pi)
        & (q_paper[:, 3] <= math.pi)
    )
    not_converged = ~stopped
    has_iterate = np.isfinite(paper.epsilon)
    epsilon = np.asarray(paper.epsilon)
    print(f"Accuracy over {ACCURACY_TARGETS:,} random reachable targets within the limits")
    print(
        f"  solve_ik       tip error |FK(q) - p|: {distribution(np.asarray(exact.tip_error))};"
        f" ok {np.mean(exact.ok):.2%}"
    )
    print(
        "  solve_ik_paper tip error of its coupled answer (epsilon, Eq 26, last iterate):\n"
        f"                 {distribution(epsilon[has_iterate])}"
        f" (over the {np.sum(has_iterate):,} targets with an iterate)"
    )
    stopped_true = stopped & ~false_branch
    print(f"                 on its true branch only: {distribution(epsilon[stopped_true])}")
    print(f"  solve_ik_paper status ok: {np.mean(paper.ok):.2%}")
    print(f"  solve_ik_paper not converged (1000 iterations): {np.mean(not_converged):.2%}")
    if np.any(not_converged):
        straight = np.degrees(np.asarray(exact.q)[not_converged, 2])
        print(
            f"                 exact q2 of those targets: max {straight.max():.3f} deg"
            f" (all nearly straight fingers: {np.all(straight < 1.0)})"
        )
    print(
        f"  solve_ik_paper false branch (stopped with q1 or q3 outside (-180, 180] deg):"
        f" {np.mean(false_branch):.2%}"
    )
    if np.any(false_branch):
        print(f"                 their epsilon: {distribution(epsilon[false_branch])}")
    failed_or_far = not_converged | false_branch | (has_iterate & (epsilon > 1.0))
    print(
        f"  solve_ik_paper errs by more than 1 mm: {np.mean(has_iterate & (epsilon > 1.0)):.2%};"
        f" fails or errs > 1 mm: {np.mean(failed_or_far):.2%}"
    )
    print(f"  mean iterations of the paper's method: {np.mean(paper.iterations):.1f}\n")

    checks = [
        (f"solve_ik >= 10x faster than solve_ik_paper per scalar target ({ratio:.1f}x)",
         ratio >= 10.0),
        (f"solve_ik batched <= 2 us per target ({exact_batch * 1e6:.2f} us)",
         exact_batch <= 2e-6),
        (f"solve_ik tip error <= 1e-9 mm everywhere (max {np.max(exact.tip_error):.2g} mm)",
         bool(np.max(exact.tip_error) <= 1e-9 and np.all(exact.ok))),
    ]  # fmt: skip
    for label, passed in checks:
        print(f"  {'PASS' if passed else 'FAIL'}  {label}")
    return 0 if all(passed for _, passed in checks) else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the interference check (kinematics.interference) and the IK that uses it.

Run from the repository root::

    /work/main/.venv/bin/python tests/benchmarks/bench_interference.py

Not a test module (pytest does not collect ``bench_*.py``). Prints the wall time per pose of
``hand_interference`` and ``finger_interference`` for 1 pose per call and for 10^4 poses in one
call, beside the engine calls they are built on (``hand_pose`` for the three fingers,
``finger_geometry`` for one), measured in the same run, with their ratios; then
``pose_interference`` on an already computed hand pose (what the app pays per change), and the
fingertip IK with and without the interference check. Timings are the best of several repeats
(the machine's load only ever adds time). Poses are random within the joint stops of
``HandParams()`` (seeded).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from kinematics.hand import (  # noqa: E402
    GRASP_NAMES,
    HandParams,
    grasp_configuration,
    hand_pose,
    solve_fingertip_ik,
)
from kinematics.interference import (  # noqa: E402
    finger_interference,
    hand_interference,
    pose_interference,
)
from kinematics.spherical_finger import finger_geometry, home_configuration  # noqa: E402

SEED = 20261213
BATCH = 10_000
SINGLE = 200
REPEATS = 5
IK_TARGETS = 100


def best_per_pose(function, arguments: list, poses_per_call: int, repeats: int = REPEATS):
    """Best (over repeats) wall time per pose of ``function(argument)`` over ``arguments``, s."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for argument in arguments:
            function(argument)
        best = min(best, (time.perf_counter() - start) / (len(arguments) * poses_per_call))
    return best


def boundary(free, lo: float, hi: float) -> float:
    """Bisection: the last value (deg) from ``lo`` (free) towards ``hi`` (not) that is free."""
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if free(mid) else (lo, mid)
    return lo


def findings(hand: HandParams) -> None:
    """The issue's cases, the boundaries behind the stops, and how much of the box interferes."""
    home = home_configuration(hand.finger)
    deg = math.pi / 180.0

    def finger_at(**joints: float) -> np.ndarray:
        q = home.copy()
        for k, name in enumerate(("theta1", "theta2", "theta6", "theta7")):
            if name in joints:
                q[k] = joints[name] * deg
        return q

    print("Findings (HandParams())")
    for label, q in (
        ("theta1 = -100 deg", finger_at(theta1=-100.0)),
        ("theta6 = 315 deg", finger_at(theta6=315.0)),
    ):
        pairs = finger_interference(q, hand).pairs
        print(f"  {label}: " + "; ".join(p.description for p in pairs))

    def all_at(theta6: float) -> np.ndarray:
        return np.tile(finger_at(theta6=theta6), (3, 1))

    onset = boundary(lambda t: bool(hand_interference(all_at(t), hand).ok), 150.0, 200.0)
    print(f"  all fingers at the same theta6: free up to {onset:.2f} deg")
    for t in (195.0, 200.0, 205.0, 210.0, 213.0, 225.9):
        print(f"    theta6 = {t:g} deg: {hand_interference(all_at(t), hand).reason}")
    for name in GRASP_NAMES:
        base = grasp_configuration(name, hand)
        result = hand_interference(base, hand)
        print(f"  preset {name}: {result.status}, clearance {float(result.clearance):.3f} mm")

        def closed(d: float, base: np.ndarray = base) -> bool:
            q = base.copy()
            q[:, 0] += d * deg
            return bool(hand_interference(q, hand).ok)

        print(
            f"    all fingers closing theta1 from it: free up to +{boundary(closed, 0, 60):.2f} deg"
        )

    def alone(**joints: float) -> bool:
        return bool(finger_interference(finger_at(**joints), hand).ok)

    h1 = home[0] / deg
    print(
        "  straight finger alone: theta1 free from home "
        f"-{h1 - boundary(lambda d: alone(theta1=d), h1, h1 - 10.0):.3f} to "
        f"+{boundary(lambda d: alone(theta1=d), h1, h1 + 95.0) - h1:.2f} deg; theta2 free in "
        f"({boundary(lambda d: alone(theta2=d), -150.0, -175.0):.2f}, "
        f"{boundary(lambda d: alone(theta2=d), -40.0, -20.0):.2f}) deg"
    )
    limits = hand.joint_limits
    axes = [np.linspace(lo, hi, 9) for lo, hi in limits]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)
    share = np.asarray(finger_interference(grid, hand).ok)
    at_home = np.isclose(grid[:, 0], limits[0, 0])
    print(
        f"  a 9^4 grid of the stops' box: one finger interferes at {np.mean(~share):.1%} of "
        f"the poses ({np.mean(~share[at_home]):.1%} at theta1 home)\n"
    )


def main() -> int:
    hand = HandParams()
    limits = hand.joint_limits
    rng = np.random.default_rng(SEED)
    q_hand = rng.uniform(limits[:, 0], limits[:, 1], size=(BATCH, 3, 4))
    q_finger = q_hand[:, 0]
    print("Interference benchmark: HandParams(), poses uniform within the joint stops")
    print(f"numpy {np.__version__}, Python {sys.version.split()[0]}, seed {SEED}\n")
    hand_interference(q_hand[:2], hand)  # build the cached pair plans
    finger_interference(q_finger[:2], hand)
    findings(hand)

    singles_hand = list(q_hand[:SINGLE])
    singles_finger = list(q_finger[:SINGLE])
    poses = [hand_pose(q, hand) for q in singles_hand[:50]]
    measured = {
        "hand1": (
            "hand_interference, 1 pose per call",
            best_per_pose(lambda q: hand_interference(q, hand), singles_hand, 1),
        ),
        "pose1": (
            "  hand_pose (its engine call), 1 pose",
            best_per_pose(lambda q: hand_pose(q, hand), singles_hand, 1),
        ),
        "handN": (
            f"hand_interference, {BATCH:,} poses in one call",
            best_per_pose(lambda q: hand_interference(q, hand), [q_hand], BATCH, repeats=3),
        ),
        "poseN": (
            f"  hand_pose, {BATCH:,} poses",
            best_per_pose(lambda q: hand_pose(q, hand), [q_hand], BATCH, repeats=3),
        ),
        "finger1": (
            "finger_interference, 1 pose per call",
            best_per_pose(lambda q: finger_interference(q, hand), singles_finger, 1),
        ),
        "geometry1": (
            "  finger_geometry, 1 pose",
            best_per_pose(lambda q: finger_geometry(q, hand.finger), singles_finger, 1),
        ),
        "fingerN": (
            f"finger_interference, {BATCH:,} poses in one call",
            best_per_pose(lambda q: finger_interference(q, hand), [q_finger], BATCH, repeats=3),
        ),
        "geometryN": (
            f"  finger_geometry, {BATCH:,} poses",
            best_per_pose(lambda q: finger_geometry(q, hand.finger), [q_finger], BATCH, 3),
        ),
        "computed1": (
            "pose_interference of a computed hand_pose, 1 pose",
            best_per_pose(lambda pose: pose_interference(pose, hand), poses, 1),
        ),
    }
    print("Wall time per pose (best of repeats)")
    for label, seconds in measured.values():
        print(f"  {label:<52s} {seconds * 1e6:10.1f} us")

    def ratio(a: str, b: str) -> float:
        return measured[a][1] / measured[b][1]

    print("\nRatios, same run")
    print(f"  hand_interference / hand_pose, 1 pose: {ratio('hand1', 'pose1'):.2f}")
    print(f"  hand_interference / hand_pose, {BATCH:,} poses: {ratio('handN', 'poseN'):.2f}")
    print(f"  finger_interference / finger_geometry, 1 pose: {ratio('finger1', 'geometry1'):.2f}")
    print(
        f"  finger_interference / finger_geometry, {BATCH:,} poses: "
        f"{ratio('fingerN', 'geometryN'):.2f}"
    )
    batch = hand_interference(q_hand, hand)
    print(
        f"\n  of the {BATCH:,} random hand postures within the stops, "
        f"{np.mean(batch.status == 'interference'):.1%} interfere; of the single fingers, "
        f"{np.mean(finger_interference(q_finger, hand).status == 'interference'):.1%}"
    )

    # ---- the IK with and without the check --------------------------------------------
    tips = hand_pose(q_hand[:IK_TARGETS], hand).fingertips[:, 0]
    starts = q_hand[:IK_TARGETS, 0]
    print(f"\nFingertip IK, finger 1, {IK_TARGETS} fingertips of random poses (theta1 kept)")
    for avoid in (False, True):
        times_ms, statuses = [], []
        for tip, start in zip(tips, starts, strict=True):
            begin = time.perf_counter()
            result = solve_fingertip_ik(tip, hand, initial=start, avoid_interference=avoid)
            times_ms.append((time.perf_counter() - begin) * 1e3)
            statuses.append(result.status)
        times_ms, statuses = np.array(times_ms), np.array(statuses)
        for status in np.unique(statuses):
            chosen = times_ms[statuses == status]
            print(
                f"  avoid_interference={avoid!s:<5s} {status:<13s} {chosen.size:4d} targets: "
                f"median {np.median(chosen):6.2f} ms, 95th percentile "
                f"{np.percentile(chosen, 95):6.2f} ms"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Figures of the hand's MJCF export (prints them): residuals, the pulling simulation, timings.

Run from the repository root::

    .venv/bin/python tests/benchmarks/bench_export.py

Not a test module (pytest does not collect ``bench_*.py``); the checks with thresholds are in
``tests/test_export.py``, whose helpers this script reuses. Printed:

* over 100 random poses (theta2, theta6, theta7 within ``HandParams.joint_limits``, theta1 within
  home +- 30 deg): the largest equality residual at qpos0, connect-site gap, fingertip and
  contact-site distance to ``hand_pose`` (m) and named-joint error (rad);
* three pulling simulations (gravity off): the loop residuals while moving and at rest, and
  MuJoCo's rest pose beside the quasi-static equilibrium of the project's model;
* the time to export and compile the hand, and MuJoCo steps per second, beside one
  ``hand_pose`` call measured in the same run (the ratio is the figure that travels).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
for path in (REPO, REPO / "tests"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

import mujoco  # noqa: E402
import test_export as t  # noqa: E402

from kinematics.export import HandModelSettings, hand_mjcf  # noqa: E402
from kinematics.spherical_finger import actuator_length, actuator_torques  # noqa: E402

SEED = 2024


def residuals_at_qpos0(count: int = 100) -> None:
    rng = np.random.default_rng(SEED)
    worst: dict[str, float] = {}
    done = 0
    while done < count:
        q = t._random_q(rng)
        if not np.all(t.hand_pose(q, t.HAND).ok):
            continue
        model, data = t._compile(hand_mjcf(t.HAND, q))
        for key, value in t._check_pose(model, data, q).items():
            worst[key] = max(worst.get(key, 0.0), value)
        done += 1
    print(f"qpos0 over {count} random poses (largest):")
    for key, value in worst.items():
        unit = "rad" if key == "angles" else "m"
        print(f"  {key:9s} {value:.2g} {unit}")


def pulling() -> None:
    stroke = t._stroke_mm()
    gradient, hessian = t._gradient_d0(t.HOME), t._hessian_d0(t.HOME)
    f10 = min(0.04 * 10.0 / abs(gradient[0]), 0.5 * 10.0 / abs(hessian[0, 0]))  # as the test
    cases = (
        (f"servo, stroke {stroke:.4f} mm, springs 10 N mm/rad on all four", (10, 10, 10, 10),
         "position", stroke * 1e-3),
        (f"force, f10 = {f10:.4f} N, springs 10 N mm/rad on all four", (10, 10, 10, 10), "force",
         f10),
        (f"servo, stroke {stroke:.4f} mm, default springs (0, 10, 10, 10)", (0, 10, 10, 10),
         "position", stroke * 1e-3),
    )  # fmt: skip
    home = t.HOME
    for label, stiffness, actuator, control in cases:
        settings = HandModelSettings(spring_stiffness=stiffness)
        model, data = t._compile(hand_mjcf(actuator=actuator, settings=settings))
        start = time.perf_counter()
        run = t._simulate(model, data, control=control)
        wall = time.perf_counter() - start
        k = np.array(stiffness, dtype=float)
        q = run["q"][0]
        if actuator == "force":
            expected = t._newton(
                lambda x, k=k, f=control: (
                    k * (x - home) - actuator_torques(x, t.HAND.finger, f10=f)
                ),
                home,
            )
        elif k[0] > 0.0:
            expected = t._quasi_static_at_d0(k, home, actuator_length(q, t.HAND.finger))
        else:
            expected = None
        print(f"{label}:")
        print(
            f"  at rest after {run['time']:.2f} s simulated ({wall:.2f} s wall); loop residuals "
            f"max {run['worst']:.3g} m while moving, {run['final']:.3g} m at rest; d0 "
            f"{actuator_length(home, t.HAND.finger):.4f} -> {run['d0'][0]:.4f} mm"
        )
        print(f"  MuJoCo dq, finger 1 (deg):       {np.degrees(q - home).round(5)}")
        if expected is not None:
            error = np.abs(q - expected).max() / np.abs(expected - home).max()
            print(f"  quasi-static dq (deg):           {np.degrees(expected - home).round(5)}")
            print(f"  largest difference / largest dq: {error:.2g}")


def timings() -> None:
    q = t.grasp_configuration("neutral", t.HAND)
    start = time.perf_counter()
    for _ in range(20):
        t.hand_pose(q, t.HAND)
    pose_s = (time.perf_counter() - start) / 20
    start = time.perf_counter()
    for _ in range(5):
        xml = hand_mjcf()
    export_s = (time.perf_counter() - start) / 5
    start = time.perf_counter()
    for _ in range(5):
        model = mujoco.MjModel.from_xml_string(xml)
    compile_s = (time.perf_counter() - start) / 5
    data = mujoco.MjData(model)
    start = time.perf_counter()
    steps = 5000
    for _ in range(steps):
        mujoco.mj_step(model, data)
    step_s = (time.perf_counter() - start) / steps
    print(
        f"hand_pose {pose_s * 1e3:.2f} ms; hand_mjcf {export_s * 1e3:.1f} ms "
        f"({export_s / pose_s:.0f} x hand_pose); MuJoCo compile {compile_s * 1e3:.1f} ms; "
        f"mj_step {step_s * 1e6:.0f} us ({model.nv} dof, {model.neq} connects): "
        f"{model.opt.timestep / step_s:.2f} x real time"
    )


if __name__ == "__main__":
    residuals_at_qpos0()
    pulling()
    timings()

"""Benchmark of the design explorer (prints figures; issue 9).

Run from the repository root::

    /work/main/.venv/bin/python tests/benchmarks/bench_design.py

Not a test module (pytest does not collect ``bench_*.py``). CPU time of this process
(``time.process_time``), the work items interleaved over rounds and the best round of each kept,
as ``bench_stability.py`` does: the machine has 2 shared cores, and load only ever adds time.
Targets, printed as PASS / FAIL:

* a 21 x 21 ``design_sweep`` of ``stable_share`` (n = 41; c2 x a2 over their default ranges,
  +- 50 %, the app's default fields) at most 1.5 times the time of 441 stability maps of 41 x 41
  measured in the same run (one map of a prebuilt model, timed 21 times per round), and under
  15 s (CPU and wall);
* one ``suggest_design`` (Table 1, fields c2, a2, b2, home_margin >= 0.05) under 5 s.

Then the findings the README quotes: the suggested design for Table 1 and what it costs
elsewhere (stable share over theta7, actuator and transmission at home, assembly ranges).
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

from kinematics.design import (  # noqa: E402
    FIELD_KINDS,
    design_sweep,
    distal_ratio,
    field_range,
    grasp_score,
    home_margin,
    stable_share,
    suggest_design,
)
from kinematics.figures import default_grid  # noqa: E402
from kinematics.hand import GRASP_NAMES, HandParams, grasp_configuration  # noqa: E402
from kinematics.interference import hand_interference  # noqa: E402
from kinematics.spherical_finger import (  # noqa: E402
    SphericalFingerParams,
    assembly_range,
    contact_forces,
    finger_model,
)

ROUNDS = 5
MAPS_PER_ROUND = 21
TARGET = 0.05
FIELDS = ("c2", "a2", "b2")


def timed(function):
    """(result, CPU seconds, wall seconds) of one call."""
    cpu, wall = time.process_time(), time.perf_counter()
    result = function()
    return result, time.process_time() - cpu, time.perf_counter() - wall


def main() -> int:
    params = SphericalFingerParams()
    model = finger_model(params)
    theta2s, theta6s = default_grid(params, 41)
    xs = np.linspace(*field_range(params, "c2"), 21)
    ys = np.linspace(*field_range(params, "a2"), 21)
    model.stability_map(theta2s, theta6s)  # warm up
    suggest_design(params, ("c2",))

    best_map = best_sweep = best_sweep_wall = best_suggest = best_suggest_wall = math.inf
    sweep = suggestion = None
    for _ in range(ROUNDS):
        _, cpu, _ = timed(
            lambda: [model.stability_map(theta2s, theta6s) for _ in range(MAPS_PER_ROUND)]
        )
        best_map = min(best_map, cpu / MAPS_PER_ROUND)
        sweep, cpu, wall = timed(
            lambda: design_sweep(params, "c2", xs, "a2", ys, "stable_share", n=41)
        )
        best_sweep, best_sweep_wall = min(best_sweep, cpu), min(best_sweep_wall, wall)
        suggestion, cpu, wall = timed(lambda: suggest_design(params, FIELDS, "home_margin", TARGET))
        best_suggest, best_suggest_wall = min(best_suggest, cpu), min(best_suggest_wall, wall)

    failures = 0
    reference = 441 * best_map
    ratio = best_sweep / reference
    print(f"one 41 x 41 stability_map (CPU):        {1e3 * best_map:8.2f} ms")
    print(f"441 maps (reference):                   {reference:8.2f} s")
    print(
        f"21 x 21 design_sweep, stable_share:     {best_sweep:8.2f} s CPU, "
        f"{best_sweep_wall:.2f} s wall ({int(sweep.ok.sum())} of 441 designs valid)"
    )
    verdict = "PASS" if ratio <= 1.5 else "FAIL"
    failures += verdict == "FAIL"
    print(f"sweep / 441 maps:                       {ratio:8.3f} x  (target <= 1.5 x)  {verdict}")
    verdict = "PASS" if max(best_sweep, best_sweep_wall) < 15.0 else "FAIL"
    failures += verdict == "FAIL"
    print(f"sweep under 15 s (CPU and wall):        {verdict}")
    verdict = "PASS" if max(best_suggest, best_suggest_wall) < 5.0 else "FAIL"
    failures += verdict == "FAIL"
    print(
        f"suggest_design (c2, a2, b2) >= {TARGET}:    {best_suggest:8.3f} s CPU, "
        f"{best_suggest_wall:.3f} s wall, {suggestion.evaluations} designs  "
        f"(target < 5 s)  {verdict}"
    )
    findings(params, suggestion, sweep)
    print("FAILURES:", failures)
    return 1 if failures else 0


def _describe(p: SphericalFingerParams, label: str) -> None:
    m = finger_model(p)
    home = m.home
    f = contact_forces(home, p)
    rho, bound = distal_ratio(p)
    t = f.transmission
    print(f"  {label}:")
    print(f"    f at home (N per N of f10): {np.array2string(f.f, precision=4)}  "
          f"min {home_margin(p):.4f}; rho {rho:.4f}, bound k4/J43 {bound:.4f}")  # fmt: skip
    print(f"    d0 {float(f.d0):.2f} mm, dd0/dtheta1 {float(f.d0_gradient[0]):.3f} mm/rad; "
          f"angles: actuator from dead centre {math.degrees(float(t.actuator_dead_centre)):.2f}, "
          f"five-bar {math.degrees(float(t.five_bar)):.2f}, "
          f"RSSR {math.degrees(float(t.rssr)):.2f} deg")  # fmt: skip
    share = stable_share(p, n=201)
    smap = m.stability_map(*default_grid(p, 201))
    print(f"    stable share of the Figure 11 slice (201 x 201): {100 * share:.2f} % "
          f"({100 * smap.ok.mean():.1f} % of it ok)")  # fmt: skip
    shares = []
    for deg in range(0, 181, 10):
        shares.append(f"{deg}:{100 * stable_share(p, theta7=math.radians(deg), n=101):.1f}")
    print(f"    stable share (%) at theta7 (deg), 101 x 101: {' '.join(shares)}")
    hand = HandParams(finger=p)
    for name in GRASP_NAMES[1:]:
        q = grasp_configuration(name, hand)
        clearance = float(hand_interference(q, hand).clearance)
        forces = contact_forces(q[1], p)
        print(f"    {name} preset: finger 2 f = {np.array2string(forces.f, precision=4)} "
              f"({forces.status}); hand clearance {clearance:.2f} mm")  # fmt: skip
    r = assembly_range(p)
    ranges = ", ".join(
        f"{n} ({math.degrees(a):.2f}, {math.degrees(b):.2f})"
        for n, (a, b) in zip(("theta1", "theta2", "theta6", "theta7"),
                             (r.theta1, r.theta2, r.theta6, r.theta7), strict=True)
    )  # fmt: skip
    print(f"    assembly ranges (deg): {ranges}")


def findings(params, suggestion, sweep) -> None:
    print("\nFindings")
    print(f"  suggestion: {suggestion.status}: {suggestion.reason}")
    for name, (old, new) in suggestion.changes.items():
        print(f"    {name}: {old:.3f} -> {new:.3f} mm ({100 * (new - old) / old:+.1f} %)")
    _describe(params, "Table 1")
    _describe(suggestion.params, "suggested")
    iy, ix = sweep.best()
    print(f"  best cell of the c2 x a2 sweep: c2 {sweep.x_values[ix]:.2f}, a2 "
          f"{sweep.y_values[iy]:.2f} mm: stable share {100 * sweep.values[iy, ix]:.2f} %; "
          f"{int((sweep.values > 0).sum())} of 441 cells hold somewhere")  # fmt: skip
    impossible = suggest_design(params, FIELDS, "home_margin", 1.0)
    print(f"  target 1.0: {impossible.status}: {impossible.reason}")
    grasp_findings(params, suggestion.params)
    print("  one field at a time, home_margin >= 0.05 within the default ranges:")
    for name, kind in FIELD_KINDS.items():
        if kind == "category":
            continue
        one = suggest_design(params, (name,), "home_margin", TARGET)
        change = ", ".join(f"{n} {a:.4g} -> {b:.4g}" for n, (a, b) in one.changes.items())
        print(f"    {name:13s} {one.status:12s} best {one.value:8.4f}  {change}")
    share = suggest_design(params, FIELDS, "stable_share", TARGET)
    print(
        f"  stable_share >= {TARGET} over {FIELDS}: {share.status}: {share.reason} "
        f"({share.evaluations} designs)"
    )
    cylindrical = grasp_configuration("cylindrical", HandParams(finger=params))[1]
    for fields in (FIELDS, (*FIELDS, "lever_angle"), (*FIELDS, "a1", "b1", "c1")):
        at = suggest_design(params, fields, "home_margin", TARGET, q=cylindrical)
        print(f"  at finger 2's cylindrical pose over {fields}: {at.status}: {at.reason}")


def grasp_findings(params, suggested) -> None:
    """Grasp score on issue 8's documented cases (kinematics.grasp.GRASP_CASES)."""
    from kinematics.grasp import GRASP_CASES, close_hand

    cases = tuple(GRASP_CASES.values())
    for label, p in (("Table 1", params), ("suggested", suggested)):
        (score, cpu, wall) = timed(lambda p=p: grasp_score(p, cases))
        print(f"  grasp score of {label} on {tuple(GRASP_CASES)}: {score:.3f} "
              f"({cpu:.2f} s CPU, {wall:.2f} s wall)")  # fmt: skip
        hand = HandParams(finger=p)
        for name, case in GRASP_CASES.items():
            g = close_hand(case.obj, hand=hand, start=case.start, f10=case.f10)
            ejected = [c.ejections for c in g.fingers]
            print(f"    {name}: held {g.held}, epsilon {g.epsilon:.4g}, {g.status}; ejections "
                  f"{ejected}; {g.reason[:160]}")  # fmt: skip
    xs = np.linspace(*field_range(params, "c2"), 5)
    ys = np.linspace(*field_range(params, "a2"), 5)
    sweep, cpu, wall = timed(
        lambda: design_sweep(params, "c2", xs, "a2", ys, "grasp_score", objects=cases)
    )
    print(f"  grasp_score sweep c2 x a2, 5 x 5 ({cpu:.1f} s CPU, {wall:.1f} s wall, "
          f"{wall / 25:.2f} s per design): rows a2 = {np.round(ys, 2).tolist()}, "
          f"columns c2 = {np.round(xs, 2).tolist()}")  # fmt: skip
    for iy in range(ys.size):
        row = " ".join(
            f"{v:5.2f}" if ok else "  -  "
            for v, ok in zip(sweep.values[iy], sweep.ok[iy], strict=True)
        )
        print(f"    {row}")
    bad = {str(r) for r in sweep.reasons[~sweep.ok]}
    if bad:
        print(f"    not ok: {sorted(bad)[:3]}")


if __name__ == "__main__":
    raise SystemExit(main())

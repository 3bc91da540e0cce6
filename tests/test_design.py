"""The design explorer (issue 9): measures, sweeps, suggestions.

Every expected value is recomputed independently of ``kinematics.design``: designs are built
with ``SphericalFingerParams(...)`` directly, the slice from its definition (Figure 11's ranges),
the forces with ``contact_forces`` / ``stability_map`` of the public API, rho from central
differences of the public psi5 passive angle. Nothing here is a number the code printed.
"""

from __future__ import annotations

import math
import threading
from dataclasses import fields, replace

import numpy as np
import pytest

from kinematics import design as dz
from kinematics import spherical_finger_params as sfp
from kinematics.design import (
    CANCELLED,
    FIELD_KINDS,
    design_sweep,
    distal_ratio,
    field_range,
    home_margin,
    stable_share,
    suggest_design,
    verdict,
)
from kinematics.spherical_finger import (
    SphericalFingerParams,
    contact_forces,
    finger_geometry,
    home_configuration,
    stability_map,
)
from kinematics.status import Status

P = SphericalFingerParams()
TARGET = 0.05


def _slice(params: SphericalFingerParams, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Figure 11's ranges, written out again: theta2 in (-pi, 0) less 0.01 rad at each end,
    theta6 = home +- pi/2."""
    home = home_configuration(params)
    return (
        np.linspace(-math.pi + 0.01, -0.01, n),
        np.linspace(home[2] - math.pi / 2.0, home[2] + math.pi / 2.0, n),
    )


def _central(function, q: np.ndarray, joint: int, step: float = 1e-6) -> np.ndarray:
    dq = np.zeros(4)
    dq[joint] = step
    return (function(q + dq) - function(q - dq)) / (2.0 * step)


def _rho_by_differences(params: SphericalFingerParams, q: np.ndarray) -> np.ndarray:
    def psi5(x: np.ndarray) -> np.ndarray:
        return finger_geometry(x, params).passive_angles["psi5"]

    return _central(psi5, q, 3) / _central(psi5, q, 2)


def _random_cells(sweep, count: int, seed: int) -> list[tuple[int, int]]:
    rng = np.random.default_rng(seed)
    ny, nx = sweep.values.shape
    picks = rng.choice(ny * nx, size=min(count, ny * nx), replace=False)
    return [(int(i) // nx, int(i) % nx) for i in picks]


# ------------------------------------------------------------------------------ fields
def test_every_field_of_the_design_can_be_explored() -> None:
    assert set(FIELD_KINDS) == {f.name for f in fields(SphericalFingerParams)}
    for name, kind in FIELD_KINDS.items():
        if kind == "category":
            continue
        low, high = field_range(P, name)
        value = getattr(P, name)
        assert low <= value <= high, name
        assert high > low, name


def test_default_ranges_are_the_documented_ones() -> None:
    assert field_range(P, "c2") == pytest.approx((8.0, 24.0))
    assert field_range(P, "b2") == pytest.approx((29.0, 87.0))
    assert field_range(P, "k4") == pytest.approx((9.5, 28.5))  # +-50 %, within [0, l3 = 38]
    assert field_range(P, "q3") == pytest.approx((-20.5, 20.5))  # 0: +- l2 / 2
    assert field_range(P, "rocker_angle") == pytest.approx((-math.pi / 4, math.pi / 4))
    assert field_range(P, "delta7") == pytest.approx((math.pi / 4, 3 * math.pi / 4))


# ----------------------------------------------------------------------------- measures
def test_the_measures_of_table_1() -> None:
    """The issue's finding: Table 1 never holds on the slice; at home f3 < 0 < f4 because rho
    = 0.5227 (the notes' |Gamma5/Theta7|) exceeds k4 / (k4 + l2) = 19/60."""
    assert stable_share(P) == 0.0
    f = contact_forces(home_configuration(P), P).f
    assert home_margin(P) == pytest.approx(float(f.min()), abs=1e-15)
    assert home_margin(P) < 0.0
    rho, bound = distal_ratio(P)
    assert bound == pytest.approx(19.0 / 60.0, abs=1e-15)
    assert rho == pytest.approx(0.5227, abs=5e-5)
    assert not distal_ratio(P).same_sign
    assert "rho = 0.5227" in verdict(P) and "outside" in verdict(P)


def test_stable_share_counts_stable_poses_from_contact_forces() -> None:
    """Recount the share from contact_forces over the slice's poses (not from stability_map),
    for a design that holds on part of the slice."""
    design = SphericalFingerParams(c2=12.0, a2=46.0, b2=50.0)
    n = 31
    t2, t6 = _slice(design, n)
    home = home_configuration(design)
    q = np.stack(np.broadcast_arrays(home[0], t2[:, None], t6[None, :], home[3]), axis=-1)
    r = contact_forces(q, design)
    expected = np.count_nonzero(r.ok & np.all(r.f > 0.0, axis=-1)) / n**2
    assert 0.0 < expected < 1.0
    assert stable_share(design, n=n) == expected
    # at another theta7 (an absolute angle), likewise
    q7 = q.copy()
    q7[..., 3] = 2.8
    r7 = contact_forces(q7, design)
    assert stable_share(design, theta7=2.8, n=n) == (
        np.count_nonzero(r7.ok & np.all(r7.f > 0.0, axis=-1)) / n**2
    )


def test_home_margin_at_a_pose_and_a_batch() -> None:
    rng = np.random.default_rng(3)
    q = home_configuration(P) + rng.uniform(-0.4, 0.4, (50, 4))
    r = contact_forces(q, P)
    expected = np.where(r.ok, r.f.min(axis=-1), 0.0)
    np.testing.assert_array_equal(home_margin(P, q), expected)
    assert home_margin(P, q[7]) == pytest.approx(float(expected[7]), abs=1e-12)


@pytest.mark.parametrize(
    "changes",
    [{}, {"p8_side": "palmar"}, {"rssr_assembly": "crossed"}, {"c2": 12.0, "a2": 46.0, "b2": 50.0}],
)
def test_distal_ratio_is_the_ratio_of_psi5_derivatives(changes) -> None:
    """rho against central differences of the public psi5 on random poses; bound from Eq 8
    with theta7 of each pose; J's entries that the band rests on from contact_jacobian."""
    params = replace(P, **changes)
    rng = np.random.default_rng(11)
    q = home_configuration(params) + rng.uniform(-0.6, 0.6, (200, 4))
    r = distal_ratio(params, q)
    closes = r.defined
    assert closes.sum() > 150
    expected = _rho_by_differences(params, q)
    np.testing.assert_allclose(r.rho[closes], expected[closes], rtol=1e-6, atol=1e-7)
    j43 = params.k4 - params.l2 * np.cos(params.delta7 + q[:, 3])
    np.testing.assert_allclose(r.bound, params.k4 / j43, rtol=1e-14)
    forces = contact_forces(q, params)
    np.testing.assert_allclose(forces.jacobian[forces.ok, 3, 2], j43[forces.ok], atol=1e-9)


def test_distal_ratio_predicts_the_sign_of_f3_f4() -> None:
    """On random poses of a design whose band edge runs through them (both signs occur), the
    sign of f3 f4 from contact_forces is the one rho predicts."""
    params = SphericalFingerParams(c2=13.5, a2=43.5, b2=50.0)
    rng = np.random.default_rng(12)
    q = home_configuration(params) + rng.uniform(-0.8, 0.8, (600, 4))
    forces = contact_forces(q, params)
    r = distal_ratio(params, q)
    ok = forces.ok
    same = forces.f[:, 2] * forces.f[:, 3] > 0.0
    assert ok.sum() > 400
    assert 0.1 < same[ok].mean() < 0.9  # both signs are present: the check can fail
    np.testing.assert_array_equal(r.same_sign[ok], same[ok])
    # and by the rho of central differences, with the band written out (J43 > 0 here)
    rho = _rho_by_differences(params, q)
    j43 = params.k4 - params.l2 * np.cos(params.delta7 + q[:, 3])
    band = (rho > 0.0) & (rho < params.k4 / j43)
    firm = ok & (j43 > 0.0) & (np.abs(rho * (params.k4 - rho * j43)) > 1e-6)
    np.testing.assert_array_equal(band[firm], same[firm])


# ------------------------------------------------------------------------------- sweeps
def test_a_stable_share_sweep_equals_the_maps_of_its_designs() -> None:
    xs = np.array([10.0, 12.0, 14.0, 16.0])
    ys = np.array([38.0, 44.0, 50.0])
    sweep = design_sweep(P, "c2", xs, "a2", ys, "stable_share", n=21)
    assert sweep.values.shape == sweep.ok.shape == sweep.reasons.shape == (3, 4)
    assert sweep.status == "ok" and sweep.done == sweep.total == 12
    assert np.any(sweep.values > 0.0)
    for iy, ix in _random_cells(sweep, 6, seed=1):
        design = SphericalFingerParams(c2=float(xs[ix]), a2=float(ys[iy]))
        t2, t6 = _slice(design, 21)
        expected = stability_map(t2, t6, design).stable.mean()
        assert sweep.ok[iy, ix]
        assert sweep.values[iy, ix] == expected
    iy, ix = sweep.best()
    assert sweep.values[iy, ix] == sweep.values.max()
    assert sweep.design(iy, ix) == SphericalFingerParams(c2=float(xs[ix]), a2=float(ys[iy]))


def test_a_home_margin_sweep_with_invalid_designs() -> None:
    """b2 = 200 mm is far too long for the RSSR to close at home: those cells are invalid with the
    construction's reason, never an exception."""
    xs = np.linspace(8.0, 24.0, 5)
    ys = np.array([200.0, 40.0, 50.0, 58.0, 70.0])
    sweep = design_sweep(P, "c2", xs, "b2", ys, "home_margin")
    assert not np.any(sweep.ok[0])
    for ix, c2 in enumerate(xs):
        with pytest.raises(ValueError) as error:
            SphericalFingerParams(c2=float(c2), b2=200.0)
        assert str(error.value) in sweep.reasons[0, ix]
    assert np.all(sweep.values[0] == 0.0)
    for iy, ix in _random_cells(sweep, 10, seed=2):
        if iy == 0:
            continue
        design = SphericalFingerParams(c2=float(xs[ix]), b2=float(ys[iy]))
        r = contact_forces(home_configuration(design), design)
        assert sweep.ok[iy, ix] == bool(r.ok)
        if r.ok:
            assert sweep.values[iy, ix] == float(r.f.min())
            assert sweep.reasons[iy, ix] == ""


def test_a_distal_ratio_sweep_over_a_contact_and_a_categorical_field() -> None:
    """k4 and the RSSR's assembly mode; the bound k4 / (k4 + l2) at home per cell."""
    xs = np.array([10.0, 19.0, 28.0])
    modes = ("open", "crossed")
    sweep = design_sweep(P, "k4", xs, "rssr_assembly", modes, "distal_ratio")
    assert sweep.values.shape == (2, 3) and np.all(sweep.ok)
    for iy, ix in _random_cells(sweep, 6, seed=3):
        design = SphericalFingerParams(k4=float(xs[ix]), rssr_assembly=modes[iy])
        home = home_configuration(design)
        rho = float(_rho_by_differences(design, home))
        assert sweep.values[iy, ix] == pytest.approx(rho, rel=1e-6)
        assert sweep.bound[iy, ix] == pytest.approx(xs[ix] / (xs[ix] + P.l2), rel=1e-14)
    assert np.all(sweep.values[0] > 0.5) and np.all(sweep.values[1] < 0.0)


@pytest.mark.parametrize("name", [n for n, kind in FIELD_KINDS.items() if kind != "category"])
def test_every_numeric_field_can_be_swept(name: str) -> None:
    """Both ends of the field's default range, against contact_forces of the design built
    directly (the contact on a changed link moved by hand to keep its ratio)."""
    low, high = field_range(P, name)
    other = "a2" if name == "c2" else "c2"  # kept at its value
    sweep = design_sweep(P, name, [low, high], other, [getattr(P, other)], "home_margin")
    assert sweep.status == "ok" and sweep.done == 2
    for ix, value in enumerate((low, high)):
        changes = {name: value}
        for contact, link in (("k1", "l1"), ("k2", "l1"), ("k3", "l2"), ("k4", "l3")):
            if name == link:
                changes[contact] = getattr(P, contact) * value / getattr(P, link)
        try:
            design = replace(P, **changes)
        except ValueError as error:
            assert not sweep.ok[0, ix] and str(error) in sweep.reasons[0, ix]
            continue
        r = contact_forces(home_configuration(design), design)
        assert sweep.ok[0, ix] == bool(r.ok)
        assert sweep.values[0, ix] == (float(r.f.min()) if r.ok else 0.0)


def test_a_design_whose_home_is_near_singular_is_not_ok_with_its_reason() -> None:
    """The straight lever puts home 3.05 deg from the actuator's dead centre (near singular):
    home_margin has no number there."""
    straight = SphericalFingerParams.straight_lever()
    r = contact_forces(home_configuration(straight), straight)
    assert str(r.status) == Status.NEAR_SINGULAR.value
    sweep = design_sweep(P, "lever_angle", [P.lever_angle, math.pi], "c2", [16.0], "home_margin")
    assert sweep.ok[0, 0] and not sweep.ok[0, 1]
    assert str(r.reason) in sweep.reasons[0, 1] and "near_singular" in sweep.reasons[0, 1]
    assert sweep.values[0, 1] == 0.0 and home_margin(straight) == 0.0


def test_each_design_is_built_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    original = sfp.assemble_at_home

    def counting(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(sfp, "assemble_at_home", counting)
    xs = np.array([15.0123, 15.0456, 15.0789])  # designs no other test builds
    ys = np.array([39.0123, 39.0456])
    sweep = design_sweep(P, "c2", xs, "a2", ys, "stable_share", n=11)
    assert np.all(sweep.ok)
    assert len(calls) == xs.size * ys.size


def test_lengths_carry_their_contacts_unless_asked_not_to() -> None:
    sweep = design_sweep(P, "l3", [30.0, 46.0], "c2", [16.0], "home_margin")
    assert sweep.design(0, 1).k4 == pytest.approx(23.0)  # mid-link, as Table 1
    assert sweep.design(0, 1) == SphericalFingerParams.table_1(l3=46.0)
    frozen = design_sweep(P, "l3", [30.0, 46.0], "c2", [16.0], "home_margin",
                          follow_contacts=False)  # fmt: skip
    assert frozen.design(0, 1).k4 == P.k4
    design = SphericalFingerParams.table_1(l3=46.0)
    assert sweep.values[0, 1] == float(contact_forces(home_configuration(design), design).f.min())
    both = design_sweep(P, "l3", [46.0], "k4", [10.0], "home_margin")
    assert both.design(0, 0).k4 == 10.0  # a named contact is not moved


def _cancel_after(cells: int, flag: threading.Event):
    seen = []

    def progress(done: int, total: int) -> None:
        seen.append((done, total))
        if done == cells:
            flag.set()

    return progress, seen


def test_a_sweep_can_be_cancelled_from_its_progress_callback() -> None:
    flag = threading.Event()
    progress, seen = _cancel_after(3, flag)
    xs, ys = np.linspace(10.0, 20.0, 4), np.linspace(30.0, 50.0, 3)
    sweep = design_sweep(P, "c2", xs, "a2", ys, "stable_share", n=11, progress=progress,
                         cancel=flag)  # fmt: skip
    assert sweep.cancelled and sweep.status == CANCELLED
    assert sweep.done == 3 and sweep.total == 12
    assert "cancelled after 3 of 12" in sweep.reason
    assert seen == [(1, 12), (2, 12), (3, 12)]
    assert sweep.ok.ravel()[:3].all() and not sweep.ok.ravel()[3:].any()
    assert all("cancelled" in r for r in sweep.reasons.ravel()[3:])
    # a callable works too, and a sweep left alone runs to the end
    calls = []
    stopped = design_sweep(P, "c2", xs, "a2", ys, "home_margin", cancel=lambda: len(calls) >= 5,
                           progress=lambda d, t: calls.append(d))  # fmt: skip
    assert stopped.cancelled and stopped.done == 5
    full_progress = []
    full = design_sweep(P, "c2", xs, "a2", ys, "home_margin",
                        progress=lambda d, t: full_progress.append((d, t)))  # fmt: skip
    assert full.status == "ok" and full_progress == [(k, 12) for k in range(1, 13)]


# -------------------------------------------------------------------------- suggestions
def _relative_distance(base, design, names) -> float:
    return math.sqrt(sum(((getattr(design, n) - getattr(base, n)) / getattr(base, n)) ** 2
                         for n in names))  # fmt: skip


DISTAL = ("c2", "a2", "b2")


@pytest.fixture(scope="module")
def table_1_suggestion():
    return suggest_design(P, DISTAL, "home_margin", TARGET)


def test_suggest_a_distal_four_bar_that_holds_at_home(table_1_suggestion) -> None:
    s = table_1_suggestion
    assert s.status == "ok" and s.ok
    assert set(s.changes) <= set(DISTAL) and s.changes
    new = {name: s.changes[name][1] for name in s.changes}
    design = SphericalFingerParams(**new)  # valid: builds without error
    assert design == s.params
    for f in fields(SphericalFingerParams):  # only the named fields moved
        if f.name not in DISTAL:
            assert getattr(design, f.name) == getattr(P, f.name)
    f = contact_forces(home_configuration(design), design)
    assert bool(f.ok) and np.all(f.f > 0.0)
    assert float(f.f.min()) / f.f10 >= TARGET
    assert s.value == float(f.f.min())
    for name in DISTAL:  # within the documented box
        low, high = field_range(P, name)
        assert low <= getattr(design, name) <= high
    assert s.distance == pytest.approx(_relative_distance(P, design, DISTAL), rel=1e-12)
    assert "Holds at home" in verdict(design)


def test_no_sampled_design_that_holds_is_nearer(table_1_suggestion) -> None:
    """Against 1500 random designs of the box: none reaching the target is nearer than the
    suggestion (it is a local search: this is the check that it is not a poor one)."""
    rng = np.random.default_rng(21)
    box = np.array([field_range(P, n) for n in DISTAL])
    samples = rng.uniform(box[:, 0], box[:, 1], (1500, 3))
    nearest = math.inf
    holding = 0
    for values in samples:
        try:
            design = SphericalFingerParams(**dict(zip(DISTAL, values, strict=True)))
        except ValueError:
            continue
        f = contact_forces(home_configuration(design), design)
        if bool(f.ok) and float(f.f.min()) >= TARGET:
            holding += 1
            nearest = min(nearest, _relative_distance(P, design, DISTAL))
    assert holding > 5
    assert table_1_suggestion.distance <= nearest + 1e-9


def test_an_impossible_target_is_reported_with_the_best_value_found() -> None:
    s = suggest_design(P, DISTAL, "home_margin", 1.0)
    assert s.status == Status.UNREACHABLE.value and not s.ok
    assert "no design" in s.reason and "1" in s.reason
    assert s.value < 1.0
    f = contact_forces(home_configuration(s.params), s.params)
    assert s.value == float(f.f.min())
    rng = np.random.default_rng(22)
    box = np.array([field_range(P, n) for n in DISTAL])
    best = -math.inf
    for values in rng.uniform(box[:, 0], box[:, 1], (400, 3)):
        try:
            design = SphericalFingerParams(**dict(zip(DISTAL, values, strict=True)))
        except ValueError:
            continue
        r = contact_forces(home_configuration(design), design)
        if bool(r.ok):
            best = max(best, float(r.f.min()))
    assert s.value >= best - 1e-6  # as good as a random search of the box, at least


def test_a_design_that_already_holds_is_left_alone() -> None:
    design = SphericalFingerParams(c2=12.0, a2=47.5, b2=58.0)
    assert float(contact_forces(home_configuration(design), design).f.min()) > TARGET
    s = suggest_design(design, DISTAL, target=TARGET)
    assert s.ok and s.changes == {} and s.params == design and s.distance == 0.0


def test_suggest_a_stable_share_over_two_fields() -> None:
    s = suggest_design(P, ("c2", "a2"), "stable_share", 0.02, n=21)
    assert s.ok and set(s.changes) <= {"c2", "a2"}
    t2, t6 = _slice(s.params, 21)
    assert stability_map(t2, t6, s.params).stable.mean() == s.value >= 0.02


def test_suggest_follows_contacts_and_respects_given_ranges() -> None:
    s = suggest_design(P, ("l3",), "home_margin", -0.2, ranges={"l3": (30.0, 60.0)})
    assert s.ok
    assert 30.0 <= s.params.l3 <= 60.0
    assert s.params.k4 == pytest.approx(s.params.l3 / 2.0)
    assert set(s.changes) == {"l3", "k4"}


def test_suggest_over_many_fields() -> None:
    """Twelve fields (the scan is then a Sobol sample, not a grid): the answer holds, moves only
    those fields and the contacts that follow l2, l3, and tidies away negligible changes."""
    names = ("l2", "l3", "a0", "a1", "a2", "b1", "b2", "c0", "c1", "c2", "delta7", "rocker_angle")
    s = suggest_design(P, names, "home_margin", TARGET)
    assert s.ok
    assert set(s.changes) <= {*names, "k3", "k4"}
    assert s.params.k3 == pytest.approx(s.params.l2 / 2.0) and s.params.k4 == pytest.approx(
        s.params.l3 / 2.0
    )
    f = contact_forces(home_configuration(s.params), s.params)
    assert bool(f.ok) and float(f.f.min()) >= TARGET
    for name, (old, new) in s.changes.items():
        assert abs(new - old) >= 1e-4 * dz.field_scale(P, name) * 0.999, name
    assert s.distance <= suggest_design(P, DISTAL).distance + 1e-9  # its fields are a superset


def test_a_suggestion_can_be_cancelled() -> None:
    flag = threading.Event()
    s = suggest_design(P, DISTAL, progress=lambda d, t: flag.set() if d >= 10 else None,
                       cancel=flag)  # fmt: skip
    assert s.status == CANCELLED and s.evaluations == 10
    assert s.params == P or s.value >= TARGET


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: design_sweep(P, "c9", [1.0], "a2", [38.0]), "x_field must be a field"),
        (lambda: design_sweep(P, "c2", [1.0], "c2", [38.0]), "must differ"),
        (lambda: design_sweep(P, "c2", [16.0, np.nan], "a2", [38.0]), "entry 1"),
        (lambda: design_sweep(P, "c2", [16.0], "a2", [np.inf]), "must be finite"),
        (lambda: design_sweep(P, "c2", [], "a2", [38.0]), "at least one value"),
        (lambda: design_sweep(P, "c2", [[16.0]], "a2", [38.0]), "1-D"),
        (lambda: design_sweep(P, "c2", [16.0], "a2", [38.0], "holds"), "measure must be one"),
        (lambda: design_sweep(P, "c2", [16.0], "p8_side", ["left"]), "p8_side must be one of"),
        (lambda: design_sweep(P, "c2", ["a"], "a2", [38.0]), "must be numbers"),
        (lambda: design_sweep(P, "c2", [16.0], "a2", [38.0], "home_margin", n=5), "unknown opt"),
        (lambda: design_sweep(P, "c2", [16.0], "a2", [38.0], n=1), "n (grid points"),
        (lambda: design_sweep(P, "c2", [16.0], "a2", [38.0], theta7=np.nan), "theta7"),
        (lambda: design_sweep(P, "c2", [16.0], "a2", [38.0], "grasp_score"), "objects"),
        (lambda: suggest_design(P, ("c2", "zz")), "field must be a field"),
        (lambda: suggest_design(P, ("p8_side",)), "categorical"),
        (lambda: suggest_design(P, ("c2", "c2")), "distinct"),
        (lambda: suggest_design(P, ()), "at least one field"),
        (lambda: suggest_design(P, ("c2",), "distal_ratio"), "measure must be one of"),
        (lambda: suggest_design(P, ("c2",), target=math.nan), "target must be finite"),
        (lambda: suggest_design(P, ("c2",), "stable_share", q=np.zeros(4)), "q is the pose"),
        (lambda: suggest_design(P, ("c2",), ranges={"c2": (20.0, 10.0)}), "low <= high"),
        (lambda: suggest_design(P, ("c2",), ranges={"c2": (1.0, np.inf)}), "must be finite"),
        (lambda: suggest_design(P, ("c2",), ranges={"a2": (1.0, 2.0)}), "not among fields"),
        (lambda: home_margin(P, np.array([0.0, np.nan, 0.0, 0.0])), "q must be finite"),
    ],
)
def test_bad_inputs_raise_clearly(call, message) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        call()


def test_wrong_types_raise() -> None:
    with pytest.raises(TypeError, match="params must be a SphericalFingerParams"):
        design_sweep({"c2": 16.0}, "c2", [16.0], "a2", [38.0])
    with pytest.raises(TypeError, match="cancel must be"):
        design_sweep(P, "c2", [16.0], "a2", [38.0], cancel=3)
    with pytest.raises(TypeError, match="progress must be"):
        design_sweep(P, "c2", [16.0], "a2", [38.0], progress="yes")


def test_design_module_imports_scipy_only_when_it_searches() -> None:
    """The search uses scipy; the measures and sweeps do not need it (architecture rule)."""
    import subprocess
    import sys

    code = (
        "import sys; import kinematics.design as d; import numpy as np\n"
        "d.design_sweep(d.SphericalFingerParams(), 'c2', [16.0], 'a2', [38.0], 'home_margin')\n"
        "print('scipy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=dz.__file__.rsplit("/kinematics/", 1)[0])  # fmt: skip
    assert out.stdout.strip() == "False"


# ------------------------------------------------------------------------- grasp score
def test_a_grasp_score_sweep_equals_close_hand_at_its_cells() -> None:
    """grasp_score over a small sweep of the distal four-bar on issue 8's documented cases,
    recomputed with close_hand directly at random cells; Table 1's cell is the documented
    outcome (every case held)."""
    from kinematics.grasp import GRASP_CASES, close_hand
    from kinematics.hand import HandParams

    cases = tuple(GRASP_CASES.values())
    xs, ys = np.array([13.175, 16.0]), np.array([38.0, 44.293])
    sweep = design_sweep(P, "c2", xs, "a2", ys, "grasp_score", objects=cases)
    assert np.all(sweep.ok)
    assert sweep.values[0, 1] == np.mean([case.held for case in cases]) == 1.0
    for iy, ix in _random_cells(sweep, 2, seed=4):
        hand = HandParams(finger=SphericalFingerParams(c2=float(xs[ix]), a2=float(ys[iy])))
        held = [
            bool(close_hand(case.obj, hand=hand, start=case.start, f10=case.f10).held)
            for case in cases
        ]
        assert sweep.values[iy, ix] == sum(held) / len(held)


def test_grasp_score_takes_objects_with_their_own_settings() -> None:
    from kinematics.grasp import GRASP_CASES, close_hand

    case = GRASP_CASES["sphere"]
    expected = float(close_hand(case.obj, start=case.start, f10=case.f10).held)
    assert dz.grasp_score(P, [case]) == expected
    assert dz.grasp_score(P, [{"object": case.obj, "start": case.start, "f10": case.f10}]) == (
        expected
    )
    assert dz.grasp_score(P, [(case.obj, case.start)], f10=case.f10) == expected
    with pytest.raises(ValueError, match="at least one object"):
        dz.grasp_score(P, [])
    with pytest.raises(ValueError, match="without an 'object' key"):
        dz.grasp_score(P, [{"start": "neutral"}])

"""Tests of the quasi-static grasp (kinematics/grasp.py): objects, springs, the closing's
equilibrium checked by central differences of public functions, the paper's force solve as a
special case, the free closing, the documented cases, the net wrench, epsilon, bad inputs.

Every expected value is computed here independently of the code under test (closed forms,
dense sampling, finite differences, brute-force hull facets) or is the documented result of
a case (README, "Grasp cases"), whose claims are then checked physically.
"""

from __future__ import annotations

import itertools
import math
import threading

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import kinematics.grasp as grasp_module
from kinematics.grasp import (
    CONE_EDGES,
    CONTACT_LINKS,
    DEFAULT_STIFFNESS,
    GRASP_CASES,
    Box,
    ClosingCancelled,
    Cylinder,
    MeshObject,
    Sphere,
    Springs,
    close_finger,
    close_hand,
    contact_equilibrium,
    ferrari_canny_epsilon,
    grasp_case,
    link_distances,
    net_wrench,
)
from kinematics.hand import HandParams, base_frames, grasp_configuration, hand_pose
from kinematics.interference import hand_interference
from kinematics.link_shapes import LINK_CAPSULES
from kinematics.spherical_finger import POINT_NAMES, actuator_length, contact_forces
from kinematics.status import Status

HAND = HandParams()
FRAMES = base_frames(HAND)
LIMITS = HAND.joint_limits
#: the contact capsule of each link (its thickest), as the README defines them
CAPSULES = [max(LINK_CAPSULES[link], key=lambda c: c[2]) for link in CONTACT_LINKS]


# ------------------------------------------------------------------------------ helpers
def _central(f, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        cols.append(
            (np.asarray(f(q + e), dtype=float) - np.asarray(f(q - e), dtype=float)) / (2 * h)
        )
    return np.stack(cols, axis=-1)


def _hand_q(q: np.ndarray, finger: int) -> np.ndarray:
    full = grasp_configuration("neutral", HAND)
    full[finger] = q
    return full


def _site_gap(q: np.ndarray, obj, finger: int, link: int, site: int, s: float | None = None):
    """The gap of one contact site through public functions only: for the interior site, the
    link's distance (``link_distances``), or, given ``s``, the object's signed distance at the
    link's point A + s (B - A) held fixed (``hand_pose``) minus the capsule's radius; for an
    end cap, the same at the end point."""
    if site == 2 and s is None:
        return float(link_distances(q, obj, finger)[link])
    pose = hand_pose(_hand_q(q, finger), HAND)
    ends = [pose.points[finger, POINT_NAMES.index(CAPSULES[link][i])] for i in (0, 1)]
    point = ends[site] if site < 2 else ends[0] + s * (ends[1] - ends[0])
    return float(obj.signed_distance(point)) - CAPSULES[link][2]


def _interior_parameter(closing, row: int, link: int) -> float | None:
    """None for a point contact (the interior site alone on its link: ``link_distances`` is
    smooth there); for a flat contact from an end cap to a point inside the link (a face
    narrower than the link: the interior site and an end both carry force, where
    ``link_distances`` has a kink), the interior site's segment parameter s, after checking
    through public functions that the link's point at s is at the link's distance (a minimiser
    of the gap along the link, so that the gradient at s held fixed is the envelope's)."""
    if closing.site_active[row, link].sum() == 1:
        return None
    s = float(closing.site_parameters[row, link, 2])
    q = closing.q[row]
    gap = _site_gap(q, closing.obj, closing.finger, link, 2, s)
    assert abs(gap - float(link_distances(q, closing.obj, closing.finger)[link])) <= 1e-9
    return s


def _equilibrium_residual(closing, row: int = -1) -> float:
    """|F grad d0 + grad U - sum f grad g - tau_stops| relative to the largest term, every
    gradient by central differences of public functions."""
    q = closing.q[row]
    grad_d0 = _central(lambda x: actuator_length(x, HAND.finger), q)
    grad_u = _central(closing.springs.energy, q)
    residual = closing.actuator_force[row] * grad_d0 + grad_u - closing.limit_torques[row]
    terms = [closing.actuator_force[row] * grad_d0, grad_u, closing.limit_torques[row]]
    for link in range(4):
        for site in range(3):
            force = closing.site_forces[row, link, site]
            if closing.site_active[row, link, site] and force > 0.0:
                at = _interior_parameter(closing, row, link) if site == 2 else None

                def gap(x, k=link, i=site, s=at):
                    return _site_gap(x, closing.obj, closing.finger, k, i, s)

                # an interior site held at s (a flat contact up to a face's edge) sits where the
                # object's distance is only once differentiable (its curvature jumps at the
                # edge): central differences err by O(h) there (1.7e-6 relative at h = 1e-6 in
                # a box placement hypothesis found), so a smaller step
                grad_g = _central(gap, q, 1e-8 if at is not None else 1e-6)
                residual = residual - force * grad_g
                terms.append(force * grad_g)
    scale = max(float(np.abs(t).max()) for t in terms)
    if scale == 0.0:  # nothing to balance (a free finger at rest): the residual must be 0
        return float(np.abs(residual).max())
    return float(np.abs(residual).max()) / scale


def _rotation(quaternion) -> np.ndarray:
    w, x, y, z = np.asarray(quaternion) / np.linalg.norm(quaternion)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _in_front(finger: int, point_b) -> np.ndarray:
    """A point given in finger ``finger``'s frame B, in the palm frame."""
    return FRAMES[finger, :3, :3] @ np.asarray(point_b, dtype=float) + FRAMES[finger, :3, 3]


def _check_rows(closing) -> None:
    """Every row: f >= 0, f = 0 off contact, g >= -1e-6 mm, within the stops, finite."""
    assert np.all(np.isfinite(closing.q)) and np.all(np.isfinite(closing.forces))
    assert closing.forces.min() >= 0.0
    assert np.all(np.where(closing.in_contact, 0.0, closing.forces) == 0.0)
    assert np.all(np.where(closing.site_active, 0.0, closing.site_forces) == 0.0)
    if closing.obj is not None:
        assert closing.distances.min() >= -1e-6
    assert np.all(closing.q >= LIMITS[:, 0] - 1e-9) and np.all(closing.q <= LIMITS[:, 1] + 1e-9)


# ------------------------------------------------------------------------------ objects
def test_signed_distances_of_the_primitives_in_closed_form() -> None:
    sphere = Sphere((1.0, 2.0, 3.0), 4.0)
    assert sphere.signed_distance([[1.0, 2.0, 10.0], [1.0, 2.0, 3.0]]) == pytest.approx([3.0, -4.0])
    cylinder = Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 2.0), 3.0, 5.0)
    points = [[7.0, 0.0, 1.0], [0.0, 0.0, 9.0], [7.0, 0.0, 9.0], [0.0, 1.0, 0.0], [0.0, 0.0, 4.5]]
    # beside the side: 7 - 3; beyond a cap: 9 - 5; beyond the rim: |(4, 4)|; inside: nearest
    # of the side (2) and the caps (5): -2; near a cap inside: -0.5
    assert cylinder.signed_distance(points) == pytest.approx([4.0, 4.0, math.sqrt(32), -2.0, -0.5])
    rot = _rotation([math.cos(0.3), 0.0, 0.0, math.sin(0.3)])  # 0.6 rad about z
    box = Box((1.0, 0.0, 0.0), (1.0, 2.0, 3.0), rot)
    local = np.array([[3.0, 5.0, 7.0], [0.5, 0.0, 0.0], [0.0, 0.0, 3.5]])
    expected = [math.sqrt(4 + 9 + 16), -0.5, 0.5]
    assert box.signed_distance(local @ rot.T + [1.0, 0.0, 0.0]) == pytest.approx(expected)


def _segment_cases(seed: int, n: int = 400):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-30, 30, (n, 3))
    b = a + rng.normal(size=(n, 3)) * rng.uniform(0, 40, (n, 1))
    return a, b


@pytest.mark.parametrize(
    "obj",
    [
        Sphere((1, 2, 3), 10),
        Cylinder((0, 0, 0), (0.3, 1.0, 0.2), 8, 15),
        Box((1, 0, -1), (5, 8, 12), _rotation([0.9, 0.1, -0.3, 0.2])),
    ],
    ids=["sphere", "cylinder", "box"],
)
def test_the_segment_minimum_is_the_dense_sampled_minimum(obj) -> None:
    """min over s of phi(a + s (b - a)): never above the minimum of 4001 samples, and below it
    by at most the sampling's bound (phi is 1-Lipschitz: |b - a| / 8000)."""
    a, b = _segment_cases(3)
    _, phi, _, _ = obj._segments(a, b)
    s = np.linspace(0.0, 1.0, 4001)
    dense = obj.signed_distance(a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]).min(axis=1)
    bound = np.linalg.norm(b - a, axis=1) / 8000.0 + 1e-12
    assert np.all(phi <= dense + 1e-12)
    assert np.all(phi >= dense - bound)
    assert np.any(phi < 0.0) and np.any(phi > 0.0)  # both regimes were exercised


def test_a_mesh_box_is_the_box_and_an_icosphere_is_near_the_sphere(tmp_path) -> None:
    rng = np.random.default_rng(4)
    points = rng.uniform(-40, 40, (200, 3)) + np.array([5.0, 0.0, 60.0])
    mesh = MeshObject(trimesh.creation.box(extents=[20, 30, 40]), centre=[5, 0, 60])
    box = Box((5, 0, 60), (10, 15, 20))
    np.testing.assert_allclose(mesh.signed_distance(points), box.signed_distance(points), atol=1e-9)
    ico = trimesh.creation.icosphere(subdivisions=3, radius=20.0)
    path = tmp_path / "ball.stl"
    ico.export(path)
    read = MeshObject.from_file(path, centre=[0, 0, 70])
    sphere = Sphere((0, 0, 70), 20.0)
    gap = read.signed_distance(points) - sphere.signed_distance(points)
    # the faceted surface lies inside the sphere, by at most R (1 - cos(edge angle / 2))
    assert np.all(gap >= -1e-9) and gap.max() < 0.25
    assert np.allclose(read.reference_point, [0, 0, 70], atol=1e-9)
    a, b = _segment_cases(5, 40)
    lift = np.array([0.0, 0.0, 70.0])
    a, b = a + lift, b + lift
    _, phi, _, _ = read._segments(a, b)
    s = np.linspace(0.0, 1.0, 401)
    dense = read.signed_distance(
        (a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]).reshape(-1, 3)
    )
    dense = dense.reshape(40, -1).min(axis=1)
    assert np.all(phi <= dense + 1e-9)
    assert np.all(phi >= dense - np.linalg.norm(b - a, axis=1) / 800.0 - 1e-9)


def test_bad_objects_raise_naming_the_value() -> None:
    with pytest.raises(ValueError, match=r"Sphere.radius must be > 0"):
        Sphere((0, 0, 0), -1.0)
    with pytest.raises(ValueError, match=r"Sphere.centre must be finite"):
        Sphere((0, np.nan, 0), 1.0)
    with pytest.raises(ValueError, match=r"Cylinder.axis must be a non-zero"):
        Cylinder((0, 0, 0), (0, 0, 0), 1.0, 1.0)
    with pytest.raises(ValueError, match=r"Cylinder.half_length must be > 0"):
        Cylinder((0, 0, 0), (0, 0, 1), 1.0, 0.0)
    with pytest.raises(ValueError, match=r"Box.half_extents\[1\] must be > 0"):
        Box((0, 0, 0), (1, -2, 3))
    with pytest.raises(ValueError, match=r"Box.rotation must be a rotation"):
        Box((0, 0, 0), (1, 2, 3), np.diag([1.0, 1.0, -1.0]))
    box = trimesh.creation.box(extents=[10, 10, 10])
    with pytest.raises(ValueError, match="not watertight"):
        MeshObject((box.vertices, box.faces[1:]))
    with pytest.raises(ValueError, match="must be finite"):
        MeshObject((np.where(np.arange(8)[:, None] == 0, np.inf, box.vertices), box.faces))
    with pytest.raises(ValueError, match="not consistently oriented"):
        flipped = box.faces.copy()
        flipped[0] = flipped[0, ::-1]
        MeshObject((box.vertices, flipped))


# ------------------------------------------------------------------------------ springs
def test_springs_energy_and_validation() -> None:
    springs = Springs((1.0, 2.0, 3.0, 4.0), (0.1, 0.2, 0.3, 0.4))
    q = np.array([[0.1, 0.2, 0.3, 0.4], [1.1, 1.2, 1.3, 1.4]])
    assert springs.energy(q) == pytest.approx([0.0, 0.5 * (1 + 2 + 3 + 4)])
    assert Springs().stiffness == DEFAULT_STIFFNESS == (0.0, 10.0, 10.0, 10.0)
    with pytest.raises(ValueError, match="rest is None"):
        Springs().energy(q)
    with pytest.raises(ValueError, match=r"stiffness\[2\] must be >= 0"):
        Springs((0, 1, -1, 1))
    with pytest.raises(ValueError, match="must be finite"):
        Springs((0, 1, 1, 1), (0, np.inf, 0, 0))


# ------------------------------------------------------------------------------ link distances
def test_link_distances_are_capsule_distances_from_the_hand_pose() -> None:
    """Against an independent computation: the sphere's centre to each link's segment (points
    of hand_pose), minus both radii."""
    rng = np.random.default_rng(6)
    for finger in range(3):
        q = grasp_configuration("neutral")[finger] + rng.uniform(0.0, 0.6, 4) * [1, 0.2, 1, 1]
        centre = _in_front(finger, [55.0, 3.0, 40.0])
        sphere = Sphere(centre, 12.0)
        pose = hand_pose(_hand_q(q, finger), HAND)
        expected = []
        for name_a, name_b, radius in CAPSULES:
            a = pose.points[finger, POINT_NAMES.index(name_a)]
            b = pose.points[finger, POINT_NAMES.index(name_b)]
            s = np.clip((centre - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
            expected.append(np.linalg.norm(a + s * (b - a) - centre) - 12.0 - radius)
        np.testing.assert_allclose(link_distances(q, sphere, finger), expected, atol=1e-9)
    batch = np.stack([grasp_configuration("neutral")[0]] * 3)
    assert link_distances(batch, sphere, 0).shape == (3, 4)


def test_contact_gradients_are_the_envelope_of_the_closest_points() -> None:
    """grad g_k = m . J(x*) with the closest-point parameter held fixed (the envelope
    theorem): the force solve's gradient at the closing's contact equals central differences
    of the public link_distances."""
    for obj, finger, start in (
        (Sphere(_in_front(0, [52.0, 2.0, 60.0]), 14.0), 0, "neutral"),
        (grasp_case("cylinder").obj, 1, "cylindrical"),
        (Box(_in_front(2, [60.0, 0.0, 80.0]), (6, 15, 8), _rotation([0.9, 0.2, 0.1, 0.3])), 2,
         "neutral"),
    ):  # fmt: skip
        _check_envelope(close_finger(obj, finger, start=start))


def _check_envelope(closing) -> None:
    touched = np.flatnonzero(closing.in_contact.any(axis=1))
    assert touched.size
    for row in (int(touched[0]), int(touched[touched.size // 2]), len(closing) - 1):
        q = closing.q[row]
        numeric = _central(lambda x: link_distances(x, closing.obj, closing.finger), q)
        for k in range(4):
            if closing.site_active[row, k].sum() > 1:
                continue  # a line contact: the distance has a kink there
            # the link's nearest point on the object and the direction into it, at any gap
            eq = contact_equilibrium(
                q, [CONTACT_LINKS[k]], _axis_point(closing, row, k)[None],
                closing.contact_normals[row, k][None], finger=closing.finger,
            )  # fmt: skip
            scale = max(1.0, float(np.abs(numeric[k]).max()))
            np.testing.assert_allclose(eq.gradients[0], numeric[k], atol=2e-7 * scale)


def test_the_sites_hessians_are_the_differences_of_their_exact_gradients() -> None:
    """The solver's second derivatives of the contact sites (closed form from the mechanism's
    structure and the object's curvature, contracted with the normal; the interior site's
    minimiser moving) against central differences of the sites' exact gradients, at rows of
    closings on a sphere, a cylinder and a box (internal: the solver's own evaluation; measured
    within 1e-8 relative)."""
    h = 1e-6
    cases = [
        (grasp_case("sphere").obj, 0, "spherical"),
        (grasp_case("cylinder").obj, 1, "cylindrical"),
        (Box(_in_front(2, [60.0, 0.0, 80.0]), (6, 15, 8), _rotation([0.9, 0.2, 0.1, 0.3])), 2,
         "neutral"),
    ]  # fmt: skip
    for obj, finger, start in cases:
        closing = close_finger(obj, finger, start=start)
        frame = grasp_module._FingerFrame(HAND, finger)
        checked = 0
        for row in range(0, len(closing), max(1, len(closing) // 6)):
            q = closing.q[row]
            ev = frame.evaluate(q, obj)
            for i in range(12):
                if not ev.valid[i] or i in (0, 3):  # the cranks' starts are fixed on the palm
                    continue
                columns = []
                for j in range(4):
                    e = np.zeros(4)
                    e[j] = h
                    plus, minus = frame.evaluate(q + e, obj), frame.evaluate(q - e, obj)
                    if not (plus.valid[i] and minus.valid[i]):
                        break
                    columns.append((plus.grad_g[i] - minus.grad_g[i]) / (2 * h))
                if len(columns) < 4:
                    continue
                numeric = np.array(columns).T
                numeric = 0.5 * (numeric + numeric.T)
                scale = max(float(np.abs(numeric).max()), 1.0)
                np.testing.assert_allclose(ev.site_hessian(i), numeric, atol=1e-6 * scale)
                checked += 1
        assert checked >= 10


def _axis_point(closing, row: int, k: int) -> np.ndarray:
    """The point of link k's axis nearest the object: the object's point moved back along
    the normal by the gap plus the radius."""
    return closing.contact_points[row, k] - closing.contact_normals[row, k] * (
        closing.distances[row, k] + CAPSULES[k][2]
    )


# ------------------------------------------------------------------------------ equilibrium
OBJECT_KIND = st.sampled_from(["sphere", "cylinder", "box"])


@st.composite
def placements(draw, kind: str | None = None):
    kind = kind or draw(OBJECT_KIND)
    finger = draw(st.integers(0, 2))
    start = draw(st.sampled_from(["neutral", "cylindrical", "spherical"]))
    point_b = [draw(st.floats(36, 70)), draw(st.floats(-15, 15)), draw(st.floats(-10, 110))]
    centre = _in_front(finger, point_b)
    size = draw(st.floats(6, 20))
    if kind == "sphere":
        obj = Sphere(centre, size)
    elif kind == "cylinder":
        axis = [draw(st.floats(-1, 1)) for _ in range(3)]
        if np.linalg.norm(axis) < 0.1:
            axis = [0.0, 1.0, 0.0]
        obj = Cylinder(centre, axis, size, draw(st.floats(8, 40)))
    else:
        quaternion = [draw(st.floats(-1, 1)) for _ in range(4)]
        if np.linalg.norm(quaternion) < 0.1:
            quaternion = [1.0, 0.0, 0.0, 0.0]
        extents = [draw(st.floats(4, 20)) for _ in range(3)]
        obj = Box(centre, extents, _rotation(quaternion))
    return obj, finger, start


def _closing_or_none(obj, finger, start):
    try:
        return close_finger(obj, finger, start=start)
    except ValueError as error:  # the draw put the object into the palm or the start pose
        assert "intersects" in str(error)
        return None


@pytest.mark.parametrize("kind", ["sphere", "cylinder", "box"])
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_the_final_state_is_the_equilibrium_with_f10(kind, data) -> None:
    obj, finger, start = data.draw(placements(kind))
    closing = _closing_or_none(obj, finger, start)
    if closing is None:
        return
    _check_rows(closing)
    if kind == "box" and closing.status == Status.NOT_CONVERGED:
        # the documented limitation (README, "Open points"): a link rolling over a face
        # narrower than itself; reported, never a wrong equilibrium (counted below)
        assert "could not be solved" in closing.reason and closing.stop == "not_converged"
        assert "contact jumps along it" in closing.reason, closing.reason
        return
    assert closing.status != Status.NOT_CONVERGED, closing.reason
    assert closing.actuator_force[-1] == pytest.approx(closing.f10, rel=1e-12)
    assert _equilibrium_residual(closing) < 1e-6
    rows = np.unique([0, len(closing) // 3, len(closing) // 2, len(closing) - 1])
    np.testing.assert_allclose(
        closing.distances[rows], link_distances(closing.q[rows], obj, finger), atol=1e-7
    )
    # a contact carries its force on its own link: KKT complementarity f_k g_k = 0
    assert np.all(np.abs(closing.forces * closing.distances) <= 1e-6)


def test_a_link_flat_on_a_narrower_face_is_a_line_contact_from_its_end_to_the_edge() -> None:
    """A box placement (from the seeded scan below) where the intermediate phalanx comes to lie
    flat on a face narrower than itself, from its start cap to the face's edge: a line contact
    carried by the start cap and the interior site at the edge, the two equal to rounding at
    the solution. The closing converges to the force balance with F = f10 (it used to end
    not_converged: the interior site vanished at the tie and the final solve cycled)."""
    rotation = _rotation([0.4181, -0.4313, 0.2723, 0.0568])
    obj = Box([-22.637, -11.635, 53.409], [16.915, 8.294, 8.289], rotation)
    closing = close_finger(obj, 2, start="neutral")
    _check_rows(closing)
    assert closing.stop == "stall", closing.reason
    assert closing.actuator_force[-1] == pytest.approx(closing.f10, rel=1e-12)
    link = CONTACT_LINKS.index("intermediate")
    assert list(closing.site_active[-1, link]) == [True, False, True]
    assert np.all(closing.site_forces[-1, link, [0, 2]] > 0.0)
    s = float(closing.site_parameters[-1, link, 2])
    assert 0.1 < s < 0.9  # the face's edge, well inside the link
    # both carry force at zero gap, and the link between them lies on the face: the gap at
    # sampled points between the two sites is 0 (to the solve's tolerance), beyond s it grows
    q = closing.q[-1]
    between = [_site_gap(q, obj, 2, link, 2, t) for t in np.linspace(0.0, s, 7)]
    assert max(abs(g) for g in between) < 1e-6
    assert _site_gap(q, obj, 2, link, 2, min(1.0, s + 0.2)) > 1e-3
    assert _equilibrium_residual(closing) < 1e-6


def test_a_contact_that_jumps_along_its_link_is_reported_not_a_wrong_equilibrium() -> None:
    """The intermediate phalanx rolls over a face narrower than itself: its contact jumps from
    one edge of the face to the other (a line contact between two points inside the link,
    which the sites do not carry). The closing says so: not_converged at that step, the reason
    naming the link and the jump, every row before it a valid state (no NaN)."""
    rotation = _rotation([-0.2561, 0.2131, 0.8512, 0.7094])
    obj = Box([-4.411, 4.501, 67.725], [12.663, 11.101, 12.853], rotation)
    closing = close_finger(obj, 0, start="cylindrical")
    _check_rows(closing)
    assert closing.status == Status.NOT_CONVERGED and closing.stop == "not_converged"
    assert "could not be solved" in closing.reason
    assert "intermediate's contact jumps along it" in closing.reason
    step = int(closing.reason.split("step ")[1].split(" ")[0])
    assert len(closing) == step  # rows 0 .. step - 1: the last solved step ends them
    assert closing.in_contact[-1, CONTACT_LINKS.index("intermediate")]
    assert np.all(np.isfinite(closing.actuator_force)) and closing.actuator_force[-1] < closing.f10


def test_boxes_rarely_leave_the_final_balance_unsolved() -> None:
    """30 seeded box placements: every closing that converges is in equilibrium with F = f10,
    and the few that end as not_converged say why: a contact that jumps along its link (the
    README's limitation; measured 2 of these 30)."""
    rng = np.random.default_rng(2024)
    failed = solved = 0
    while solved + failed < 30:
        finger = int(rng.integers(3))
        centre = _in_front(
            finger, [rng.uniform(36, 70), rng.uniform(-15, 15), rng.uniform(-10, 110)]
        )
        obj = Box(centre, rng.uniform(4, 20, 3), _rotation(rng.normal(size=4)))
        closing = _closing_or_none(
            obj, finger, str(rng.choice(["neutral", "cylindrical", "spherical"]))
        )
        if closing is None:
            continue
        _check_rows(closing)
        if closing.status == Status.NOT_CONVERGED:
            assert "contact jumps along it" in closing.reason, closing.reason
            failed += 1
            continue
        solved += 1
        assert closing.actuator_force[-1] == pytest.approx(closing.f10, rel=1e-12)
        assert _equilibrium_residual(closing) < 1e-6
    assert failed <= 3


def test_the_steps_are_equilibria_too() -> None:
    """Intermediate rows: the same balance with their own actuator force (to the steps'
    tolerance, 1e-5 of the terms)."""
    case = grasp_case("cylinder")
    closing = close_finger(case.obj, 1, start=case.start, f10=case.f10)
    loaded = [r for r in range(1, len(closing) - 1) if closing.in_contact[r].any()]
    assert len(loaded) > 5
    for row in loaded[:: max(1, len(loaded) // 5)]:
        assert _equilibrium_residual(closing, row) < 5e-5


def _hessian_by_differences(f, q: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """``(4, 4)`` the Hessian of a scalar f of a pose by central second differences, f taking a
    batch of poses ``(n, 4)``."""
    eye = np.eye(4) * h
    shifts = [np.zeros(4)]
    for i in range(4):
        shifts += [eye[i], -eye[i]]
        for j in range(i + 1, 4):
            shifts += [eye[i] + eye[j], eye[i] - eye[j], -eye[i] + eye[j], -eye[i] - eye[j]]
    values = iter(np.asarray(f(q + np.array(shifts)), dtype=float))
    centre = next(values)
    hess = np.zeros((4, 4))
    for i in range(4):
        plus, minus = next(values), next(values)
        hess[i, i] = (plus - 2.0 * centre + minus) / h**2
        for j in range(i + 1, 4):
            pp, pm, mp, mm = next(values), next(values), next(values), next(values)
            hess[i, j] = hess[j, i] = (pp - pm - mp + mm) / (4.0 * h**2)
    return hess


def _reduced_curvature(q, force, contact_force, obj, finger, link, springs) -> float:
    """The smallest eigenvalue of the Lagrangian's Hessian ``U + F d0 - f g_link`` on the
    tangent space of d0 and the link's gap (one point contact), everything by central
    differences of public functions (``Springs.energy``, ``actuator_length``,
    ``link_distances``)."""

    def lagrangian(x):
        return (springs.energy(x) + force * actuator_length(x, HAND.finger)
                - contact_force * link_distances(x, obj, finger)[..., link])  # fmt: skip

    rows = np.array([
        _central(lambda x: actuator_length(x, HAND.finger), q),
        _central(lambda x: link_distances(x, obj, finger)[link], q),
    ])  # fmt: skip
    basis = np.linalg.svd(rows)[2][2:].T  # (4, 2): orthonormal, rows @ basis = 0
    reduced = basis.T @ _hessian_by_differences(lagrangian, q) @ basis
    return float(np.linalg.eigvalsh(0.5 * (reduced + reduced.T))[0])


def test_the_closing_leaves_the_symmetric_equilibrium_where_it_becomes_unstable() -> None:
    """Finger 1 on the sphere case's ball from the spherical preset at f10 = 1 N: the
    intermediate phalanx touches and the finger plane stays symmetric (theta2 at its start)
    until that equilibrium loses its positive curvature, then turns. The row where the closing
    leaves it is the row where a check of the curvature at every step, by central differences
    of public functions, finds it unstable: every symmetric row the closing shows is a minimum,
    and the symmetric equilibrium at the next row's d0 (solved independently by scipy's SLSQP
    with theta2 held, on public functions) is not. (Before the check was exact at every step,
    the closing showed six already-unstable symmetric rows: it left at row 21, not 15.)"""
    from scipy.optimize import minimize

    case = grasp_case("sphere")
    closing = close_finger(case.obj, 0, start=case.start, f10=1.0)
    springs, obj, link = closing.springs, case.obj, CONTACT_LINKS.index("intermediate")
    # (an unstable symmetric row drifts off exponentially, 2e-6 rad after six rows before the
    # check was exact; the escape turns the plane by more than 0.02 rad)
    turned = np.flatnonzero(np.abs(closing.q[:, 1] - closing.q[0, 1]) > 1e-3)
    assert turned.size, "the finger plane never turns"
    leave = int(turned[0])
    loaded = [r for r in range(1, leave) if closing.in_contact[r].any()]
    assert len(loaded) >= 3
    for row in loaded:  # the symmetric rows shown: one point contact, stable
        assert closing.in_contact[row].tolist() == [False, False, True, False]
        value = _reduced_curvature(closing.q[row], closing.actuator_force[row],
                                   closing.forces[row, link], obj, 0, link, springs)  # fmt: skip
        assert value > 0.0, (row, value)

    # the symmetric equilibrium at the leaving row's d0 (theta2 held at its start value)
    theta2, target = float(closing.q[0, 1]), float(closing.d0[leave])

    def pose(x):
        return np.array([x[0], theta2, x[1], x[2]])

    solved = minimize(
        lambda x: float(springs.energy(pose(x))),
        closing.q[leave - 1][[0, 2, 3]],
        method="SLSQP",
        constraints=[
            {"type": "eq", "fun": lambda x: float(actuator_length(pose(x), HAND.finger)) - target},
            {"type": "eq", "fun": lambda x: float(link_distances(pose(x), obj, 0)[link])},
        ],
        options={"ftol": 1e-14, "maxiter": 200},
    )
    assert solved.success, solved.message
    q = pose(solved.x)
    assert abs(float(actuator_length(q, HAND.finger)) - target) < 1e-7
    grads = np.array([
        _central(lambda x: actuator_length(x, HAND.finger), q),
        _central(lambda x: link_distances(x, obj, 0)[link], q),
    ])  # fmt: skip
    # the multipliers: grad U = -F grad d0 + f grad g (least squares; the residual checks it)
    grad_u = _central(springs.energy, q)
    (lam, contact_force), *_ = np.linalg.lstsq(grads.T, grad_u, rcond=None)
    assert np.abs(grads.T @ [lam, contact_force] - grad_u).max() < 1e-6 * np.abs(grad_u).max()
    force = -float(lam)
    assert force > 0.0 and contact_force > 0.0
    value = _reduced_curvature(q, force, float(contact_force), obj, 0, link, springs)
    assert value < 0.0, value


def test_d0s_second_derivatives_by_complex_step_are_the_differences_of_its_gradient() -> None:
    """The stability check's second derivatives of d0 along a tangent basis (complex step of
    the closed chain) against central differences of the model's exact gradient, at rows of a
    closing and at random poses within the stops (internal; measured within ~1e-9), and its
    one-evaluation reading against them (within a tenth of the margin below which the check
    takes the exact value; measured within 2e-6)."""
    frame = grasp_module._FingerFrame(HAND, 0)
    case = grasp_case("sphere")
    closing = close_finger(case.obj, 0, start=case.start)
    rng = np.random.default_rng(7)
    poses = list(closing.q[:: max(1, len(closing) // 8)])
    poses += list(LIMITS[:, 0] + rng.random((8, 4)) * (LIMITS[:, 1] - LIMITS[:, 0]))
    h = 1e-6
    checked = 0
    for q in poses:
        if frame.kinematics(q).status != Status.OK.value:
            continue
        columns = []
        for j in range(4):
            e = np.zeros(4)
            e[j] = h
            columns.append((frame.kinematics(q + e).grad_d0 - frame.kinematics(q - e).grad_d0)
                           / (2 * h))  # fmt: skip
        numeric = np.array(columns).T
        numeric = 0.5 * (numeric + numeric.T)
        for m in (1, 2, 3, 4):
            basis = np.linalg.qr(rng.normal(size=(4, m)))[0]
            value = grasp_module._d0_curvatures(frame, q, basis)
            scale = max(float(np.abs(numeric).max()), 1.0)
            np.testing.assert_allclose(value, basis.T @ numeric @ basis, atol=1e-7 * scale)
            # the one-evaluation reading: within a tenth of the check's margin of the exact
            reading = grasp_module._d0_curvatures(frame, q, basis, frame.kinematics(q).d0)
            np.testing.assert_allclose(reading, value, atol=0.1 * grasp_module._READING_MARGIN)
        checked += 1
    assert checked >= 8


def test_the_papers_force_solve_is_a_special_case() -> None:
    """The four contacts at S1..S4 with n1..n4 and no springs: contact_forces's f (Eq 5)."""
    rng = np.random.default_rng(11)
    for finger in range(3):
        for _ in range(4):
            q = grasp_configuration("cylindrical")[finger] + rng.uniform(0.0, 0.5, 4)
            pose = hand_pose(_hand_q(q, finger), HAND)
            solve = contact_equilibrium(
                q, CONTACT_LINKS, pose.contact_points[finger], pose.contact_directions[finger],
                finger=finger, springs=Springs((0.0, 0.0, 0.0, 0.0)), f10=1.7,
            )  # fmt: skip
            paper = contact_forces(q, HAND.finger, f10=1.7)
            assert str(paper.status) == "ok"
            np.testing.assert_allclose(solve.forces, paper.f, rtol=1e-9, atol=1e-12)
            assert solve.relative_residual < 1e-12


def test_the_closings_forces_are_the_force_solve_at_its_contacts() -> None:
    """At the final state of a closing with point contacts, the force solve handed its
    contacts (points, normals) and springs returns its forces."""
    case = grasp_case("cylinder")
    closing = close_finger(case.obj, 2, start=case.start, f10=case.f10)
    final = -1
    links = [k for k in range(4) if closing.in_contact[final, k]]
    assert len(links) == 2 and closing.limit_torques[final].tolist() == [0, 0, 0, 0]
    assert all(closing.site_active[final, k].sum() == 1 for k in links)
    solve = contact_equilibrium(
        closing.q[final], [CONTACT_LINKS[k] for k in links], closing.contact_points[final, links],
        closing.contact_normals[final, links], finger=2, springs=closing.springs, f10=case.f10,
    )  # fmt: skip
    np.testing.assert_allclose(solve.forces, closing.forces[final, links], rtol=1e-9)


# ------------------------------------------------------------------------------ free closing
def test_the_free_closing_follows_the_springs() -> None:
    closing = close_finger(None, 0)
    _check_rows(closing)
    home = closing.start
    theta1_stop = LIMITS[0, 1]
    free = closing.q[:, 0] < theta1_stop - 1e-9
    # no spring on theta1: it turns alone, with no actuator force, the others stay at rest
    assert free[:10].all()
    np.testing.assert_array_equal(closing.q[free, 1:], np.tile(home[1:], (free.sum(), 1)))
    assert np.all(np.diff(closing.q[free, 0]) > 0.0)
    assert np.all(closing.actuator_force[free] == 0.0)
    # then theta1 rests on its stop and the actuator flexes theta6, theta7 against the springs
    assert np.all(closing.q[~free, 0] == pytest.approx(theta1_stop))
    assert closing.q[-1, 2] > home[2] + 0.3 and closing.q[-1, 3] > home[3] + 0.1
    assert closing.stop == "stall" and closing.actuator_force[-1] == pytest.approx(1.0)
    assert closing.status == Status.OK and closing.order == ()
    for row in (len(closing) // 2, len(closing) - 2, len(closing) - 1):
        assert _equilibrium_residual(closing, row) < 5e-5
    # d0 follows the actuator's steps down the stroke
    assert np.all(np.diff(closing.d0) < 0.0)


def test_with_a_spring_on_theta1_every_joint_shares_the_motion() -> None:
    springs = Springs((20.0, 10.0, 10.0, 10.0))
    closing = close_finger(None, 1, springs=springs, start="spherical", f10=0.5)
    _check_rows(closing)
    moved = closing.q[-1] - closing.start
    assert moved[0] > 0 and moved[2] > 0 and moved[3] > 0
    for row in (len(closing) // 3, len(closing) - 1):
        assert _equilibrium_residual(closing, row) < 5e-5


def test_a_sphere_on_the_free_path_is_touched_first_by_the_link_that_runs_into_it() -> None:
    free = close_finger(None, 0)
    row = 30
    pose = hand_pose(_hand_q(free.q[row], 0), HAND)
    tip = pose.points[0, POINT_NAMES.index("tip")]
    o7 = pose.points[0, POINT_NAMES.index("O7")]
    axis_point = 0.5 * (tip + o7)
    # the direction the distal phalanx moves at that row
    later = hand_pose(_hand_q(free.q[row + 1], 0), HAND)
    motion = (
        0.5 * (later.points[0, POINT_NAMES.index("tip")] + later.points[0, POINT_NAMES.index("O7")])
        - axis_point
    )
    motion /= np.linalg.norm(motion)
    radius = 12.0
    sphere = Sphere(axis_point + motion * (radius + CAPSULES[3][2] - 1.0), radius)
    assert link_distances(free.q[row], sphere, 0)[3] < 0.0  # the free finger would pass through
    closing = close_finger(sphere, 0)
    _check_rows(closing)
    assert closing.order[0] == "distal"
    first = int(np.flatnonzero(closing.in_contact[:, 3])[0])
    assert first <= row
    assert _equilibrium_residual(closing) < 1e-6


def test_an_object_out_of_reach_is_never_touched() -> None:
    free = close_finger(None, 0)
    far = Sphere(_in_front(0, [-60.0, 0.0, 60.0]), 15.0)  # behind the finger
    closing = close_finger(far, 0)
    assert closing.status == Status.UNREACHABLE and "never touches" in closing.reason
    assert not closing.in_contact.any() and closing.order == () and closing.ejections == ()
    assert closing.distances.min() > 5.0
    np.testing.assert_allclose(closing.q, free.q, atol=1e-9)


# ------------------------------------------------------------------------------ cases
@pytest.mark.parametrize("name", list(GRASP_CASES))
def test_the_documented_cases(name: str) -> None:
    case = grasp_case(name)
    grasp = case.close()
    assert grasp.status == Status.OK, grasp.reason
    assert grasp.held == case.held and (grasp.epsilon > 0) == case.held
    for finger, closing in enumerate(grasp.fingers):
        _check_rows(closing)
        assert closing.order == case.order[finger]
        assert tuple(link for link, _ in closing.ejections) == case.ejections[finger]
        assert closing.stop == "stall"
        assert _equilibrium_residual(closing) < 1e-6
    # free of interference at every frame, as the README says
    clearance = hand_interference(grasp.postures, HAND).clearance
    assert np.nanmin(clearance) > 0.0 and grasp.interference_frame == -1


def test_an_ejection_is_a_contact_lost_while_the_actuator_pulls() -> None:
    closing = grasp_case("ejection").close().fingers[0]
    ((link, row),) = closing.ejections
    k = CONTACT_LINKS.index(link)
    assert closing.in_contact[row - 1, k] and closing.forces[row - 1, k] > 0.0
    assert not closing.in_contact[row, k] and closing.distances[row, k] > 0.0
    assert closing.actuator_force[row] > 0.0 and closing.actuator_force[row - 1] > 0.0
    assert closing.in_contact[row, CONTACT_LINKS.index("distal")]  # the distal took over


def test_the_grasp_case_table() -> None:
    assert set(GRASP_CASES) == {"cylinder", "sphere", "ejection"}
    with pytest.raises(ValueError, match="name must be one of"):
        grasp_case("banana")


# ------------------------------------------------------------------------------ hand
def test_the_net_wrench_is_the_sum_of_the_contact_forces() -> None:
    grasp = grasp_case("cylinder").close()
    centre = grasp_case("cylinder").obj.centre
    force = np.zeros(3)
    moment = np.zeros(3)
    for closing in grasp.fingers:
        for k in range(4):
            for site in range(3):
                f = closing.site_forces[-1, k, site]
                if f > 0:
                    vector = f * closing.site_normals[-1, k, site]
                    force += vector
                    moment += np.cross(closing.site_points[-1, k, site] - centre, vector)
    np.testing.assert_allclose(grasp.net_wrench, np.concatenate([force, moment]), atol=1e-12)
    # with one site per contact, the per-link fields give the same wrench
    per_link = np.zeros(6)
    for closing in grasp.fingers:
        f = closing.forces[-1]
        n = closing.contact_normals[-1]
        p = closing.contact_points[-1]
        per_link[:3] += (f[:, None] * n).sum(axis=0)
        per_link[3:] += np.cross(p - centre, f[:, None] * n).sum(axis=0)
    np.testing.assert_allclose(per_link, grasp.net_wrench, atol=1e-12)
    assert net_wrench([[1, 0, 0]], [[0, 1, 0]], [2.0], [0, 0, 0]).tolist() == [0, 2, 0, 0, 0, 2]


def _brute_force_epsilon(wrenches: np.ndarray) -> float:
    """The inscribed radius of the hull about the origin by enumerating every hyperplane
    through 6 of the points that leaves all points on one side (its facets)."""
    best = math.inf
    found = False
    for subset in itertools.combinations(range(len(wrenches)), 6):
        points = wrenches[list(subset)]
        base = points[1:] - points[0]
        _, sv, vt = np.linalg.svd(base)
        if sv[-1] < 1e-9:
            continue
        normal = vt[-1]
        offset = normal @ points[0]
        side = wrenches @ normal - offset
        if np.all(side <= 1e-9) or np.all(side >= -1e-9):
            found = True
            if np.all(side >= -1e-9):
                normal, offset = -normal, -offset
            if offset <= 1e-12:  # the origin is not strictly inside
                return 0.0
            best = min(best, offset)
    return best if found else 0.0


def _cone_wrenches(points, normals, centre, mu, edges, length):
    out = []
    for p, n in zip(points, normals, strict=True):
        n = np.asarray(n, float) / np.linalg.norm(n)
        helper = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
        t1 = np.cross(n, helper)
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for j in range(edges):
            a = 2 * math.pi * j / edges
            f = n + mu * (math.cos(a) * t1 + math.sin(a) * t2)
            out.append(np.concatenate([f, np.cross(np.asarray(p) - centre, f) / length]))
    return np.array(out)


def test_epsilon_of_two_opposed_contacts_on_a_sphere_is_zero() -> None:
    """Two antipodal point contacts with friction cannot resist a torque about the line
    through them (every force passes through that line or is parallel... the moment of each
    about it is zero): the hull lies in a 5-dimensional subspace, epsilon = 0."""
    r = 20.0
    points = [[r, 0, 0], [-r, 0, 0]]
    normals = [[-1, 0, 0], [1, 0, 0]]
    assert ferrari_canny_epsilon(points, normals, [0, 0, 0], 0.5, length=r) == 0.0
    wrenches = _cone_wrenches(points, normals, np.zeros(3), 0.5, CONE_EDGES, r)
    assert np.allclose(wrenches[:, 3], 0.0)  # the moment about the x axis is zero


def test_epsilon_of_three_contacts_120_degrees_apart() -> None:
    r = 20.0
    angles = np.radians([0.0, 120.0, 240.0])
    points = np.stack([r * np.cos(angles), r * np.sin(angles), 0 * angles], 1)
    normals = -points / r
    # frictionless: every normal passes through the centre, no moment at all
    assert ferrari_canny_epsilon(points, normals, [0, 0, 0], 0.0, length=r) == 0.0
    # with friction, 4-edge cones: the brute-force facets of the 12 primitive wrenches
    wrenches = _cone_wrenches(points, normals, np.zeros(3), 0.5, 4, r)
    expected = _brute_force_epsilon(wrenches)
    assert expected > 0.0
    got = ferrari_canny_epsilon(points, normals, [0, 0, 0], 0.5, edges=4, length=r)
    assert got == pytest.approx(expected, rel=1e-9)
    # invariances: translating the whole grasp; scaling the object with its length (a
    # rotation is not one: the linearised cones' edges are placed in each contact's frame)
    moved = ferrari_canny_epsilon(points + 7, normals, [7, 7, 7], 0.5, edges=4, length=r)
    assert moved == pytest.approx(got, rel=1e-9)
    scaled = ferrari_canny_epsilon(3 * points, normals, [0, 0, 0], 0.5, edges=4, length=3 * r)
    assert scaled == pytest.approx(got, rel=1e-9)
    # more friction, more quality
    assert ferrari_canny_epsilon(points, normals, [0, 0, 0], 0.8, edges=4, length=r) > got


def test_close_hand_reports_finger_interference() -> None:
    """The ball of the sphere case with f10 = 1 N: fingers 2 and 3 wrap further and their
    distal phalanges cross above it (the README's reason for f10 = 0.2 N in that case)."""
    grasp = grasp_case("sphere").close(f10=1.0)
    assert grasp.status == Status.INTERFERENCE and not grasp.held
    assert "distal phalanx" in grasp.reason and grasp.interference_frame > 0


# ------------------------------------------------------------------------------ bad inputs
def test_bad_closing_inputs_raise() -> None:
    sphere = Sphere(_in_front(0, [55.0, 0.0, 60.0]), 10.0)
    with pytest.raises(ValueError, match="intersects the palm"):
        close_finger(Sphere((0, 0, 5), 10.0), 0)
    with pytest.raises(ValueError, match="intersects the palm"):
        close_hand(Box((0, 0, -2), (20, 20, 5)))
    with pytest.raises(ValueError, match="intersects finger 1's intermediate at the start"):
        close_finger(Sphere(_in_front(0, [30.0, 0.0, 60.0]), 5.0), 0)
    with pytest.raises(ValueError, match="f10 must be > 0"):
        close_finger(sphere, 0, f10=-1.0)
    with pytest.raises(ValueError, match="f10 must be finite"):
        close_finger(sphere, 0, f10=np.nan)
    with pytest.raises(ValueError, match="steps must be >= 1"):
        close_finger(sphere, 0, steps=0)
    with pytest.raises(ValueError, match="finger must be 0, 1 or 2"):
        close_finger(sphere, 3)
    with pytest.raises(ValueError, match=r"start\[0\] \(theta1\).*joint stops"):
        close_finger(sphere, 0, start=grasp_configuration("neutral")[0] - [0.5, 0, 0, 0])
    with pytest.raises(ValueError, match="start must be a pose"):
        close_finger(sphere, 0, start="fist")
    with pytest.raises(ValueError, match="mu must be >= 0"):
        close_hand(sphere, mu=-0.1)
    with pytest.raises(TypeError, match="obj must be"):
        close_hand(None)
    with pytest.raises(ValueError, match="a contact must be on the link"):
        contact_equilibrium(grasp_configuration("neutral")[0], ["distal"], [[0, 0, 0]], [[1, 0, 0]])


# ------------------------------------------------------------------------------ progress, cancel
def test_progress_counts_every_step_and_leaves_the_result_unchanged() -> None:
    """close_hand tells its progress from 0 (inputs checked) to the total, never backwards,
    at least once per row of each finger; the closing is the one computed without it."""
    case = grasp_case("sphere")
    calls: list[tuple[int, int]] = []
    with_progress = case.close(steps=40, progress=lambda done, total: calls.append((done, total)))
    plain = case.close(steps=40)
    total = 3 * (40 + 1) + 1
    assert {t for _, t in calls} == {total}
    done = [d for d, _ in calls]
    assert done[0] == 0 and done[-1] == total
    assert all(b >= a for a, b in itertools.pairwise(done))
    rows = sum(len(c) for c in plain.fingers)
    assert len(calls) >= rows - 3  # one per step (the final rows are the force balance)
    for a, b in zip(with_progress.fingers, plain.fingers, strict=True):
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.forces, b.forces)
    assert with_progress.epsilon == plain.epsilon
    # one finger: total = steps + 1
    finger_calls: list[tuple[int, int]] = []
    close_finger(case.obj, 0, f10=case.f10, steps=30, start=case.start,
                 progress=lambda d, t: finger_calls.append((d, t)))  # fmt: skip
    assert finger_calls[0] == (0, 31) and finger_calls[-1] == (31, 31)


def test_cancel_stops_the_closing_at_the_next_step() -> None:
    case = grasp_case("cylinder")
    stop = threading.Event()
    seen: list[int] = []

    def progress(done: int, total: int) -> None:
        seen.append(done)
        if done >= 5:
            stop.set()

    with pytest.raises(ClosingCancelled):
        case.close(progress=progress, cancel=stop)
    assert max(seen) == 5  # the step after the one that set it never ran
    # a callable works too, and an event already set runs only the input checks
    with pytest.raises(ClosingCancelled):
        close_finger(case.obj, 0, start=case.start, cancel=lambda: True)
    calls: list[int] = []
    with pytest.raises(ClosingCancelled):
        case.close(cancel=stop, progress=lambda d, t: calls.append(d))
    assert calls == [0]
    with pytest.raises(ValueError, match="intersects the palm"):  # checks come first
        close_hand(Sphere((0, 0, 5), 10.0), cancel=stop)
    with pytest.raises(TypeError, match="cancel must be"):
        close_hand(case.obj, start=case.start, cancel=3)
    with pytest.raises(TypeError, match="progress must be"):
        close_finger(case.obj, 0, start=case.start, progress="yes")

"""The three-finger Hamon hand: finger placement, grasp presets, hand pose and fingertip IK.

Hamon, Chablat and Plestan (2021), section 2.2: three identical spatial fingers on a palm; the
finger centres G1, G2, G3 are the sphere centres C of the fingers' spherical mechanisms; the
neutral, cylindrical and spherical grasps are reached by each finger's own spherical mechanism
(theta2), which turns the plane of that finger's intermediate and distal phalanges. Figure 3 (the
placement) is missing from the paper; the placement chosen here, the reasons for it and every
number are in ``kinematics/README.md`` and drawn in ``assets/hand/hand_layout.png``.

Frames (mm, rad), stated once::

    palm frame H   origin O at the centre of the palm's top face; z along the palm normal, out of
                   the palm (the fingers point along +z at home); x from finger 1 (the thumb-like
                   finger at G1) towards the pair 2, 3 in the default placement; y = z cross x.
    finger frame B_i   the base frame B of :mod:`kinematics.spherical_finger` for finger i,
                   placed by  T_H_Bi = Trans(G_i) Rot_z(yaw_i),  G_i = (x_i, y_i, h),
                   h = l1 / 2 = the height of C above the O1 axis at home, so that every O1 axis
                   (and P11, O2, O5) lies on the palm's top face z = 0.

A finger closes towards the +x of its own frame B_i. Finger i is index i - 1 in every ``(3, ...)``
axis (``finger=0`` is the paper's finger 1).

The finger plane of finger i is the plane of its intermediate and distal phalanges: it passes
through C = G_i and its normal is the O6 axis (O3 -> O4, the ``y`` axis of the ``coupler`` link
frame). theta2 turns it about C while keeping it nearly perpendicular to the palm (its normal
rises 1.27 deg out of the palm plane at a turn of +-30 deg, 0 at home). Its *turn* is the
top-view angle of that plane from its home orientation, right-handed about +z (theta2 above home
turns it counterclockwise seen from above; 1.35 deg of turn per deg of theta2 at home).

Grasp presets (:data:`GRASP_PRESETS`, :func:`grasp_configuration`): theta1, theta6, theta7 at home
(open, straight fingers: the pre-shape the underactuated fingers close from) and theta2 per
finger from a geometric rule, solved to machine precision for the current design:

* neutral: theta2 at home for all three (the paper's "neutral position (home position)").
* cylindrical: every finger plane contains the opposition direction (``opposition_angle`` in the
  palm plane, +x by default): the three top-view lines are parallel, fingers 2, 3 side by side
  facing finger 1; the normals are parallel to 1.3 deg (finger 1 to 2 or 3; 2.5 deg from 2 to 3).
* spherical: every finger plane passes through the grasp centre (``grasp_centre`` at the height
  of the finger centres): the three top-view lines meet there, 120 deg apart by default.

Joint stops (:attr:`HandParams.joint_limits`, ``(4, 2)``): theta1 from home (the open stop) to
home + 45 deg, theta2 in (-160, -40) deg, theta6 and theta7 from home (straight) to home + 90 deg;
the reasons are in ``kinematics/README.md``.

The fingertip inverse kinematics, within the stops and free of interference, is
:func:`kinematics.hand_ik.solve_fingertip_ik`; this module holds the fingertip model it uses
(:func:`_tip`, the engine's construction at theta1 home, tested equal to it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from types import MappingProxyType

import numpy as np

from kinematics import spherical_finger_loops as loops
from kinematics._validation import (
    as_finite_scalar,
    as_float_array,
    require_in_range,
    require_positive,
)
from kinematics.spherical_finger import (
    LINK_NAMES,
    POINT_NAMES,
    SphericalFingerParams,
    finger_geometry,
    home_configuration,
)
from kinematics.spherical_finger_model import finger_model
from kinematics.status import Status

__all__ = [
    "FINGER_COUNT",
    "GRASP_NAMES",
    "GRASP_PRESETS",
    "LINK_NAMES",
    "POINT_NAMES",
    "GraspPreset",
    "HandParams",
    "HandPose",
    "base_frames",
    "finger_centres",
    "grasp_configuration",
    "hand_pose",
    "hand_pose_update",
]

_DEG = math.pi / 180.0
FINGER_COUNT = 3
GRASP_NAMES: tuple[str, ...] = ("neutral", "cylindrical", "spherical")

#: theta2 nodes of the table that brackets the roots of the plane conditions (over theta2_range).
_PLANE_TABLE_NODES = 321
#: Newton / bisection iterations allowed for one plane root.
_PLANE_ROOT_ITERATIONS = 60
#: Complex-step size (rad): exact first derivatives in float64.
_COMPLEX_STEP = 1.0e-30
#: grid per joint on which the joint-limit box is checked to assemble (HandParams validation).
_BOX_CHECK_NODES = 9
_BOX_CHECK_THETA1_NODES = 5

_DEFAULT_RING_RADIUS = 60.0


def _ring_centres(radius: float) -> tuple[tuple[float, float], ...]:
    """G1 at (-r, 0), G2 at (r/2, r sqrt(3)/2), G3 at (r/2, -r sqrt(3)/2): 120 deg apart."""
    half_chord = radius * math.sqrt(3.0) / 2.0
    return ((-radius, 0.0), (radius / 2.0, half_chord), (radius / 2.0, -half_chord))


_DEFAULT_CENTRES = _ring_centres(_DEFAULT_RING_RADIUS)
#: finger 1 faces +x; fingers 2, 3 face halfway between -x (cylindrical) and O (spherical).
_DEFAULT_YAWS = (0.0, -150.0 * _DEG, 150.0 * _DEG)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


def _pair(name: str, value: object) -> tuple[float, float]:
    try:
        items = tuple(value)  # type: ignore[arg-type]
    except TypeError as error:
        raise TypeError(f"HandParams.{name} must be a pair of numbers; got {value!r}") from error
    if len(items) != 2:
        raise ValueError(f"HandParams.{name} must be a pair of numbers; got {value!r}")
    return (
        as_finite_scalar(f"HandParams.{name}[0]", items[0]),
        as_finite_scalar(f"HandParams.{name}[1]", items[1]),
    )


def _ordered_pair(name: str, value: object, unit: str) -> tuple[float, float]:
    low, high = _pair(name, value)
    if not low < high:
        raise ValueError(
            f"HandParams.{name} must be ordered, low < high; got ({low!r}, {high!r}) {unit}"
        )
    return low, high


@dataclass(frozen=True)
class HandParams:
    """The hand: finger design, palm, placement of the three fingers and their joint limits.

    ``HandParams()`` is the placement documented in ``kinematics/README.md``: the centres on
    a circle of radius 60 mm about O, 120 deg apart (G1 = (-60, 0), G2 = (30, 51.96),
    G3 = (30, -51.96) mm), finger 1 facing +x (yaw 0), fingers 2 and 3 at yaw -150 and +150 deg,
    i.e. halfway between facing -x (cylindrical) and facing O (spherical), so that the neutral
    (home) posture lies between the two grasps and each grasp turns the planes of fingers 2 and 3
    by 30 deg.

    Attributes:
        finger: the design of the three (identical) fingers.
        centres: ``((x1, y1), (x2, y2), (x3, y3))`` mm: G_i (the point C of finger i) in the palm
            plane; G_i's height h = l1/2 above the palm face follows from the design.
        yaws: ``(yaw1, yaw2, yaw3)`` rad: rotation of finger i's base frame B_i about the palm
            normal (+z): B_i's +x, the side the finger closes towards, is at angle yaw_i from H's
            +x. Stored wrapped to (-pi, pi].
        grasp_centre: ``(x, y)`` mm: the point, at the height of the finger centres, through
            which the spherical preset turns every finger plane.
        opposition_angle: rad: direction in the palm plane that every finger plane contains in
            the cylindrical preset (0: the x axis).
        palm_radius: mm, radius of the palm disc (every G_i must lie inside it); the palm is
            a body of the interference check (:mod:`kinematics.interference`).
        palm_thickness: mm: the palm occupies -palm_thickness <= z <= 0.
        theta1_flexion: ``(low, high)`` rad, relative to home: the stops of the proximal joint
            theta1 (the joint the actuator closes). Default (0, 45) deg: home is the open stop
            (opening further puts the five-bar coupler into the palm at 1.1 deg), and the finger
            closes by up to 45 deg: beyond about 47 deg, with the phalanges flexed, the actuator
            comes within 5 deg of its dead centre (near_singular: it can no longer close the
            finger), while the straight finger alone would stay free of the palm up to 85.8 deg.
        theta2_range: ``(low, high)`` rad: the stops of theta2, within the working mode
            (-pi, 0) of the spherical 4R and containing home. Default (-160, -40) deg: the
            straight finger is free of interference over it (its cranks meet the intermediate
            phalanx beyond about -165 and -30 deg, and each other nearer the 4R's mode-change
            points); the finger plane turns by -71 to +70 deg.
        theta6_flexion, theta7_flexion: ``(low, high)`` rad, relative to the home value: the
            stops of theta6 and theta7 (home = straight finger). Default (0, 90) deg: from
            straight to a right angle at each joint, no hyperextension, as for the coupled finger.

    Raises:
        ValueError: a field breaks its rule (non-finite, wrong length, coincident or too close
            centres, a centre off the palm, limits that exclude home or leave the 4R's working
            mode, a joint-limit box in which a loop cannot close, or a preset that no theta2 in
            ``theta2_range`` can realise); the message names the field and the rule.
        TypeError: a field of the wrong type.
    """

    finger: SphericalFingerParams = field(default_factory=SphericalFingerParams)
    centres: tuple[tuple[float, float], ...] = _DEFAULT_CENTRES
    yaws: tuple[float, ...] = _DEFAULT_YAWS
    grasp_centre: tuple[float, float] = (0.0, 0.0)
    opposition_angle: float = 0.0
    palm_radius: float = 90.0
    palm_thickness: float = 20.0
    theta1_flexion: tuple[float, float] = (0.0, 45.0 * _DEG)
    theta2_range: tuple[float, float] = (-160.0 * _DEG, -40.0 * _DEG)
    theta6_flexion: tuple[float, float] = (0.0, 90.0 * _DEG)
    theta7_flexion: tuple[float, float] = (0.0, 90.0 * _DEG)

    def __post_init__(self) -> None:
        if not isinstance(self.finger, SphericalFingerParams):
            raise TypeError(
                "HandParams.finger must be a SphericalFingerParams; got "
                f"{type(self.finger).__name__}"
            )
        set_ = object.__setattr__
        try:
            raw = tuple(self.centres)
        except TypeError as error:
            raise TypeError(
                f"HandParams.centres must be 3 pairs (x, y) in mm; got {self.centres!r}"
            ) from error
        if len(raw) != FINGER_COUNT:
            raise ValueError(
                f"HandParams.centres must hold {FINGER_COUNT} pairs (x, y) in mm, "
                f"one per finger; got {len(raw)}"
            )
        centres = tuple(_pair(f"centres[{i}]", c) for i, c in enumerate(raw))
        set_(self, "centres", centres)
        try:
            raw_yaws = tuple(self.yaws)
        except TypeError as error:
            raise TypeError(f"HandParams.yaws must be 3 angles (rad); got {self.yaws!r}") from error
        if len(raw_yaws) != FINGER_COUNT:
            raise ValueError(
                f"HandParams.yaws must hold {FINGER_COUNT} angles (rad), one per "
                f"finger; got {len(raw_yaws)}"
            )
        yaws = tuple(
            _wrap(as_finite_scalar(f"HandParams.yaws[{i}]", y)) for i, y in enumerate(raw_yaws)
        )
        set_(self, "yaws", yaws)
        set_(self, "grasp_centre", _pair("grasp_centre", self.grasp_centre))
        set_(
            self,
            "opposition_angle",
            as_finite_scalar("HandParams.opposition_angle", self.opposition_angle),
        )
        for name in ("palm_radius", "palm_thickness"):
            require_positive(f"HandParams.{name}", getattr(self, name))
            set_(self, name, float(getattr(self, name)))

        radius = finger_model(self.finger).radius
        for i, (x, y) in enumerate(centres):
            if not math.hypot(x, y) < self.palm_radius:
                raise ValueError(
                    f"HandParams.centres[{i}] = ({x:g}, {y:g}) mm must lie on the palm: its "
                    f"distance {math.hypot(x, y):.6g} mm from O must be < palm_radius = "
                    f"{self.palm_radius:g} mm"
                )
        for i in range(FINGER_COUNT):
            for j in range(i + 1, FINGER_COUNT):
                gap = math.dist(centres[i], centres[j])
                if not gap >= radius:
                    raise ValueError(
                        f"HandParams.centres[{i}] and centres[{j}] are {gap:.6g} mm apart; finger "
                        f"centres must be distinct and at least one sphere radius R = "
                        f"l1 / (2 sin(alpha/2)) = {radius:.6g} mm apart (a centre may not lie "
                        "inside another finger's spherical mechanism)"
                    )

        home = home_configuration(self.finger)
        low2, high2 = _ordered_pair("theta2_range", self.theta2_range, "rad")
        require_in_range(
            "HandParams.theta2_range[0]",
            low2,
            -math.pi,
            0.0,
            low_inclusive=False,
            high_inclusive=False,
            unit="rad (the 4R's working mode is (-pi, 0))",
        )
        require_in_range(
            "HandParams.theta2_range[1]",
            high2,
            -math.pi,
            0.0,
            low_inclusive=False,
            high_inclusive=False,
            unit="rad (the 4R's working mode is (-pi, 0))",
        )
        if not low2 <= home[1] <= high2:
            raise ValueError(
                f"HandParams.theta2_range = ({low2!r}, {high2!r}) rad must contain the home "
                f"theta2 = {home[1]!r} rad (the neutral preset)"
            )
        set_(self, "theta2_range", (low2, high2))
        for name in ("theta1_flexion", "theta6_flexion", "theta7_flexion"):
            low, high = _ordered_pair(name, getattr(self, name), "rad")
            if not (low <= 0.0 <= high and high - low < 2.0 * math.pi):
                raise ValueError(
                    f"HandParams.{name} = ({low!r}, {high!r}) rad (relative to home) must "
                    "contain 0 (the straight finger of the presets) and span less than a turn"
                )
            set_(self, name, (low, high))
        # Derived data; raises ValueError if the limit box does not assemble or a preset cannot
        # be realised within theta2_range.
        _constants(self)

    @property
    def joint_limits(self) -> np.ndarray:
        """``(4, 2)`` rad: the stops (low, high) of theta1, theta2, theta6 and theta7."""
        return _constants(self).limits.copy()

    @property
    def centre_height(self) -> float:
        """h, mm: height of every G_i above the palm face (l1/2: the O1 axes lie on the face)."""
        return _constants(self).height


def _check_params(params: object) -> HandParams:
    if not isinstance(params, HandParams):
        raise TypeError(f"params must be a HandParams; got {type(params).__name__}")
    return params


def _check_finger(finger: object) -> int:
    if isinstance(finger, bool) or not isinstance(finger, (int, np.integer)):
        raise TypeError(f"finger must be an int 0, 1 or 2; got {finger!r}")
    if not 0 <= int(finger) < FINGER_COUNT:
        raise ValueError(
            f"finger must be 0, 1 or 2 (the paper's fingers 1, 2, 3 at G1, G2, G3); got {finger!r}"
        )
    return int(finger)


def _wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - angle, 2.0 * np.pi))


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------------------------
# The fingertip model used by the IK (theta1 at home; checked against the engine in the tests)
# --------------------------------------------------------------------------------------------


def _coupler(th2: np.ndarray, finger: SphericalFingerParams, k) -> tuple[np.ndarray, ...]:
    """P6, x_c, y_c, z_c (each ``(..., 3)``) in the finger frame B at theta1 home.

    The engine's own spherical 4R (:func:`kinematics.spherical_finger_loops.spherical_four_bar`,
    analytic, so complex-step safe), at theta1 home (where F = B). y_c (O3 -> O4, the O6 axis) is
    the normal of the finger plane, which passes through C (P6 . y_c = 0).
    """
    th2 = np.asarray(th2)
    maths = loops.NUMPY_COMPLEX if np.iscomplexobj(th2) else loops.NUMPY
    four = loops.spherical_four_bar(th2, k.constants, maths)
    shape = np.shape(th2)
    return tuple(loops.as_array(v, shape) for v in (four.p6, four.x_c, four.y_c, four.z_c))


def _tip(x: np.ndarray, finger: SphericalFingerParams, k) -> np.ndarray:
    """Fingertip in B at theta1 home for x = (theta2, theta6, theta7) ``(..., 3)`` -> ``(..., 3)``.

    Eqs (11)-(12): the intermediate phalanx at theta6 from z_c towards x_c in the finger plane,
    the distal one turned further by theta7 - (pi - delta7).
    """
    p6, x_c, _, z_c = _coupler(x[..., 0], finger, k)
    a6 = x[..., 1]
    a7 = a6 + x[..., 2] - (math.pi - finger.delta7)
    along_x = finger.l2 * np.sin(a6) + finger.l3 * np.sin(a7)
    along_z = finger.l2 * np.cos(a6) + finger.l3 * np.cos(a7)
    return p6 + along_x[..., None] * x_c + along_z[..., None] * z_c


def _tip_and_jacobian(x: np.ndarray, finger, k) -> tuple[np.ndarray, np.ndarray]:
    """tip ``(3,)`` and d tip / d x ``(3, 3)`` (columns theta2, theta6, theta7), complex step."""
    probes = x[None, :] + 1j * _COMPLEX_STEP * np.eye(3)
    values = _tip(probes, finger, k)
    return np.real(values[0]), np.imag(values).T / _COMPLEX_STEP


def _plane_normal_b(th2: np.ndarray, finger, k) -> np.ndarray:
    return _coupler(th2, finger, k)[2]


# --------------------------------------------------------------------------------------------
# Derived constants of a hand (cached per HandParams)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _HandConstants:
    height: float
    base_frames: np.ndarray  # (3, 4, 4) T_H_Bi
    rotations: np.ndarray  # (3, 3, 3)
    origins: np.ndarray  # (3, 3) G_i in H
    limits: np.ndarray  # (4, 2)
    theta2_table: np.ndarray  # (N,)
    normal_table: np.ndarray  # (N, 3) y_c in B over theta2_table
    presets: Mapping[str, np.ndarray]  # name -> (3, 4)


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@lru_cache(maxsize=32)
def _constants(params: HandParams) -> _HandConstants:
    finger = params.finger
    k = finger_model(finger)
    home = home_configuration(finger)
    height = float(-k.p1[2])  # C above the O1 axis: z1 sin(theta1_home) = l1/2
    rotations = np.stack([_rot_z(y) for y in params.yaws])
    origins = np.array([[x, y, height] for x, y in params.centres])
    frames = np.zeros((FINGER_COUNT, 4, 4))
    frames[:, :3, :3] = rotations
    frames[:, :3, 3] = origins
    frames[:, 3, 3] = 1.0
    limits = np.array([
        [home[0] + params.theta1_flexion[0], home[0] + params.theta1_flexion[1]],
        list(params.theta2_range),
        [home[2] + params.theta6_flexion[0], home[2] + params.theta6_flexion[1]],
        [home[3] + params.theta7_flexion[0], home[3] + params.theta7_flexion[1]],
    ])  # fmt: skip
    _check_box_assembles(params, limits)
    table = np.linspace(limits[1, 0], limits[1, 1], _PLANE_TABLE_NODES)
    normals = _plane_normal_b(table, finger, k)
    partial = _HandConstants(
        height=height, base_frames=_read_only(frames), rotations=_read_only(rotations),
        origins=_read_only(origins), limits=_read_only(limits), theta2_table=_read_only(table),
        normal_table=_read_only(normals), presets=MappingProxyType({}),
    )  # fmt: skip
    presets = {name: _read_only(_solve_preset(name, params, partial)) for name in GRASP_NAMES}
    return _HandConstants(**{**partial.__dict__, "presets": MappingProxyType(presets)})


def _check_box_assembles(params: HandParams, limits: np.ndarray) -> None:
    """Every pose of the joint-limit box must assemble: checked on a grid.

    theta1 turns the whole finger about the O1 axis and enters only the actuator's loop (P11 is
    on the palm), so it gets fewer nodes than the joints that close the 4R, five-bar and RSSR.
    """
    axes = [np.linspace(*limits[0], _BOX_CHECK_THETA1_NODES)]
    axes += [np.linspace(lo, hi, _BOX_CHECK_NODES) for lo, hi in limits[1:]]
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)
    geometry = finger_geometry(q, params.finger)
    # near_singular poses assemble (their forces are merely unreliable): they may lie inside.
    assembles = geometry.ok | (geometry.status == Status.NEAR_SINGULAR.value)
    bad = np.flatnonzero(~assembles)
    if bad.size:
        first = q[bad[0]]
        raise ValueError(
            "the joint limits (HandParams.theta1_flexion, theta2_range, theta6_flexion, "
            "theta7_flexion) must lie where the finger assembles; at (theta1, theta2, theta6, "
            f"theta7) = ({first[0] / _DEG:.4g}, {first[1] / _DEG:.4g}, {first[2] / _DEG:.4g}, "
            f"{first[3] / _DEG:.4g}) deg: {geometry.reason[bad[0]]}"
        )


# --------------------------------------------------------------------------------------------
# Plane roots: theta2 such that the finger plane (through C, normal y_c(theta2)) contains w
# --------------------------------------------------------------------------------------------


def _plane_roots(w_b: np.ndarray, finger, consts: _HandConstants) -> list[float]:
    """Every theta2 in the theta2 range with y_c(theta2) . w_b = 0, sorted, to machine precision.

    w_b ``(3,)`` is a direction or a point (relative to C) in the finger frame B. The sign
    changes of the tabulated function bracket the roots; each is refined by Newton's method
    (complex-step derivative) kept inside its bracket by bisection.
    """
    k = finger_model(finger)
    table = consts.theta2_table
    g = consts.normal_table @ w_b
    roots: list[float] = []
    for i in np.flatnonzero(g == 0.0):
        roots.append(float(table[i]))
    for i in np.flatnonzero(g[:-1] * g[1:] < 0.0):
        roots.append(
            _refine_root(float(table[i]), float(table[i + 1]), float(g[i]), w_b, finger, k)
        )
    return sorted(roots)


def _refine_root(lo: float, hi: float, g_lo: float, w_b, finger, k) -> float:
    x = lo - g_lo * (hi - lo) / (float(_plane_normal_b(np.array(hi), finger, k) @ w_b) - g_lo)
    for _ in range(_PLANE_ROOT_ITERATIONS):
        value = _plane_normal_b(np.array(x + 1j * _COMPLEX_STEP), finger, k) @ w_b
        g, slope = float(np.real(value)), float(np.imag(value)) / _COMPLEX_STEP
        if g == 0.0:
            return x
        if (g < 0.0) == (g_lo < 0.0):
            lo, g_lo = x, g
        else:
            hi = x
        step = g / slope if slope != 0.0 else math.inf
        candidate = x - step
        if not lo < candidate < hi:
            candidate = 0.5 * (lo + hi)
        if abs(candidate - x) <= 4e-16 * max(1.0, abs(x)):
            return candidate
        x = candidate
    return x


# --------------------------------------------------------------------------------------------
# Grasp presets
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GraspPreset:
    """One grasp posture of the hand (section 2.2).

    Attributes:
        name: "neutral", "cylindrical" or "spherical".
        rule: the geometric rule theta2 of each finger satisfies (theta1, theta6, theta7 stay at
            home: open, straight fingers).
        description: a sentence for a GUI or a lesson.
    """

    name: str
    rule: str
    description: str


GRASP_PRESETS: Mapping[str, GraspPreset] = MappingProxyType({
    "neutral": GraspPreset(
        "neutral",
        "theta2 = home (Eq 2) for every finger",
        "All three spherical mechanisms at home, where the springs return them: finger 1 faces "
        "the centre, fingers 2 and 3 face halfway between the cylindrical and spherical grasps.",
    ),
    "cylindrical": GraspPreset(
        "cylindrical",
        "every finger plane contains the opposition direction (opposition_angle in the palm "
        "plane): y_c . d = 0",
        "Fingers 2 and 3 turn their planes until they are parallel to finger 1's: the two "
        "fingers side by side face the thumb-like finger 1 and wrap a cylinder lying across "
        "the palm.",
    ),
    "spherical": GraspPreset(
        "spherical",
        "every finger plane passes through the grasp centre (at the height of the finger "
        "centres): y_c . (X - G_i) = 0",
        "Fingers 2 and 3 turn their planes the other way until the three planes meet at the "
        "grasp centre, 120 deg apart: the fingers close towards one point around a ball.",
    ),
})  # fmt: skip


def _solve_preset(name: str, params: HandParams, consts: _HandConstants) -> np.ndarray:
    finger = params.finger
    home = home_configuration(finger)
    q = np.broadcast_to(home, (FINGER_COUNT, 4)).copy()
    if name == "neutral":
        return q
    k = finger_model(finger)
    for i in range(FINGER_COUNT):
        rotation = consts.rotations[i]
        if name == "cylindrical":
            a = params.opposition_angle
            w_h = np.array([math.cos(a), math.sin(a), 0.0])
            what = f"contain the opposition direction at {a / _DEG:.6g} deg"
        else:
            w_h = np.array([*params.grasp_centre, consts.height]) - consts.origins[i]
            what = f"pass through the grasp centre {params.grasp_centre}"
        w_b = rotation.T @ w_h
        home_value = float(_plane_normal_b(np.array(home[1]), finger, k) @ w_b)
        if abs(home_value) <= 1e-12 * max(1.0, float(np.linalg.norm(w_b))):
            q[i, 1] = home[1]  # already true at home (finger 1 in the default placement)
        else:
            roots = _plane_roots(w_b, finger, consts)
            if not roots:
                low, high = params.theta2_range
                raise ValueError(
                    f"the {name} preset needs finger {i + 1}'s plane to {what}, which no theta2 "
                    f"in theta2_range = ({low / _DEG:.4g}, {high / _DEG:.4g}) deg achieves: "
                    "change HandParams.centres, yaws, grasp_centre or opposition_angle"
                )
            q[i, 1] = min(roots, key=lambda r: abs(r - home[1]))
        if name == "spherical":
            closing = _closing_direction_h(q[i], params, consts, i)
            if not float(closing @ w_h) > 0.0:
                raise ValueError(
                    f"the spherical preset needs finger {i + 1} to close towards the grasp "
                    f"centre {params.grasp_centre}, but it faces away from it: change "
                    "HandParams.yaws or grasp_centre"
                )
    return q


def _closing_direction_h(q: np.ndarray, params: HandParams, consts, i: int) -> np.ndarray:
    """The horizontal direction in finger i's plane towards which it closes, in H."""
    finger = params.finger
    _, _, y_c, _ = _coupler(np.array(q[1]), finger, finger_model(finger))
    direction = consts.rotations[i] @ np.cross(y_c, [0.0, 0.0, 1.0])
    return direction / np.linalg.norm(direction)


def grasp_configuration(name: str, params: HandParams | None = None) -> np.ndarray:
    """The hand posture of a grasp preset, ``(3, 4)`` rad (row i: finger i's q).

    theta1, theta6, theta7 are at home for every finger; theta2 follows the preset's rule
    (:data:`GRASP_PRESETS`), solved for the design and placement in ``params`` to machine
    precision (the root nearest home within ``theta2_range``). For ``HandParams()``:
    neutral (-109.482, -109.482, -109.482) deg, cylindrical (-109.482, -130.485, -85.396) deg and
    spherical (-109.482, -85.396, -130.485) deg for theta2 of fingers (1, 2, 3): the planes of
    fingers 2 and 3 turn by (-30, +30) deg and (+30, -30) deg.

    Raises:
        ValueError: an unknown name.
    """
    params = HandParams() if params is None else _check_params(params)
    if name not in GRASP_PRESETS:
        raise ValueError(f"name must be one of {GRASP_NAMES}; got {name!r}")
    return _constants(params).presets[name].copy()


# --------------------------------------------------------------------------------------------
# Hand pose
# --------------------------------------------------------------------------------------------


def base_frames(params: HandParams | None = None) -> np.ndarray:
    """``(3, 4, 4)`` T_H_Bi: finger i's base frame B_i in the palm frame H."""
    params = HandParams() if params is None else _check_params(params)
    return _constants(params).base_frames.copy()


def finger_centres(params: HandParams | None = None) -> np.ndarray:
    """``(3, 3)`` mm: G1, G2, G3 in the palm frame H, at height ``params.centre_height``."""
    params = HandParams() if params is None else _check_params(params)
    return _constants(params).origins.copy()


@dataclass(frozen=True, eq=False)
class HandPose:
    """The three fingers at a batch of hand postures, in the palm frame H (mm, rad).

    Attributes (batch shape ``(...)`` is that of ``q[..., 0, 0]``):
        q: ``(..., 3, 4)`` rad, row i = finger i's (theta1, theta2, theta6, theta7).
        base_frames: ``(3, 4, 4)`` T_H_Bi.
        link_frames: ``(..., 3, L, 4, 4)`` T_H_link per finger, links in the order of
            :data:`LINK_NAMES` (L = 15).
        points: ``(..., 3, N, 3)`` the named points per finger, order of :data:`POINT_NAMES`.
        contact_points: ``(..., 3, 4, 3)`` S1..S4 per finger.
        contact_directions: ``(..., 3, 4, 3)`` unit n1..n4 (force of the finger on the object).
        fingertips: ``(..., 3, 3)``.
        plane_normals: ``(..., 3, 3)`` unit normal of each finger plane (the O6 axis O3 -> O4);
            the plane passes through G_i.
        plane_turns: ``(..., 3)`` rad: top-view angle of each finger plane from its home
            orientation, right-handed about +z (0 at home).
        status: ``(..., 3)`` str (``Status`` values) per finger, from
            :func:`kinematics.spherical_finger.finger_geometry`.
        reason: ``(..., 3)`` str, empty when ok.
    """

    q: np.ndarray
    base_frames: np.ndarray
    link_frames: np.ndarray
    points: np.ndarray
    contact_points: np.ndarray
    contact_directions: np.ndarray
    fingertips: np.ndarray
    plane_normals: np.ndarray
    plane_turns: np.ndarray
    status: np.ndarray
    reason: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """``(..., 3)`` bool: the finger assembles and is regular."""
        return self.status == Status.OK.value


def _finger_arrays(q: np.ndarray, params: HandParams, fingers: list[int]) -> dict:
    """The :class:`HandPose` arrays of the fingers ``fingers`` (their rows of ``q``, shape
    ``(..., len(fingers), 4)``), each finger in its own base frame's place."""
    consts = _constants(params)
    geometry = finger_geometry(q, params.finger)
    base, rot, origin = (consts.base_frames[fingers], consts.rotations[fingers],
                         consts.origins[fingers])  # fmt: skip
    coupler = geometry.link_frames[..., LINK_NAMES.index("coupler"), :3, 1]  # y_c in B
    return {
        "link_frames": np.einsum("fij,...fljk->...flik", base, geometry.link_frames),
        "points": np.einsum("fij,...fpj->...fpi", rot, geometry.points) + origin[:, None, :],
        "contact_points": np.einsum("fij,...fpj->...fpi", rot, geometry.contact_points)
        + origin[:, None, :],
        "contact_directions": np.einsum("fij,...fpj->...fpi", rot, geometry.contact_directions),
        "fingertips": np.einsum("fij,...fj->...fi", rot, geometry.fingertip) + origin,
        "plane_normals": np.einsum("fij,...fj->...fi", rot, coupler),
        "plane_turns": np.arctan2(-coupler[..., 0], coupler[..., 1]),
        "status": geometry.status,
        "reason": geometry.reason,
    }


def hand_pose(q: object, params: HandParams | None = None) -> HandPose:
    """Every finger's link frames, points and contacts in the palm frame, vectorised.

    Args:
        q: ``(..., 3, 4)`` float, rad: per finger (theta1, theta2, theta6, theta7); any values
            (no joint limit is applied; the status says where a finger cannot be assembled).
        params: the hand.

    Returns:
        :class:`HandPose` with batch shape ``q.shape[:-2]``.

    Raises:
        ValueError: ``q`` has the wrong shape or a NaN/inf entry.
        TypeError: ``params`` is not a :class:`HandParams`.
    """
    params = HandParams() if params is None else _check_params(params)
    q = as_float_array("q", q, (FINGER_COUNT, 4))
    arrays = _finger_arrays(q, params, list(range(FINGER_COUNT)))
    return HandPose(
        q=_read_only(q),
        base_frames=_constants(params).base_frames.copy(),
        **{name: _read_only(value) for name, value in arrays.items()},
    )


def hand_pose_update(
    previous: HandPose, q: object, params: HandParams | None, fingers: object
) -> HandPose:
    """:func:`hand_pose` of one posture ``q`` that differs from ``previous``' only in the
    fingers ``fingers`` (a slider moves one): only those are evaluated, the others' arrays are
    ``previous``'. The result equals ``hand_pose(q, params)``.

    Args:
        previous: :func:`hand_pose` of one posture (batch shape ()) of the same hand.
        q: ``(3, 4)`` float, rad: the new posture.
        params: the hand ``previous`` was computed with.
        fingers: the indices (0, 1, 2) of the fingers whose rows of ``q`` differ.

    Raises:
        TypeError: ``previous`` is not a :class:`HandPose`, ``params`` not a
            :class:`HandParams`.
        ValueError: ``q`` not (3, 4) finite, ``previous`` a batch, or ``fingers`` not among
            0, 1, 2.
    """
    params = HandParams() if params is None else _check_params(params)
    if not isinstance(previous, HandPose):
        raise TypeError(f"previous must be a HandPose; got {type(previous).__name__}")
    q = as_float_array("q", q, (FINGER_COUNT, 4))
    if q.shape != (FINGER_COUNT, 4) or np.shape(previous.q) != (FINGER_COUNT, 4):
        raise ValueError(
            f"hand_pose_update takes one posture; got q {q.shape}, previous {np.shape(previous.q)}"
        )
    chosen = sorted({_check_finger(f) for f in fingers})  # type: ignore[union-attr]
    arrays = _finger_arrays(q[chosen], params, chosen) if chosen else {}
    fields = {}
    for name in ("link_frames", "points", "contact_points", "contact_directions", "fingertips",
                 "plane_normals", "plane_turns", "status", "reason"):  # fmt: skip
        if name in ("status", "reason"):  # text: rebuilt (a fixed-width copy would cut it)
            text = [str(v) for v in np.asarray(getattr(previous, name))]
            for row, finger in enumerate(chosen):
                text[finger] = str(arrays[name][row])
            value = np.array(text)
        else:
            value = np.array(getattr(previous, name))
            if chosen:
                value[chosen] = arrays[name]
        value.setflags(write=False)
        fields[name] = value
    return HandPose(q=_read_only(q), base_frames=_constants(params).base_frames.copy(), **fields)

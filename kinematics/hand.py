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
home + 60 deg, theta2 in (-160, -40) deg, theta6 and theta7 from home (straight) to home + 90 deg;
the reasons are in ``kinematics/README.md``.

Fingertip inverse kinematics (:func:`solve_fingertip_ik`) for one finger over (theta2, theta6,
theta7) with theta1 held (``initial``'s, else home), within the stops: seeds from the structure
(the plane through C containing the target fixes theta2, a planar 2R then gives theta6, theta7),
then a box-constrained damped least-squares (Levenberg-Marquardt) on the fingertip with its exact
Jacobian (complex step); solutions that interfere (:mod:`kinematics.interference`: the finger
with itself, the palm and, given a posture, the other fingers) are rejected, the nearest pose
free of interference is searched where none is left, and the pose and its tip are finally
checked on :func:`kinematics.spherical_finger.finger_geometry`.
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
    "IK_TIP_TOLERANCE_MM",
    "LINK_NAMES",
    "POINT_NAMES",
    "FingertipIKResult",
    "GraspPreset",
    "HandParams",
    "HandPose",
    "base_frames",
    "finger_centres",
    "grasp_configuration",
    "hand_pose",
    "solve_fingertip_ik",
]

_DEG = math.pi / 180.0
FINGER_COUNT = 3
GRASP_NAMES: tuple[str, ...] = ("neutral", "cylindrical", "spherical")

#: The IK is ok when the fingertip is within this distance of the target (mm). The engine and the
#: IK's fingertip model agree to ~1e-13 mm; the solver reaches ~1e-13 mm on reachable targets.
IK_TIP_TOLERANCE_MM: float = 1.0e-9
#: theta2 nodes of the table that brackets the roots of the plane conditions (over theta2_range).
_PLANE_TABLE_NODES = 321
#: Newton / bisection iterations allowed for one plane root.
_PLANE_ROOT_ITERATIONS = 60
#: Levenberg-Marquardt iterations allowed to polish one pose, and its damping bounds.
_LM_POLISH_ITERATIONS = 20
_LM_LAMBDA_START = 1.0e-6
_LM_LAMBDA_MAX = 1.0e6
#: |J^T r| on the free variables below this fraction of |J| |r|: stationary (the residual is
#: orthogonal to every direction the fingertip can still move in).
_LM_GRADIENT_TOLERANCE = 1.0e-10
#: An accepted LM step shorter than this (rad) while the cost stalls counts as stationary.
_LM_STEP_TOLERANCE = 1.0e-13
#: Relative cost decrease below which an accepted LM step counts as a stall.
_LM_STALL = 1.0e-14
#: Finer theta2 grids (nodes, count) around the best node when searching the nearest pose: each
#: divides the spacing by (nodes - 1) / 2; table spacing 0.5 deg -> ~4e-6 deg after three.
_NEAREST_ZOOM_NODES = 41
_NEAREST_ZOOMS = 3
#: A 2R inverse solution this far (rad) outside a limit is rounding: it is clipped onto it (and
#: then polished). acos near 1 (a straight joint) loses half the digits: a pose exactly on the
#: straight limit comes back up to ~5e-8 rad outside it, so the slack must exceed sqrt(eps).
_LIMIT_SLACK = 1.0e-6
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
            theta1 (the joint the actuator closes). Default (0, 60) deg: home is the open stop
            (opening further puts the five-bar coupler into the palm at 1.1 deg), and the finger
            closes by up to 60 deg, where the straight finger still stands 30 deg above the palm
            face (it lies on the palm at 90 deg).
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
    theta1_flexion: tuple[float, float] = (0.0, 60.0 * _DEG)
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
    consts = _constants(params)
    geometry = finger_geometry(q, params.finger)
    rot, origin = consts.rotations, consts.origins
    frames = np.einsum("fij,...fljk->...flik", consts.base_frames, geometry.link_frames)
    points = np.einsum("fij,...fpj->...fpi", rot, geometry.points) + origin[:, None, :]
    contacts = np.einsum("fij,...fpj->...fpi", rot, geometry.contact_points) + origin[:, None, :]
    directions = np.einsum("fij,...fpj->...fpi", rot, geometry.contact_directions)
    coupler = geometry.link_frames[..., LINK_NAMES.index("coupler"), :3, 1]  # y_c in B
    turns = np.arctan2(-coupler[..., 0], coupler[..., 1])
    normals = np.einsum("fij,...fj->...fi", rot, coupler)
    tips = np.einsum("fij,...fj->...fi", rot, geometry.fingertip) + origin
    return HandPose(
        q=_read_only(q), base_frames=consts.base_frames.copy(), link_frames=_read_only(frames),
        points=_read_only(points), contact_points=_read_only(contacts),
        contact_directions=_read_only(directions), fingertips=_read_only(tips),
        plane_normals=_read_only(normals), plane_turns=_read_only(turns),
        status=_read_only(geometry.status), reason=_read_only(geometry.reason),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Fingertip inverse kinematics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FingertipIKResult:
    """Result of :func:`solve_fingertip_ik` for one finger and one target.

    Attributes:
        finger: 0, 1 or 2.   frame: "palm" or "finger", the frame of ``target`` and ``tip``.
        target: ``(3,)`` mm, the requested fingertip position.
        q: ``(4,)`` rad, (theta1 held, theta2, theta6, theta7): finite, within
            :attr:`HandParams.joint_limits` and assembled; for a target that cannot be reached,
            the nearest reachable pose found (free of interference where one was found).
        tip: ``(3,)`` mm, the fingertip at ``q`` (from
            :func:`kinematics.spherical_finger.finger_geometry`).
        ok: the target is reached free of interference: status ok.
        status: ``Status`` value: ok, unreachable, interference (reached only with interference),
            not_converged (or, should the final check find it, the pose's own singular /
            cannot_assemble status).
        reason: why not ok, in words (empty when ok).
        tip_error: mm, ``|tip - target|``.
        iterations: damped least-squares iterations used (over every seed tried).
    """

    finger: int
    frame: str
    target: np.ndarray
    q: np.ndarray
    tip: np.ndarray
    ok: bool
    status: str
    reason: str
    tip_error: float
    iterations: int


@dataclass
class _Run:
    x: np.ndarray
    error: float
    iterations: int
    stationary: bool


def _lm(
    x0: np.ndarray,
    target: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    finger,
    k,
    max_iterations: int,
) -> _Run:
    """Box-constrained Levenberg-Marquardt on |tip(x) - target|^2 (x = theta2, theta6, theta7).

    Variables on a bound whose gradient pushes outwards are held there (active set); the free
    ones take a damped Gauss-Newton step (exact Jacobian), clipped into the box. Only steps that
    lower the cost are taken. Stops when the tip is within a tenth of
    :data:`IK_TIP_TOLERANCE_MM`, when no step lowers the cost (stationary), or after
    ``max_iterations``.
    """
    x = np.clip(x0, lo, hi)
    tip, jac = _tip_and_jacobian(x, finger, k)
    residual = tip - target
    cost = float(residual @ residual)
    lam = _LM_LAMBDA_START
    for iteration in range(1, max_iterations + 1):
        if math.sqrt(cost) <= 0.1 * IK_TIP_TOLERANCE_MM:
            return _Run(x, math.sqrt(cost), iteration - 1, True)
        grad = jac.T @ residual
        free = ~(((x <= lo) & (grad > 0.0)) | ((x >= hi) & (grad < 0.0)))
        if not np.any(free):
            return _Run(x, math.sqrt(cost), iteration - 1, True)
        jf = jac[:, free]
        if np.linalg.norm(grad[free]) <= _LM_GRADIENT_TOLERANCE * np.linalg.norm(jf) * math.sqrt(
            cost
        ):
            return _Run(x, math.sqrt(cost), iteration - 1, True)  # first-order stationary
        normal = jf.T @ jf
        scale = np.diag(np.diag(normal)) + 1e-12 * np.eye(normal.shape[0])
        accepted = False
        while lam <= _LM_LAMBDA_MAX:
            step = -np.linalg.solve(normal + lam * scale, grad[free])
            trial = x.copy()
            trial[free] += step
            trial = np.clip(trial, lo, hi)
            t_tip, t_jac = _tip_and_jacobian(trial, finger, k)
            t_res = t_tip - target
            t_cost = float(t_res @ t_res)
            if t_cost < cost:
                moved = float(np.max(np.abs(trial - x)))
                stalled = cost - t_cost <= _LM_STALL * cost
                x, jac, residual, cost = trial, t_jac, t_res, t_cost
                lam = max(lam * 0.1, 1e-15)
                accepted = True
                if stalled or moved <= _LM_STEP_TOLERANCE:
                    return _Run(x, math.sqrt(cost), iteration, True)
                break
            lam *= 10.0
        if not accepted:
            return _Run(x, math.sqrt(cost), iteration, True)
    return _Run(x, math.sqrt(cost), max_iterations, False)


def _in_plane(th2: np.ndarray, p_b: np.ndarray, finger, k) -> tuple[np.ndarray, ...]:
    """The target relative to P6 in the finger plane's axes at theta2 ``(n,)``: X (along x_c),
    Z (along z_c), Y (out of the plane, along y_c), each ``(n,)`` mm."""
    p6, x_c, y_c, z_c = _coupler(th2, finger, k)
    rel = p_b - p6
    return (np.sum(rel * x_c, axis=-1), np.sum(rel * z_c, axis=-1), np.sum(rel * y_c, axis=-1))


def _planar_tip(a6: np.ndarray, phi: np.ndarray, finger) -> tuple[np.ndarray, np.ndarray]:
    """In-plane fingertip (X, Z) relative to P6: the planar 2R (l2, l3) of Eqs (11)-(12)."""
    return (
        finger.l2 * np.sin(a6) + finger.l3 * np.sin(a6 + phi),
        finger.l2 * np.cos(a6) + finger.l3 * np.cos(a6 + phi),
    )


def _wrap_array(angle: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _two_r_inverse(big_x: np.ndarray, big_z: np.ndarray, finger, a_lim, f_lim):
    """Both elbow solutions (a6, phi) of the planar 2R for in-plane points ``(n,)``, and
    whether each lies within the limits: arrays ``(n, 2)``. phi = theta7 - (pi - delta7)."""
    l2, l3 = finger.l2, finger.l3
    cos_phi = (big_x**2 + big_z**2 - l2**2 - l3**2) / (2.0 * l2 * l3)
    real = np.abs(cos_phi) <= 1.0 + 1e-12
    phi0 = np.arccos(np.clip(cos_phi, -1.0, 1.0))
    phi = np.stack([phi0, -phi0], axis=-1)
    a6 = np.arctan2(big_x, big_z)[..., None] - np.arctan2(l3 * np.sin(phi), l2 + l3 * np.cos(phi))
    a6 = _into_window(a6, a_lim)
    phi = _into_window(phi, f_lim)
    tol = _LIMIT_SLACK
    inside = (
        real[..., None]
        & (a6 >= a_lim[0] - tol)
        & (a6 <= a_lim[1] + tol)
        & (phi >= f_lim[0] - tol)
        & (phi <= f_lim[1] + tol)
    )
    return np.clip(a6, *a_lim), np.clip(phi, *f_lim), inside


def _into_window(angle: np.ndarray, window) -> np.ndarray:
    """angle + 2 pi n nearest to the centre of ``window`` (inside it when possible)."""
    centre = 0.5 * (window[0] + window[1])
    return centre + _wrap_array(angle - centre)


def _nearest_planar(big_x: np.ndarray, big_z: np.ndarray, finger, a_lim, f_lim):
    """The point of the planar 2R's workspace within the limits nearest to (X, Z) ``(n,)``.

    Returns (a6, phi, distance) ``(n,)``. Inside the workspace the distance is 0 (the inverse
    solution); outside, the nearest point lies on the image of a box edge or of a singular line
    (phi = 0 or pi inside the phi limits): circle arcs whose nearest points are closed-form.
    """
    l2, l3 = finger.l2, finger.l3
    cand_a, cand_f = [], []
    a_mid = 0.5 * (a_lim[0] + a_lim[1])
    f_mid = 0.5 * (f_lim[0] + f_lim[1])
    for a_edge in a_lim:  # theta6 on a limit: arc about O7-centre l2 u(a), radius l3
        bx, bz = big_x - l2 * np.sin(a_edge), big_z - l2 * np.cos(a_edge)
        beta = np.arctan2(bx, bz)
        phi = np.clip(f_mid + _wrap_array(beta - a_edge - f_mid), *f_lim)
        cand_a.append(np.full_like(big_x, a_edge))
        cand_f.append(phi)
    phis = list(f_lim) + [v for v in (0.0, math.pi, -math.pi) if f_lim[0] < v < f_lim[1]]
    beta = np.arctan2(big_x, big_z)
    for phi_edge in phis:  # phi on a limit (or singular): arc about P6
        gamma = math.atan2(l3 * math.sin(phi_edge), l2 + l3 * math.cos(phi_edge))
        a6 = np.clip(a_mid + _wrap_array(beta - gamma - a_mid), *a_lim)
        cand_a.append(a6)
        cand_f.append(np.full_like(big_x, phi_edge))
    inv_a, inv_f, _ = _two_r_inverse(big_x, big_z, finger, a_lim, f_lim)
    cand_a += [inv_a[..., 0], inv_a[..., 1]]
    cand_f += [inv_f[..., 0], inv_f[..., 1]]
    a6 = np.stack(cand_a, axis=-1)
    phi = np.stack(cand_f, axis=-1)
    tx, tz = _planar_tip(a6, phi, finger)
    dist = np.hypot(tx - big_x[..., None], tz - big_z[..., None])
    best = np.argmin(dist, axis=-1)
    pick = np.take_along_axis
    return (
        pick(a6, best[..., None], -1)[..., 0],
        pick(phi, best[..., None], -1)[..., 0],
        pick(dist, best[..., None], -1)[..., 0],
    )


def _nearest_pose(p_b: np.ndarray, params: HandParams, consts: _HandConstants) -> np.ndarray:
    """(theta2, theta6, theta7) within the limits whose fingertip is nearest to p_b.

    The distance is the hypotenuse of the target's offset from the finger plane and its
    in-plane distance to the planar workspace (:func:`_nearest_planar`), minimised over theta2
    on the table, then on successively finer grids around the best node.
    """
    finger = params.finger
    k = finger_model(finger)
    limits = consts.limits
    a_lim = (float(limits[2, 0]), float(limits[2, 1]))
    shift = math.pi - finger.delta7
    f_lim = (float(limits[3, 0]) - shift, float(limits[3, 1]) - shift)
    th2 = consts.theta2_table
    low, high = float(limits[1, 0]), float(limits[1, 1])
    for _ in range(_NEAREST_ZOOMS + 1):
        big_x, big_z, big_y = _in_plane(th2, p_b, finger, k)
        a6, phi, dist = _nearest_planar(big_x, big_z, finger, a_lim, f_lim)
        total = np.hypot(dist, big_y)
        i = int(np.argmin(total))
        best = np.array([th2[i], a6[i], phi[i] + shift])
        left, right = th2[max(i - 1, 0)], th2[min(i + 1, len(th2) - 1)]
        th2 = np.linspace(max(left, low), min(right, high), _NEAREST_ZOOM_NODES)
    return best


def _exact_solutions(p_b: np.ndarray, params: HandParams, consts: _HandConstants) -> list:
    """Every (theta2, theta6, theta7) within the limits that reaches p_b (plane root + 2R)."""
    finger = params.finger
    k = finger_model(finger)
    limits = consts.limits
    a_lim = (float(limits[2, 0]), float(limits[2, 1]))
    shift = math.pi - finger.delta7
    f_lim = (float(limits[3, 0]) - shift, float(limits[3, 1]) - shift)
    roots = _plane_roots(p_b, finger, consts)
    if not roots:
        return []
    big_x, big_z, _ = _in_plane(np.array(roots), p_b, finger, k)
    a6, phi, inside = _two_r_inverse(big_x, big_z, finger, a_lim, f_lim)
    found = []
    for r, root in enumerate(roots):
        for b in range(2):
            if inside[r, b]:
                found.append(np.array([root, a6[r, b], phi[r, b] + shift]))
    return found


def _deg_pair(limits: np.ndarray) -> str:
    return f"[{limits[0] / _DEG:.4g}, {limits[1] / _DEG:.4g}] deg"


def solve_fingertip_ik(
    target: object,
    params: HandParams | None = None,
    *,
    finger: int = 0,
    initial: object = None,
    frame: str = "palm",
    posture: object = None,
    avoid_interference: bool = True,
) -> FingertipIKResult:
    """Joint angles of one finger that put its fingertip at ``target``, free of interference.

    Solves for (theta2, theta6, theta7) within :attr:`HandParams.joint_limits`, theta1 held (at
    ``initial``'s theta1, clipped to its stops, else at home), using the structure of the
    finger: theta1 turns the finger rigidly about the O1 axis, so the target is turned back to
    theta1 home; there the fingertip lies in the finger plane, which passes through C with the
    O6 axis as normal and turns with theta2 only, and within that plane the phalanges are a
    planar 2R (l2, l3) from P6. So

    1. theta2: every root in the range of y_c(theta2) . (target - C) = 0 (the plane that
       contains the target; tabulated sign changes, then Newton with a complex-step derivative);
    2. theta6, theta7: the 2R's inverse in that plane, both elbows, kept if within the limits;
    3. each solution is polished by a box-constrained damped least squares (Levenberg-Marquardt)
       on the fingertip with its exact Jacobian (complex step);
    4. with ``avoid_interference``, every solution is checked by
       :func:`kinematics.interference.finger_interference` (the finger with itself and the palm)
       or, given ``posture``, :func:`kinematics.interference.hand_interference` with the other
       fingers where ``posture`` holds them; a solution that interferes is rejected;
    5. among the solutions left, the one nearest ``initial`` (else home) in joint space;
    6. if none reaches the target, the nearest pose within the limits: the distance (offset
       from the plane, and in-plane distance to the 2R's bounded workspace, in closed form) is
       minimised over theta2 on a table and finer grids, then polished by the same damped least
       squares;
    7. if every pose found interferes, the nearest pose free of interference: seeds from a
       table of the box and from the last free pose on the way from ``initial`` (else home),
       then a damped least squares whose steps are kept only where the finger stays free.

    The pose and its fingertip are finally checked on
    :func:`kinematics.spherical_finger.finger_geometry` (the engine), which gives ``tip_error``.

    Args:
        target: ``(3,)`` float, mm: the fingertip position, in the palm frame H
            (``frame="palm"``) or in finger i's base frame B_i (``frame="finger"``).
        params: the hand.
        finger: 0, 1 or 2 (the paper's fingers 1, 2, 3).
        initial: optional ``(4,)`` float, rad: its theta1 is kept (clipped to the stops);
            where several poses reach the target (both elbows, or several planes), the one
            nearest to ``initial`` in joint space is returned (pass the previous solution while
            dragging).
        frame: "palm" or "finger".
        posture: optional ``(3, 4)`` float, rad: the hand's posture; the other fingers stand
            there and the solution must not interfere with them (row ``finger`` is ignored).
            Without it the finger is checked alone (with itself and the palm).
        avoid_interference: False skips steps 4 and 7 (the kinematic solution only).

    Returns:
        :class:`FingertipIKResult`. ``ok``: the target is reached free of interference.
        ``unreachable``: no pose within the limits reaches it; ``q`` is the nearest pose (free
        of interference where one was found), ``tip_error`` its distance. ``interference``:
        poses within the limits reach it, but each interferes; ``q`` is the nearest pose free of
        interference found (``reason`` gives its distance and the pair that blocks), or, when
        none is found, the interfering solution (``reason`` names the pair).

    Raises:
        ValueError: ``target`` not of shape (3,) or not finite; ``initial`` not of shape (4,) or
            not finite; ``posture`` not of shape (3, 4) or not finite; ``finger`` not 0, 1, 2;
            ``frame`` unknown.
        TypeError: ``params`` not a :class:`HandParams`; ``finger`` not an int.
    """
    params = HandParams() if params is None else _check_params(params)
    finger = _check_finger(finger)
    if frame not in ("palm", "finger"):
        raise ValueError(f"frame must be 'palm' or 'finger'; got {frame!r}")
    point = as_float_array("target", target, (3,))
    if point.shape != (3,):
        raise ValueError(
            f"target must have shape (3,) (one fingertip position); got shape {point.shape}"
        )
    consts = _constants(params)
    design = params.finger
    home = home_configuration(design)
    reference = home[1:]
    theta1 = float(home[0])
    if initial is not None:
        start = as_float_array("initial", initial, (4,))
        if start.shape != (4,):
            raise ValueError(
                f"initial must have shape (4,) (theta1, theta2, theta6, theta7); "
                f"got shape {start.shape}"
            )
        reference = start[1:]
        theta1 = float(np.clip(start[0], *consts.limits[0]))
    if posture is not None:
        hand_q = as_float_array("posture", posture, (FINGER_COUNT, 4))
        if hand_q.shape != (FINGER_COUNT, 4):
            raise ValueError(
                f"posture must have shape (3, 4) (one hand posture); got shape {hand_q.shape}"
            )
        posture = hand_q
    k = finger_model(design)
    rotation, origin = consts.rotations[finger], consts.origins[finger]
    p_b = rotation.T @ (point - origin) if frame == "palm" else point.copy()
    # theta1 turns the finger about the O1 axis (+y through P1): solve at theta1 home
    turn = _rot_y(theta1 - float(home[0]))
    p_h = k.p1 + turn.T @ (p_b - k.p1)
    lo, hi = consts.limits[1:, 0], consts.limits[1:, 1]
    checker = _InterferenceCheck(params, finger, theta1, posture) if avoid_interference else None

    total = 0
    runs = []
    for seed in _exact_solutions(p_h, params, consts):
        run = _lm(seed, p_h, lo, hi, design, k, _LM_POLISH_ITERATIONS)
        total += run.iterations
        runs.append(run)
    if not runs:
        run = _lm(_nearest_pose(p_h, params, consts), p_h, lo, hi, design, k, _LM_POLISH_ITERATIONS)
        total += run.iterations
        runs = [run]
        exact = False
    else:
        exact = True
    reached = [run for run in runs if run.error <= IK_TIP_TOLERANCE_MM]
    candidates = reached if reached else [min(runs, key=lambda run: run.error)]
    blocking = ""
    free_found = True
    if checker is not None:
        verdict = checker(np.array([run.x for run in candidates]))
        free = [run for run, hit in zip(candidates, verdict.hits, strict=True) if not hit]
        if free:
            candidates = free
        else:
            blocking = verdict.reason(0)
            start_x = reference if initial is not None else home[1:]
            found = _nearest_free_pose(
                p_h, np.clip(start_x, lo, hi), [run.x for run in candidates], params, consts,
                checker,
            )  # fmt: skip
            if found is None:
                free_found = False
            else:
                total += found.iterations
                candidates = [found]
    best = min(candidates, key=lambda run: float(np.sum((run.x - reference) ** 2)))

    q = np.concatenate([[theta1], best.x])
    geometry = finger_geometry(q, design)
    tip_b = np.array(geometry.fingertip)
    error = float(np.linalg.norm(tip_b - p_b))
    limits_text = (
        f"theta1 at {theta1 / _DEG:.4g} deg, theta2 in {_deg_pair(consts.limits[1])}, theta6 "
        f"in {_deg_pair(consts.limits[2])}, theta7 in {_deg_pair(consts.limits[3])}"
    )
    # A near-singular pose is reached all the same (only its forces are unreliable).
    if str(geometry.status) not in (Status.OK.value, Status.NEAR_SINGULAR.value):
        status, reason = str(geometry.status), str(geometry.reason)
    elif blocking and reached:
        status = Status.INTERFERENCE.value
        if free_found:
            reason = (
                f"finger {finger + 1} reaches the target only with interference ({blocking}); "
                f"q is the nearest pose free of interference found, {error:.4g} mm from the "
                "target"
            )
        else:
            reason = (
                f"finger {finger + 1} reaches the target only with interference ({blocking}) "
                "and no pose free of interference was found near it; q is that pose"
            )
    elif error <= IK_TIP_TOLERANCE_MM:
        status, reason = Status.OK.value, ""
    elif exact and not blocking:
        status = Status.NOT_CONVERGED.value
        reason = (
            f"the target lies in the finger's reach, but the damped least squares stopped "
            f"{error:.4g} mm from it after {total} iterations"
        )
    else:
        active = [
            name
            for name, value, low, high in zip(
                ("theta2", "theta6", "theta7"), best.x, lo, hi, strict=True
            )
            if value <= low or value >= high
        ]
        bound = (" (" + ", ".join(active) + " on a limit)") if active else ""
        if not blocking:
            status = Status.UNREACHABLE.value
            reason = (
                f"finger {finger + 1} cannot reach the target within its joint limits "
                f"({limits_text}): the nearest fingertip position is {error:.4g} mm away{bound}; "
                "q is that nearest pose"
            )
        elif free_found:
            status = Status.UNREACHABLE.value
            reason = (
                f"finger {finger + 1} cannot reach the target within its joint limits "
                f"({limits_text}), and its nearest pose interferes ({blocking}): q is the "
                f"nearest pose free of interference found, {error:.4g} mm from the target{bound}"
            )
        else:
            status = Status.INTERFERENCE.value
            reason = (
                f"finger {finger + 1} cannot reach the target within its joint limits, and its "
                f"nearest pose interferes ({blocking}); no pose free of interference was found "
                "near it; q is that pose"
            )
    tip = rotation @ tip_b + origin if frame == "palm" else tip_b
    return FingertipIKResult(
        finger=finger, frame=frame, target=_read_only(point), q=_read_only(q),
        tip=_read_only(tip), ok=status == Status.OK.value, status=status, reason=reason,
        tip_error=error, iterations=total,
    )  # fmt: skip


def _rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class _Verdict:
    hits: np.ndarray  # (M,) bool: the pose interferes
    result: object  # the InterferenceResult of the batch
    finger: int

    def reason(self, m: int) -> str:
        """The worst pair of pose m that involves the solved finger, in words."""
        mine = [p for p in self.result.pairs_at(m) if self.finger in (p.finger_a, p.finger_b)]
        return mine[0].description if mine else str(self.result.reason[m])


class _InterferenceCheck:
    """Interference of the solved finger at (theta1, x) for a batch of x = (theta2, theta6,
    theta7) ``(M, 3)``: with itself and the palm, and with the other fingers of ``posture``."""

    def __init__(self, params: HandParams, finger: int, theta1: float, posture) -> None:
        self.params, self.finger, self.theta1, self.posture = params, finger, theta1, posture

    def __call__(self, x: np.ndarray) -> _Verdict:
        from kinematics.interference import finger_interference, hand_interference

        q = np.column_stack([np.full(len(x), self.theta1), x])
        if self.posture is None:
            result = finger_interference(q, self.params, finger=self.finger)
            status = np.asarray(result.finger_status)
        else:
            hand_q = np.repeat(self.posture[None], len(x), axis=0)
            hand_q[:, self.finger] = q
            result = hand_interference(hand_q, self.params)
            status = np.asarray(result.finger_status)[:, self.finger]
        return _Verdict(hits=status == Status.INTERFERENCE.value, result=result, finger=self.finger)


#: The nearest free pose: table poses nearest the target tried as seeds, points on the way from
#: the start to each interfering solution, and damped least-squares iterations with trial steps
#: (damping factors x step fractions) kept only where the finger is free.
_FREE_TABLE_NODES = 11
_FREE_TABLE_SEEDS = 12
_FREE_PATH_POINTS = 16
_FREE_ITERATIONS = 20
_FREE_STARTS = 3
_FREE_DAMPING = (1e-6, 1e-2, 1.0)
_FREE_FRACTIONS = (1.0, 0.5, 0.25, 0.0625)
#: the pattern's first step and the step (rad) below which a start stops
_FREE_PATTERN_STEP = 0.05
_FREE_PATTERN_MIN = 2e-4


@lru_cache(maxsize=32)
def _free_table(params: HandParams) -> tuple[np.ndarray, np.ndarray]:
    """A grid of the (theta2, theta6, theta7) box ``(G, 3)`` and its fingertips at theta1
    home ``(G, 3)`` in B (the seeds of the nearest free pose)."""
    limits = _constants(params).limits
    axes = [np.linspace(lo, hi, _FREE_TABLE_NODES) for lo, hi in limits[1:]]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    tips = _tip(grid, params.finger, finger_model(params.finger))
    return _read_only(grid), _read_only(tips)


def _nearest_free_pose(
    p_h: np.ndarray,
    start: np.ndarray,
    solutions: list[np.ndarray],
    params: HandParams,
    consts: _HandConstants,
    checker: _InterferenceCheck,
) -> _Run | None:
    """The pose free of interference (within the limits) whose fingertip is nearest ``p_h``.

    Seeds: the table poses whose fingertips are nearest, and the points on the way from
    ``start`` to each (interfering) solution, refined where the way first interferes. From the
    best few free seeds, a descent on the fingertip distance whose trial steps (damped
    Gauss-Newton steps and a pattern of single-joint and steepest-descent steps, halved when
    none helps) are kept only where the finger stays free; it slides along the boundary of the
    free set. A local search, not a proof: None if no seed is free.
    """
    design = params.finger
    k = finger_model(design)
    lo, hi = consts.limits[1:, 0], consts.limits[1:, 1]
    grid, tips = _free_table(params)
    order = np.argsort(np.linalg.norm(tips - p_h, axis=-1))[:_FREE_TABLE_SEEDS]
    fractions = np.linspace(0.0, 1.0, _FREE_PATH_POINTS + 1)
    paths = [start + fractions[:, None] * (x - start) for x in solutions]
    seeds = np.concatenate([grid[order], *paths], axis=0)
    verdict = checker(seeds)
    hits = verdict.hits
    # refine each path between its last free point before the first interfering one and that
    # point: the boundary of the free set on the way to the solution
    table = len(order)
    finer = []
    for n, path in enumerate(paths):
        path_hits = hits[table + n * len(fractions) : table + (n + 1) * len(fractions)]
        if path_hits[0] or not np.any(path_hits):
            continue
        first = int(np.argmax(path_hits))
        finer.append(path[first - 1] + fractions[:, None] * (path[first] - path[first - 1]))
    if finer:
        more = np.concatenate(finer, axis=0)
        seeds = np.concatenate([seeds, more], axis=0)
        hits = np.concatenate([hits, checker(more).hits])
    free = seeds[~hits]
    if free.size == 0:
        return None
    errors = np.linalg.norm(_tip(free, design, k) - p_h, axis=-1)
    # a few of the best free seeds, far enough apart to be different starts
    chosen: list[np.ndarray] = []
    for index in np.argsort(errors):
        if all(np.max(np.abs(free[index] - c)) > 0.05 for c in chosen):
            chosen.append(free[index])
        if len(chosen) == _FREE_STARTS:
            break
    xs = np.array(chosen)
    costs = np.sum((_tip(xs, design, k) - p_h) ** 2, axis=-1)
    steps = np.full(len(xs), _FREE_PATTERN_STEP)
    iterations = 0
    for _ in range(_FREE_ITERATIONS):
        active = (steps >= _FREE_PATTERN_MIN) & (costs > (0.1 * IK_TIP_TOLERANCE_MM) ** 2)
        if not np.any(active):
            break
        iterations += 1
        trials, owner = [], []
        for n in np.flatnonzero(active):
            x = xs[n]
            tip, jac = _tip_and_jacobian(x, design, k)
            grad = jac.T @ (tip - p_h)
            normal = jac.T @ jac
            scale = np.diag(np.diag(normal)) + 1e-12 * np.eye(3)
            moves = [
                f * -np.linalg.solve(normal + lam * scale, grad)
                for lam in _FREE_DAMPING
                for f in _FREE_FRACTIONS
            ]
            # a pattern: each joint alone, and the steepest descent, by the current step
            moves += [sign * steps[n] * axis for axis in np.eye(3) for sign in (1.0, -1.0)]
            norm = float(np.linalg.norm(grad))
            if norm > 0.0:
                moves.append(-steps[n] * grad / norm)
            trials += [np.clip(x + m, lo, hi) for m in moves]
            owner += [n] * len(moves)
        trials = np.array(trials)
        owner = np.array(owner)
        t_cost = np.sum((_tip(trials, design, k) - p_h) ** 2, axis=-1)
        better = t_cost < costs[owner] * (1.0 - 1e-12)
        ok = np.zeros(len(trials), dtype=bool)
        if np.any(better):
            ok[better] = ~checker(trials[better]).hits
        for n in np.flatnonzero(active):
            mine = ok & (owner == n)
            if np.any(mine):
                index = int(np.argmin(np.where(mine, t_cost, np.inf)))
                xs[n], costs[n] = trials[index], t_cost[index]
            else:
                steps[n] *= 0.5
    best = int(np.argmin(costs))
    x, cost = xs[best], float(costs[best])
    return _Run(x, math.sqrt(cost), iterations, True)

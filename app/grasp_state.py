"""The grasp's shared part of the review state: the object, the closing's settings, its result.

Frozen snapshots, as :mod:`app.hand_state` (no physics here: :mod:`kinematics.grasp` closes the
hand):

* :class:`GraspObjectSpec`: what the reviewers placed in the palm (a sphere, a cylinder, a box
  or an uploaded mesh: kind, centre and sizes in mm), with :meth:`GraspObjectSpec.core_object`
  building the core's object (which validates it);
* :class:`GraspSettings`: the object with the closing's settings (the start preset the fingers
  close from, the stall force f10, the friction mu of the grasp quality, the number of steps),
  and ``to_dict`` / ``from_dict`` (plain JSON types) for a saved review;
* :class:`GraspResult`: one closing as the core returned it (:class:`kinematics.grasp.HandGrasp`
  or one finger's :class:`kinematics.grasp.Closing`), with :class:`GraspFrames`, what the
  playback draws frame by frame (the hand's pose, each contact-carrying link's state, the
  contacts, the interference of each frame);
* :class:`GraspView`: the settings and the latest result (None until someone closes the hand,
  and again when the settings change).

The state of a contact-carrying link at a frame (:func:`link_states`) is one of
:data:`LINK_STATES`: ``pushing`` (in contact, its force above the near-zero band of
:data:`app.colours.ZERO_FORCE_FRACTION` x f10), ``touching`` (in contact with a force within
that band: the contact is just made), ``ejected`` (its contact was lost while the actuator
pulled, :attr:`kinematics.grasp.Closing.ejections`, and it has not touched again since) and
``free`` (not touching: never touched, or let go while the actuator did not pull).
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from kinematics.grasp import (
    CONTACT_LINKS,
    DEFAULT_MU,
    GRASP_CASES,
    Box,
    Closing,
    ClosingCancelled,
    Cylinder,
    HandGrasp,
    MeshObject,
    Sphere,
    close_finger,
    close_hand,
)
from kinematics.hand import GRASP_NAMES, HandParams, HandPose, grasp_configuration, hand_pose
from kinematics.interference import InterferenceResult, pose_interference
from kinematics.spherical_finger import LINK_NAMES

from . import checks
from .colours import ZERO_FORCE_FRACTION

#: The objects a person can place, and their words in the panel.
OBJECT_KINDS: tuple[str, ...] = ("sphere", "cylinder", "box", "mesh")
OBJECT_LABELS: Mapping[str, str] = {
    "sphere": "sphere",
    "cylinder": "cylinder",
    "box": "box",
    "mesh": "uploaded mesh",
}
#: A cylinder's axis: along one axis of the palm frame H.
AXES: Mapping[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
}
#: The unit of an uploaded mesh's coordinates -> mm per unit.
MESH_UNITS: Mapping[str, float] = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
#: File types an upload may have (by name) and the largest upload accepted.
MESH_SUFFIXES: tuple[str, ...] = (".stl", ".obj")
MAX_UPLOAD_BYTES: int = 5 * 1024 * 1024
#: The most triangles an uploaded mesh may have: the closing's distance to a mesh loops over
#: its triangles, so a closing's time grows with them (README, "Grasp" tab: a 1,280-triangle
#: ball closes in 3-6 s, 5,120 triangles in 46 s).
MAX_MESH_FACES: int = 2000
#: The closing's number of actuator steps accepted from the panel.
STEPS_RANGE: tuple[int, int] = (10, 400)
#: What a link is doing at a frame of the closing (module docstring).
LINK_STATES: tuple[str, ...] = ("pushing", "touching", "ejected", "free")
#: The version of :meth:`GraspSettings.to_dict`'s layout.
SETTINGS_VERSION = 1


def _floats(name: str, value: object, count: int) -> tuple[float, ...]:
    """``count`` finite numbers (TypeError for text or another type: :func:`app.checks.reals`)."""
    return tuple(float(v) for v in checks.reals(name, value, (count,)))


def _float(name: str, value: object) -> float:
    """A finite number (TypeError for text, a bool or another type: :func:`app.checks.real`)."""
    return checks.real(name, value)


@dataclass(frozen=True)
class MeshData:
    """An uploaded mesh as read from its file: ``vertices (n, 3)`` in the file's unit, ``faces
    (m, 3)``; two meshes are equal when their name and content are (``digest``: SHA-256 of the
    vertices and faces)."""

    name: str
    vertices: np.ndarray = field(compare=False, repr=False)
    faces: np.ndarray = field(compare=False, repr=False)
    digest: str = ""

    def __post_init__(self) -> None:
        vertices = np.array(self.vertices, dtype=float).reshape(-1, 3)
        faces = np.array(self.faces, dtype=np.int64).reshape(-1, 3)
        vertices.setflags(write=False)
        faces.setflags(write=False)
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", faces)
        digest = hashlib.sha256(vertices.tobytes() + faces.tobytes()).hexdigest()
        object.__setattr__(self, "digest", digest)

    @property
    def face_count(self) -> int:
        return int(self.faces.shape[0])


@dataclass(frozen=True)
class GraspObjectSpec:
    """The object of the grasp, in the palm frame H (mm).

    Every kind's sizes are kept (switching kind and back keeps them); ``kind`` says which one
    is the object. A mesh is placed with its volume centroid at ``centre_mm``.
    """

    kind: str = "sphere"
    centre_mm: tuple[float, float, float] = (0.0, 0.0, 70.0)
    sphere_radius_mm: float = 19.0
    cylinder_radius_mm: float = 7.0
    cylinder_half_length_mm: float = 70.0
    cylinder_axis: str = "y"
    box_half_extents_mm: tuple[float, float, float] = (12.0, 12.0, 12.0)
    mesh: MeshData | None = None
    mesh_unit: str = "mm"

    def __post_init__(self) -> None:
        if self.kind not in OBJECT_KINDS:
            raise ValueError(f"the object must be one of {OBJECT_KINDS}; got {self.kind!r}")
        if self.cylinder_axis not in AXES:
            raise ValueError(
                f"the cylinder's axis must be one of x, y, z; got {self.cylinder_axis!r}"
            )
        if self.mesh_unit not in MESH_UNITS:
            raise ValueError(
                f"the mesh unit must be one of {tuple(MESH_UNITS)}; got {self.mesh_unit!r}"
            )
        if self.mesh is not None and not isinstance(self.mesh, MeshData):
            raise TypeError(f"mesh must be a MeshData or None; got {type(self.mesh).__name__}")
        if self.kind == "mesh" and self.mesh is None:
            raise ValueError("the object is an uploaded mesh, but no mesh was uploaded")
        object.__setattr__(self, "centre_mm", _floats("the object's centre", self.centre_mm, 3))
        half = _floats("the box's half extents", self.box_half_extents_mm, 3)
        object.__setattr__(self, "box_half_extents_mm", half)
        for name in ("sphere_radius_mm", "cylinder_radius_mm", "cylinder_half_length_mm"):
            object.__setattr__(self, name, _float(name, getattr(self, name)))

    @cached_property
    def core(self) -> Sphere | Cylinder | Box | MeshObject:
        """The core's object (built once; its constructor validates the sizes).

        Raises:
            ValueError: a size the core refuses (e.g. a radius <= 0), or a mesh that is not
                closed (named in the message).
        """
        c = self.centre_mm
        if self.kind == "sphere":
            return Sphere(c, self.sphere_radius_mm)
        if self.kind == "cylinder":
            return Cylinder(
                c, AXES[self.cylinder_axis], self.cylinder_radius_mm, self.cylinder_half_length_mm
            )
        if self.kind == "box":
            return Box(c, self.box_half_extents_mm)
        assert self.mesh is not None
        return MeshObject(
            (self.mesh.vertices, self.mesh.faces), scale=MESH_UNITS[self.mesh_unit], centre=c
        )

    def describe(self) -> str:
        """Words for the object ("sphere R 19 mm at (0, 0, 70) mm")."""
        at = "(" + ", ".join(f"{v:g}" for v in self.centre_mm) + ") mm"
        if self.kind == "sphere":
            return f"sphere R {self.sphere_radius_mm:g} mm at {at}"
        if self.kind == "cylinder":
            return (
                f"cylinder R {self.cylinder_radius_mm:g} mm, half length "
                f"{self.cylinder_half_length_mm:g} mm along {self.cylinder_axis}, at {at}"
            )
        if self.kind == "box":
            half = " x ".join(f"{v:g}" for v in self.box_half_extents_mm)
            return f"box of half extents {half} mm at {at}"
        assert self.mesh is not None
        return f"mesh {self.mesh.name} ({self.mesh.face_count} triangles, {self.mesh_unit}) at {at}"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (lists, numbers, strings); the mesh's vertices and faces included."""
        mesh = None
        if self.mesh is not None:
            mesh = {
                "name": self.mesh.name,
                "vertices": self.mesh.vertices.tolist(),
                "faces": self.mesh.faces.tolist(),
            }
        return {
            "kind": self.kind,
            "centre_mm": list(self.centre_mm),
            "sphere_radius_mm": self.sphere_radius_mm,
            "cylinder_radius_mm": self.cylinder_radius_mm,
            "cylinder_half_length_mm": self.cylinder_half_length_mm,
            "cylinder_axis": self.cylinder_axis,
            "box_half_extents_mm": list(self.box_half_extents_mm),
            "mesh": mesh,
            "mesh_unit": self.mesh_unit,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> GraspObjectSpec:
        """The inverse of :meth:`to_dict` (missing keys take the defaults).

        Raises:
            ValueError: an unknown key or a value out of its rule (named).
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"the grasp object must be a mapping; got {type(data).__name__}")
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown grasp object field(s): {unknown}")
        values = dict(data)
        mesh = values.get("mesh")
        if mesh is not None:
            if not isinstance(mesh, Mapping) or set(mesh) != {"name", "vertices", "faces"}:
                raise ValueError("the grasp object's mesh must have name, vertices and faces")
            values["mesh"] = MeshData(str(mesh["name"]), mesh["vertices"], mesh["faces"])
        for key in ("centre_mm", "box_half_extents_mm"):
            if key in values:
                values[key] = tuple(values[key])
        return cls(**values)


def object_from_core(obj: object) -> GraspObjectSpec:
    """The spec of a core sphere, an axis-aligned cylinder or an unrotated box (the documented
    cases' objects)."""
    if isinstance(obj, Sphere):
        return GraspObjectSpec(
            kind="sphere", centre_mm=tuple(obj.centre), sphere_radius_mm=obj.radius
        )
    if isinstance(obj, Cylinder):
        axis = next(
            (name for name, a in AXES.items() if np.allclose(np.abs(obj.axis), a, atol=1e-12)),
            None,
        )
        if axis is None:
            raise ValueError(f"the panel places cylinders along x, y or z; got {obj.axis.tolist()}")
        return GraspObjectSpec(
            kind="cylinder", centre_mm=tuple(obj.centre), cylinder_radius_mm=obj.radius,
            cylinder_half_length_mm=obj.half_length, cylinder_axis=axis,
        )  # fmt: skip
    if isinstance(obj, Box):
        if not np.allclose(obj.rotation, np.eye(3)):
            raise ValueError("the panel places boxes aligned with the palm frame")
        return GraspObjectSpec(
            kind="box", centre_mm=tuple(obj.centre), box_half_extents_mm=tuple(obj.half_extents)
        )
    raise ValueError(f"no panel spec for a {type(obj).__name__}")


@dataclass(frozen=True)
class GraspSettings:
    """The grasp the reviewers share: the object and how the hand closes on it (mm, N).

    Attributes:
        object: the object.   start: the grasp preset the fingers close from
            (:data:`kinematics.hand.GRASP_NAMES`).   f10: N, each actuator's stall force.
        mu: the Coulomb friction of the grasp quality (the closing is frictionless).
        steps: the actuator's steps.   case: the documented case these settings were set
            from (:data:`kinematics.grasp.GRASP_CASES`), "custom" once changed.
    """

    object: GraspObjectSpec = field(default_factory=GraspObjectSpec)
    start: str = "spherical"
    f10: float = 0.2
    mu: float = DEFAULT_MU
    steps: int = 100
    case: str = "custom"

    def __post_init__(self) -> None:
        if not isinstance(self.object, GraspObjectSpec):
            raise TypeError(f"object must be a GraspObjectSpec; got {type(self.object).__name__}")
        if self.start not in GRASP_NAMES:
            raise ValueError(f"start must be one of {GRASP_NAMES}; got {self.start!r}")
        f10 = _float("f10", self.f10)
        if not f10 > 0.0:
            raise ValueError(f"f10 must be > 0 N (the actuator pulls); got {f10!r}")
        mu = _float("mu", self.mu)
        if mu < 0.0:
            raise ValueError(f"mu must be >= 0 (Coulomb friction); got {mu!r}")
        if not float(_float("steps", self.steps)).is_integer():
            raise ValueError(f"steps must be a whole number; got {self.steps!r}")
        steps = int(self.steps)
        low, high = STEPS_RANGE
        if not low <= steps <= high:
            raise ValueError(f"steps must lie in [{low}, {high}]; got {steps}")
        if self.case != "custom" and self.case not in GRASP_CASES:
            raise ValueError(
                f"case must be 'custom' or one of {tuple(GRASP_CASES)}; got {self.case!r}"
            )
        object.__setattr__(self, "f10", f10)
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "steps", steps)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, for a saved review (:meth:`from_dict` reads it back)."""
        return {
            "version": SETTINGS_VERSION,
            "object": self.object.to_dict(),
            "start": self.start,
            "f10": self.f10,
            "mu": self.mu,
            "steps": self.steps,
            "case": self.case,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> GraspSettings:
        """The inverse of :meth:`to_dict`.

        Raises:
            ValueError: another layout version, an unknown key, or a value out of its rule.
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"the grasp settings must be a mapping; got {type(data).__name__}")
        values = dict(data)
        version = values.pop("version", SETTINGS_VERSION)
        if version != SETTINGS_VERSION:
            raise ValueError(
                f"grasp settings of version {version!r}; this app reads {SETTINGS_VERSION}"
            )
        unknown = sorted(set(values) - {"object", "start", "f10", "mu", "steps", "case"})
        if unknown:
            raise ValueError(f"unknown grasp setting(s): {unknown}")
        if "object" in values:
            values["object"] = GraspObjectSpec.from_dict(values["object"])
        return cls(**values)


def case_settings(name: str) -> GraspSettings:
    """The settings of a documented grasp case (:data:`kinematics.grasp.GRASP_CASES`): its
    object, start preset and f10 (mu and steps the defaults).

    Raises:
        ValueError: an unknown case.
    """
    if name not in GRASP_CASES:
        raise ValueError(f"the grasp case must be one of {tuple(GRASP_CASES)}; got {name!r}")
    case = GRASP_CASES[name]
    return GraspSettings(
        object=object_from_core(case.obj), start=case.start, f10=case.f10, case=name
    )


def default_grasp_settings() -> GraspSettings:
    """The sphere case: the object the page opens with."""
    return case_settings("sphere")


def check_clear(settings: GraspSettings, params: HandParams) -> None:
    """The core's input checks of a closing of ``settings``, without the closing: the object
    must be valid and clear of the palm and of every finger at the start preset.

    Raises:
        ValueError: the core's reason (it names the finger, the link and the depth in mm).
    """
    stop = threading.Event()
    stop.set()
    try:
        close_hand(settings.object.core, params, f10=settings.f10, mu=settings.mu,
                   steps=settings.steps, start=settings.start, cancel=stop)  # fmt: skip
    except ClosingCancelled:
        return


# --------------------------------------------------------------------------------------------
# Results and their frames
# --------------------------------------------------------------------------------------------


def link_states(closing: Closing) -> np.ndarray:
    """``(n, 4)`` str: the state of each contact-carrying link at each row of ``closing``
    (:data:`LINK_STATES`; module docstring)."""
    n = len(closing)
    tolerance = ZERO_FORCE_FRACTION * abs(float(closing.f10))
    ejected_at = {(CONTACT_LINKS.index(link), row) for link, row in closing.ejections}
    states = np.empty((n, len(CONTACT_LINKS)), dtype=object)
    for k in range(len(CONTACT_LINKS)):
        ejected = False
        for row in range(n):
            if bool(closing.in_contact[row, k]):
                ejected = False
                pushing = float(closing.forces[row, k]) > tolerance
                states[row, k] = "pushing" if pushing else "touching"
                continue
            if (k, row) in ejected_at:
                ejected = True
            states[row, k] = "ejected" if ejected else "free"
    return states.astype(str)


@dataclass(frozen=True, eq=False)
class GraspFrames:
    """What the playback draws, frame by frame (T frames; palm frame H, mm, N).

    Frame t shows row ``rows[t, i]`` of finger i's closing (a finger that has stopped keeps its
    final row; -1 for a finger that does not close: it stays at its start).

    Attributes:
        postures: ``(T, 3, 4)`` rad.   pose: :func:`kinematics.hand.hand_pose` of them (batch
            ``(T,)``).   rows: ``(T, 3)`` int.
        states: ``(T, 3, 4)`` str of :data:`LINK_STATES` ("free" for a finger not closing).
        forces: ``(T, 3, 4)`` N.   actuator_force: ``(T, 3)`` N (0 for a finger not closing).
        in_contact: ``(T, 3, 4)``.   contact_points, contact_normals: ``(T, 3, 4, 3)``.
        interference: :func:`kinematics.interference.pose_interference` of every frame.
        colliding: per frame and finger, the names of its links that interfere.
    """

    postures: np.ndarray
    pose: HandPose
    rows: np.ndarray
    states: np.ndarray
    forces: np.ndarray
    actuator_force: np.ndarray
    in_contact: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    interference: InterferenceResult
    colliding: tuple[tuple[tuple[str, ...], ...], ...]

    @property
    def count(self) -> int:
        return int(self.postures.shape[0])

    def finger_status(self, frame: int, finger: int) -> str:
        return str(np.asarray(self.interference.finger_status)[frame, finger])

    def interference_reason(self, frame: int, finger: int) -> str:
        """The worst interfering pair of ``finger`` at ``frame`` in words ("" if none)."""
        if self.finger_status(frame, finger) != "interference":
            return ""
        pairs = self.interference.pairs_at(frame)
        mine = [p for p in pairs if finger in (p.finger_a, p.finger_b)]
        return mine[0].description if mine else str(np.asarray(self.interference.reason)[frame])


def compute_frames(
    closings: Sequence[Closing | None], starts: np.ndarray, params: HandParams
) -> GraspFrames:
    """The frames of the closings of some fingers (``None``: that finger stays at its row of
    ``starts`` ``(3, 4)``), with the hand's pose and interference at every frame."""
    lengths = [len(c) for c in closings if c is not None]
    if not lengths:
        raise ValueError("no finger closes: at least one closing is needed")
    count = max(lengths)
    links = len(CONTACT_LINKS)
    postures = np.tile(np.asarray(starts, dtype=float), (count, 1, 1))
    rows = np.full((count, 3), -1, dtype=int)
    states = np.full((count, 3, links), "free", dtype=object)
    forces = np.zeros((count, 3, links))
    actuator = np.zeros((count, 3))
    in_contact = np.zeros((count, 3, links), dtype=bool)
    points = np.zeros((count, 3, links, 3))
    normals = np.zeros((count, 3, links, 3))
    for i, closing in enumerate(closings):
        if closing is None:
            continue
        r = np.minimum(np.arange(count), len(closing) - 1)
        rows[:, i] = r
        postures[:, i] = closing.q[r]
        states[:, i] = link_states(closing)[r]
        forces[:, i] = closing.forces[r]
        actuator[:, i] = closing.actuator_force[r]
        in_contact[:, i] = closing.in_contact[r]
        points[:, i] = closing.contact_points[r]
        normals[:, i] = closing.contact_normals[r]
    pose = hand_pose(postures, params)
    interference = pose_interference(pose, params)
    flags = np.asarray(interference.colliding_links).reshape(count, 3, len(LINK_NAMES))
    colliding = tuple(
        tuple(
            tuple(name for name, hit in zip(LINK_NAMES, flags[t, i], strict=True) if hit)
            for i in range(3)
        )
        for t in range(count)
    )
    arrays = [postures, rows, forces, actuator, in_contact, points, normals]
    for array in arrays:
        array.setflags(write=False)
    states = states.astype(str)
    states.setflags(write=False)
    return GraspFrames(
        postures=postures, pose=pose, rows=rows, states=states, forces=forces,
        actuator_force=actuator, in_contact=in_contact, contact_points=points,
        contact_normals=normals, interference=interference, colliding=colliding,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class GraspResult:
    """One closing, as the core returned it, and its frames.

    Attributes:
        settings: what was closed on.   params: the hand it was computed for.
        fingers: ``(0, 1, 2)`` for the hand, ``(i,)`` for finger i alone.
        grasp: the :class:`kinematics.grasp.HandGrasp` (hand) or None (one finger).
        closings: per finger its :class:`kinematics.grasp.Closing`, None for a finger that did
            not close.   frames: :class:`GraspFrames`.
        seconds: wall time of the closing in its worker.   requester: who asked for it.
    """

    settings: GraspSettings
    params: HandParams
    fingers: tuple[int, ...]
    grasp: HandGrasp | None
    closings: tuple[Closing | None, Closing | None, Closing | None]
    frames: GraspFrames
    seconds: float = 0.0
    requester: str = ""

    @property
    def is_hand(self) -> bool:
        return self.grasp is not None

    def title(self) -> str:
        which = "the hand" if self.is_hand else f"finger {self.fingers[0] + 1}"
        return f"{which} closed on the {self.settings.object.describe()}"


def run_closing(
    settings: GraspSettings,
    params: HandParams,
    fingers: tuple[int, ...] = (0, 1, 2),
    *,
    progress: Any = None,
    cancel: Any = None,
    requester: str = "",
) -> GraspResult:
    """Close the hand (``fingers`` = (0, 1, 2)) or one finger on the settings' object with the
    core, and compute the frames. Long (0.1 s to tens of seconds): run it off the GUI thread.

    Raises:
        ValueError: the core's refusal (an object that intersects the palm or a finger at the
            start, in mm).   kinematics.grasp.ClosingCancelled: ``cancel`` was set.
    """
    import time

    started = time.perf_counter()
    obj = settings.object.core
    fingers = tuple(int(f) for f in fingers)
    common = {"f10": settings.f10, "steps": settings.steps, "start": settings.start}
    if fingers == (0, 1, 2):
        grasp = close_hand(obj, params, mu=settings.mu, progress=progress, cancel=cancel, **common)
        closings: tuple[Closing | None, ...] = tuple(grasp.fingers)
    elif len(fingers) == 1 and fingers[0] in (0, 1, 2):
        grasp = None
        closing = close_finger(obj, fingers[0], params, progress=progress, cancel=cancel, **common)
        closings = tuple(closing if i == fingers[0] else None for i in range(3))
    else:
        raise ValueError(f"fingers must be (0, 1, 2) or one finger; got {fingers!r}")
    starts = grasp_configuration(settings.start, params)
    frames = compute_frames(closings, starts, params)
    return GraspResult(
        settings=settings, params=params, fingers=fingers, grasp=grasp,
        closings=closings,  # type: ignore[arg-type]
        frames=frames, seconds=time.perf_counter() - started, requester=requester,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class GraspView:
    """A snapshot of the grasp: the settings and the latest closing of them (or None)."""

    settings: GraspSettings = field(default_factory=default_grasp_settings)
    result: GraspResult | None = None

    def result_for(self, params: HandParams) -> GraspResult | None:
        """The result if it was computed for this hand (a design changed since: None)."""
        if self.result is None or self.result.params != params:
            return None
        return self.result


def with_object(settings: GraspSettings, **changes: object) -> GraspSettings:
    """``settings`` with some of its object's fields changed (case: "custom")."""
    return replace(settings, object=replace(settings.object, **changes), case="custom")


__all__ = [
    "AXES",
    "LINK_STATES",
    "MAX_MESH_FACES",
    "MAX_UPLOAD_BYTES",
    "MESH_SUFFIXES",
    "MESH_UNITS",
    "OBJECT_KINDS",
    "GraspFrames",
    "GraspObjectSpec",
    "GraspResult",
    "GraspSettings",
    "GraspView",
    "MeshData",
    "case_settings",
    "check_clear",
    "compute_frames",
    "default_grasp_settings",
    "link_states",
    "run_closing",
    "with_object",
]

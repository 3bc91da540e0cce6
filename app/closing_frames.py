"""A closing of the hand as frames to play (the tour, the exported HTML) and as a CSV table.

The physics is :mod:`kinematics.grasp`'s quasi-static closing (``close_finger``,
``close_hand``); this module only lays its rows out frame by frame for the three fingers
(:class:`ClosingFrames`), draws its object (:func:`object_mesh`, trimesh) and writes its
per-step forces (:func:`closing_csv`).

The closings it lays out:

* :func:`grasp_closing`: the closing the Grasp panel ran (:class:`app.grasp_state.GraspResult`,
  the shared result in the review state): its object, its frames, each link coloured by its
  contact state as the panel colours it (:data:`app.colours.GRASP_STATE_COLOURS`: pushing,
  touching, ejected, free); what the review's "Closing" exports send.
* :func:`free_closing`: each finger closes from the current pose with nothing to touch
  (``close_finger(None, ...)``): theta1 turns first, with no actuator force (it has no
  spring), up to its stop; then the actuator flexes theta6 and theta7 against their springs and
  stalls at f10. One actuator moves four joints, in an order the springs and stops decide.
* :func:`case_closing`: one of the core's documented grasp cases (``GRASP_CASES``: "cylinder",
  "sphere", "ejection"), with its object: the fingers touch it one link after another and the
  finger planes turn (theta2 yields), the shape adaptation of the paper's spherical mechanism;
  its links coloured by their contact states as the Grasp panel colours them (the tour).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from kinematics.grasp import (
    CONTACT_LINKS,
    GRASP_CASES,
    Box,
    Closing,
    Cylinder,
    MeshObject,
    Sphere,
    close_finger,
)
from kinematics.hand import HandParams
from kinematics.spherical_finger import actuator_length

from .colours import COLOUR_PUSHES, COLOUR_STRUCTURE, RGB, grasp_state_colour
from .grasp_state import GraspResult, link_states

#: The object of a closing, drawn translucent.
COLOUR_OBJECT = (230, 200, 120)


@dataclass(frozen=True, eq=False)
class ClosingFrames:
    """A closing of the three fingers, frame by frame (a finger that stopped keeps its pose).

    Attributes:
        postures: ``(T, 3, 4)`` rad.   d0, actuator_force: ``(T, 3)`` mm, N.
        forces: ``(T, 3, 4)`` N, each link's contact force (0 off contact).
        in_contact: ``(T, 3, 4)`` bool.   contact_points, contact_normals: ``(T, 3, 4, 3)``.
        obj: the object (None for the free closing).   title: what it is, in a few words.
        closings: the three fingers' :class:`kinematics.grasp.Closing` (for the CSV; None
            for a finger that did not close: it stays at its start).
        summary: how it ended, one sentence.
        states: ``(T, 3, 4)`` str, each link's state at each frame
            (:data:`app.grasp_state.LINK_STATES`), or None: touching or not only.
    """

    postures: np.ndarray
    d0: np.ndarray
    actuator_force: np.ndarray
    forces: np.ndarray
    in_contact: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    obj: object | None
    title: str
    closings: tuple[Closing | None, ...]
    summary: str = ""
    states: np.ndarray | None = None

    @property
    def count(self) -> int:
        return int(self.postures.shape[0])

    def colours(self, frame: int) -> list[list[RGB]]:
        """Per finger, per link f1..f4: with ``states``, the colour of each link's state (the
        Grasp panel's legend); else green where the link touches the object, the structure's
        colour elsewhere."""
        if self.states is not None:
            return [[grasp_state_colour(s) for s in self.states[frame, f]] for f in range(3)]
        touching = self.in_contact[frame]
        return [
            [COLOUR_PUSHES if bool(touching[f, k]) else COLOUR_STRUCTURE for k in range(4)]
            for f in range(3)
        ]


def _frames(closings: list[Closing], obj: object | None, title: str, summary: str,
            states: bool = False):  # fmt: skip
    length = max(len(c.q) for c in closings)

    def padded(values: np.ndarray) -> np.ndarray:
        values = np.asarray(values)
        extra = length - values.shape[0]
        if extra <= 0:
            return values
        return np.concatenate([values, np.repeat(values[-1:], extra, axis=0)], axis=0)

    def stack(name: str) -> np.ndarray:
        return np.stack([padded(getattr(c, name)) for c in closings], axis=1)

    link = np.stack([padded(link_states(c)) for c in closings], axis=1) if states else None
    return ClosingFrames(
        postures=stack("q"), d0=stack("d0"), actuator_force=stack("actuator_force"),
        forces=stack("forces"), in_contact=stack("in_contact").astype(bool),
        contact_points=stack("contact_points"), contact_normals=stack("contact_normals"),
        obj=obj, title=title, closings=tuple(closings), summary=summary, states=link,
    )  # fmt: skip


def grasp_closing(result: GraspResult) -> ClosingFrames:
    """The Grasp panel's closing ``result`` (the hand, or one finger: the others stay at the
    start preset), frame by frame as the panel plays it, with its object and its verdict."""
    frames = result.frames
    d0 = np.zeros(frames.actuator_force.shape)
    for i, closing in enumerate(result.closings):
        if closing is not None:
            d0[:, i] = np.asarray(closing.d0)[frames.rows[:, i]]
        else:
            d0[:, i] = float(actuator_length(frames.postures[0, i], result.params.finger))
    if result.grasp is not None:
        grasp = result.grasp
        verdict = "held" if grasp.held else "not held"
        summary = f"{verdict}: Ferrari-Canny epsilon {grasp.epsilon:.3g} (mu {grasp.mu:g})"
    else:
        i = result.fingers[0]
        closing = result.closings[i]
        assert closing is not None
        summary = f"finger {i + 1} ended by {closing.stop.replace('_', ' ')}"
    settings = result.settings
    title = f"{result.title()} from the {settings.start} preset, f10 = {settings.f10:g} N"
    return ClosingFrames(
        postures=frames.postures, d0=d0, actuator_force=frames.actuator_force,
        forces=frames.forces, in_contact=frames.in_contact,
        contact_points=frames.contact_points, contact_normals=frames.contact_normals,
        obj=settings.object.core, title=title, closings=tuple(result.closings),
        summary=summary, states=frames.states,
    )  # fmt: skip


def free_closing(hand: HandParams, start: np.ndarray, f10: float = 1.0) -> ClosingFrames:
    """Each finger closes freely from ``start`` ((3, 4) rad, within the stops), f10 N.

    Raises:
        ValueError: a start pose past a joint stop (the core's message).
    """
    start = np.asarray(start, dtype=float).reshape(3, 4)
    closings = [
        close_finger(None, finger=i, hand=hand, f10=float(f10), start=start[i]) for i in range(3)
    ]
    stops = ", ".join(f"finger {i + 1}: {c.stop.replace('_', ' ')}" for i, c in enumerate(closings))
    return _frames(closings, None, f"free closing at f10 = {f10:g} N", f"ended by {stops}")


@lru_cache(maxsize=4)
def _case(name: str, hand: HandParams):
    case = GRASP_CASES[name]
    return case, case.close(hand=hand)


def case_closing(name: str, hand: HandParams | None = None) -> ClosingFrames:
    """The documented grasp case ``name`` (:data:`kinematics.grasp.GRASP_CASES`) for ``hand``
    (cached: a closing of the hand takes about 2 s).

    Raises:
        KeyError: an unknown case.  ValueError: the hand cannot close on it (e.g. the object
            intersects the start pose of this design).
    """
    case, grasp = _case(name, HandParams() if hand is None else hand)
    verdict = "held" if grasp.held else "not held"
    summary = (
        f"{verdict}: Ferrari-Canny epsilon {grasp.epsilon:.3g} (mu {grasp.mu:g}); {grasp.reason}"
    )
    return _frames(
        list(grasp.fingers), case.obj, f"the {name} case from the {case.start} preset, "
        f"f10 = {case.f10:g} N", summary, states=True,
    )  # fmt: skip


def object_mesh(obj: object) -> trimesh.Trimesh:
    """A mesh (mm, palm frame) of a closing's object."""
    if isinstance(obj, Sphere):
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=float(obj.radius))
        mesh.apply_translation(np.asarray(obj.centre, dtype=float))
        return mesh
    if isinstance(obj, Cylinder):
        mesh = trimesh.creation.cylinder(
            radius=float(obj.radius), height=2.0 * float(obj.half_length), sections=48
        )
        axis = np.asarray(obj.axis, dtype=float)
        mesh.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], axis))
        mesh.apply_translation(np.asarray(obj.centre, dtype=float))
        return mesh
    if isinstance(obj, Box):
        mesh = trimesh.creation.box(extents=2.0 * np.asarray(obj.half_extents, dtype=float))
        transform = np.eye(4)
        if obj.rotation is not None:
            transform[:3, :3] = np.asarray(obj.rotation, dtype=float)
        transform[:3, 3] = np.asarray(obj.centre, dtype=float)
        mesh.apply_transform(transform)
        return mesh
    if isinstance(obj, MeshObject):
        return trimesh.Trimesh(vertices=obj.vertices, faces=obj.faces, process=False)
    raise TypeError(f"no mesh for an object of type {type(obj).__name__}")


CSV_COLUMNS = (
    "step", "finger", "theta1_deg", "theta2_deg", "theta6_deg", "theta7_deg", "d0_mm",
    "actuator_force_N",
    *(f"f_{link}_N" for link in CONTACT_LINKS),
    *(f"contact_{link}" for link in CONTACT_LINKS),
)  # fmt: skip


def closing_csv(closings: tuple[Closing | None, ...] | list[Closing | None]) -> str:
    """The per-step table of a closing: one row per finger and step (row 0 the start, the
    last the final state), joints in degrees, d0 mm, the actuator force F and each link's
    contact force in N (0 off contact), and whether each link touches; a finger that did not
    close (None) has no rows."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for finger, closing in enumerate(closings):
        if closing is None:
            continue
        for step in range(len(closing.q)):
            writer.writerow([
                step, finger + 1,
                *(f"{math.degrees(float(v)):.6f}" for v in closing.q[step]),
                f"{float(closing.d0[step]):.6f}", f"{float(closing.actuator_force[step]):.6g}",
                *(f"{float(v):.6g}" for v in closing.forces[step]),
                *(int(bool(v)) for v in closing.in_contact[step]),
            ])  # fmt: skip
    return buffer.getvalue()


__all__ = [
    "COLOUR_OBJECT",
    "CSV_COLUMNS",
    "ClosingFrames",
    "case_closing",
    "closing_csv",
    "free_closing",
    "grasp_closing",
    "object_mesh",
]

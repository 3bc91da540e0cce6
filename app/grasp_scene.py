"""Scene of the grasp: the object (shared) and one person's playback of a closing.

* :class:`GraspObjectScene` (the server's scene, everyone sees it): the object of the shared
  grasp settings under ``/grasp/object``, translucent (:data:`app.colours.COLOUR_OBJECT`), its
  mesh in its own frame at the object's centre, so a move only moves the node.
* :class:`GraspPlaybackNodes` (one client's scene): the three fingers of a closing's frame under
  ``/grasp/playback``, posed from :attr:`app.grasp_state.GraspFrames.pose` and coloured by each
  contact-carrying link's state (:data:`app.colours.GRASP_STATE_COLOURS`), with a marker at each
  contact point and an arrow for the link's push on the object, from the contact point into the
  (translucent) object, its length proportional to the force (the largest force of the closing
  drawn :func:`arrow_length_mm` long: most of the object's depth, so the arrows stay inside it
  and no link hides them). While a person shows the playback, the shared fingers of the posed
  hand are hidden for them (client-scoped frames shadow ``/hand/finger_i``): one hand is on
  screen.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
import trimesh
import viser
import viser.transforms as vtf

from kinematics.link_shapes import CONTACT_LINKS
from kinematics.spherical_finger import (
    LINK_NAMES,
    SphericalFingerParams,
    finger_geometry,
    home_configuration,
)

from .colours import (
    COLOUR_CONTACT_POINT,
    COLOUR_INTERFERENCE,
    COLOUR_OBJECT,
    COLOUR_UNDEFINED,
    RGB,
    grasp_state_colour,
)
from .grasp_state import AXES, GraspFrames, GraspObjectSpec, GraspResult
from .hand_meshes import TRANSMISSION_LINKS, link_meshes
from .spatial_finger_scene import _link_colour
from .units import mm_to_scene

#: How opaque the object is drawn (0 transparent, 1 opaque): the links behind it stay visible.
OBJECT_OPACITY = 0.35
#: The longest force arrow of a closing lies within these bounds (mm).
ARROW_RANGE_MM = (8.0, 30.0)
#: Arrows are drawn darker than their link (their lit material renders them paler).
ARROW_SHADE = 0.75
#: Radius of a contact point's marker (mm).
CONTACT_MARKER_MM = 1.6


def arrow_length_mm(spec: GraspObjectSpec) -> float:
    """The length (mm) of the largest force's arrow: 0.9 of the object's half thickness (the
    radius of a sphere or a cylinder, the smallest half extent of a box, half the largest
    centroid-to-surface distance of a mesh), within :data:`ARROW_RANGE_MM`."""
    if spec.kind == "sphere":
        inner = spec.sphere_radius_mm
    elif spec.kind == "cylinder":
        inner = spec.cylinder_radius_mm
    elif spec.kind == "box":
        inner = min(spec.box_half_extents_mm)
    else:
        inner = 0.5 * spec.core.characteristic_length
    low, high = ARROW_RANGE_MM
    return float(min(max(0.9 * inner, low), high))


def object_mesh(spec: GraspObjectSpec) -> trimesh.Trimesh:
    """The object's surface (mm) in its own frame: centred at its centre (a mesh: at its
    volume centroid), axes of the palm frame."""
    if spec.kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=3, radius=spec.sphere_radius_mm)
    if spec.kind == "cylinder":
        mesh = trimesh.creation.cylinder(
            radius=spec.cylinder_radius_mm, height=2.0 * spec.cylinder_half_length_mm,
            sections=48,
        )  # fmt: skip
        mesh.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], AXES[spec.cylinder_axis]))
        return mesh
    if spec.kind == "box":
        return trimesh.creation.box(extents=2.0 * np.asarray(spec.box_half_extents_mm))
    obj = spec.core  # the placed mesh (mm): back to its centroid
    return trimesh.Trimesh(
        vertices=np.asarray(obj.vertices) - obj.reference_point, faces=obj.faces, process=False
    )


class GraspObjectScene:
    """The shared object node; :meth:`show` follows the grasp settings."""

    def __init__(self, server: viser.ViserServer, spec: GraspObjectSpec) -> None:
        self.server = server
        self.root = server.scene.add_frame("/grasp", show_axes=False)
        self.node: viser.MeshHandle | None = None
        self._shape: GraspObjectSpec | None = None
        self.spec: GraspObjectSpec | None = None
        self.show(spec)

    def show(self, spec: GraspObjectSpec) -> None:
        if spec == self.spec:
            return
        moved_only = self._shape is not None and _same_shape(self._shape, spec)
        position = tuple(mm_to_scene(spec.centre_mm))
        if moved_only and self.node is not None:
            self.node.position = position
        else:
            mesh = object_mesh(spec)
            if self.node is not None:
                self.node.remove()
            self.node = self.server.scene.add_mesh_simple(
                "/grasp/object", vertices=mm_to_scene(mesh.vertices).astype(np.float32),
                faces=np.asarray(mesh.faces, dtype=np.uint32), color=COLOUR_OBJECT,
                opacity=OBJECT_OPACITY, position=position, cast_shadow=False,
                receive_shadow=False,
            )  # fmt: skip
            self._shape = spec
        self.spec = spec


def _same_shape(a: GraspObjectSpec, b: GraspObjectSpec) -> bool:
    """The two specs differ at most in their centre."""
    return replace(a, centre_mm=b.centre_mm) == b


@lru_cache(maxsize=4)
def _playback_meshes(design: SphericalFingerParams) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """link -> (vertices (n, 3) float32 m, faces (m, 3) uint32) of a design (built once for
    every page)."""
    home = finger_geometry(home_configuration(design), design)
    return {
        link: (mm_to_scene(mesh.vertices).astype(np.float32), np.asarray(mesh.faces, np.uint32))
        for link, mesh in link_meshes(home).items()
    }


class GraspPlaybackNodes:
    """One person's playback hand (client-scoped nodes); built for one finger design."""

    def __init__(self, client: viser.ClientHandle, design: SphericalFingerParams) -> None:
        self.client = client
        self.design = design
        scene = client.scene
        self.root = scene.add_frame("/grasp/playback", show_axes=False)
        self.links: list[dict[str, viser.MeshHandle]] = []
        self.transmission: list[viser.FrameHandle] = []
        self._colours: dict[tuple[int, str], RGB] = {}
        self._poses: dict[tuple[int, str], tuple] = {}
        meshes = _playback_meshes(design)
        for i in range(3):
            root = f"/grasp/playback/finger_{i + 1}"
            scene.add_frame(root, show_axes=False)
            self.transmission.append(scene.add_frame(f"{root}/transmission", show_axes=False))
            handles = {}
            for link, (vertices, faces) in meshes.items():
                parent = "transmission" if link in TRANSMISSION_LINKS else "links"
                handles[link] = scene.add_mesh_simple(
                    f"{root}/{parent}/{link}", vertices=vertices, faces=faces,
                    color=_link_colour(link), cast_shadow=False, receive_shadow=False,
                )  # fmt: skip
                self._colours[(i, link)] = _link_colour(link)
            self.links.append(handles)
        marker = trimesh.creation.icosphere(subdivisions=2, radius=CONTACT_MARKER_MM)
        self.markers: list[list[viser.MeshHandle]] = []
        self.arrows: list[list[viser.ArrowsHandle]] = []
        for i in range(3):
            row_markers, row_arrows = [], []
            for k in range(len(CONTACT_LINKS)):
                name = f"/grasp/playback/contacts/finger_{i + 1}_{CONTACT_LINKS[k]}"
                point = scene.add_mesh_simple(
                    f"{name}/point", vertices=mm_to_scene(marker.vertices).astype(np.float32),
                    faces=np.asarray(marker.faces, dtype=np.uint32), color=COLOUR_CONTACT_POINT,
                    visible=False, cast_shadow=False, receive_shadow=False,
                )  # fmt: skip
                arrow = scene.add_arrows(
                    f"{name}/arrow", points=np.zeros((1, 2, 3), dtype=np.float32),
                    colors=np.array(COLOUR_CONTACT_POINT, dtype=np.uint8), shaft_radius=0.0011,
                    head_radius=0.0028, head_length=0.0055, visible=False,
                )  # fmt: skip
                row_markers.append(point)
                row_arrows.append(arrow)
            self.markers.append(row_markers)
            self.arrows.append(row_arrows)
        self.frame_shown: tuple[int, int] | None = None  # (id of the result, frame)

    def remove(self) -> None:
        self.root.remove()

    def set_visible(self, visible: bool) -> None:
        if self.root.visible != visible:
            self.root.visible = visible

    def set_transmission_visible(self, visible: bool) -> None:
        for group in self.transmission:
            if group.visible != visible:
                group.visible = visible

    def colour_of(self, finger: int, link: str) -> RGB:
        """The colour currently set on a link (for tests)."""
        return self._colours[(finger, link)]

    def show(self, result: GraspResult, frame: int) -> None:
        """Pose and colour frame ``frame`` of ``result``."""
        frames = result.frames
        frame = int(min(max(frame, 0), frames.count - 1))
        key = (id(result), frame)
        if self.frame_shown == key:
            return
        with self.client.atomic():
            scale = arrow_length_mm(result.settings.object)
            for i in range(3):
                self._show_finger(frames, frame, i, _largest_force(result), scale)
        self.frame_shown = key

    def _show_finger(
        self, frames: GraspFrames, t: int, i: int, largest: float, arrow_mm: float
    ) -> None:
        link_frames = np.asarray(frames.pose.link_frames)[t, i]
        wxyz = vtf.SO3.from_matrix(link_frames[:, :3, :3]).wxyz
        positions = mm_to_scene(link_frames[:, :3, 3])
        for index, link in enumerate(LINK_NAMES):
            handle = self.links[i].get(link)
            if handle is None:
                continue
            pose = (tuple(positions[index]), tuple(wxyz[index]))
            if self._poses.get((i, link)) != pose:
                handle.position = positions[index]
                handle.wxyz = wxyz[index]
                self._poses[(i, link)] = pose
        colours = frame_colours(frames, t, i)
        for link, colour in colours.items():
            if link in self.links[i] and self._colours.get((i, link)) != colour:
                self.links[i][link].color = colour
                self._colours[(i, link)] = colour
        for k, link in enumerate(CONTACT_LINKS):
            touching = bool(frames.in_contact[t, i, k])
            force = float(frames.forces[t, i, k])
            length = arrow_mm * force / largest if touching and largest > 0.0 else 0.0
            marker, arrow = self.markers[i][k], self.arrows[i][k]
            point = frames.contact_points[t, i, k]
            if touching:
                marker.position = tuple(mm_to_scene(point))
            drawn = length > 0.5  # shorter than its head: the marker alone says it
            if drawn:
                end = point + length * frames.contact_normals[t, i, k]
                arrow.points = mm_to_scene(np.stack([point, end]))[None].astype(np.float32)
                shade = np.rint(ARROW_SHADE * np.asarray(colours[link], dtype=float))
                arrow.colors = shade.astype(np.uint8)
            if marker.visible != touching:
                marker.visible = touching
            if arrow.visible != drawn:
                arrow.visible = drawn


def _largest_force(result: GraspResult) -> float:
    forces = result.frames.forces
    return float(forces.max()) if forces.size else 0.0


def frame_colours(frames: GraspFrames, t: int, i: int) -> dict[str, RGB]:
    """The colour of every link of finger ``i`` at frame ``t``: an interfering frame has its
    colliding links magenta and its other contact links grey (as a pose, issue 10); else each
    contact-carrying link has its state's colour and the others their structure or
    transmission colour."""
    colliding = frames.colliding[t][i]
    interferes = frames.finger_status(t, i) == "interference"
    colours: dict[str, RGB] = {}
    for link in LINK_NAMES:
        if interferes and link in colliding:
            colours[link] = COLOUR_INTERFERENCE
        elif link in CONTACT_LINKS:
            k = CONTACT_LINKS.index(link)
            state = str(frames.states[t, i, k])
            colours[link] = COLOUR_UNDEFINED if interferes else grasp_state_colour(state)
        else:
            colours[link] = _link_colour(link)
    return colours


__all__ = ["GraspObjectScene", "GraspPlaybackNodes", "frame_colours", "object_mesh"]

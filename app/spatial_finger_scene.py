"""Scene nodes of one spatial (Hamon) finger: link meshes, contact patches, forces, overlays.

Everything of a finger lives under its root node, a group in the palm frame H
(:mod:`kinematics.hand`). Link nodes are created once per design, with their meshes in their own
link frames, and a pose change only moves them (``position`` / ``wxyz`` from the link frames
T_H_link of :func:`kinematics.hand.hand_pose`) and recolours the
four phalanx links and patches by the sign of their contact force, or by the pose's status
(:mod:`app.colours`) when it is not a valid grasp.

What a display toggle hides hangs under one group frame per finger (:data:`TOGGLE_GROUPS`:
``transmission``, ``overlay``, ``arrows``, ``labels``, ``names``), so that a person's toggle is
one client-scoped frame of the same name that shadows the shared group for that person only
(:mod:`app.session`).
"""

from __future__ import annotations

import numpy as np
import viser
import viser.transforms as vtf

from kinematics.hand import HandPose
from kinematics.spherical_finger import (
    LINK_NAMES,
    ContactForces,
    SphericalFingerParams,
    finger_geometry,
    home_configuration,
)

from .colours import (
    COLOUR_INTERFERENCE,
    COLOUR_PALM,
    COLOUR_SPHERICAL,
    COLOUR_STRUCTURE,
    COLOUR_TRANSMISSION,
    COLOUR_UNDEFINED,
    RGB,
    force_colours,
)
from .hand_meshes import (
    FORCE_LINKS,
    TRANSMISSION_LINKS,
    link_meshes,
    patch_mesh,
    spherical_arc_meshes,
    spherical_axis_meshes,
)
from .scene_poses import set_pose
from .units import mm_to_scene

#: The longest force arrow (mm): each finger's arrows are scaled by f_i / max_j |f_j|.
ARROW_MAX_MM = 40.0

#: The display toggles: the group frame each hides, and whether the shared scene shows it.
TOGGLE_GROUPS: dict[str, tuple[str, bool]] = {
    "show_transmission": ("transmission", True),
    "show_spherical": ("overlay", True),
    "show_arrows": ("arrows", True),
    "show_labels": ("labels", False),
    "show_names": ("names", True),
}


def _link_colour(link: str) -> RGB:
    if link in TRANSMISSION_LINKS:
        return COLOUR_TRANSMISSION
    if link == "palm":
        return COLOUR_PALM
    return COLOUR_STRUCTURE


class SpatialFingerNodes:
    """The scene nodes of one spatial finger under ``root`` (its base frame B)."""

    def __init__(self, server: viser.ViserServer, root: str, params: SphericalFingerParams):
        self.server = server
        self.root = root
        scene = server.scene
        self.frame = scene.add_frame(root, show_axes=False)
        self.groups = {
            group: scene.add_frame(f"{root}/{group}", show_axes=False, visible=shown)
            for group, shown in TOGGLE_GROUPS.values()
        }
        #: The structure's group (no toggle: the tour hides it for one person).
        self.groups["links"] = scene.add_frame(f"{root}/links", show_axes=False)
        self.links: dict[str, viser.MeshHandle] = {}
        self._colours: dict[str, RGB] = {}
        self._patch_colours: list[RGB] = []
        self._poses: dict[str, tuple] = {}
        home = finger_geometry(home_configuration(params), params)
        for link, mesh in link_meshes(home).items():
            parent = "transmission" if link in TRANSMISSION_LINKS else "links"
            self.links[link] = scene.add_mesh_simple(
                f"{root}/{parent}/{link}",
                vertices=mm_to_scene(mesh.vertices).astype(np.float32),
                faces=np.asarray(mesh.faces, dtype=np.uint32),
                color=_link_colour(link),
                cast_shadow=False,
                receive_shadow=False,
            )
            self._colours[link] = _link_colour(link)
        # Each contact patch hangs under its phalanx at S_i's place in that link's frame (fixed:
        # S_i lies on its link), so a pose change moves it with the link, at no cost.
        patch = patch_mesh()
        self.patches = []
        for link, k in FORCE_LINKS.items():
            frame = home.link_frames[LINK_NAMES.index(link)]
            local = np.linalg.solve(frame, np.append(home.contact_points[k], 1.0))[:3]
            self.patches.append(
                scene.add_mesh_simple(
                    f"{root}/links/{link}/patch",
                    vertices=mm_to_scene(patch.vertices).astype(np.float32),
                    faces=np.asarray(patch.faces, dtype=np.uint32),
                    color=COLOUR_STRUCTURE,
                    cast_shadow=False,
                    receive_shadow=False,
                    position=tuple(mm_to_scene(local)),
                )
            )
        self.arrows = scene.add_arrows(
            f"{root}/arrows/forces",
            points=np.zeros((4, 2, 3), dtype=np.float32),
            colors=np.tile(np.array(COLOUR_STRUCTURE, dtype=np.uint8), (4, 1)),
            shaft_radius=0.0012,
            head_radius=0.003,
            head_length=0.006,
        )
        self.labels = [
            scene.add_label(
                f"{root}/labels/label_{k + 1}",
                f"f{k + 1}",
                font_screen_scale=0.7,
                anchor="bottom-left",
            )
            for k in range(4)
        ]
        # The spherical links drawn as arcs on the sphere about C: each a child of its link's
        # node (rigid in it: a pose change moves it with the link, at no cost).
        self.arcs = {
            link: scene.add_mesh_simple(
                f"{root}/links/{link}/arc",
                vertices=mm_to_scene(mesh.vertices).astype(np.float32),
                faces=np.asarray(mesh.faces, dtype=np.uint32),
                color=COLOUR_SPHERICAL,
                cast_shadow=False,
                receive_shadow=False,
            )
            for link, mesh in spherical_arc_meshes(home).items()
        }
        # The joint axes through C (and C itself), in the overlay group (a display toggle):
        # one node per carrying link, posed with it.
        self.axes = {
            link: scene.add_mesh_simple(
                f"{root}/overlay/axes_{link}",
                vertices=mm_to_scene(mesh.vertices).astype(np.float32),
                faces=np.asarray(mesh.faces, dtype=np.uint32),
                color=COLOUR_SPHERICAL,
                cast_shadow=False,
                receive_shadow=False,
            )
            for link, mesh in spherical_axis_meshes(home).items()
        }
        self._axes_poses: dict[str, tuple] = {}

    def rebuild(self, params: SphericalFingerParams) -> None:
        """A new design: regenerate every link's vertices and place the patches again (same
        nodes, updated in place)."""
        home = finger_geometry(home_configuration(params), params)
        for link, mesh in link_meshes(home).items():
            handle = self.links[link]
            handle.vertices = mm_to_scene(mesh.vertices).astype(np.float32)
            handle.faces = np.asarray(mesh.faces, dtype=np.uint32)
        for (link, k), patch in zip(FORCE_LINKS.items(), self.patches, strict=True):
            frame = home.link_frames[LINK_NAMES.index(link)]
            local = np.linalg.solve(frame, np.append(home.contact_points[k], 1.0))[:3]
            patch.position = tuple(mm_to_scene(local))
        for meshes, handles in ((spherical_arc_meshes(home), self.arcs),
                                (spherical_axis_meshes(home), self.axes)):  # fmt: skip
            for link, mesh in meshes.items():
                handles[link].vertices = mm_to_scene(mesh.vertices).astype(np.float32)
                handles[link].faces = np.asarray(mesh.faces, dtype=np.uint32)

    def _set_colour(self, link: str, colour: RGB) -> None:
        if self._colours.get(link) != colour:
            self.links[link].color = colour
            self._colours[link] = colour

    def set_visible(self, visible: bool) -> None:
        self.frame.visible = visible

    def show(
        self,
        geometry: HandPose,
        forces: ContactForces,
        *,
        status: str = "ok",
        colliding: tuple[str, ...] = (),
        overlay: bool = True,
        arrows: bool = True,
        labels: bool = False,
        colours: list[RGB] | None = None,
    ) -> list[RGB]:
        """Pose the links of one finger and colour them; return f1..f4's colours.

        ``geometry`` is one finger's slice of a :class:`kinematics.hand.HandPose` (link frames,
        points, contacts in the palm frame) and ``forces`` of its :class:`ContactForces`.

        ``status`` is the pose's status (:attr:`app.hand_state.HandView.statuses`); unless "ok"
        the phalanges take its colour instead of the forces' (interference: the links named in
        ``colliding`` are magenta, the other phalanges grey). ``overlay``, ``arrows``,
        ``labels``: whether anyone shows them (their nodes are updated only then).
        ``colours``: f1..f4's colours to use instead of the forces' (a closing colours the links
        that touch its object).

        Where the pose cannot be assembled the geometry's numbers are finite but meaningless:
        the links are left where they are and only the colours (grey) change.
        """
        ok_geometry = str(geometry.status) == "ok"
        ok_forces = bool(forces.ok) and status == "ok"
        if colours is None:
            colours = force_colours(forces.f, bool(forces.ok), forces.f10, status)
        if status == "interference" and colliding:
            colours = [
                COLOUR_INTERFERENCE if link in colliding else COLOUR_UNDEFINED
                for link in FORCE_LINKS
            ]
        if ok_geometry:
            frames = geometry.link_frames
            wxyz = vtf.SO3.from_matrix(frames[:, :3, :3]).wxyz
            positions = mm_to_scene(frames[:, :3, 3])
            positions_list, wxyz_list = positions.tolist(), wxyz.tolist()
            for index, link in enumerate(LINK_NAMES):
                handle = self.links.get(link)
                if handle is None:
                    continue
                pose = (tuple(positions_list[index]), tuple(wxyz_list[index]))
                if self._poses.get(link) == pose:
                    continue  # unchanged (e.g. the palm link, or links before theta7)
                set_pose(handle, *pose)
                self._poses[link] = pose
            if overlay:
                for link, handle in self.axes.items():
                    index = LINK_NAMES.index(link)
                    pose = (tuple(positions_list[index]), tuple(wxyz_list[index]))
                    if self._axes_poses.get(link) != pose:
                        set_pose(handle, *pose)
                        self._axes_poses[link] = pose
        if ok_geometry and arrows:
            f = np.asarray(forces.f, dtype=float)
            largest = float(np.max(np.abs(f))) if ok_forces else 0.0
            scale = ARROW_MAX_MM / largest if largest > 0.0 else 0.0
            starts = geometry.contact_points
            ends = starts + (scale * f)[:, None] * geometry.contact_directions
            self.arrows.points = mm_to_scene(np.stack([starts, ends], axis=1)).astype(np.float32)
        if ok_geometry and labels:
            contacts = mm_to_scene(geometry.contact_points)
            for k, label in enumerate(self.labels):
                label.position = contacts[k]
        for link, k in FORCE_LINKS.items():
            self._set_colour(link, colours[k])
        for link in self.links:
            if link in FORCE_LINKS:
                continue
            hit = status == "interference" and link in colliding
            self._set_colour(link, COLOUR_INTERFERENCE if hit else _link_colour(link))
        if colours != self._patch_colours:
            for k, patch in enumerate(self.patches):
                patch.color = colours[k]
            self.arrows.colors = np.array(colours, dtype=np.uint8)
            self._patch_colours = colours
        if labels:
            for k, label in enumerate(self.labels):
                value = float(forces.f[k])
                label.text = f"f{k + 1} = {value:+.4f} N" if ok_forces else f"f{k + 1}: —"
        self.arrows.visible = ok_forces and ok_geometry
        return colours

    def colour_of(self, link: str) -> RGB:
        """The colour currently set on a link (for tests and the legend)."""
        return self._colours[link]

"""A candidate design drawn as a ghost hand beside the review's hand, for one person only.

Before a design from the explorer is loaded into the shared review, the person who is exploring
sees it as a translucent copy of the hand, beside the real one on their own scene
(``client.scene``): the palm and the three fingers built to the candidate design, at the pose the
review would take if it were loaded (:meth:`app.state.ReviewState.set_design`'s rule), each
phalanx and contact patch in its own colour from the candidate's contact forces (or its status:
the same rules, :mod:`app.colours`, as the review's hand). The rest of the ghost is a pale
amber, and the whole of it translucent, so it cannot be mistaken for the hand in the review; a
label over it says what it is.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import viser

from kinematics.spherical_finger import SphericalFingerParams

from .colours import COLOUR_INTERFERENCE, RGB
from .hand_meshes import FORCE_LINKS, link_meshes, palm_mesh
from .hand_scene import _index
from .hand_state import HandView
from .spatial_finger_scene import TOGGLE_GROUPS, SpatialFingerNodes
from .units import mm_to_scene

#: The ghost's links other than the four phalanges (and its palm): pale amber.
COLOUR_GHOST_BODY: RGB = (235, 190, 110)
#: Opacity of every part of the ghost.
GHOST_OPACITY = 0.5
#: Where the ghost stands (m, scene frame): beside the hand, on the left of the page's opening
#: view (whose right is about +x +y, where the coupled finger stands), clear of the hand's
#: 90 mm palm and of its fingers.
GHOST_OFFSET_M = (-0.155, -0.185, 0.0)
#: Groups of a finger the ghost never shows (the overlays belong to the review's hand).
_HIDDEN_GROUPS = tuple(
    group for name, (group, _) in TOGGLE_GROUPS.items() if name != "show_transmission"
)


class _GhostFingerNodes(SpatialFingerNodes):
    """A finger of the ghost: translucent, its structure and transmission pale amber."""

    def __init__(self, scene: viser.SceneApi, root: str, params: SphericalFingerParams):
        super().__init__(SimpleNamespace(scene=scene), root, params)  # type: ignore[arg-type]
        for handle in (*self.links.values(), *self.patches):
            handle.opacity = GHOST_OPACITY
        for group in _HIDDEN_GROUPS:
            self.groups[group].visible = False
        self._meshes = {link: np.array(h.vertices) for link, h in self.links.items()}

    def _set_colour(self, link: str, colour: RGB) -> None:
        if link not in FORCE_LINKS and colour != COLOUR_INTERFERENCE:
            colour = COLOUR_GHOST_BODY
        super()._set_colour(link, colour)

    def rebuild(self, params: SphericalFingerParams) -> None:
        """A new design: only the links whose meshes changed are sent again."""
        from kinematics.spherical_finger import (
            LINK_NAMES,
            finger_geometry,
            home_configuration,
        )

        home = finger_geometry(home_configuration(params), params)
        for link, mesh in link_meshes(home).items():
            vertices = mm_to_scene(mesh.vertices).astype(np.float32)
            handle = self.links[link]
            if vertices.shape == self._meshes[link].shape and np.array_equal(
                vertices, self._meshes[link]
            ):
                continue
            handle.vertices = vertices
            handle.faces = np.asarray(mesh.faces, dtype=np.uint32)
            self._meshes[link] = vertices
        for (link, k), patch in zip(FORCE_LINKS.items(), self.patches, strict=True):
            frame = home.link_frames[LINK_NAMES.index(link)]
            local = np.linalg.solve(frame, np.append(home.contact_points[k], 1.0))[:3]
            position = tuple(mm_to_scene(local))
            if not np.allclose(patch.position, position, atol=1e-12):
                patch.position = position


class GhostHand:
    """The ghost on one person's scene; hidden until :meth:`show`."""

    def __init__(self, scene: viser.SceneApi, view: HandView, root: str = "/explorer_ghost"):
        self.scene = scene
        self.root = root
        params = view.inputs.params
        self.frame = scene.add_frame(root, show_axes=False, position=GHOST_OFFSET_M, visible=False)
        mesh = palm_mesh(params.palm_radius, params.palm_thickness)
        self.palm = scene.add_mesh_simple(
            f"{root}/palm",
            vertices=mm_to_scene(mesh.vertices).astype(np.float32),
            faces=np.asarray(mesh.faces, dtype=np.uint32),
            color=COLOUR_GHOST_BODY,
            opacity=GHOST_OPACITY,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.fingers = [
            _GhostFingerNodes(scene, f"{root}/finger_{i + 1}", view.inputs.design) for i in range(3)
        ]
        top = float(np.max(view.fingertips[:, 2])) + 25.0
        self.label = scene.add_label(
            f"{root}/label", "candidate", position=tuple(mm_to_scene([0.0, 0.0, top])),
            font_screen_scale=0.8, anchor="bottom-center",
        )  # fmt: skip
        self._design = view.inputs.design
        #: the view shown (None while hidden) and each finger's f1..f4 colours
        self.view: HandView | None = None
        self.colours: list[list[RGB]] = [[], [], []]

    @property
    def visible(self) -> bool:
        return bool(self.frame.visible)

    def show(self, view: HandView, label: str) -> None:
        """Draw ``view`` (the review as it would be with the candidate loaded)."""
        design = view.inputs.design
        if design != self._design:
            for finger in self.fingers:
                finger.rebuild(design)
            self._design = design
        for i, finger in enumerate(self.fingers):
            self.colours[i] = finger.show(
                _index(view.pose, i), _index(view.forces, i), status=view.statuses[i],
                colliding=view.colliding[i], overlay=False, arrows=False, labels=False,
            )  # fmt: skip
        top = float(np.max(view.fingertips[:, 2])) + 25.0
        self.label.position = tuple(mm_to_scene([0.0, 0.0, top]))
        if self.label.text != label:
            self.label.text = label
        self.view = view
        if not self.frame.visible:
            self.frame.visible = True

    def hide(self) -> None:
        self.view = None
        if self.frame.visible:
            self.frame.visible = False

    def points_m(self) -> np.ndarray:
        """(N, 3) m: the ghost's fingertips and palm rim in the scene (for framing)."""
        from .session import hand_points_m

        assert self.view is not None
        return hand_points_m(self.view) + np.asarray(GHOST_OFFSET_M)

    def remove(self) -> None:
        self.frame.remove()


__all__ = ["COLOUR_GHOST_BODY", "GHOST_OFFSET_M", "GHOST_OPACITY", "GhostHand"]

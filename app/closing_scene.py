"""Drawing a played closing (:class:`app.closing_frames.ClosingFrames`) on any scene: the object,
the contact forces as arrows into it, and the hand posed frame by frame.

Used by the exported HTML (on a private server, :mod:`app.scene_export`) and by the tour (on
one person's own scene, :mod:`app.tour`), so that both show the same thing. A scene here is
anything with viser's scene API (``server.scene`` or ``client.scene``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import viser

from .closing_frames import COLOUR_OBJECT, ClosingFrames, object_mesh
from .colours import COLOUR_PUSHES
from .hand_scene import HandScene
from .hand_state import HandView, _pose_tuple, compute_hand_view
from .units import mm_to_scene

#: The longest contact-force arrow (mm), for the largest force of the closing.
CONTACT_ARROW_MM = 30.0


class SceneOwner:
    """Gives :class:`app.hand_scene.HandScene` (which draws on ``owner.scene``) another scene:
    a client's own (``client.scene``), or a private server's."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene


def frame_view(view: HandView, q: np.ndarray) -> HandView:
    """``view``'s hand at the pose ``q`` ((3, 4) rad), recomputed by the core."""
    inputs = replace(view.inputs, q=_pose_tuple(np.asarray(q, dtype=float)), preset="custom")
    return compute_hand_view(inputs, view.design_data)


class ClosingNodes:
    """The object of a closing and its contact forces, under ``root`` of ``scene``."""

    def __init__(self, scene: viser.SceneApi, root: str, frames: ClosingFrames) -> None:
        self.scene = scene
        self.root = root
        self.frames = frames
        self.object = None
        if frames.obj is not None:
            mesh = object_mesh(frames.obj)
            self.object = scene.add_mesh_simple(
                f"{root}/object",
                vertices=mm_to_scene(mesh.vertices).astype(np.float32),
                faces=np.asarray(mesh.faces, dtype=np.uint32),
                color=COLOUR_OBJECT,
                opacity=0.55,
                cast_shadow=False,
                receive_shadow=False,
            )
        largest = float(np.max(frames.forces)) if frames.forces.size else 0.0
        self._scale = CONTACT_ARROW_MM / largest if largest > 0.0 else 0.0
        self.arrows = scene.add_arrows(
            f"{root}/contact_forces",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=np.array(COLOUR_PUSHES, dtype=np.uint8),
            shaft_radius=0.0012,
            head_radius=0.003,
            head_length=0.006,
            visible=False,
        )

    def show(self, t: int) -> None:
        """The contact forces of frame ``t``: arrows ending at each contact, along its normal."""
        frames = self.frames
        touching = frames.in_contact[t]
        if not touching.any() or self._scale == 0.0:
            self.arrows.visible = False
            return
        points = frames.contact_points[t][touching]  # (m, 3)
        normals = frames.contact_normals[t][touching]
        lengths = self._scale * frames.forces[t][touching]
        starts = points - np.maximum(lengths, 2.0)[:, None] * normals
        segments = mm_to_scene(np.stack([starts, points], axis=1)).astype(np.float32)
        self.arrows.points = segments
        self.arrows.colors = np.tile(np.array(COLOUR_PUSHES, dtype=np.uint8), (len(points), 1))
        self.arrows.visible = True

    def remove(self) -> None:
        for node in (self.object, self.arrows):
            if node is not None:
                node.remove()


def show_closing_frame(hand: HandScene, nodes: ClosingNodes, view: HandView, t: int) -> HandView:
    """Pose ``hand`` at frame ``t`` of the closing (links touching the object green) and draw
    its contact forces; returns the frame's view."""
    frames = nodes.frames
    shown = frame_view(view, frames.postures[t])
    hand.show(shown, colours=frames.colours(t))
    nodes.show(t)
    return shown


__all__ = ["ClosingNodes", "SceneOwner", "frame_view", "show_closing_frame"]

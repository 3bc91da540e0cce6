"""Scene of the three-finger spatial hand: palm, three fingers, the fingertip target gizmo.

Everything is under ``/hand``, whose frame is the palm frame H of :mod:`kinematics.hand`
(origin at the centre of the palm's top face, z out of the palm). Finger i's nodes are under
``/hand/finger_i`` placed at its base frame T_H_Bi (:func:`kinematics.hand.base_frames`).
"""

from __future__ import annotations

import numpy as np
import viser
import viser.transforms as vtf

from kinematics.hand import HandParams, base_frames

from .colours import COLOUR_PALM, RGB
from .hand_meshes import palm_mesh
from .hand_state import HandView
from .spatial_finger_scene import SpatialFingerNodes
from .units import mm_to_scene

COLOUR_TARGET_REACHED: RGB = (40, 170, 80)
COLOUR_TARGET_MISSED: RGB = (235, 120, 20)


def _pose(frame_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position m, wxyz) of a (4, 4) mm frame."""
    return mm_to_scene(frame_mm[:3, 3]), vtf.SO3.from_matrix(frame_mm[:3, :3]).wxyz


class HandScene:
    """Owns the hand's scene nodes; :meth:`show` pushes a view to them."""

    def __init__(
        self,
        server: viser.ViserServer,
        view: HandView,
        *,
        root: str = "/hand",
        position_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        self.server = server
        self.root = root
        params = view.inputs.params
        self.frame = server.scene.add_frame(root, show_axes=False, position=position_m)
        mesh = palm_mesh(params.palm_radius, params.palm_thickness)
        self.palm = server.scene.add_mesh_simple(
            f"{root}/palm",
            vertices=mm_to_scene(mesh.vertices).astype(np.float32),
            faces=np.asarray(mesh.faces, dtype=np.uint32),
            color=COLOUR_PALM,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.fingers = [
            SpatialFingerNodes(server, f"{root}/finger_{i + 1}", params.finger) for i in range(3)
        ]
        self.finger_labels = [
            server.scene.add_label(f"{root}/finger_{i + 1}/name", f"finger {i + 1}",
                                   font_screen_scale=0.8, anchor="top-center")
            for i in range(3)
        ]  # fmt: skip
        self._params = params
        self._place(params)
        self.gizmo = server.scene.add_transform_controls(
            f"{root}/target", scale=0.04, disable_rotations=True, visible=False
        )
        self.target_marker = server.scene.add_icosphere(
            f"{root}/target/marker", radius=0.003, color=COLOUR_TARGET_REACHED
        )
        self.miss_line = server.scene.add_line_segments(
            f"{root}/miss",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=np.array(COLOUR_TARGET_MISSED, dtype=np.uint8),
            thickness=3.0,
            thickness_units="screen",
            visible=False,
        )
        self.toggles = {
            "show_transmission": True,
            "show_spherical": True,
            "show_arrows": True,
            "show_labels": False,
        }
        self.colours: list[list[RGB]] = [[], [], []]
        self._shown: list[tuple | None] = [None, None, None]  # what each finger last showed
        self.show(view)

    def _place(self, params: HandParams) -> None:
        frames = base_frames(params)
        for finger, frame in zip(self.fingers, frames, strict=True):
            position, wxyz = _pose(frame)
            finger.frame.position = position
            finger.frame.wxyz = wxyz
        for label in self.finger_labels:
            label.position = (0.0, 0.0, -0.004)

    def set_toggles(self, toggles: dict[str, bool], view: HandView) -> None:
        self.toggles.update(toggles)
        self._shown = [None, None, None]
        self.show(view)

    def fingertips_mm(self, view: HandView) -> np.ndarray:
        """(3, 3) mm: the fingertips in the palm frame."""
        frames = base_frames(view.inputs.params)
        tips = view.geometry.fingertip
        return np.einsum("fij,fj->fi", frames[:, :3, :3], tips) + frames[:, :3, 3]

    def show(self, view: HandView) -> None:
        """Push ``view``: link poses and colours, target gizmo and marker."""
        params = view.inputs.params
        if params is not self._params:
            if params.finger != self._params.finger:
                for finger in self.fingers:
                    finger.rebuild(params.finger)
            mesh = palm_mesh(params.palm_radius, params.palm_thickness)
            self.palm.vertices = mm_to_scene(mesh.vertices).astype(np.float32)
            self.palm.faces = np.asarray(mesh.faces, dtype=np.uint32)
            self._place(params)
            self._params = params
            self._shown = [None, None, None]
        for i, finger in enumerate(self.fingers):
            # A finger whose pose, design and f10 did not change is left as it is.
            key = (view.inputs.q[i], view.inputs.f10, id(params))
            if self._shown[i] == key:
                continue
            self.colours[i] = finger.show(
                _index(view.geometry, i), _index(view.forces, i), **self.toggles
            )
            self._shown[i] = key
        inputs = view.inputs
        single = inputs.selected != "all"
        self.gizmo.visible = single
        self.miss_line.visible = False
        if single:
            finger = inputs.selected_indices[0]
            tip = self.fingertips_mm(view)[finger]
            target = np.asarray(inputs.target_mm) if inputs.target_mm is not None else tip
            target_m = mm_to_scene(target)
            if not np.allclose(self.gizmo.position, target_m, atol=1e-9):
                self.gizmo.position = tuple(target_m)
            reached = view.target is None or bool(view.target.ok)
            self.target_marker.color = COLOUR_TARGET_REACHED if reached else COLOUR_TARGET_MISSED
            if not reached:
                self.miss_line.points = mm_to_scene(np.stack([tip, target]))[None].astype(
                    np.float32
                )
                self.miss_line.visible = True


class _Indexed:
    """One finger's slice of a batched core result (attributes indexed on the first axis)."""

    def __init__(self, batched: object, index: int) -> None:
        self._batched = batched
        self._index = index

    def __getattr__(self, name: str) -> object:
        value = getattr(self._batched, name)
        if isinstance(value, np.ndarray) and value.ndim >= 1:
            return value[self._index]
        return value


def _index(batched: object, index: int):
    return _Indexed(batched, index)

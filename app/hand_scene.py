"""Scene of the three-finger spatial hand, shared by everyone: palm and three fingers.

Everything is under ``/hand``, whose frame is the palm frame H of :mod:`kinematics.hand`
(origin at the centre of the palm's top face, z out of the palm). Finger i's nodes are under
``/hand/finger_i`` (a group at H itself), each link posed by its frame T_H_link from
:func:`kinematics.hand.hand_pose`. Each person's fingertip gizmo and display toggles are theirs
(:mod:`app.session`).
"""

from __future__ import annotations

import numpy as np
import viser

from kinematics.hand import HandParams, base_frames

from .colours import COLOUR_PALM, RGB
from .hand_meshes import palm_mesh
from .hand_state import HandView
from .spatial_finger_scene import SpatialFingerNodes
from .units import mm_to_scene

#: What the shared scene updates only while someone shows it (see :meth:`HandScene.show`).
DEMANDED = ("overlay", "arrows", "labels")


class HandScene:
    """Owns the hand's shared scene nodes; :meth:`show` pushes a view to them."""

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
            server.scene.add_label(f"{root}/finger_{i + 1}/names/name", f"finger {i + 1}",
                                   font_screen_scale=0.8, anchor="top-center")
            for i in range(3)
        ]  # fmt: skip
        self._params = params
        self._place(params)
        #: Whether anyone shows the overlay, arrows, labels (set by the app from the sessions).
        self.demand = {name: name != "labels" for name in DEMANDED}
        self.colours: list[list[RGB]] = [[], [], []]
        self._shown: list[tuple | None] = [None, None, None]  # what each finger last showed
        self.show(view)

    def _place(self, params: HandParams) -> None:
        """The finger names stand just below each finger centre G_i."""
        for label, frame in zip(self.finger_labels, base_frames(params), strict=True):
            label.position = tuple(mm_to_scene(frame[:3, 3] - np.array([0.0, 0.0, 4.0])))

    def set_demand(self, demand: dict[str, bool], view: HandView) -> None:
        """Who shows what changed: refresh what someone now shows."""
        changed = {k: v for k, v in demand.items() if self.demand.get(k) != v}
        if not changed:
            return
        self.demand.update(changed)
        if any(changed.values()):
            self._shown = [None, None, None]
            self.show(view)

    @staticmethod
    def fingertips_mm(view: HandView) -> np.ndarray:
        """(3, 3) mm: the fingertips in the palm frame."""
        return view.fingertips

    def show(self, view: HandView, colours: list[list[RGB]] | None = None) -> None:
        """Push ``view``: link poses and colours (``colours``: per finger, f1..f4's colours
        to use instead of the forces', e.g. a closing's contacts)."""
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
            # A finger whose pose, status, design and f10 did not change is left as it is.
            override = None if colours is None else colours[i]
            key = (view.inputs.q[i], view.inputs.f10, id(params), view.statuses[i],
                   view.colliding[i], None if override is None else tuple(override))  # fmt: skip
            if self._shown[i] == key:
                continue
            self.colours[i] = finger.show(
                _index(view.pose, i),
                _index(view.forces, i),
                status=view.statuses[i],
                colliding=view.colliding[i],
                colours=override,
                **self.demand,
            )
            self._shown[i] = key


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

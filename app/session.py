"""One person's page: their view options, panels, camera and fingertip gizmo.

viser builds a :class:`Session` for every browser that connects (:meth:`FingervizApp`'s
``on_client_connect``), on that client's own GUI and scene (``client.gui``, ``client.scene``):

* shared (the review state, :mod:`app.state`): the pose of every finger, f10, the designs, the
  coupled finger's target and solver, the grasp's object, settings and latest closing;
* this person's: which finger their sliders drive, the map's force, the display toggles
  (transmission, spherical overlay, force arrows and labels, finger names, the coupled finger,
  its workspace), the fingertip target they typed or dragged and its outcome, their camera,
  their playback of the closing (:mod:`app.grasp_panel`), and every message about an input
  they made.

A display toggle is a client-scoped frame with the name of the shared group frame it hides
(``/hand/finger_i/transmission`` ...): in viser a client-scoped node shadows the shared node of
the same name for that client only, with the shared children still hanging under it.
"""

from __future__ import annotations

import logging
import math
import threading
from typing import TYPE_CHECKING

import numpy as np
import viser

from .coupled_panel import CoupledFingerPanel
from .coupled_scene import COLOUR_WORKSPACE, workspace_points_m
from .errors import guarded, notify_client
from .grasp_panel import GraspPanel
from .grasp_state import GraspView
from .hand_panel import HandPanel
from .hand_scene import HandScene
from .hand_state import FINGER_CHOICES, HandView
from .review_panel import ActivityBar, ReviewPanel
from .spatial_finger_scene import TOGGLE_GROUPS
from .stability_image import MapPicture, MapRequest
from .state import CoupledFingerView
from .tour import TourPanel
from .units import mm_to_scene, scene_to_mm

if TYPE_CHECKING:
    from .server import FingervizApp

LOG = logging.getLogger("fingerviz")

COLOUR_TARGET_REACHED = (40, 170, 80)
COLOUR_TARGET_MISSED = (235, 120, 20)

#: Display toggles: name -> label (the hand's defaults come from the scene's groups).
TOGGLE_LABELS = {
    "show_transmission": "Show transmission",
    "show_spherical": "Show the spherical axes through C",
    "show_arrows": "Show force arrows",
    "show_labels": "Show force labels",
    "show_names": "Show finger names",
    "show_coupled": "Show the coupled finger",
}
#: Where the camera looks from (unit vectors from the target towards the camera) and its up.
VIEWS = {
    "hand": ((0.62, -0.52, 0.58), (0.0, 0.0, 1.0)),
    "top": ((0.0, -0.035, 1.0), (0.0, 0.0, 1.0)),
    "side": ((0.0, -1.0, 0.12), (0.0, 0.0, 1.0)),
}
#: Sets the browser tab's title (viser's page is titled "Viser"): an image that fails to load
#: runs its onerror handler when viser inserts the HTML.
TITLE_HTML = '<img src="data:," alt="" style="display:none" onerror="document.title=\'fingerviz\'">'
#: Padding (mm) added around the named points when framing: the links' drawn radius.
FRAME_PADDING_MM = 6.0


#: Width (px) of viser's control panel, which floats over the right of the 3D view.
PANEL_WIDTH_PX = 400.0


def fit_camera(
    points: np.ndarray,
    direction: np.ndarray,
    up: np.ndarray,
    fov_vertical: float,
    aspect: float,
    margin: float = 1.06,
    covered_right: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at): a camera looking along ``-direction`` at ``points`` ((N, 3) m) that
    puts every point inside its view, as close as that allows (perspective, ``fov_vertical``
    rad, width / height ``aspect``), ``margin`` times farther.

    ``covered_right``: the fraction of the view's width on the right that the control panel
    covers; the points are fitted into the rest and centred there."""
    points = np.asarray(points, dtype=float)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    back = np.asarray(direction, dtype=float)
    back = back / np.linalg.norm(back)
    forward = -back
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    relative = points - centre
    x, y, z = relative @ right, relative @ true_up, relative @ forward
    tan_v = math.tan(fov_vertical / 2.0)
    tan_h = tan_v * aspect
    # The camera sits at centre - forward D + right s + up t. A point is in view when
    # -tan_h <= (x - s) / (D + z) <= tan_h (1 - 2 covered) and |y - t| <= tan_v (D + z): for a
    # given D, s and t exist iff these intervals meet; the smallest such D is found by
    # bisection (feasibility only grows with D), then s and t are the intervals' middles.
    right_edge = tan_h * (1.0 - 2.0 * covered_right)

    def offsets(distance: float) -> tuple[float, float, float, float]:
        depth = distance + z
        return (
            float(np.max(x - right_edge * depth)),
            float(np.min(x + tan_h * depth)),
            float(np.max(y - tan_v * depth)),
            float(np.min(y + tan_v * depth)),
        )

    def fits(distance: float) -> bool:
        s_low, s_high, t_low, t_high = offsets(distance)
        return s_low <= s_high and t_low <= t_high and bool(np.all(distance + z > 0.0))

    high = max(1e-3, float(np.max(np.abs(relative)))) * 4.0 / min(tan_v, right_edge + tan_h)
    while not fits(high):
        high *= 2.0
    low = 0.0
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (low, middle) if fits(middle) else (middle, high)
    distance = high * margin
    s_low, s_high, t_low, t_high = offsets(distance)
    look_at = centre + right * (0.5 * (s_low + s_high)) + true_up * (0.5 * (t_low + t_high))
    return look_at + back * distance, look_at


def hand_points_m(view: HandView) -> np.ndarray:
    """(N, 3) m: the named points of the three fingers and the palm's rim, in the scene."""
    params = view.inputs.params
    frames_points = np.asarray(view.pose.points).reshape(-1, 3)
    angles = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    rim = params.palm_radius * np.column_stack([np.cos(angles), np.sin(angles)])
    palm = np.vstack([
        np.column_stack([rim, np.zeros(len(rim))]),
        np.column_stack([rim, np.full(len(rim), -params.palm_thickness)]),
    ])  # fmt: skip
    points = np.vstack([frames_points, palm])
    padded = np.vstack([points + FRAME_PADDING_MM, points - FRAME_PADDING_MM])
    return mm_to_scene(padded)


class Session:
    """One connected person (one browser page)."""

    def __init__(self, app: FingervizApp, client: viser.ClientHandle) -> None:
        self.app = app
        self.client = client
        self.id = client.client_id
        self.name = f"client {self.id}"  # what the others see; set in the Review tab
        self.gui = gui = client.gui
        self.scene = client.scene
        self.selected = "all"
        self.map_force = 1
        self.toggles = {name: shown for name, (_group, shown) in TOGGLE_GROUPS.items()}
        self.toggles["show_coupled"] = True
        self.target_mm: tuple[float, float, float] | None = None
        self.target_result = None
        self._target_pose: tuple | None = None
        self.messages: list[tuple[str, str]] = []  # what this person was told (newest last)
        self._shadows: dict[str, viser.FrameHandle] = {}
        self._tour_shadows: dict[str, viser.FrameHandle] = {}
        self._map_wanted: MapRequest | None = None
        self._map_lock = threading.Lock()
        self._workspace: viser.PointCloudHandle | None = None
        self.closed = False
        #: held while this page's panels are updated from the review state (the app's page
        #: thread, :mod:`app.fanout`, or this person's own callbacks): one update at a time,
        #: each reading the state's newest snapshot once it holds the lock
        self.render_lock = threading.RLock()
        with client.atomic():
            gui.add_html(TITLE_HTML)
            self.views = gui.add_button_group("View", options=("Hand", "Coupled", "Top", "Side"))
            self.activity = ActivityBar(self, gui)
            tabs = gui.add_tab_group()
            with tabs.add_tab("Hand", icon=None):
                self.hand_panel = HandPanel(self, gui)
                with gui.add_folder("Display (yours only)", expand_by_default=False):
                    self.toggle_boxes = {
                        name: gui.add_checkbox(label, self.toggles[name])
                        for name, label in TOGGLE_LABELS.items()
                    }
            with tabs.add_tab("Grasp", icon=None):
                self.grasp_panel = GraspPanel(self, gui)
            self.grasp_panel.follow_hand_controls(self.hand_panel)
            with tabs.add_tab("Coupled finger", icon=None):
                self.coupled_panel = CoupledFingerPanel(self, gui)
            with tabs.add_tab("Review", icon=None):
                self.review_panel = ReviewPanel(self, gui)
            with tabs.add_tab("Tour", icon=None):
                self.tour = TourPanel(self, gui)
            self._build_scene()
        on_view = guarded("the view buttons", self.tell, who=self.who)(self.frame)
        self.views.on_click(lambda _e: on_view(self.views.value.lower()))
        for name, box in self.toggle_boxes.items():
            handler = guarded("a display toggle", self.tell, who=self.who)(self._toggle_handler)
            box.on_update(lambda _e, name=name, handler=handler: handler(name))
        client.camera.on_update(lambda _camera: app.room.presenter_moved(self))

    # -- identity and messages -------------------------------------------------------------
    def who(self) -> str:
        """This person's name (``client N`` until they set one), for logs and the activity."""
        return self.name

    def set_name(self, name: str) -> None:
        """The name the others see (already cleaned: :func:`app.review_panel.clean_name`)."""
        if name == self.name:
            return
        LOG.info("%s is now called %r", self.name, name)
        self.name = name
        self.app.room.renamed(self)

    def tell(self, title: str, body: str, level: str = "error") -> None:
        """Tell this person (a notification on their page only)."""
        self.messages.append((title, body))
        del self.messages[:-20]
        notify_client(self.client, title, body, level=level)

    # -- the scene of this person ------------------------------------------------------------
    def _build_scene(self) -> None:
        scene = self.scene
        # The fingertip target: drawn on top of the finger (no depth test) and larger than the
        # phalanges, so it is never hidden inside the mesh and always grabbable.
        self.gizmo = scene.add_transform_controls(
            "/hand/target",
            scale=0.045,
            line_width=3.0,
            disable_rotations=True,
            depth_test=False,
            visible=False,
        )
        self.target_marker = scene.add_icosphere(
            "/hand/target/marker", radius=0.0035, color=COLOUR_TARGET_REACHED
        )
        self.miss_line = scene.add_line_segments(
            "/hand/miss",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=np.array(COLOUR_TARGET_MISSED, dtype=np.uint8),
            thickness=3.0,
            thickness_units="screen",
            visible=False,
        )
        on_drag = guarded("the fingertip gizmo", self.tell, who=self.who)(self._on_drag)
        self.gizmo.on_update(on_drag)

    def _on_drag(self, event: viser.TransformControlsEvent) -> None:
        if self.selected == "all":
            return
        self.solve_target(tuple(float(v) for v in scene_to_mm(event.target.position)))

    # -- what this person chooses ------------------------------------------------------------
    @property
    def fingers(self) -> tuple[int, ...]:
        return (0, 1, 2) if self.selected == "all" else (int(self.selected) - 1,)

    def select(self, choice: str) -> None:
        """Which finger this person's sliders, map and target drive ("all", "1".."3")."""
        if choice not in FINGER_CHOICES:
            raise ValueError(f"finger must be all, 1, 2 or 3; got {choice!r}")
        if choice == self.selected:
            return
        self.selected = choice
        self._clear_target()
        self.refresh_hand()

    def set_map_force(self, index: int) -> None:
        if index not in (1, 2, 3, 4):
            raise ValueError(f"the map shows f1..f4; got f{index}")
        self.map_force = index
        self.refresh_hand()

    def tip_mm(self, view: HandView) -> np.ndarray:
        return HandScene.fingertips_mm(view)[self.fingers[0]]

    def solve_target(self, target_mm: tuple[float, float, float]) -> None:
        """Solve this person's finger for a fingertip target (it moves for everyone)."""
        if self.selected == "all":
            raise ValueError("the fingertip target drives one finger: select finger 1, 2 or 3")
        finger = self.fingers[0]
        self.target_mm = tuple(float(v) for v in target_mm)  # type: ignore[assignment]
        result = self.app.state.solve_target(finger, self.target_mm)
        self.target_result = result
        self._target_pose = tuple(float(v) for v in np.asarray(result.q, dtype=float))
        self.refresh_hand()

    def _clear_target(self) -> None:
        self.target_mm = None
        self.target_result = None
        self._target_pose = None

    def _toggle_handler(self, name: str) -> None:
        self.set_toggle(name, bool(self.toggle_boxes[name].value))

    def set_toggle(self, name: str, shown: bool) -> None:
        """Show or hide a part of the scene for this person only."""
        if name not in self.toggles:
            raise ValueError(f"unknown display toggle {name!r}")
        self.toggles[name] = shown
        if self.toggle_boxes[name].value != shown:
            self.toggle_boxes[name].value = shown
        with self.client.atomic():
            if name == "show_coupled":
                self._shadow("/coupled", shown, default=True)
            elif self.tour.active:
                pass  # the tour has set the hand aside: applied when it ends (show_shared)
            else:
                group, default = TOGGLE_GROUPS[name]
                for i in range(3):
                    self._shadow(f"/hand/finger_{i + 1}/{group}", shown, default)
            self.grasp_panel.on_toggle()
        self.app.update_demand()

    def _shadow(self, name: str, shown: bool, default: bool) -> None:
        """Differ from the shared node ``name``'s visibility (a client-scoped frame at the same
        place shadows it for this client), or follow it again (the frame is removed)."""
        existing = self._shadows.pop(name, None)
        if existing is not None:
            existing.remove()
        if shown != default:
            position = (0.0, 0.0, 0.0)
            if name == "/coupled":
                position = tuple(self.app.coupled_scene.base_position_m)
            self._shadows[name] = self.scene.add_frame(
                name, show_axes=False, visible=shown, position=position
            )

    # -- the tour: this person's view of the shared scene set aside -------------------------
    def hide_shared(self, names: tuple[str, ...]) -> None:
        """Hide the shared scene nodes ``names`` for this person only (the tour draws its own
        scene): the display toggles' shadows are set aside, one hidden client-scoped frame
        shadows each name. :meth:`show_shared` undoes it."""
        with self.client.atomic():
            for name in [n for n in self._shadows if n.startswith("/hand/")]:
                self._shadows.pop(name).remove()
            for name in names:
                self._tour_shadows[name] = self.scene.add_frame(
                    name, show_axes=False, visible=False, position=self._shadow_position(name)
                )
            self.gizmo.visible = False
            self.miss_line.visible = False
            if self._workspace is not None and self._workspace.visible:
                self._workspace.visible = False
                self._workspace_hidden = True

    def show_shared(self) -> None:
        """The shared scene again, as this person's display toggles show it."""
        with self.client.atomic():
            for shadow in self._tour_shadows.values():
                shadow.remove()
            self._tour_shadows.clear()
            for name, (group, default) in TOGGLE_GROUPS.items():
                for i in range(3):
                    self._shadow(f"/hand/finger_{i + 1}/{group}", self.toggles[name], default)
            if getattr(self, "_workspace_hidden", False) and self._workspace is not None:
                self._workspace.visible = True
            self._workspace_hidden = False
            self._show_gizmo(self.app.state.hand)

    def _shadow_position(self, name: str) -> tuple[float, float, float]:
        """Where the shared node ``name`` stands relative to its parent (a shadow must too)."""
        if name == "/coupled/target":
            return tuple(self.app.coupled_scene.gizmo.position)  # type: ignore[return-value]
        return (0.0, 0.0, 0.0)

    def set_workspace_visible(self, visible: bool) -> None:
        view = self.app.state.coupled
        if visible:
            points = workspace_points_m(view.inputs.parameter_set)
            if self._workspace is None:
                self._workspace = self.scene.add_point_cloud(
                    "/coupled/workspace", points=points, colors=COLOUR_WORKSPACE,
                    point_size=0.0015,
                )  # fmt: skip
            else:
                self._workspace.points = points
                self._workspace.visible = True
        elif self._workspace is not None:
            self._workspace.visible = False

    # -- the camera ------------------------------------------------------------------------
    def _camera_shape(self) -> tuple[float, float, float]:
        """(vertical field of view rad, width / height, fraction covered by the panel)."""
        camera = self.client.camera
        if camera.update_timestamp == 0.0:
            return math.radians(50.0), 1.6, PANEL_WIDTH_PX / 1280.0
        width = float(camera.image_width)
        covered = PANEL_WIDTH_PX / width if width > 2.0 * PANEL_WIDTH_PX else 0.0
        return float(camera.fov), float(camera.aspect), covered

    def frame(self, kind: str) -> None:
        """Point this person's camera at the hand ("hand", "top", "side") or at the coupled
        finger ("coupled"), as close as the view allows."""
        fov, aspect, covered = self._camera_shape()
        if kind == "coupled":  # from the side away from the hand: it bends in its x-z plane
            points = self.app.coupled_scene.points_m(self.app.state.coupled)
            direction, up = (0.3, 1.0, 0.35), (0.0, 0.0, 1.0)
        elif kind in VIEWS:
            points = hand_points_m(self.app.state.hand)
            direction, up = VIEWS[kind]
        else:
            raise ValueError(f"view must be hand, coupled, top or side; got {kind!r}")
        position, look_at = fit_camera(
            points, np.array(direction), np.array(up), fov, aspect, covered_right=covered
        )
        camera = self.client.camera
        with self.client.atomic():
            camera.up_direction = up
            camera.position = position
            camera.look_at = look_at

    # -- state -> this person's widgets and nodes ---------------------------------------------
    def refresh_hand(self) -> None:
        """Show the review state's hand as it is now (after a choice of this person's)."""
        with self.render_lock:
            self.show_hand(self.app.state.hand)

    def show_hand(self, view: HandView) -> None:
        if self.closed:
            return
        if self._target_pose is not None and self.selected != "all":
            q = tuple(float(v) for v in view.inputs.q_array[self.fingers[0]])
            if q != self._target_pose:  # someone moved the finger since: the target is stale
                self._clear_target()
        with self.client.atomic():
            self.hand_panel.show(view)
            self.hand_panel.design.show(view)
            self.hand_panel.explorer.show(view)
            self._show_gizmo(view)
            self._request_map(view)
            self.grasp_panel.show_hand_changed()

    def _show_gizmo(self, view: HandView) -> None:
        single = self.selected != "all" and not self.tour.active
        if self.gizmo.visible != single:
            self.gizmo.visible = single
        if not single:
            self.miss_line.visible = False
            return
        tip = self.tip_mm(view)
        target = np.asarray(self.target_mm) if self.target_mm is not None else tip
        target_m = mm_to_scene(target)
        if not np.allclose(self.gizmo.position, target_m, atol=1e-9):
            self.gizmo.position = tuple(target_m)
        result = self.target_result
        reached = result is None or bool(result.ok)
        colour = COLOUR_TARGET_REACHED if reached else COLOUR_TARGET_MISSED
        if tuple(self.target_marker.color) != colour:
            self.target_marker.color = colour
        if reached:
            self.miss_line.visible = False
        else:
            self.miss_line.points = mm_to_scene(np.stack([tip, target]))[None].astype(np.float32)
            self.miss_line.visible = True

    def map_request(self, view: HandView) -> MapRequest:
        """The slice this person's map shows: the theta1, theta7 of their finger (finger 1
        when all three are selected), over the sliders' ranges."""
        finger = self.fingers[0]
        q = view.inputs.q_array[finger]
        data = view.design_data
        return MapRequest(
            design=view.inputs.design,
            theta1=float(q[0]),
            theta7=float(q[3]),
            force_index=self.map_force - 1,
            f10=float(view.inputs.f10),
            theta2_range=data.slider_ranges["theta2"],
            theta6_range=data.slider_ranges["theta6"],
            home=tuple(float(v) for v in data.home),  # type: ignore[arg-type]
        )

    def _request_map(self, view: HandView) -> None:
        request = self.map_request(view)
        with self._map_lock:
            self._map_wanted = request
        picture = self.app.maps.request(request, self.id, self._on_picture)
        busy = None if picture is not None else request
        self.hand_panel.show_map(picture, view, busy, self._markers(view, picture or request))

    def _markers(self, view: HandView, shown: MapPicture | MapRequest | None):
        """(theta2, theta6, label) of the fingers on the slice (all three: each finger whose
        theta1 and theta7 are the slice's)."""
        request = shown.request if isinstance(shown, MapPicture) else shown
        q = view.inputs.q_array
        if self.selected != "all":
            finger = self.fingers[0]
            return [(float(q[finger, 1]), float(q[finger, 2]), "")]
        spots: dict[tuple[float, float], list[str]] = {}
        for finger in range(3):
            on_slice = request is None or (
                abs(q[finger, 0] - request.theta1) < 1e-9
                and abs(q[finger, 3] - request.theta7) < 1e-9
            )
            if on_slice:  # fingers at the same point share one ring
                spot = (round(float(q[finger, 1]), 6), round(float(q[finger, 2]), 6))
                spots.setdefault(spot, []).append(str(finger + 1))
        return [(a, b, ", ".join(names)) for (a, b), names in spots.items()]

    def _on_picture(self, picture: MapPicture) -> None:
        """A picture computed on the map thread: show it if it is still what this person
        wants (a newer request wins)."""
        with self.render_lock:
            with self._map_lock:
                wanted = self._map_wanted
            if self.closed or picture.request != wanted:
                return
            view = self.app.state.hand
            with self.client.atomic():
                self.hand_panel.show_map(picture, view, None, self._markers(view, picture))

    def show_coupled(self, view: CoupledFingerView) -> None:
        if self.closed:
            return
        with self.client.atomic():
            self.coupled_panel.show(view)
            if self._workspace is not None and self._workspace.visible:
                self.set_workspace_visible(True)

    def show_grasp(self, view: GraspView) -> None:
        if self.closed:
            return
        self.grasp_panel.show(view)

    def close(self) -> None:
        self.closed = True
        self.grasp_panel.close()
        self.app.maps.forget(self.id)
        self.hand_panel.explorer.close()
        self.tour.close()
        self.review_panel.close()
        self.app.room.left(self)


__all__ = ["Session", "fit_camera", "hand_points_m"]

"""Server wiring: one viser server, one review state, the panels and the scene updaters.

:class:`FingervizApp` is what ``fingerviz`` runs and what the in-process tests drive. The GUI
and scene are added to the *server* (not to one client), so every connected browser sees the
same state, the review; each keeps its own camera.
"""

from __future__ import annotations

import logging
import time

import viser

from .coupled_panel import CoupledFingerPanel
from .coupled_scene import CoupledFingerScene
from .errors import guarded
from .hand_panel import HandPanel
from .hand_scene import HandScene
from .state import ReviewState
from .units import scene_to_mm

LOG = logging.getLogger("fingerviz")

LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})

#: Where the coupled finger's base stands, beside the palm (m, scene frame).
COUPLED_BASE_M = (0.0, 0.24, 0.0)


class FingervizApp:
    """The running app: ``FingervizApp(port=8080)`` starts serving at once."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, *, verbose: bool = False):
        self.host = host
        self.started_at = time.perf_counter()
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose, label="fingerviz")
        self.port = self.server.get_port()
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.server.scene.set_up_direction("+z")
        # Software-rendered browsers (no GPU) redraw far faster without shadow maps.
        self.server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        # No HDRI environment map either: it is costly to load in a software renderer (first
        # frame about 2 s sooner); an ambient and a hemisphere light stand in for it.
        self.server.scene.configure_environment_map(hdri=None)
        self.server.scene.add_light_ambient("/lights/ambient", intensity=1.2)
        self.server.scene.add_light_hemisphere("/lights/sky", intensity=1.0)
        self.state = ReviewState()

        self.server.scene.add_grid(
            "/grid", width=0.6, height=0.6, cell_size=0.01, section_size=0.05, plane="xy",
            position=(0.0, 0.1, -0.0201),
        )  # fmt: skip
        self.hand_scene = HandScene(self.server, self.state.hand)
        self.coupled_scene = CoupledFingerScene(
            self.server, self.state.coupled, base_position_m=COUPLED_BASE_M
        )
        self.tabs = tabs = self.server.gui.add_tab_group()
        with tabs.add_tab("Hand", icon=None):
            self.hand_panel = HandPanel(self.server, self.state)
        with tabs.add_tab("Coupled finger", icon=None):
            self.coupled_panel = CoupledFingerPanel(self.server, self.state)
        self._wire()
        self.state.subscribe(self._push)
        self._frame_camera()
        self.ready_seconds = time.perf_counter() - self.started_at

    def _wire(self) -> None:
        @guarded(self.server, "the coupled finger's target gizmo")
        def on_coupled_drag(event: viser.TransformControlsEvent) -> None:
            self.state.set_coupled(target_mm=tuple(scene_to_mm(event.target.position)))

        self.coupled_scene.gizmo.on_update(on_coupled_drag)

        @guarded(self.server, "the spatial finger's target gizmo")
        def on_hand_drag(event: viser.TransformControlsEvent) -> None:
            self.state.set_hand_target(scene_to_mm(event.target.position))

        self.hand_scene.gizmo.on_update(on_hand_drag)

        @guarded(self.server, "the workspace toggle")
        def on_workspace(_event: object) -> None:
            self.coupled_scene.set_workspace_visible(
                bool(self.coupled_panel.show_workspace.value), self.state.coupled
            )

        self.coupled_panel.show_workspace.on_update(on_workspace)

        def on_toggles(toggles: dict[str, bool]) -> None:
            with self.server.atomic():
                self.hand_scene.set_toggles(toggles, self.state.hand)

        self.hand_panel.toggle_listeners.append(on_toggles)
        # The initial readout of the target boxes: the selected finger's fingertip.
        self.hand_panel.show(self.state.hand, tip_mm=self._selected_tip_mm())

    def _selected_tip_mm(self):
        view = self.state.hand
        return self.hand_scene.fingertips_mm(view)[view.inputs.selected_indices[0]]

    def _push(self, state: ReviewState, part: str) -> None:
        """The one function that pushes the state to the scene and the GUI readouts."""
        with self.server.atomic():
            if part == "coupled":
                self.coupled_scene.show(state.coupled)
                self.coupled_panel.show(state.coupled)
            else:
                self.hand_scene.show(state.hand)
                self.hand_panel.show(state.hand, tip_mm=self._selected_tip_mm())

    def _frame_camera(self) -> None:
        """Frame both models: the hand at the origin, the coupled finger beside it."""
        camera = self.server.initial_camera
        camera.position = (0.30, -0.16, 0.26)
        camera.look_at = (0.0, 0.10, 0.05)
        camera.up = (0.0, 0.0, 1.0)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{host}:{self.port}"

    def stop(self) -> None:
        self.server.stop()

    def __enter__(self) -> FingervizApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

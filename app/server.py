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
from .coupled_scene import CoupledFingerScene, scene_to_mm
from .errors import guarded
from .state import ReviewState

LOG = logging.getLogger("fingerviz")

LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})


class FingervizApp:
    """The running app: ``FingervizApp(port=8080)`` starts serving at once."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, *, verbose: bool = False):
        self.host = host
        self.started_at = time.perf_counter()
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose, label="fingerviz")
        self.port = self.server.get_port()
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.server.scene.set_up_direction("+z")
        self.state = ReviewState()

        self.server.scene.add_grid(
            "/grid", width=0.4, height=0.4, cell_size=0.01, section_size=0.05, plane="xy"
        )
        self.coupled_scene = CoupledFingerScene(self.server, self.state.coupled)
        self.coupled_panel = CoupledFingerPanel(self.server, self.state)
        self._wire_gizmo()
        self.state.subscribe(self._push)
        self._frame_camera()

    def _wire_gizmo(self) -> None:
        @guarded(self.server, "the coupled finger's target gizmo")
        def on_drag(event: viser.TransformControlsEvent) -> None:
            self.state.set_coupled(target_mm=tuple(scene_to_mm(event.target.position)))

        self.coupled_scene.gizmo.on_update(on_drag)

    def _push(self, state: ReviewState) -> None:
        """The one function that pushes the state to the scene and the GUI readouts."""
        with self.server.atomic():
            self.coupled_scene.show(state.coupled)
            self.coupled_panel.show(state.coupled)

    def _frame_camera(self) -> None:
        camera = self.server.initial_camera
        camera.position = (0.20, -0.24, 0.17)
        camera.look_at = (-0.02, 0.0, 0.065)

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

"""Server wiring: one viser server, one review state, the shared scene, a session per person.

:class:`FingervizApp` is what ``fingerviz`` runs and what the in-process tests drive. The
scene of the models is added to the *server* (everyone sees the same hand and coupled finger:
the review); each browser that connects gets a :class:`app.session.Session` built on its own
GUI and scene (their finger choice, toggles, map, typed inputs, messages and camera).
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np
import viser

from .coupled_scene import COUPLED_BASE, GRID_CENTRE, CoupledFingerScene
from .errors import guarded
from .fanout import PageFanout
from .gate import AccessGate, check_token
from .grasp_scene import GraspObjectScene
from .grasp_service import GraspJob, GraspListener, GraspOutcome, GraspService
from .hand_scene import DEMANDED, HandScene
from .history import acting
from .room import ReviewRoom
from .session import PANEL_WIDTH_PX, VIEWS, Session, fit_camera, hand_points_m
from .stability_image import MapService
from .state import ReviewState
from .units import scene_to_mm

LOG = logging.getLogger("fingerviz")

LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})

#: The page's 3D view as first opened, with viser's default vertical field of view, a 1280 x 800
#: window whose right 400 px the panel covers: the hand is framed in the rest.
INITIAL_ASPECT = 1280.0 / 800.0
INITIAL_FOV = np.radians(50.0)


class FingervizApp(GraspListener):
    """The running app: ``FingervizApp(port=8080)`` starts serving at once."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        *,
        verbose: bool = False,
        token: str | None = None,
    ):
        """``token``: None serves viser itself on ``host:port`` (loopback is the default; the
        CLI refuses a wider bind without a token unless told ``--no-token``); a token puts
        viser on an internal loopback port behind :class:`app.gate.AccessGate` on
        ``host:port``, which admits only a page or websocket that carries it."""
        self.host = host
        self.token = token
        self.gate: AccessGate | None = None
        self.started_at = time.perf_counter()
        if token is not None:
            check_token(token)
            self.server = viser.ViserServer(
                host="127.0.0.1", port=0, verbose=verbose, label="fingerviz"
            )
            self.internal_port = self.server.get_port()
            self.gate = AccessGate(host, port, self.internal_port, token).start()
            self.port = self.gate.port
        else:
            self.server = viser.ViserServer(
                host=host, port=port, verbose=verbose, label="fingerviz"
            )
            self.port = self.internal_port = self.server.get_port()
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
        self.room = ReviewRoom(self)  # names, presenter mode, the activity line
        self.maps = MapService()
        self.sessions: dict[int, Session] = {}
        self._sessions_lock = threading.Lock()
        #: every page's own panels are updated off the change's call (:mod:`app.fanout`)
        self.pages = PageFanout(self._render_page, wait_turn=self._wait_for_no_change)

        self.grid = self.server.scene.add_grid(
            "/grid", width=0.6, height=0.6, cell_size=0.01, section_size=0.05, plane="xy",
            position=GRID_CENTRE,
        )  # fmt: skip
        self.hand_scene = HandScene(self.server, self.state.hand)
        self.coupled_scene = CoupledFingerScene(
            self.server, self.state.coupled, base_position_m=COUPLED_BASE
        )
        self.grasp_scene = GraspObjectScene(self.server, self.state.grasp.settings.object)
        self.grasps = GraspService(self)
        self._wire()
        self.state.subscribe(self._push)
        self._frame_camera()
        # The map every page opens with, computed now so the first page shows it at once.
        self.maps.request(self._initial_map_request(), "startup", lambda _picture: None)
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self.ready_seconds = time.perf_counter() - self.started_at

    def _initial_map_request(self):
        from .stability_image import MapRequest

        view = self.state.hand
        q = view.inputs.q_array[0]
        data = view.design_data
        return MapRequest(
            design=view.inputs.design, theta1=float(q[0]), theta7=float(q[3]), force_index=0,
            f10=float(view.inputs.f10), theta2_range=data.slider_ranges["theta2"],
            theta6_range=data.slider_ranges["theta6"], home=tuple(float(v) for v in data.home),
        )  # fmt: skip

    def _wire(self) -> None:
        @guarded("the coupled finger's target gizmo")
        def on_coupled_drag(event: viser.TransformControlsEvent) -> None:
            session = self.sessions.get(event.client_id)
            who = session.name if session is not None else f"client {event.client_id}"
            with acting(who, "the coupled finger's target gizmo"):
                self.state.set_coupled(target_mm=tuple(scene_to_mm(event.target.position)))

        self.coupled_scene.gizmo.on_update(on_coupled_drag)

    # -- sessions ----------------------------------------------------------------------------
    def _on_connect(self, client: viser.ClientHandle) -> None:
        try:
            session = Session(self, client)
        except Exception:
            LOG.error("building the page of client %s failed", client.client_id, exc_info=True)
            return
        with self.state._lock:  # no change of the state between its first view and the next
            with self._sessions_lock:
                self.sessions[client.client_id] = session
            with session.render_lock:
                session.show_hand(self.state.hand)
                session.show_coupled(self.state.coupled)
                session.show_grasp(self.state.grasp)
        LOG.info("client %s connected (%d connected)", client.client_id, len(self.sessions))

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._sessions_lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            self.pages.forget(session)
            session.close()
        self.update_demand()
        LOG.info("client %s left (%d connected)", client.client_id, len(self.sessions))

    def session_list(self) -> list[Session]:
        with self._sessions_lock:
            return list(self.sessions.values())

    def wait_for_sessions(self, count: int, timeout: float = 20.0) -> list[Session]:
        """Block until ``count`` pages are connected and built (tests, benchmark)."""
        deadline = time.monotonic() + timeout
        while len(self.sessions) < count:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{len(self.sessions)} of {count} sessions after {timeout} s")
            time.sleep(0.02)
        return self.session_list()

    def update_demand(self) -> None:
        """The shared scene updates overlays only while someone shows them."""
        sessions = self.session_list()
        demand = {}
        for name, toggle in zip(DEMANDED, ("show_spherical", "show_arrows", "show_labels"),
                                strict=True):  # fmt: skip
            shown = [s.toggles[toggle] for s in sessions]
            demand[name] = any(shown) if shown else name != "labels"
        with self.state._lock:
            with self.server.atomic():
                self.hand_scene.set_demand(demand, self.state.hand)

    # -- state -> scene and pages --------------------------------------------------------------
    def _push(self, state: ReviewState, part: str) -> None:
        """The one function that pushes the state to the scene and every person's page: the
        shared scene now (one window), each page's own panels off this call
        (:meth:`flush_pages` waits for them)."""
        if part in ("grasp", "hand"):  # a closing of other settings or another hand is stale
            self.grasps.cancel_unless(state.grasp.settings, state.hand.inputs.params)
        with self.server.atomic():
            if part == "coupled":
                self.coupled_scene.show(state.coupled)
            elif part == "grasp":
                self.grasp_scene.show(state.grasp.settings.object)
            else:
                self.hand_scene.show(state.hand)
        self.pages.mark(self.session_list(), part)

    def flush_pages(self, timeout: float = 10.0) -> bool:
        """Wait until every connected page shows the review state's newest snapshot (its
        updates run on :attr:`pages`' thread); False if ``timeout`` s passed first. The
        in-process tests call it after a change, before they read a page's widgets. Not
        while holding the review state's lock (the page thread waits for it to be free: the
        call would time out)."""
        return self.pages.flush(timeout)

    def _wait_for_no_change(self) -> None:
        """Until no change of the review state is under way (its lock free; not kept)."""
        with self.state._lock:
            pass

    def _render_page(self, session: Session, parts: tuple[str, ...]) -> None:
        """Bring one page up to date (on :attr:`pages`' thread): each part from the review
        state's snapshot as it is now (a page that was behind skips the ones in between),
        under the page's render lock, never the state's, in one window."""
        if session.closed:
            return
        try:
            with session.render_lock, session.client.atomic():
                for part in parts:
                    if session.closed:
                        return
                    if part == "coupled":
                        session.show_coupled(self.state.coupled)
                    elif part == "grasp":
                        session.show_grasp(self.state.grasp)
                    elif part == "activity":
                        self.room.show_activity(session)
                    else:
                        session.show_hand(self.state.hand)
        except Exception as error:
            LOG.error("updating the page of %s failed: %r", session.who(), error)

    def _frame_camera(self) -> None:
        """The camera every page opens with: the hand, filling the view."""
        direction, up = VIEWS["hand"]
        position, look_at = fit_camera(
            hand_points_m(self.state.hand), np.array(direction), np.array(up),
            INITIAL_FOV, INITIAL_ASPECT, covered_right=PANEL_WIDTH_PX / 1280.0,
        )  # fmt: skip
        camera = self.server.initial_camera
        camera.fov = float(INITIAL_FOV)
        camera.position = tuple(position)
        camera.look_at = tuple(look_at)
        camera.up = up

    # -- the closing's worker (app/grasp_service.py) -------------------------------------------
    def grasp_progress(self, job: GraspJob, done: int, total: int) -> None:
        """Every page shows a closing's progress (the result will be shared)."""
        for session in self.session_list():
            try:
                session.grasp_panel.show_progress(job, done, total)
            except Exception:
                LOG.error("showing the progress to %s failed", session.who(), exc_info=True)

    def grasp_finished(self, outcome: GraspOutcome) -> None:
        """A finished closing enters the review state (unless stale); every page is told."""
        accepted = False
        if outcome.result is not None:
            accepted = self.state.set_grasp_result(outcome.result)
            self.flush_pages(5.0)  # the pages show the result before they are told of it
        for session in self.session_list():
            try:
                session.grasp_panel.show_outcome(outcome, accepted)
            except Exception:
                LOG.error("showing the closing to %s failed", session.who(), exc_info=True)

    @property
    def url(self) -> str:
        """The page's address on this machine (with the access token when there is one)."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        if ":" in host:
            host = f"[{host}]"
        if self.token is not None:
            return f"http://{host}:{self.port}/?token={self.token}"
        return f"http://{host}:{self.port}"

    def stop(self) -> None:
        for session in self.session_list():  # their playback threads end first
            session.close()
        self.pages.stop()
        self.grasps.stop()
        if self.gate is not None:
            self.gate.stop()
        self.maps.stop()
        self.server.stop()

    def __enter__(self) -> FingervizApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

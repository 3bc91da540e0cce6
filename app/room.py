"""The people in a review: their names, who presents their camera, who follows it, and the
activity line every page shows.

One :class:`ReviewRoom` per app (:class:`app.server.FingervizApp`). Presenter mode: a person
ticks "Present my camera" (one presenter at a time: the latest to tick it); every other person
then sees a checkbox "Follow <name>'s camera" and, if they tick it (opt-in, per person), their
camera is moved to the presenter's whenever the presenter's browser reports a move. Nobody's
camera is moved without their consent, and un-ticking stops it at once. The activity line
(:mod:`app.history`) is pushed to every page after each change of the shared review.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import viser

from .history import Event

if TYPE_CHECKING:
    from .server import FingervizApp
    from .session import Session

LOG = logging.getLogger("fingerviz")


class ReviewRoom:
    """Presenter, followers and the activity line of one app."""

    def __init__(self, app: FingervizApp) -> None:
        self.app = app
        self.presenter: Session | None = None
        self._lock = threading.RLock()
        #: the newest change or undo, which every page's activity line shows
        self.latest_event: Event | None = None
        app.state.history.subscribe(self._on_event)

    # -- the activity line ---------------------------------------------------------------
    def _on_event(self, event: Event) -> None:
        """A change or undo of the shared review (called under the state's lock): every
        page's activity line shows it, updated off this call with the pages' other panels
        (:mod:`app.fanout`; a page that is behind shows the newest event)."""
        self.latest_event = event
        self.app.pages.mark(self.app.session_list(), "activity")

    def show_activity(self, session: Session) -> None:
        """Bring ``session``'s activity line up to date (on the pages' thread)."""
        event = self.latest_event
        if event is not None:
            session.activity.show(event)

    # -- names ---------------------------------------------------------------------------
    def renamed(self, session: Session) -> None:
        """A person changed their name: the follow boxes name the presenter anew."""
        self.refresh_follow_boxes()

    # -- presenting ----------------------------------------------------------------------
    def set_presenting(self, session: Session, presenting: bool) -> None:
        with self._lock:
            if presenting:
                previous = self.presenter
                self.presenter = session
                if previous is not None and previous is not session:
                    previous.review_panel.show_presenting(False)
                    previous.tell(
                        "Presenting",
                        f"{session.name} now presents their camera; you no longer do.",
                        level="info",
                    )
            elif self.presenter is session:
                self.presenter = None
            self.refresh_follow_boxes()
        if presenting:
            self.presenter_moved(session)

    def refresh_follow_boxes(self) -> None:
        presenter = self.presenter
        for other in self.app.session_list():
            other.review_panel.show_follow(presenter if presenter is not other else None)

    def presenter_moved(self, session: Session) -> None:
        """The presenter's camera moved: move every follower's camera to it."""
        if session is not self.presenter or session.closed:
            return
        camera = session.client.camera
        for other in self.app.session_list():
            if other is session or not other.review_panel.following or other.closed:
                continue
            try:
                copy_camera(camera, other.client)
            except Exception:
                LOG.debug("moving the camera of %s failed", other.who(), exc_info=True)

    def left(self, session: Session) -> None:
        """A person's page closed."""
        with self._lock:
            if self.presenter is session:
                self.presenter = None
                self.refresh_follow_boxes()


def copy_camera(camera: viser.CameraHandle, client: viser.ClientHandle) -> None:
    """Move ``client``'s camera to ``camera``'s pose and field of view."""
    target = client.camera
    with client.atomic():
        target.up_direction = tuple(camera.up_direction)
        target.position = tuple(camera.position)
        target.look_at = tuple(camera.look_at)
        target.fov = float(camera.fov)


__all__ = ["ReviewRoom", "copy_camera"]

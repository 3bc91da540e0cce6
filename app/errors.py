"""Callbacks that cannot take the server down: exceptions are caught, logged and shown."""

from __future__ import annotations

import functools
import logging
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

import viser

LOG = logging.getLogger("fingerviz")

F = TypeVar("F", bound=Callable[..., Any])


def notify_all(server: viser.ViserServer, title: str, body: str, *, color: str = "red") -> None:
    """Show a notification on every connected client (never raises)."""
    for client in list(server.get_clients().values()):
        try:
            client.add_notification(title, body, auto_close_seconds=8.0, color=color)
        except Exception:  # a client that just left must not break the others
            LOG.debug("could not notify client %s", client.client_id, exc_info=True)


def guarded(
    server: viser.ViserServer, what: str, on_error: Callable[[], None] | None = None
) -> Callable[[F], F]:
    """Decorator for GUI/scene callbacks: an exception is logged and notified, never raised.

    Args:
        server: the server whose clients are told.
        what: a few words naming the control, used in the log line and the notification.
        on_error: called after a failure, e.g. to write the (unchanged) state back to a widget
            that holds a refused value.
    """

    def decorate(func: F) -> F:
        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return func(*args, **kwargs)
            except Exception as error:
                LOG.error("callback for %s raised:\n%s", what, traceback.format_exc())
                notify_all(server, f"Error in {what}", f"{type(error).__name__}: {error}")
                if on_error is not None:
                    try:
                        on_error()
                    except Exception:
                        LOG.error("restoring %s failed:\n%s", what, traceback.format_exc())
                return None

        return wrapper  # type: ignore[return-value]

    return decorate

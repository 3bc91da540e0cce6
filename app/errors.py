"""Callbacks that cannot take the server down, and messages that reach the right person.

A refused input (:class:`app.inputs.InputRefused`, or a ValueError the core raises for a
caller's mistake) is shown only to the person who made it and logged as one line at WARNING. Any
other exception is a bug: it is logged with its traceback at ERROR and the person is told that
something went wrong. Either way the callback returns normally.
"""

from __future__ import annotations

import functools
import logging
import traceback
from collections.abc import Callable
from typing import Any, Protocol, TypeVar

from .history import acting
from .inputs import InputRefused, translate_core_message

LOG = logging.getLogger("fingerviz")

F = TypeVar("F", bound=Callable[..., Any])


class Teller(Protocol):
    """Tells one person something: ``tell(title, body, level)`` (level "error"/"info")."""

    def __call__(self, title: str, body: str, level: str = "error") -> None: ...


def notify_client(client: object, title: str, body: str, *, level: str = "error") -> None:
    """A notification on one viser client (never raises: the client may just have left)."""
    color = {"error": "red", "info": "blue", "ok": "green"}.get(level, "red")
    try:
        client.add_notification(title, body, auto_close_seconds=8.0, color=color)  # type: ignore[attr-defined]
    except Exception:
        LOG.debug("could not notify client %s", getattr(client, "client_id", "?"), exc_info=True)


def refusal_text(error: Exception) -> str:
    """The words for a refused input: an InputRefused as it is, a core ValueError translated to
    the GUI's units."""
    if isinstance(error, InputRefused):
        return str(error)
    return translate_core_message(str(error))


def guarded(
    what: str,
    tell: Teller | None = None,
    on_error: Callable[[], None] | None = None,
    *,
    who: Callable[[], str] | None = None,
) -> Callable[[F], F]:
    """Decorator for GUI/scene callbacks: an exception is logged and told, never raised.

    Args:
        what: a few words naming the control, for the log line and the message title.
        tell: tells the person whose control this is (their session); without it, the client
            of the viser event passed as the callback's first argument is told.
        on_error: called after a failure, e.g. to write the value in use back to the widget that
            holds the refused one.
        who: names the person in the log line (e.g. "client 3") and in the review's activity
            line: every change of the shared review made inside the callback is attributed to
            them (:func:`app.history.acting`).
    """

    def decorate(func: F) -> F:
        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                with acting(_actor_name(who, args), what):
                    return func(*args, **kwargs)
            except Exception as error:
                person = who() if who is not None else "a client"
                if isinstance(error, ValueError):
                    text = refusal_text(error)
                    LOG.warning("refused %s from %s: %s", what, person, " ".join(text.split()))
                    title, level = f"Refused: {what}", "error"
                else:
                    LOG.error("callback for %s raised:\n%s", what, traceback.format_exc())
                    text = f"{type(error).__name__}: {error} (logged on the server)"
                    title, level = f"Internal error in {what}", "error"
                client = getattr(args[0], "client", None) if args else None
                if tell is not None:
                    tell(title, text, level)
                elif client is not None:
                    notify_client(client, title, text, level=level)
                if on_error is not None:
                    try:
                        on_error()
                    except Exception:
                        LOG.error("restoring %s failed:\n%s", what, traceback.format_exc())
                return None

        return wrapper  # type: ignore[return-value]

    return decorate


def _actor_name(who: Callable[[], str] | None, args: tuple) -> str | None:
    """Who a callback acts for: ``who()``, else the client of the viser event it was given."""
    if who is not None:
        try:
            return who()
        except Exception:
            return None
    client = getattr(args[0], "client", None) if args else None
    client_id = getattr(client, "client_id", None)
    return None if client_id is None else f"client {client_id}"

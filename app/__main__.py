"""``fingerviz`` / ``python -m app``: serve the app on http://127.0.0.1:8080 until Ctrl-C.

Closed by default: loopback needs no token; any other ``--host`` needs the access token (random,
printed in the URL, or ``--token``), checked by :class:`app.gate.AccessGate`; ``--no-token``
opens it with a loud warning. The review is saved to a per-user state file on every change
(:mod:`app.persist`); ``--resume`` restores it.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import socket
import sys
import threading
import time
import traceback
from pathlib import Path

from .gate import check_token, new_token
from .persist import ReviewStore, StateFileError, default_state_path
from .server import LOOPBACK_HOSTS, FingervizApp

LOG = logging.getLogger("fingerviz")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="fingerviz",
        description="Interactive 3D visualiser for underactuated robotic fingers (viser).",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1, this machine only; 0.0.0.0 serves every "
        "network interface and then requires the access token, see --token)",
    )
    parser.add_argument("--port", type=int, default=8080, help="port to serve on (default 8080)")
    parser.add_argument("--verbose", action="store_true", help="viser's own log lines too")
    parser.add_argument(
        "--review",
        metavar="FILE",
        help="start with this review (a file saved with the page's Save review); a file that "
        "is not one is refused, and fingerviz exits with the reason",
    )
    parser.add_argument(
        "--token",
        help="the access token a page must carry (default: a random one whenever --host is not "
        "loopback; at least 16 URL-safe characters). Given with a loopback --host, the "
        "token is required there too",
    )
    parser.add_argument(
        "--no-token",
        action="store_true",
        help="serve a non-loopback --host without an access token: anyone who can reach the "
        "port drives the review (a loud warning is printed)",
    )
    parser.add_argument(
        "--state-file",
        type=Path,
        help=f"where the review is saved on every change (default {default_state_path()})",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="restore the review saved in the state file (after a crash or a restart)",
    )
    parser.add_argument(
        "--no-save", action="store_true", help="do not save the review to the state file"
    )
    args = parser.parse_args(argv)
    if not 0 <= args.port <= 65535:
        parser.error(f"--port must lie in [0, 65535]; got {args.port}")
    if args.token is not None and args.no_token:
        parser.error("--token and --no-token contradict each other")
    if args.token is not None:
        try:
            check_token(args.token)
        except ValueError as error:
            parser.error(f"--token: {error}")
    if args.resume and args.no_save:
        parser.error("--resume restores the state file, which --no-save leaves alone")
    return args


OPEN_WARNING = """
!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!
WARNING: --no-token: serving {host}:{port} WITHOUT an access token. Anyone who can reach this
machine on port {port} can view AND CHANGE the review state; nothing is encrypted (no TLS).
Leave out --no-token to require a token, or serve loopback only and use an SSH tunnel
(ssh -L {port}:127.0.0.1:{port} this-host).
!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!
"""


def choose_token(args: argparse.Namespace) -> str | None:
    """The access token the app requires, or None (loopback without --token, or --no-token)."""
    if args.no_token:
        return None
    if args.token is not None:
        return args.token
    return None if args.host in LOOPBACK_HOSTS else new_token()


#: After Ctrl-C or SIGTERM the clean stop has this long (s) before the process exits anyway:
#: the review is already on disk (written atomically on every change), and a stop must never
#: hang on a thread that does not end (a page being built as the signal arrives, a full pipe).
STOP_GRACE_SECONDS = 3.0


def _exit_soon() -> None:
    """Start (once) the watchdog that ends the process :data:`STOP_GRACE_SECONDS` after the
    first stop signal, whatever the clean stop is doing."""
    global _watchdog
    if _watchdog is not None:
        return

    def force() -> None:
        try:
            print(
                f"fingerviz: the clean stop took over {STOP_GRACE_SECONDS:g} s; exiting now",
                file=sys.stderr, flush=True,
            )  # fmt: skip
        finally:
            os._exit(0)

    _watchdog = threading.Timer(STOP_GRACE_SECONDS, force)
    _watchdog.daemon = True
    _watchdog.start()


_watchdog: threading.Timer | None = None


def _stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM stop the app cleanly, even when started in the background
    (where a shell may have set SIGINT to be ignored)."""

    def interrupt(signum: int, _frame: object) -> None:
        _exit_soon()
        raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)


#: How often (s) the main thread wakes while the app serves, to run a stop signal's handler.
SIGNAL_POLL_SECONDS = 0.2


def wait_for_stop() -> None:
    """Wait in the main thread until a stop signal's handler raises KeyboardInterrupt.

    The kernel delivers a process's signal to any of its threads; CPython only notes it there
    and runs the handler when the main thread next runs Python code. A main thread blocked in
    ``threading.Event().wait()`` with no timeout is woken only if the signal happens to land on
    it: one landing on a server or worker thread left the app running (a CI run saw Ctrl-C
    ignored for 20 s). Waking every :data:`SIGNAL_POLL_SECONDS` runs the handler within that
    time wherever the signal landed."""
    never = threading.Event()
    while not never.wait(SIGNAL_POLL_SECONDS):
        pass


def _read_review(path: str):
    """The review of ``--review FILE``, or None after printing why it cannot be used (one
    line on stderr)."""
    from .review import ReviewFileError, read_review_file

    try:
        document = read_review_file(path)
    except ReviewFileError as error:
        print(f"fingerviz: --review refused: {' '.join(str(error).split())}", file=sys.stderr)
        return None
    for message in document.messages:
        print(f"fingerviz: {path}: {message}", file=sys.stderr)
    return document


def open_store(args: argparse.Namespace) -> tuple[ReviewStore | None, object]:
    """The state file's store (None with ``--no-save``) and, with ``--resume``, what it holds
    (None if nothing was saved).

    Raises:
        StateFileError: ``--resume`` and the file cannot be restored (it is left as it is).
    """
    if args.no_save:
        return None, None
    path = args.state_file or default_state_path()
    store = ReviewStore(path, keep_previous=not args.resume)
    saved = None
    if args.resume:
        try:
            saved = store.load()
        except StateFileError:
            store.close()
            raise
        if saved is None:
            print(f"fingerviz: no review saved at {path}: starting a new one", flush=True)
    elif path.exists():
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(path.stat().st_mtime))
        print(
            f"fingerviz: a review saved {when} is in {path}; `fingerviz --resume` restores "
            f"it (it is kept as {store.previous_path.name} once this review changes)",
            flush=True,
        )
    return store, saved


def attach_store(app: FingervizApp, store: ReviewStore | None, saved: object) -> None:
    """Restore ``saved`` (if any) into the app's state, then save every change from now on."""
    if store is None:
        return
    if saved is not None:
        store.serializer.restore(app.state, saved)
        print(f"fingerviz: restored the review saved in {store.path}", flush=True)
        for message in getattr(saved, "messages", ()):
            print(f"fingerviz: {store.path}: {message}", flush=True)
    store.attach(app.state)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    review = _read_review(args.review) if args.review else None
    if args.review and review is None:
        return 2
    if threading.current_thread() is threading.main_thread():
        _stop_on_signals()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    token = choose_token(args)
    if args.host not in LOOPBACK_HOSTS and token is None:
        print(OPEN_WARNING.format(host=args.host, port=args.port), file=sys.stderr, flush=True)
    try:
        store, saved = open_store(args)
    except StateFileError as error:
        print(f"fingerviz: cannot resume: {error}", file=sys.stderr)
        return 2
    app: FingervizApp | None = None
    try:  # Ctrl-C is honoured during start-up too
        app = FingervizApp(host=args.host, port=args.port, verbose=args.verbose, token=token)
        attach_store(app, store, saved)
        if review is not None:
            from .review import apply_review

            apply_review(app.state, review, who="the command line", source=args.review)
            print(f"fingerviz: review {args.review} loaded ({review.summary()})", flush=True)
        print(f"fingerviz serving at {app.url}  (Ctrl-C to stop)", flush=True)
        if args.host in ("0.0.0.0", "::"):
            shown = f"http://{socket.gethostname()}:{app.port}"
            if token is not None:
                shown += f"/?token={token}"
            print(f"  from another machine: {shown}", flush=True)
        if store is not None:
            print(f"  the review is saved to {store.path} on every change", flush=True)
        wait_for_stop()
    except KeyboardInterrupt:
        print("\nstopping fingerviz", flush=True)
    finally:
        if app is not None:
            app.stop()
        if store is not None:
            store.close()
    return 0


def cli() -> None:
    """The ``fingerviz`` command: :func:`main`, then exit at once.

    Once :func:`main` has stopped the servers and written the review, nothing is left to do;
    the interpreter's own finalisation (tearing down the scene's objects and the server
    threads) measured 1-3.5 s after a page had been connected, so the process ends with
    :func:`os._exit` after flushing its output (SIGTERM to exit within 1 s)."""
    code = 1
    try:
        code = main()
    except SystemExit as stop:  # argparse's refusals, sys.exit: their code, their words
        code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
        if stop.code is not None and not isinstance(stop.code, int):
            print(stop.code, file=sys.stderr)
    except BaseException:  # said in full, then the process ends below
        traceback.print_exc()
    finally:  # even if the clean stop raised: never left to the interpreter's finalisation
        try:
            logging.shutdown()
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


if __name__ == "__main__":
    cli()

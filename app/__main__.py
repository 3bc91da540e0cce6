"""``fingerviz`` / ``python -m app``: serve the app on http://127.0.0.1:8080 until Ctrl-C."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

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
        help="address to bind (default 127.0.0.1, this machine only; "
        "0.0.0.0 serves every network interface, with a warning)",
    )
    parser.add_argument("--port", type=int, default=8080, help="port to serve on (default 8080)")
    parser.add_argument("--verbose", action="store_true", help="viser's own log lines too")
    parser.add_argument(
        "--review",
        metavar="FILE",
        help="start with this review (a file saved with the page's Save review); a file that "
        "is not one is refused, and fingerviz exits with the reason",
    )
    args = parser.parse_args(argv)
    if not 0 <= args.port <= 65535:
        parser.error(f"--port must lie in [0, 65535]; got {args.port}")
    return args


def _stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM stop the app cleanly, even when started in the background
    (where a shell may have set SIGINT to be ignored)."""

    def interrupt(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)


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


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    review = _read_review(args.review) if args.review else None
    if args.review and review is None:
        return 2
    if threading.current_thread() is threading.main_thread():
        _stop_on_signals()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    if args.host not in LOOPBACK_HOSTS:
        print(
            f"WARNING: binding to {args.host}: anyone who can reach this machine on port "
            f"{args.port} can view and change the review state (there is no authentication).",
            file=sys.stderr,
        )
    app: FingervizApp | None = None
    try:  # Ctrl-C is honoured during start-up too
        app = FingervizApp(host=args.host, port=args.port, verbose=args.verbose)
        if review is not None:
            from .review import apply_review

            apply_review(app.state, review, who="the command line", source=args.review)
            print(f"fingerviz: review {args.review} loaded ({review.summary()})", flush=True)
        print(f"fingerviz serving at {app.url}  (Ctrl-C to stop)", flush=True)
        threading.Event().wait()
    except KeyboardInterrupt:
        print("\nstopping fingerviz", flush=True)
    finally:
        if app is not None:
            app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())

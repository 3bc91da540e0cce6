"""Shared fixtures: a free port, the app running in-process, a connected page, a headless Chromium.

A *page* here is a websocket client that connects to the app as a browser tab does (viser then
builds that person's session: their panels and view options) and receives, decodes and counts
every message the server sends it, without drawing anything.
"""

from __future__ import annotations

import asyncio
import atexit
import os
import shutil
import socket
import tempfile
import threading
import time
from collections.abc import Iterator

import pytest

from tests.pagesync import settle, track  # noqa: F401  (re-exported for the tests)


def pytest_configure(config: pytest.Config) -> None:
    """Every app a test starts (in-process or a ``fingerviz`` subprocess) saves its review
    under a temporary XDG_STATE_HOME, never in the user's ~/.local/state."""
    if "FINGERVIZ_TEST_STATE" not in os.environ:
        folder = tempfile.mkdtemp(prefix="fingerviz-test-state-")
        atexit.register(shutil.rmtree, folder, True)
        os.environ["FINGERVIZ_TEST_STATE"] = folder
        os.environ["XDG_STATE_HOME"] = folder


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def camera_message() -> bytes:
    """A viewer camera report as a page sends it (a 880 x 800 view, viser's 50° field)."""
    import math

    import msgspec
    from viser import _messages

    message = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.3, 0.3), fov=math.radians(50.0),
        near=0.01, far=100.0, image_height=800, image_width=880, look_at=(0.0, 0.0, 0.05),
        up_direction=(0.0, 0.0, 1.0),
    )  # fmt: skip
    return msgspec.msgpack.encode(message.as_serializable_dict())


class PageClient:
    """``count`` websocket clients of ``url`` in one thread, each receiving every message.

    Each reports a camera once connected, as a browser's page does (viser counts a client as
    connected, and builds its session, from its first camera message). ``received[i]`` counts
    the websocket frames client i got and ``bytes[i]`` their bytes (what the server sent it, as
    it went over the socket)."""

    def __init__(self, url: str, count: int = 1) -> None:
        self.url = url.replace("http://", "ws://")
        self.count = count
        self.received = [0] * count
        self.bytes = [0] * count
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> PageClient:
        self._thread.start()
        assert self._ready.wait(30), "the websocket clients did not connect"
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(10)

    def settle(self, quiet_seconds: float = 0.3, timeout: float = 10.0) -> None:
        """Wait until no frame arrived for ``quiet_seconds``."""
        deadline = time.monotonic() + timeout
        last = sum(self.received)
        quiet_since = time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(0.05)
            now = sum(self.received)
            if now != last:
                last, quiet_since = now, time.monotonic()
            elif time.monotonic() - quiet_since >= quiet_seconds:
                return

    def _run(self) -> None:
        import viser
        import websockets

        connected = [0]

        async def one(index: int) -> None:
            async with websockets.connect(
                self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
            ) as ws:
                await ws.send(camera_message())
                connected[0] += 1
                if connected[0] == self.count:
                    self._ready.set()
                while not self._stop.is_set():
                    try:
                        frame = await asyncio.wait_for(ws.recv(), timeout=0.1)
                    except asyncio.TimeoutError:
                        continue
                    self.received[index] += 1
                    self.bytes[index] += len(frame)

        async def main() -> None:
            await asyncio.gather(*(one(i) for i in range(self.count)))

        asyncio.run(main())


@pytest.fixture
def running_app() -> Iterator[object]:
    """A :class:`app.server.FingervizApp` serving on a free loopback port."""
    from app.server import FingervizApp

    app = track(FingervizApp(host="127.0.0.1", port=free_port()))
    try:
        yield app
    finally:
        app.stop()


#: The access token of :func:`gated_app`.
GATE_TOKEN = "review-token-0123456789abcdef"


@pytest.fixture
def gated_app() -> Iterator[object]:
    """The app behind its access gate (token :data:`GATE_TOKEN`) on a free loopback port."""
    from app.server import FingervizApp

    app = track(FingervizApp(host="127.0.0.1", port=free_port(), token=GATE_TOKEN))
    try:
        yield app
    finally:
        app.stop()


@pytest.fixture
def page(running_app) -> Iterator[object]:
    """One connected page: yields its :class:`app.session.Session` (``.page`` is the client)."""
    with PageClient(running_app.url) as client:
        (session,) = running_app.wait_for_sessions(1)
        session.page = client
        yield session

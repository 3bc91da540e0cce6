"""Shared fixtures: a free port, the app running in-process, and a headless Chromium."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import pytest


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture
def running_app() -> Iterator[object]:
    """A :class:`app.server.FingervizApp` serving on a free loopback port."""
    from app.server import FingervizApp

    app = FingervizApp(host="127.0.0.1", port=free_port())
    try:
        yield app
    finally:
        app.stop()

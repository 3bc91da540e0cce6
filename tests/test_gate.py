"""The access gate (app/gate.py): a page or websocket without the token is refused and logged;
with it (in the query, or in the cookie the gate set) the app works as without a gate.

Expected bytes come from viser itself (its internal port, fetched here), never from the gate."""

from __future__ import annotations

import asyncio
import logging
import re
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest
import viser
import websockets
import websockets.asyncio.client
import websockets.exceptions

from app.gate import MIN_TOKEN_LENGTH, AccessGate, check_token, new_token
from tests.conftest import GATE_TOKEN as TOKEN
from tests.conftest import PageClient, camera_message, free_port


def get(url: str, headers: dict[str, str] | None = None) -> tuple[int, dict[str, str], bytes]:
    request = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(request, timeout=10) as reply:
            return reply.status, dict(reply.headers), reply.read()
    except urllib.error.HTTPError as error:
        return error.code, dict(error.headers), error.read()


def base(app) -> str:
    return f"http://127.0.0.1:{app.port}"


def run_async(coroutine):
    """``asyncio.run(coroutine)`` in a thread of its own: a test earlier in the session (a
    browser test's Playwright) may leave an event loop running in this thread."""
    outcome: dict[str, object] = {}

    def target() -> None:
        try:
            outcome["value"] = asyncio.run(coroutine)
        except BaseException as error:  # re-raised in the test's thread
            outcome["error"] = error

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join()
    if "error" in outcome:
        raise outcome["error"]  # type: ignore[misc]
    return outcome["value"]


def ws_status(url: str, headers: dict[str, str] | None = None) -> int:
    """The HTTP status of a websocket handshake at ``url`` (101 if it opened)."""

    async def attempt() -> int:
        try:
            async with websockets.asyncio.client.connect(
                url, subprotocols=[f"viser-v{viser.__version__}"], additional_headers=headers,
                open_timeout=10,
            ):  # fmt: skip
                return 101
        except websockets.exceptions.InvalidStatus as error:
            return error.response.status_code

    return run_async(attempt())


def test_tokens_are_random_long_and_checked() -> None:
    tokens = {new_token() for _ in range(50)}
    assert len(tokens) == 50
    assert all(len(t) >= 32 and re.fullmatch(r"[A-Za-z0-9_-]+", t) for t in tokens)
    assert check_token("a" * MIN_TOKEN_LENGTH) == "a" * MIN_TOKEN_LENGTH
    for bad, words in (("short", "at least 16"), ("x" * 20 + " ;", "letters, digits")):
        with pytest.raises(ValueError, match=words):
            check_token(bad)
    with pytest.raises(TypeError):
        check_token(None)  # type: ignore[arg-type]


def test_a_page_load_needs_the_token(gated_app, caplog) -> None:
    app = gated_app
    caplog.set_level(logging.INFO, logger="fingerviz")
    status, headers, body = get(base(app) + "/")
    assert status == 401, status
    assert b"access token" in body
    assert "Set-Cookie" not in headers
    status, _headers, _body = get(base(app) + "/?token=" + "x" * len(TOKEN))
    assert status == 401
    status, _headers, _body = get(base(app) + "/assets/index.js")  # a script, no token
    assert status == 401
    refusals = [r.getMessage() for r in caplog.records if "gate refused" in r.getMessage()]
    assert len(refusals) == 3, refusals  # one line each
    assert "no token" in refusals[0] and "wrong token" in refusals[1]
    assert all(TOKEN not in line and "xxxxxxxx" not in line for line in refusals)
    assert app.gate.refused == 3


def test_the_token_url_serves_viser_page_and_sets_a_strict_cookie(gated_app) -> None:
    app = gated_app
    _status, _headers, direct = get(f"http://127.0.0.1:{app.internal_port}/")
    status, headers, body = get(app.url)
    assert status == 200
    assert body == direct and b"<html" in body.lower()
    cookie = headers["Set-Cookie"]
    assert cookie.startswith(f"fingerviz_token_{app.port}={TOKEN};")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie and "Path=/" in cookie
    assert headers["Referrer-Policy"] == "no-referrer"
    # The page's own requests carry the cookie instead of the query.
    status, headers, body = get(base(app) + "/", {"Cookie": f"fingerviz_token_{app.port}={TOKEN}"})
    assert status == 200 and body == direct and "Set-Cookie" not in headers
    status, _headers, _body = get(base(app) + "/", {"Cookie": f"fingerviz_token_{app.port}=nope"})
    assert status == 401
    # Another port's cookie (another app on this host) does not admit.
    status, _headers, _body = get(base(app) + "/", {"Cookie": f"fingerviz_token_1={TOKEN}"})
    assert status == 401


def test_a_websocket_needs_the_token_and_is_relayed_with_it(gated_app, caplog) -> None:
    app = gated_app
    caplog.set_level(logging.INFO, logger="fingerviz")
    ws = f"ws://127.0.0.1:{app.port}/"
    assert ws_status(ws) == 403
    assert ws_status(ws + "?token=wrong-token-wrong-token") == 403
    assert ws_status(ws, {"Cookie": f"fingerviz_token_{app.port}=wrong"}) == 403
    assert sum("gate refused websocket" in r.getMessage() for r in caplog.records) == 3
    assert app.sessions == {}  # nothing reached viser
    assert ws_status(ws, {"Cookie": f"fingerviz_token_{app.port}={TOKEN}"}) == 101
    # A page through the gate: its camera report (page -> viser) builds its session, and the
    # state's changes (viser -> page) reach it.
    with PageClient(app.url) as page:
        (session,) = app.wait_for_sessions(1)
        page.settle()
        before = page.received[0]
        app.state.set_joint("theta2", float(app.state.hand.inputs.q_array[0, 1]) + 0.05, (0,))
        page.settle()
        assert page.received[0] > before
        assert session.client.camera.image_width == 880  # what the page reported


def test_an_upstream_close_reaches_the_page() -> None:
    """A version mismatch: viser closes the relayed websocket with 1002, and so does the
    gate towards the page."""
    from app.server import FingervizApp

    app = FingervizApp(host="127.0.0.1", port=free_port(), token=TOKEN)
    try:

        async def attempt() -> int | None:
            async with websockets.asyncio.client.connect(
                app.url.replace("http", "ws"), subprotocols=["viser-v0.0.0"]
            ) as ws:
                await ws.send(camera_message())
                try:
                    await asyncio.wait_for(ws.recv(), 10)
                except websockets.exceptions.ConnectionClosed:
                    pass
                return ws.close_code

        assert run_async(attempt()) == 1002
    finally:
        app.stop()


def test_the_gate_stops_with_a_page_connected(gated_app) -> None:
    """stop() returns with a relayed page open, and the port is closed after it (its
    duration is measured by tests/benchmarks/bench_stop.py, not asserted here)."""
    with PageClient(gated_app.url):
        gated_app.wait_for_sessions(1)
        gated_app.gate.stop()
        assert not gated_app.gate._thread.is_alive()
        with pytest.raises(OSError):
            ws_status(f"ws://127.0.0.1:{gated_app.port}/?token={TOKEN}")


def test_a_gate_whose_viser_is_gone_answers_502() -> None:
    gate = AccessGate("127.0.0.1", 0, free_port(), TOKEN).start()
    try:
        status, _headers, body = get(f"http://127.0.0.1:{gate.port}/?token={TOKEN}")
        assert status == 502 and b"not serving" in body
    finally:
        gate.stop()


def _serve_cli(*args: str, env: dict | None = None) -> tuple[subprocess.Popen, list[str]]:
    process = subprocess.Popen(
        [sys.executable, "-m", "app", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env=env,
    )  # fmt: skip
    lines: list[str] = []
    deadline = time.monotonic() + 60
    # up to the last line of the start-up: where the review is saved
    while not any("the review is saved to" in line for line in lines):
        line = process.stdout.readline()
        assert line, (lines, process.communicate())
        lines.append(line)
        assert time.monotonic() < deadline
    return process, lines


@pytest.fixture
def cli_env(tmp_path, monkeypatch):
    import os

    env = dict(os.environ)
    env["XDG_STATE_HOME"] = str(tmp_path / "state")
    return env


def test_cli_on_the_network_requires_the_printed_token(cli_env) -> None:
    port = free_port()
    process, lines = _serve_cli("--host", "0.0.0.0", "--port", str(port), env=cli_env)
    try:
        served = next(line for line in lines if "fingerviz serving at" in line)
        url = re.search(r"(http://\S+)", served).group(1)
        token = re.search(r"token=([A-Za-z0-9_-]+)", url).group(1)
        assert len(token) >= 32
        assert any(f"/?token={token}" in line and "another machine" in line for line in lines)
        assert get(f"http://127.0.0.1:{port}/")[0] == 401
        assert get(url)[0] == 200
    finally:
        process.send_signal(2)
        _out, err = process.communicate(timeout=20)
    assert process.returncode == 0, err
    assert "WITHOUT an access token" not in err
    assert "gate refused HTTP GET / from 127.0.0.1" in err


def test_cli_takes_a_given_token_and_refuses_a_short_one(cli_env) -> None:
    port = free_port()
    process, lines = _serve_cli("--port", str(port), "--token", TOKEN, env=cli_env)
    try:  # a token on loopback is required there too
        assert any(f"http://127.0.0.1:{port}/?token={TOKEN}" in line for line in lines)
        assert get(f"http://127.0.0.1:{port}/")[0] == 401
        assert get(f"http://127.0.0.1:{port}/?token={TOKEN}")[0] == 200
    finally:
        process.send_signal(15)
        process.communicate(timeout=20)
    assert process.returncode == 0
    short = subprocess.run(
        [sys.executable, "-m", "app", "--token", "abc"], capture_output=True, text=True,
        env=cli_env, timeout=60,
    )  # fmt: skip
    assert short.returncode == 2 and "at least 16 characters" in short.stderr
    both = subprocess.run(
        [sys.executable, "-m", "app", "--token", TOKEN, "--no-token"], capture_output=True,
        text=True, env=cli_env, timeout=60,
    )  # fmt: skip
    assert both.returncode == 2 and "contradict" in both.stderr


def test_cli_no_token_serves_the_network_openly_with_a_loud_warning(cli_env) -> None:
    port = free_port()
    process, lines = _serve_cli("--host", "0.0.0.0", "--port", str(port), "--no-token", env=cli_env)
    try:
        assert get(f"http://127.0.0.1:{port}/")[0] == 200
        assert not any("token=" in line for line in lines)
    finally:
        process.send_signal(2)
        _out, err = process.communicate(timeout=20)
    assert process.returncode == 0
    assert "WITHOUT an access token" in err and "!!!!" in err and "SSH tunnel" in err

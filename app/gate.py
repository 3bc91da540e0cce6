"""A minimal access gate in front of viser: a review over the network needs the access token.

viser (1.1) has no authentication hook, so when a token is required the app runs viser on an
internal loopback port and puts this gate on the public address. The gate

* serves every HTTP request (the page, its scripts) by fetching it from viser, but only for a
  request that carries the token: in the query (``/?token=...``, the URL the app prints) or in
  the cookie the gate set on such a request (``fingerviz_token_<port>``, HttpOnly,
  SameSite=Strict, Path=/). viser's page opens its websocket at the page's URL *without* the
  query string, so the cookie is what admits the websocket of a page opened with the token URL;
* relays an authorised websocket, frame by frame in both directions, to viser's websocket;
* refuses anything else, before any byte reaches viser: an HTTP request with 401, a websocket
  upgrade with 403, each logged as one line (what, the path without its query, the peer, why:
  "no token" or "wrong token"; never the token). Tokens are compared in constant time
  (:func:`secrets.compare_digest`).

There is no TLS: the token and the review cross the network in the clear. The gate is for a
review on a trusted network; beyond that, use an SSH tunnel to a loopback-only app
(``ssh -L 8080:127.0.0.1:8080 host``; README, "Security").
"""

from __future__ import annotations

import asyncio
import http
import logging
import re
import secrets
import threading
from urllib.parse import parse_qsl, urlencode

import websockets
import websockets.asyncio.client
import websockets.asyncio.server
import websockets.exceptions
from websockets.datastructures import Headers
from websockets.http11 import Request, Response
from websockets.typing import Subprotocol

LOG = logging.getLogger("fingerviz")

#: The query parameter of the token (``http://host:port/?token=...``).
TOKEN_PARAMETER = "token"
#: A token given with ``--token`` must be at least this long and URL-safe.
MIN_TOKEN_LENGTH = 16
TOKEN_PATTERN = re.compile(r"^[A-Za-z0-9_~.\-]+$")
#: The largest websocket message a page may send (viser's own limit, for file uploads).
MAX_MESSAGE_BYTES = 50 * 1024 * 1024
#: The largest HTTP reply relayed from viser (its page and scripts are about 2 MB).
MAX_REPLY_BYTES = 64 * 1024 * 1024


def new_token() -> str:
    """A random access token (32 URL-safe characters, 192 bits, :func:`secrets.token_urlsafe`)."""
    return secrets.token_urlsafe(24)


def check_token(token: str) -> str:
    """``token`` if it is usable as an access token, else ValueError naming the rule."""
    if not isinstance(token, str):
        raise TypeError(f"the token must be a string; got {type(token).__name__}")
    if len(token) < MIN_TOKEN_LENGTH:
        raise ValueError(
            f"the token must be at least {MIN_TOKEN_LENGTH} characters long; got {len(token)} "
            "(a short token can be guessed; leave --token out for a random one)"
        )
    if not TOKEN_PATTERN.match(token):
        raise ValueError(
            "the token may hold only letters, digits and - _ . ~ (it travels in a URL and a cookie)"
        )
    return token


def _cookies(headers: Headers) -> dict[str, str]:
    found: dict[str, str] = {}
    for header in headers.get_all("Cookie"):
        for part in header.split(";"):
            name, sep, value = part.strip().partition("=")
            if sep and name not in found:
                found[name] = value.strip().strip('"')
    return found


class AccessGate:
    """The gate: ``AccessGate(host, port, upstream_port, token).start()`` serves at once.

    Args:
        host, port: the public address (``port`` 0: a free port, see :attr:`port`).
        upstream_port: viser's port on 127.0.0.1.
        token: the access token (:func:`check_token`).
    """

    def __init__(self, host: str, port: int, upstream_port: int, token: str) -> None:
        self.host = host
        self.requested_port = port
        self.upstream_port = upstream_port
        self.token = check_token(token)
        self.port = port
        self.refused = 0  # refusals so far (HTTP and websocket)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._bridges: set[asyncio.Task] = set()
        self._quiet = logging.getLogger("fingerviz.gate.websockets")
        self._quiet.setLevel(logging.WARNING)  # not one line per 401 from the library too

    @property
    def cookie_name(self) -> str:
        """The cookie's name: one per port, so two apps on one host keep their own tokens."""
        return f"fingerviz_token_{self.port}"

    # -- the checks -------------------------------------------------------------------------
    def _verdict(self, request: Request) -> tuple[bool, bool, str]:
        """(admitted, token came in the query, why refused) for a request."""
        _path, _sep, query = request.path.partition("?")
        given = [v for k, v in parse_qsl(query, keep_blank_values=True) if k == TOKEN_PARAMETER]
        cookie = _cookies(request.headers).get(self.cookie_name)
        expected = self.token.encode()
        if given:
            if secrets.compare_digest(given[-1].encode(), expected):
                return True, True, ""
            return False, True, "wrong token"
        if cookie is not None:
            if secrets.compare_digest(cookie.encode(), expected):
                return True, False, ""
            return False, False, "wrong token in the cookie"
        return False, False, "no token"

    async def _process_request(
        self, connection: websockets.asyncio.server.ServerConnection, request: Request
    ) -> Response | None:
        is_websocket = request.headers.get("Upgrade", "").lower() == "websocket"
        admitted, in_query, why = self._verdict(request)
        path = request.path.partition("?")[0]
        if not admitted:
            self.refused += 1
            peer = connection.remote_address
            where = f"{peer[0]}:{peer[1]}" if peer else "?"
            kind = "websocket" if is_websocket else "HTTP GET"
            LOG.warning("gate refused %s %s from %s: %s", kind, path, where, why)
            if is_websocket:
                return _text_response(
                    http.HTTPStatus.FORBIDDEN,
                    "fingerviz: this review needs its access token; open the URL the app "
                    "printed (http://host:port/?token=...)\n",
                )
            response = _text_response(
                http.HTTPStatus.UNAUTHORIZED,
                "fingerviz: this review needs its access token; open the URL the app printed "
                "(http://host:port/?token=...)\n",
            )
            response.headers["WWW-Authenticate"] = 'Bearer realm="fingerviz"'
            return response
        if is_websocket:
            return None  # the handshake goes on; _bridge relays the connection
        response = await self._fetch(request)
        if in_query:
            response.headers["Set-Cookie"] = (
                f"{self.cookie_name}={self.token}; HttpOnly; SameSite=Strict; Path=/"
            )
        # The token URL must not leak to another site in a Referer header.
        response.headers["Referrer-Policy"] = "no-referrer"
        response.headers["Cache-Control"] = "no-store"
        return response

    async def _fetch(self, request: Request) -> Response:
        """viser's reply to the same GET (its query without the token)."""
        path, _sep, query = request.path.partition("?")
        kept = [(k, v) for k, v in parse_qsl(query, keep_blank_values=True) if k != "token"]
        target = path + ("?" + urlencode(kept) if kept else "")
        lines = [f"GET {target} HTTP/1.1", f"Host: 127.0.0.1:{self.upstream_port}"]
        encoding = request.headers.get("Accept-Encoding")
        if encoding:
            lines.append(f"Accept-Encoding: {encoding}")
        lines += ["Connection: close", "", ""]
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", self.upstream_port)
        except OSError as error:
            LOG.error("gate: viser on 127.0.0.1:%d unreachable: %s", self.upstream_port, error)
            return _text_response(http.HTTPStatus.BAD_GATEWAY, "fingerviz is not serving\n")
        try:
            writer.write("\r\n".join(lines).encode("latin-1"))
            await writer.drain()
            head = await reader.readuntil(b"\r\n\r\n")
            status_line, *header_lines = head.decode("latin-1").split("\r\n")
            status = int(status_line.split(" ", 2)[1])
            headers = Headers()
            for line in header_lines:
                if line:
                    name, _sep, value = line.partition(":")
                    headers[name.strip()] = value.strip()
            length = headers.get("Content-Length")
            if length is not None and int(length) <= MAX_REPLY_BYTES:
                body = await reader.readexactly(int(length))
            else:
                body = await reader.read(MAX_REPLY_BYTES)
        except (OSError, ValueError, IndexError, asyncio.IncompleteReadError) as error:
            LOG.error("gate: bad reply from viser for %s: %s", path, error)
            return _text_response(http.HTTPStatus.BAD_GATEWAY, "bad reply from fingerviz\n")
        finally:
            writer.close()
        kept_headers = Headers()
        for name in ("Content-Type", "Content-Encoding"):
            if name in headers:
                kept_headers[name] = headers[name]
        kept_headers["Content-Length"] = str(len(body))
        try:
            phrase = http.HTTPStatus(status).phrase
        except ValueError:
            phrase = ""
        return Response(status, phrase, kept_headers, body)

    # -- the websocket relay ------------------------------------------------------------------
    async def _bridge(self, client: websockets.asyncio.server.ServerConnection) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._bridges.add(task)
        peer = client.remote_address
        path = client.request.path.partition("?")[0] if client.request else "/"
        subprotocols = [client.subprotocol] if client.subprotocol else None
        try:
            async with websockets.asyncio.client.connect(
                f"ws://127.0.0.1:{self.upstream_port}{path}",
                subprotocols=subprotocols,
                compression=None,
                max_size=None,
                ping_interval=None,
                open_timeout=10,
            ) as upstream:
                LOG.info("gate admitted a websocket from %s:%s", *(peer or ("?", "?")))
                pumps = [
                    asyncio.create_task(_pump(client, upstream)),
                    asyncio.create_task(_pump(upstream, client)),
                ]
                try:
                    await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
                finally:
                    for pump in pumps:
                        pump.cancel()
                    await asyncio.gather(*pumps, return_exceptions=True)
                code = upstream.close_code or 1000
                await client.close(code if 1000 <= code < 5000 and code != 1005 else 1000)
        except (OSError, websockets.exceptions.WebSocketException) as error:
            LOG.error("gate: could not relay the websocket to viser: %s", error)
            await client.close(1011, "fingerviz is not serving")
        finally:
            if task is not None:
                self._bridges.discard(task)

    # -- life cycle -------------------------------------------------------------------------------
    def start(self) -> AccessGate:
        self._thread = threading.Thread(target=self._run, name="fingerviz-gate", daemon=True)
        self._thread.start()
        self._ready.wait(30)
        if self._error is not None:
            raise self._error
        return self

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._serve())
        except BaseException as error:  # reported to start()
            self._error = error
            self._ready.set()
        finally:
            loop.close()

    async def _serve(self) -> None:
        self._stopping = asyncio.Event()
        async with websockets.asyncio.server.serve(
            self._bridge,
            self.host,
            self.requested_port,
            process_request=self._process_request,
            select_subprotocol=lambda _connection, offered: next(
                (Subprotocol(p) for p in offered if p.startswith("viser-v")), None
            ),
            compression=None,
            max_size=MAX_MESSAGE_BYTES,
            logger=self._quiet,
            close_timeout=0.5,
        ) as server:
            self.port = int(server.sockets[0].getsockname()[1])
            self._ready.set()
            await self._stopping.wait()
            for task in list(self._bridges):
                task.cancel()
            server.close(close_connections=False)
            for task in list(self._bridges):
                try:
                    await asyncio.wait_for(task, 0.5)
                except (asyncio.CancelledError, asyncio.TimeoutError, Exception):
                    pass

    def stop(self) -> None:
        """Stop serving (open connections are dropped); returns within about 1 s."""
        loop, stopping = self._loop, self._stopping
        if loop is not None and stopping is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(stopping.set)
            except RuntimeError:  # the loop already ended
                pass
        if self._thread is not None:
            self._thread.join(timeout=1.0)


async def _pump(source, target) -> None:
    """Relay every frame from ``source`` to ``target`` until either closes."""
    try:
        async for message in source:
            await target.send(message)
    except websockets.exceptions.ConnectionClosed:
        pass


def _text_response(status: http.HTTPStatus, text: str) -> Response:
    body = text.encode()
    headers = Headers()
    headers["Content-Type"] = "text/plain; charset=utf-8"
    headers["Content-Length"] = str(len(body))
    headers["Cache-Control"] = "no-store"
    return Response(status.value, status.phrase, headers, body)


__all__ = ["MIN_TOKEN_LENGTH", "AccessGate", "check_token", "new_token"]

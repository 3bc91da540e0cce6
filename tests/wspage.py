"""A page that speaks viser's websocket protocol as a browser tab does, without drawing.

It reports a camera (viser builds the person's session from it), decodes every frame the
server sends (viser's wire format: two little-endian uint64 sizes, a zstd-compressed msgpack
``{"messages": [...]}``, then binary buffers), remembers each GUI component by its label, and
can move a slider by sending the ``GuiUpdateMessage`` a browser sends when a person drags it.
Used where the app runs in another process (the CLI, the installed wheel, the load benchmark).
"""

from __future__ import annotations

import asyncio
import threading
import time

import msgspec
import viser
import websockets
import zstandard
from viser import _messages

from tests.conftest import camera_message


def decode_frame(frame: bytes) -> list[dict]:
    """The messages of one server frame (their serialisable dicts, ``"type"`` included)."""
    inner = int.from_bytes(frame[0:8], "little")
    compressed = int.from_bytes(frame[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed], inner)
    return list(msgspec.msgpack.decode(payload)["messages"])


def slider_message(uuid: str, value: float) -> bytes:
    """What a browser sends when a person moves a slider to ``value``."""
    message = _messages.GuiUpdateMessage(uuid=uuid, updates={"value": float(value)})
    return msgspec.msgpack.encode(message.as_serializable_dict())


class WsPage:
    """One page at ``url`` (``http://`` or ``ws://``, a token query kept) in its own thread."""

    def __init__(self, url: str) -> None:
        self.url = url.replace("http://", "ws://")
        self.components: dict[str, dict] = {}  # label -> its creation message
        self.values: dict[str, object] = {}  # uuid -> latest value
        self.frames = 0
        self.bytes = 0
        self._outbox: asyncio.Queue | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    def __enter__(self) -> WsPage:
        self._thread.start()
        assert self._ready.wait(60), f"the page did not connect to {self.url}"
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(10)

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._outbox = asyncio.Queue()
        async with websockets.connect(
            self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        ) as ws:
            await ws.send(camera_message())
            self._ready.set()
            while not self._stop.is_set():
                while not self._outbox.empty():
                    await ws.send(self._outbox.get_nowait())
                try:
                    frame = await asyncio.wait_for(ws.recv(), timeout=0.05)
                except asyncio.TimeoutError:
                    continue
                except websockets.exceptions.ConnectionClosed:
                    return
                self._take(frame)

    def _take(self, frame: bytes) -> None:
        messages = decode_frame(frame)
        with self._lock:
            self.frames += 1
            self.bytes += len(frame)
            for message in messages:
                kind = message.get("type")
                if kind == "GuiComponentMessage" or ("props" in message and "uuid" in message):
                    label = (message.get("props") or {}).get("label")
                    if label:
                        self.components[label] = message
                    if "value" in message:
                        self.values[message["uuid"]] = message["value"]
                elif kind == "GuiUpdateMessage" and "value" in message.get("updates", {}):
                    self.values[message["uuid"]] = message["updates"]["value"]

    def component(self, label_start: str, timeout: float = 60.0) -> dict:
        """The GUI component whose label starts with ``label_start`` (waits for it)."""
        deadline = time.monotonic() + timeout
        while True:
            with self._lock:
                for label, message in self.components.items():
                    if label.startswith(label_start):
                        return message
            if time.monotonic() > deadline:
                raise AssertionError(f"no GUI component labelled {label_start!r}")
            time.sleep(0.05)

    def value(self, uuid: str) -> object:
        with self._lock:
            return self.values.get(uuid)

    def move_slider(self, label_start: str, value: float) -> None:
        """Move the slider labelled ``label_start...`` as a person does (one update)."""
        uuid = self.component(label_start)["uuid"]
        data = slider_message(uuid, value)
        assert self._loop is not None and self._outbox is not None
        self._loop.call_soon_threadsafe(self._outbox.put_nowait, data)

    def settle(self, quiet: float = 0.3, timeout: float = 20.0) -> None:
        """Wait until no frame arrived for ``quiet`` seconds."""
        deadline = time.monotonic() + timeout
        last, since = self.frames, time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(0.03)
            if self.frames != last:
                last, since = self.frames, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return

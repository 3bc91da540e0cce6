"""Uploads (a mesh for the grasp, a review file): their limits, names and refusals, in one place.

Every file a person uploads goes through here before its own parser (the mesh's
:func:`app.grasp_panel.parse_upload`, the review's :meth:`app.review.ReviewDocument.from_json`):

* **size**: each upload button has a documented limit (:data:`app.grasp_state.MAX_UPLOAD_BYTES`
  for meshes, :data:`app.review.MAX_BYTES` for reviews). :func:`limit_upload` enforces it on the
  wire: viser announces an upload with its size before sending it, and an announced size over
  the limit (or parts adding up to more than announced) is refused at once, so the server never
  buffers more than the limit; :func:`check_upload` checks the received bytes again;
* **type**: the name's extension must be one of the button's (the file picker offers only
  those, but a page can send anything), then the content must parse as that type;
* **the name** is only ever shown (:func:`shown_name`: its last path component, printable
  characters only, at most 60 characters): no upload name reaches a filesystem path, and none
  reaches a log line with control characters in it;
* **in memory**: the content is parsed from the bytes (``io.BytesIO``); nothing is written to
  disk, and a mesh parser is never given a path (so an OBJ's ``mtllib`` cannot make it read a
  file).

A refusal raises :class:`UploadRefused` (an :class:`app.inputs.InputRefused`), whose message
names the file as shown and the rule; the panel shows it to the person who uploaded.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import PurePosixPath

from .inputs import InputRefused

LOG = logging.getLogger("fingerviz")

#: The longest upload name shown (longer ones are cut with an ellipsis).
NAME_LIMIT = 60


class UploadRefused(InputRefused):
    """An uploaded file the app does not take (type, size, content)."""


def shown_name(name: object, limit: int = NAME_LIMIT) -> str:
    """An uploaded file's name as it may be shown (never used as a path): its last path
    component (after / or \\), printable characters only, at most ``limit`` characters;
    "the uploaded file" if nothing is left."""
    base = str(name).replace("\\", "/").rsplit("/", 1)[-1]
    clean = "".join(ch for ch in base if ch.isprintable()).strip()
    if clean in ("", ".", ".."):
        clean = "the uploaded file"
    return clean if len(clean) <= limit else clean[: limit - 1] + "…"


def size_words(size: int) -> str:
    """A size in words: "812 bytes", "5 MB" (MB = 2**20 bytes), "5.2 MB"."""
    if size >= 2**20:
        return f"{size // 2**20} MB" if size % 2**20 == 0 else f"{size / 2**20:.1f} MB"
    return f"{size:,} bytes"


def check_upload(
    name: object, content: bytes, *, suffixes: Sequence[str], max_bytes: int, what: str
) -> str:
    """The checks every upload passes before it is parsed; returns the name as shown.

    Args:
        name: the name the page sent (only shown).   content: the bytes received.
        suffixes: the extensions the button takes (".stl", ".obj"; ".json").
        max_bytes: the button's documented limit.   what: "an STL or OBJ file", "a review
            file (.json)", for the message.

    Raises:
        UploadRefused: another extension, over ``max_bytes``, or empty.
    """
    shown = shown_name(name)
    suffix = PurePosixPath(shown).suffix.lower()
    if suffix not in tuple(s.lower() for s in suffixes):
        raise UploadRefused(
            f"{shown} refused: upload {what} ({', '.join(suffixes)}); got "
            f"{suffix or 'no extension'}"
        )
    if not isinstance(content, (bytes, bytearray, memoryview)):
        raise UploadRefused(f"{shown} refused: no file content was received")
    size = len(content)
    if size > max_bytes:
        raise UploadRefused(
            f"{shown} refused: {size_words(size)} is over the {size_words(max_bytes)} limit of "
            "this upload"
        )
    if size == 0:
        raise UploadRefused(f"{shown} refused: the file is empty")
    return shown


#: ``refuse(client_id, message)``: tell the person whose upload was refused on the wire.
Refuse = Callable[[object, str], None]


def limit_upload(gui: object, button: object, max_bytes: int, refuse: Refuse) -> bool:
    """Enforce ``max_bytes`` on ``button``'s uploads (a viser upload button on ``gui``, a
    client's GUI) before viser buffers them: an upload announced larger, or whose parts add up
    to more than announced, is dropped, its progress closed on the page, and ``refuse`` is
    called with the person's client id and the reason. Returns False (and changes nothing) if
    this viser has no such hook; the received bytes are checked by :func:`check_upload` anyway.
    """
    from viser import _messages

    interface = getattr(gui, "_websock_interface", None)
    states = getattr(gui, "_current_file_upload_states", None)
    start = getattr(gui, "_handle_file_transfer_start", None)
    part = getattr(gui, "_handle_file_transfer_part", None)
    uuid = getattr(getattr(button, "_impl", None), "uuid", None)
    if None in (interface, states, start, part, uuid) or not hasattr(interface, "register_handler"):
        return False
    limits: dict[str, tuple[int, Refuse]] | None = getattr(gui, "_fingerviz_upload_limits", None)
    if limits is None:
        limits = {}
        gui._fingerviz_upload_limits = limits  # type: ignore[attr-defined]

        def close_progress(message, total: int) -> None:
            interface.queue_message(
                _messages.FileTransferPartAck(
                    source_component_uuid=message.source_component_uuid,
                    transfer_uuid=message.transfer_uuid,
                    transferred_bytes=total,
                    total_bytes=total,
                )
            )

        def on_start(client_id, message) -> None:
            limit = limits.get(message.source_component_uuid)
            size = int(message.size_bytes)
            if limit is not None and not 0 <= size <= limit[0]:
                shown = shown_name(message.filename)
                close_progress(message, max(size, 0))
                LOG.info("client %s: upload %s refused: %d bytes announced", client_id,
                         shown, size)  # fmt: skip
                limit[1](client_id, f"{shown} refused: {size_words(size)} is over the "
                         f"{size_words(limit[0])} limit of this upload")  # fmt: skip
                return
            start(client_id, message)

        def on_part(client_id, message) -> None:
            state = states.get(message.transfer_uuid)
            limit = limits.get(message.source_component_uuid or "")
            if state is not None and limit is not None:
                received = int(state["transferred_bytes"]) + len(message.content)
                if received > int(state["total_bytes"]):
                    states.pop(message.transfer_uuid, None)
                    shown = shown_name(state["filename"])
                    LOG.info("client %s: upload %s dropped: more bytes than announced",
                             client_id, shown)  # fmt: skip
                    limit[1](client_id, f"{shown} refused: the page sent more than the "
                             f"{size_words(int(state['total_bytes']))} it announced")  # fmt: skip
                    return
            part(client_id, message)

        replaced = []
        try:
            for cls, original, ours in ((_messages.FileTransferStartUpload, start, on_start),
                                        (_messages.FileTransferPart, part, on_part)):  # fmt: skip
                interface.unregister_handler(cls, original)  # raises if viser registered none
                replaced.append((cls, original))
                interface.register_handler(cls, ours)
        except (AssertionError, ValueError, KeyError):  # another viser: leave it as it was
            for cls, original in replaced:
                interface.unregister_handler(cls, on_start if original is start else on_part)
                interface.register_handler(cls, original)
            del gui._fingerviz_upload_limits  # type: ignore[attr-defined]
            LOG.warning("this viser has no upload hook: upload sizes are checked once received")
            return False
    limits[uuid] = (int(max_bytes), refuse)
    return True


__all__ = ["UploadRefused", "check_upload", "limit_upload", "shown_name", "size_words"]

"""Moving many scene nodes per change, cheaply.

A slider change of one finger moves about fourteen link nodes (position and orientation each).
viser's ``handle.position = ...`` setter compares the new value with the old one by
``np.allclose`` (about 20 us of numpy overhead for three numbers) before it queues the message;
the scene updaters here compare the poses themselves (exactly, per link) and call
:func:`set_pose` only for a node that moved, so that comparison is done twice. :func:`set_pose`
writes the node's pose and queues the same messages viser's setters would
(``SetPositionMessage``, ``SetOrientationMessage``, through the node's own scene API, so a
client-scoped node stays client-scoped), without the second comparison: about eight times
faster.

It relies on viser's handle internals (``handle._impl.position`` / ``.wxyz`` / ``.api`` /
``.name``); :data:`FAST` is False when they are not as expected (another viser version), and
:func:`set_pose` then uses the public setters.
"""

from __future__ import annotations

import math

import viser
from viser import _messages


def _fast_path_available() -> bool:
    needed = ("SetPositionMessage", "SetOrientationMessage")
    if not all(hasattr(_messages, name) for name in needed):
        return False
    try:
        from viser._scene_handles import _SceneNodeHandleState
    except ImportError:
        return False
    fields = getattr(_SceneNodeHandleState, "__dataclass_fields__", {})
    return all(name in fields for name in ("name", "api", "wxyz", "position", "removed"))


#: True when :func:`set_pose` can write viser's node state directly.
FAST = _fast_path_available()


def set_pose(
    handle: viser.SceneNodeHandle,
    position: tuple[float, float, float],
    wxyz: tuple[float, float, float, float],
) -> None:
    """Give the scene node ``handle`` this pose (its parent's frame, m; a unit quaternion),
    as ``handle.position = position; handle.wxyz = wxyz`` would, for a caller that has already
    checked that the pose changed."""
    if not FAST:
        handle.position = position
        handle.wxyz = wxyz
        return
    impl = handle._impl
    if impl.removed:
        raise RuntimeError(f"cannot move the removed scene node {impl.name!r}")
    p = (float(position[0]), float(position[1]), float(position[2]))
    q = (float(wxyz[0]), float(wxyz[1]), float(wxyz[2]), float(wxyz[3]))
    if not math.isfinite(sum(p) + sum(q)):  # a NaN or an infinity survives the sum
        raise ValueError(f"a scene pose must be finite; got {p}, {q} for {impl.name!r}")
    impl.position[:] = p
    impl.wxyz[:] = q
    queue = impl.api._queue_scene_message
    queue(_messages.SetPositionMessage(impl.name, p))
    queue(_messages.SetOrientationMessage(impl.name, q))


__all__ = ["FAST", "set_pose"]

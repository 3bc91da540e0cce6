"""Pixel helpers for browser tests: what changed on the canvas, and where."""

from __future__ import annotations

import io
import time
from collections.abc import Callable

import numpy as np
from PIL import Image


def screenshot_rgb(page) -> np.ndarray:
    """The page as an (H, W, 3) uint8 array."""
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


def changed_mask(before: np.ndarray, after: np.ndarray, threshold: int = 40) -> np.ndarray:
    """(H, W) bool: pixels whose colour moved by more than ``threshold`` in some channel."""
    return np.abs(before.astype(int) - after.astype(int)).max(axis=-1) > threshold


def centroid(mask: np.ndarray) -> np.ndarray:
    """(2,) mean (row, column) of the True pixels."""
    rows, cols = np.nonzero(mask)
    return np.array([rows.mean(), cols.mean()])


def wait_until(page, condition: Callable[[], bool], timeout: float = 20.0, what: str = "") -> None:
    """Poll ``condition`` while letting Playwright dispatch its events (console, websocket)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        page.wait_for_timeout(50)


def settled_screenshot(page, *, pause_ms: int = 400, tries: int = 30) -> np.ndarray:
    """A screenshot taken once two consecutive ones agree (the renderer has caught up)."""
    previous = screenshot_rgb(page)
    for _ in range(tries):
        page.wait_for_timeout(pause_ms)
        current = screenshot_rgb(page)
        if not changed_mask(previous, current, threshold=8).any():
            return current
        previous = current
    return previous

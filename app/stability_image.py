"""The Figure-11 map for the GUI: f_i over theta2 x theta6 at a finger's theta1 and theta7.

The map comes from :func:`kinematics.spherical_finger.stability_map` over the sliders' ranges
(the joint stops), for the theta1 and theta7 of the finger a person looks at, and is drawn as
HTML in degrees: a small PNG of the colour field (:func:`app.colours.force_ramp`: green where f_i
> 0 holds, red where f_i < 0 ejects, grey where no force is defined, as in the scene), the
f_i = 0 line as SVG, the axes and a colour bar as text. That picture is sent once per slice; the
pose marker is a separate, tiny HTML element laid over it (:meth:`MapPicture.marker_html`), so
moving the pose sends a few hundred bytes, not the picture.

:class:`MapService` computes pictures on its own thread (never the GUI's, never under the review
state's lock), keeps the latest request of each person (older ones are dropped) and caches
recent pictures.
"""

from __future__ import annotations

import base64
import io
import logging
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass

import contourpy
import numpy as np
from PIL import Image

from kinematics.spherical_finger import SphericalFingerParams, stability_map

from .colours import COLOUR_UNDEFINED, css, force_ramp
from .units import fixed

LOG = logging.getLogger("fingerviz")

#: Grid of the GUI's stability map per axis (the figures command uses a finer one).
MAP_SAMPLES = 121
#: Layout of the picture (px): margins around the plot area, and its width / height.
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_TOP, MARGIN_BOTTOM = 46, 58, 18, 30
PLOT_ASPECT = 1.45
#: How many recent pictures are kept.
CACHE_SIZE = 24


@dataclass(frozen=True)
class MapRequest:
    """Which map: the design, the slice (theta1, theta7, rad), the force (0-based), f10 (N)
    and the grid's ranges (rad)."""

    design: SphericalFingerParams
    theta1: float
    theta7: float
    force_index: int
    f10: float
    theta2_range: tuple[float, float]
    theta6_range: tuple[float, float]
    home: tuple[float, float, float, float] | None = None  # marked when on this slice

    def __post_init__(self) -> None:
        if self.force_index not in range(4):
            raise ValueError(f"force_index must be 0, 1, 2 or 3; got {self.force_index!r}")
        for name in ("theta2_range", "theta6_range"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"{name} must be finite with low < high; got {(low, high)}")

    def slice_text(self) -> str:
        return (
            f"θ1 = {fixed(math.degrees(self.theta1), 1)}°, "
            f"θ7 = {fixed(math.degrees(self.theta7), 1)}°"
        )


@dataclass(frozen=True, eq=False)
class MapPicture:
    """A rendered map: its HTML and what is needed to place a marker over it."""

    request: MapRequest
    html: str
    limit: float  # N, the force at which the colours are full
    theta2s: np.ndarray  # (n2,) rad
    theta6s: np.ndarray  # (n6,) rad
    forces: np.ndarray  # (n2, n6) N of the mapped f_i, NaN where undefined
    png_bytes: int

    def position(self, theta2: float, theta6: float) -> tuple[float, float] | None:
        """(x, y) of a pose in the plot area, as fractions (x across from the left, y down
        from the top), clipped to [0, 1]; None if not finite."""
        low6, high6 = self.request.theta6_range
        low2, high2 = self.request.theta2_range
        x = (theta6 - low6) / (high6 - low6)
        y = (high2 - theta2) / (high2 - low2)
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        return min(max(x, 0.0), 1.0), min(max(y, 0.0), 1.0)

    def marker_html(
        self, markers: list[tuple[float, float, str]], *, busy: str | None = None
    ) -> str:
        """The overlay: a ring at each (theta2, theta6, label) (rad), with crosshair lines to
        the axes when there is one, and a veil saying which slice is being computed when
        ``busy``. It is placed just before the picture in the panel and laid over it (zero
        height, the same margins and plot area)."""
        inner = ""
        line = "position:absolute;background:rgba(20,20,20,0.55)"
        gap = 9  # px from the ring's centre where the lines stop
        for theta2, theta6, label in markers:
            spot = self.position(theta2, theta6)
            if spot is None:
                continue
            x, y = 100.0 * spot[0], 100.0 * spot[1]
            if len(markers) == 1:
                inner += (
                    f'<div style="{line};left:{x:.2f}%;top:0;width:1px;'
                    f'height:max(0px,calc({y:.2f}% - {gap}px))"></div>'
                    f'<div style="{line};left:{x:.2f}%;top:calc({y:.2f}% + {gap}px);'
                    'width:1px;bottom:0"></div>'
                    f'<div style="{line};top:{y:.2f}%;left:0;height:1px;'
                    f'width:max(0px,calc({x:.2f}% - {gap}px))"></div>'
                    f'<div style="{line};top:{y:.2f}%;left:calc({x:.2f}% + {gap}px);'
                    'height:1px;right:0"></div>'
                )
            inner += (
                f'<div class="fv-map-marker" data-x="{spot[0]:.5f}" data-y="{spot[1]:.5f}" '
                f'style="position:absolute;left:{x:.2f}%;top:{y:.2f}%;width:14px;height:14px;'
                "margin:-7px 0 0 -7px;box-sizing:border-box;border-radius:50%;"
                'border:2px solid #111;box-shadow:0 0 0 1.5px #fff"></div>'
            )
            if label:
                inner += (
                    f'<div style="position:absolute;left:{x:.2f}%;top:{y:.2f}%;'
                    'margin:-19px 0 0 6px;font-weight:700;text-shadow:0 0 2px #fff">'
                    f"{label}</div>"
                )
        if busy:
            inner += (
                '<div class="fv-map-busy" style="position:absolute;inset:0;'
                "background:rgba(255,255,255,0.6);display:flex;align-items:center;"
                'justify-content:center;text-align:center;font-weight:600;padding:0 8px">'
                f"computing the map at {busy} …</div>"
            )
        return (
            '<div style="position:relative;height:0;z-index:3;pointer-events:none">'
            f'<div style="position:absolute;top:0;left:0;right:0;padding:{MARGIN_TOP}px '
            f'{MARGIN_RIGHT}px 0 {MARGIN_LEFT}px;font:11px/1.2 sans-serif">'
            f'<div style="position:relative;width:100%;aspect-ratio:{PLOT_ASPECT}">'
            f"{inner}</div></div></div>"
        )

    def value_at(self, theta2: float, theta6: float) -> float:
        """The mapped force (N) at the grid node nearest (theta2, theta6) (NaN if undefined)."""
        i = int(np.argmin(np.abs(self.theta2s - theta2)))
        j = int(np.argmin(np.abs(self.theta6s - theta6)))
        return float(self.forces[i, j])


def _nice_step(span_deg: float, target_ticks: int = 5) -> float:
    for step in (1, 2, 5, 10, 15, 20, 30, 45, 60, 90, 120, 180):
        if span_deg / step <= target_ticks:
            return float(step)
    return 360.0


def _ticks(low: float, high: float) -> list[float]:
    """Tick values (deg) inside [low, high] (rad), at a nice step."""
    lo, hi = math.degrees(low), math.degrees(high)
    step = _nice_step(hi - lo)
    first = math.ceil(lo / step - 1e-9) * step
    return [v for v in np.arange(first, hi + 1e-9, step)]


def _colour_limit(values: np.ndarray) -> float:
    finite = np.abs(values[np.isfinite(values)])
    if finite.size == 0:
        return 1.0
    limit = float(np.percentile(finite, 98))
    return limit if limit > 0.0 else (float(finite.max()) or 1.0)


def _png_base64(rgb: np.ndarray) -> tuple[str, int]:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="PNG", optimize=True)
    data = buffer.getvalue()
    return base64.b64encode(data).decode("ascii"), len(data)


def _contour_path(theta2s, theta6s, values, request: MapRequest) -> str:
    """SVG path (viewBox 0..1000 both ways) of f = 0."""
    finite = values[np.isfinite(values)]
    if finite.size == 0 or not (finite.min() < 0.0 < finite.max()):
        return ""
    generator = contourpy.contour_generator(theta6s, theta2s, np.ma.masked_invalid(values))
    low6, high6 = request.theta6_range
    low2, high2 = request.theta2_range
    parts = []
    for line in generator.lines(0.0):
        if len(line) < 2:
            continue
        x = (line[:, 0] - low6) / (high6 - low6) * 1000.0
        y = (high2 - line[:, 1]) / (high2 - low2) * 1000.0
        points = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(x, y, strict=True))
        parts.append(f"M{points}")  # further pairs after M are implicit line-tos
    return " ".join(parts)


def render_map(request: MapRequest, samples: int = MAP_SAMPLES) -> MapPicture:
    """Compute the slice with the core and draw it (about 0.1 s for 121 x 121)."""
    theta2s = np.linspace(*request.theta2_range, samples)
    theta6s = np.linspace(*request.theta6_range, samples)
    smap = stability_map(
        theta2s,
        theta6s,
        request.design,
        request.f10,
        theta1=request.theta1,
        theta7=request.theta7,
    )
    values = np.where(smap.ok, smap.forces[..., request.force_index], np.nan)
    limit = _colour_limit(values)
    rgb = force_ramp(values, limit)[::-1]  # row 0 = the top of the picture = highest theta2
    png, png_bytes = _png_base64(np.ascontiguousarray(rgb))
    contour = _contour_path(theta2s, theta6s, values, request)
    html = _picture_html(request, png, contour, limit)
    return MapPicture(
        request=request,
        html=html,
        limit=limit,
        theta2s=theta2s,
        theta6s=theta6s,
        forces=values,
        png_bytes=png_bytes,
    )


def _picture_html(request: MapRequest, png: str, contour: str, limit: float) -> str:
    index = request.force_index + 1
    low6, high6 = request.theta6_range
    low2, high2 = request.theta2_range
    ticks = []
    for value in _ticks(low6, high6):
        x = (math.radians(value) - low6) / (high6 - low6) * 100.0
        ticks.append(
            f'<div style="position:absolute;left:{x:.2f}%;top:100%;height:4px;width:1px;'
            'background:#333"></div>'
            f'<div style="position:absolute;left:{x:.2f}%;top:100%;margin-top:4px;'
            f'transform:translateX(-50%)">{value:g}</div>'
        )
    for value in _ticks(low2, high2):
        y = (high2 - math.radians(value)) / (high2 - low2) * 100.0
        ticks.append(
            f'<div style="position:absolute;top:{y:.2f}%;right:100%;width:4px;height:1px;'
            'background:#333"></div>'
            f'<div style="position:absolute;top:{y:.2f}%;right:100%;margin-right:6px;'
            f'transform:translateY(-50%)">{value:g}</div>'
        )
    home = ""
    if request.home is not None:
        h1, h2, h6, h7 = request.home
        on_slice = abs(h1 - request.theta1) < 1e-9 and abs(h7 - request.theta7) < 1e-9
        inside = low2 <= h2 <= high2 and low6 <= h6 <= high6
        if on_slice and inside:
            x = (h6 - low6) / (high6 - low6) * 100.0
            y = (high2 - h2) / (high2 - low2) * 100.0
            home = (
                f'<div style="position:absolute;left:{x:.2f}%;top:{y:.2f}%;width:6px;'
                'height:6px;margin:-3px 0 0 -3px;border-radius:50%;background:#000"></div>'
                f'<div style="position:absolute;left:{x:.2f}%;top:{y:.2f}%;margin:3px 0 0 '
                '5px;font-size:10px">home</div>'
            )
    stops = ", ".join(
        f"{css(tuple(int(c) for c in rgb))} {100.0 * k / 10:.0f}%"
        for k, rgb in enumerate(force_ramp(np.linspace(-limit, limit, 11), limit))
    )
    bar = (
        '<div style="position:absolute;left:100%;top:0;bottom:0;margin-left:8px;width:10px;'
        f'background:linear-gradient(to top, {stops});border:1px solid #888"></div>'
        f'<div style="position:absolute;left:100%;top:0;margin-left:21px;line-height:1">'
        f"+{limit:.2g}<br><span style='font-size:9px'>holds</span></div>"
        '<div style="position:absolute;left:100%;top:50%;margin-left:21px;'
        'transform:translateY(-50%)">0</div>'
        '<div style="position:absolute;left:100%;bottom:0;margin-left:21px;line-height:1">'
        f"<span style='font-size:9px'>ejects</span><br>−{limit:.2g}</div>"
    )
    path = (
        '<svg viewBox="0 0 1000 1000" preserveAspectRatio="none" style="position:absolute;'
        'inset:0;width:100%;height:100%;overflow:visible"><path d="'
        + contour
        + '" fill="none" stroke="#000" stroke-width="1.6" vector-effect="non-scaling-stroke"/>'
        "</svg>"
        if contour
        else ""
    )
    grey = css(COLOUR_UNDEFINED)
    return (
        f'<div class="fv-map" style="position:relative;padding:{MARGIN_TOP}px {MARGIN_RIGHT}px '
        f'{MARGIN_BOTTOM}px {MARGIN_LEFT}px;font:11px/1.2 sans-serif;color:#222">'
        f'<div style="position:absolute;top:2px;left:{MARGIN_LEFT + 4}px;right:{MARGIN_RIGHT}px;'
        f'text-align:center;white-space:nowrap;overflow:hidden">f{index} (N) at '
        f"{request.slice_text()}; black: f{index} = 0</div>"
        f'<div class="fv-map-plot" data-theta2="{low2!r},{high2!r}" '
        f'data-theta6="{low6!r},{high6!r}" style="position:relative;width:100%;'
        f'aspect-ratio:{PLOT_ASPECT};background:{grey};outline:1px solid #555">'
        f'<img alt="map of f{index}" src="data:image/png;base64,{png}" style="position:absolute;'
        'inset:0;width:100%;height:100%;display:block">'
        f"{path}{home}{''.join(ticks)}{bar}"
        '<div style="position:absolute;top:100%;left:0;right:0;margin-top:15px;'
        'text-align:center">θ6 (°)</div>'
        '<div style="position:absolute;right:100%;bottom:100%;margin:0 2px 2px 0;'
        'white-space:nowrap">θ2 (°)</div>'
        "</div></div>"
    )


Callback = Callable[[MapPicture], None]


class MapService:
    """Computes map pictures on one worker thread; the latest request of each requester wins.

    :meth:`request` returns a cached picture at once, or schedules the computation and returns
    None; the callback runs on the worker thread when the picture is ready. A requester's newer
    request drops its older pending one (nobody else wanting it). Pictures are cached (LRU).
    """

    def __init__(self, render: Callable[[MapRequest], MapPicture] = render_map) -> None:
        self._render = render
        self._cache: OrderedDict[MapRequest, MapPicture] = OrderedDict()
        self._pending: OrderedDict[MapRequest, dict[Hashable, Callback]] = OrderedDict()
        self._condition = threading.Condition()
        self._stopped = False
        self._busy: MapRequest | None = None
        self.rendered = 0  # pictures computed (for tests and the benchmark)
        self._thread = threading.Thread(target=self._run, name="fingerviz-map", daemon=True)
        self._thread.start()

    def cached(self, request: MapRequest) -> MapPicture | None:
        with self._condition:
            picture = self._cache.get(request)
            if picture is not None:
                self._cache.move_to_end(request)
            return picture

    def request(self, request: MapRequest, requester: Hashable, callback: Callback):
        """The picture if cached; else None and ``callback(picture)`` later (worker thread)."""
        with self._condition:
            picture = self._cache.get(request)
            for key in list(self._pending):  # this requester's older requests are dropped
                if key != request:
                    self._pending[key].pop(requester, None)
                    if not self._pending[key]:
                        del self._pending[key]
            if picture is not None:
                self._cache.move_to_end(request)
                return picture
            waiting = self._pending.pop(request, {})
            waiting[requester] = callback
            self._pending[request] = waiting  # newest last: computed first
            self._condition.notify()
            return None

    def forget(self, requester: Hashable) -> None:
        with self._condition:
            for key in list(self._pending):
                self._pending[key].pop(requester, None)
                if not self._pending[key]:
                    del self._pending[key]

    @property
    def busy(self) -> bool:
        with self._condition:
            return self._busy is not None or bool(self._pending)

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until nothing is pending or computing (tests)."""
        with self._condition:
            return self._condition.wait_for(
                lambda: self._busy is None and not self._pending, timeout
            )

    def stop(self) -> None:
        with self._condition:
            self._stopped = True
            self._condition.notify_all()
        self._thread.join(5.0)

    def _run(self) -> None:
        while True:
            with self._condition:
                self._condition.wait_for(lambda: self._stopped or bool(self._pending))
                if self._stopped:
                    return
                request, _ = self._pending.popitem(last=True)
                self._pending[request] = _  # keep it visible as pending until done
                self._busy = request
            try:
                picture = self._render(request)
            except Exception:
                LOG.error("the stability map for %s failed", request, exc_info=True)
                picture = None
            with self._condition:
                waiting = self._pending.pop(request, {})
                if picture is not None:
                    self.rendered += 1
                    self._cache[request] = picture
                    while len(self._cache) > CACHE_SIZE:
                        self._cache.popitem(last=False)
                self._busy = None
                self._condition.notify_all()
            if picture is None:
                continue
            for callback in waiting.values():
                try:
                    callback(picture)
                except Exception:
                    LOG.error("delivering the stability map failed", exc_info=True)

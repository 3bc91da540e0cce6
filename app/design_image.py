"""The design explorer's heatmap: a measure over two fields of the design, drawn as HTML.

:func:`render_sweep` turns a :class:`kinematics.design.DesignSweep` into a picture in the user's
units (mm, degrees, the choices of a categorical field), the same way the stability map is drawn
(:mod:`app.stability_image`): a small PNG with one pixel per cell (scaled up without smoothing),
SVG over it for the line where the measure changes sign and for the invalid cells (hatched grey,
each with its reason as a tooltip), the axes and a colour bar as text, a legend and a summary
below. The markers (the current design, the chosen cell, the best cell) are a separate, tiny
overlay (:meth:`SweepPicture.marker_html`), so picking a cell never re-sends the picture.

Colours follow the scene's convention (:mod:`app.colours`): green holds, red lets go, grey
where the design is invalid.

* ``home_margin`` (min_i f_i / f10 at home): green > 0 (every phalanx pushes), red < 0; the
  black line is min_i f_i = 0.
* ``distal_ratio``: the cell's place in the band of Eq 8, s = min(rho, bound - rho) / |bound|:
  green inside 0 < rho < bound (f3 and f4 agree), red outside; the black lines are rho = 0 and
  rho = bound.
* ``stable_share``, ``grasp_score`` (shares in [0, 1]): pale red where the share is 0 (the
  design never holds on the slice / holds no object), greens growing with the share; the black
  line separates the designs that hold somewhere from those that never do.

No physics here: every value comes from the sweep.
"""

from __future__ import annotations

import base64
import html
import io
import math
import re
from collections import Counter
from dataclasses import dataclass

import contourpy
import numpy as np
from PIL import Image

from kinematics.design import FIELD_KINDS, DesignSweep

from .colours import COLOUR_UNDEFINED, css, force_ramp
from .inputs import FIELDS_BY_NAME

#: Layout of the picture (px): margins around the plot area, and its width / height.
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_TOP, MARGIN_BOTTOM = 50, 66, 32, 34
PLOT_ASPECT = 1.3
#: Cells not evaluated (the sweep was cancelled before them).
COLOUR_NOT_EVALUATED = (255, 255, 255)

#: The measures as the panel names them.
MEASURE_LABELS: dict[str, str] = {
    "stable_share": "stable share of the Figure 11 slice",
    "home_margin": "home margin: min f_i / f10 at home",
    "distal_ratio": "distal ratio ρ against its band (Eq 8)",
    "grasp_score": "grasp score: objects held (slow)",
}
#: What each measure is, in one sentence (the picture's summary says it under the map).
MEASURE_DEFINITIONS: dict[str, str] = {
    "stable_share": (
        "the share of Figure 11's θ2 × θ6 slice (θ1, θ7 at the design's home) where every "
        "f<sub>i</sub> &gt; 0"
    ),
    "home_margin": (
        "min<sub>i</sub> f<sub>i</sub> / f10 at the design's home (&gt; 0: every phalanx "
        "pushes on the object)"
    ),
    "distal_ratio": (
        "where ρ = (dψ5/dθ7)/(dψ5/dθ6) at home lies against its band (0, k4/J43), inside "
        "which f3 and f4 have the same sign"
    ),
    "grasp_score": (
        "the share of the objects the hand holds after closing on each (Ferrari-Canny ε &gt; 0)"
    ),
}


@dataclass(frozen=True)
class Axis:
    """One axis of the map: a field and its swept values, in the core's and the user's units.

    Cells are centred at fractions (i + 0.5) / n of the axis; a value between two swept values
    is placed by linear interpolation (the values increase along the axis)."""

    field: str
    core: tuple  # the swept values (mm, rad, or the choices)
    categorical: bool

    @property
    def unit(self) -> str:
        """ "mm", "°" or "" (a choice)."""
        if self.categorical:
            return ""
        return FIELDS_BY_NAME[self.field].unit_text

    @property
    def title(self) -> str:
        """e.g. "c2 (mm)", "delta7 (°)", "rssr_assembly"."""
        return f"{self.field} ({self.unit})" if self.unit else self.field

    @property
    def shown(self) -> tuple:
        """The swept values in the user's units."""
        if self.categorical:
            return tuple(str(v) for v in self.core)
        field = FIELDS_BY_NAME[self.field]
        return tuple(float(field.to_shown(float(v))) for v in self.core)

    @property
    def size(self) -> int:
        return len(self.core)

    def text(self, index: int) -> str:
        """The value of cell ``index`` as the user reads it: "12 mm", "47.5°", "crossed"."""
        return value_text(self.field, self.core[index])

    def fraction(self, core_value: object) -> float | None:
        """Where a value of the field lies along the axis, in [0, 1] (cell centres at
        (i + 0.5) / n); None where it is outside the swept values (or not one of the choices)."""
        n = self.size
        if self.categorical:
            if core_value not in self.core:
                return None
            return (self.core.index(core_value) + 0.5) / n
        values = np.asarray(self.core, dtype=float)
        value = float(core_value)  # type: ignore[arg-type]
        span = float(values[-1] - values[0])
        slack = 1e-9 * max(1.0, abs(span))
        if not values[0] - slack <= value <= values[-1] + slack:
            return None
        index = float(np.interp(value, values, np.arange(n, dtype=float)))
        return (index + 0.5) / n

    def nearest(self, core_value: object) -> int:
        """The cell nearest a value (0 for a choice not swept)."""
        if self.categorical:
            return self.core.index(core_value) if core_value in self.core else 0
        values = np.asarray(self.core, dtype=float)
        return int(np.argmin(np.abs(values - float(core_value))))  # type: ignore[arg-type]


def axes_of(sweep: DesignSweep) -> tuple[Axis, Axis]:
    """(x axis, y axis) of a sweep."""

    def axis(field: str, values: np.ndarray) -> Axis:
        categorical = FIELD_KINDS[field] == "category"
        core = tuple(str(v) if categorical else float(v) for v in values)
        return Axis(field, core, categorical)

    return axis(sweep.x_field, sweep.x_values), axis(sweep.y_field, sweep.y_values)


def value_text(field: str, core_value: object) -> str:
    """A field's value in the user's units: "12 mm", "47.5°" (6 significant digits at most,
    no trailing zeros), or the choice."""
    spec = FIELDS_BY_NAME[field]
    if spec.choices:
        return str(core_value)
    text = spec.format(float(core_value))  # type: ignore[arg-type]
    return f"{text}°" if spec.unit == "deg" else f"{text} {spec.unit}"


def change_text(field: str, old: object, new: object) -> str:
    """A change in the user's units: "c2 16 → 12.0 mm (−4 mm, −25.0 %)"."""
    spec = FIELDS_BY_NAME[field]
    if spec.choices:
        return f"{field} {old} → {new}"
    old_shown, new_shown = float(spec.to_shown(old)), float(spec.to_shown(new))  # type: ignore[arg-type]
    unit = "°" if spec.unit == "deg" else f" {spec.unit}"
    delta = new_shown - old_shown
    sign = "+" if delta >= 0 else "−"
    relative = f", {sign}{abs(100.0 * delta / old_shown):.1f} %" if old_shown else ""
    return (
        f"{field} {spec.format(old)} → {spec.format(new)}{unit} "  # type: ignore[arg-type]
        f"({sign}{_short(abs(delta))}{unit}{relative})"
    )


def _short(value: float) -> str:
    return f"{round(value, 9) + 0.0:.4g}"


def objects_count(sweep: DesignSweep) -> int:
    """How many objects a grasp_score sweep closed on (1 for the other measures)."""
    return len(sweep.options.get("objects", ())) or 1


def measure_text(sweep: DesignSweep, iy: int, ix: int) -> str:
    """The measure at a cell in words: "8.1 % of the slice", "min f_i/f10 = +0.031",
    "ρ = 0.287 in its band (0, 0.317)", "2 of 3 objects held"; the reason where it is not ok."""
    if not bool(sweep.ok[iy, ix]):
        return str(sweep.reasons[iy, ix]) or "not available"
    value = float(sweep.values[iy, ix])
    return _value_words(sweep, value, None if sweep.bound is None else sweep.bound[iy, ix])


def _value_words(sweep: DesignSweep, value: float, bound: float | None) -> str:
    if sweep.measure == "stable_share":
        return f"{100.0 * value:.1f} % of the slice stable"
    if sweep.measure == "home_margin":
        return f"min f<sub>i</sub>/f10 = {value:+.3f} at home"
    if sweep.measure == "distal_ratio":
        inside = bound is not None and (0.0 < value < bound if bound > 0 else False)
        where = "inside" if inside else "outside"
        return f"ρ = {value:.3f}, {where} its band (0, {float(bound or 0.0):.3f})"
    count = objects_count(sweep)
    return f"{round(value * count)} of {count} objects held"


def score(sweep: DesignSweep) -> np.ndarray:
    """(ny, nx) float: the quantity the colours and the sign line show, NaN where not ok.

    home_margin, the shares: the value; distal_ratio: min(rho, bound - rho) / |bound| (> 0
    inside the band, the ranking of :meth:`DesignSweep.best`)."""
    values = np.array(sweep.values, dtype=float)
    if sweep.measure == "distal_ratio" and sweep.bound is not None:
        bound = np.asarray(sweep.bound, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            values = np.minimum(values, bound - values) / np.abs(bound)
        values = np.where(np.isfinite(values), values, np.nan)
    return np.where(np.asarray(sweep.ok), values, np.nan)


def sign_level(sweep: DesignSweep) -> float:
    """The level of the black line: 0 for the signed measures; for a share, half its smallest
    step (1/n^2 of the slice, 1/N of the objects), between "never" and "somewhere"."""
    if sweep.measure == "stable_share":
        n = int(sweep.options.get("n", 41))
        return 0.5 / (n * n)
    if sweep.measure == "grasp_score":
        return 0.5 / objects_count(sweep)
    return 0.0


def holds(sweep: DesignSweep) -> np.ndarray:
    """(ny, nx) bool: the cells on the good side of the sign line."""
    s = score(sweep)
    return np.nan_to_num(s, nan=-np.inf) > sign_level(sweep)


def colour_limit(sweep: DesignSweep) -> float:
    """The score at which the colours are full: 98th percentile of |score| (signed measures),
    the largest share (shares); 1.0 when there is nothing to scale by."""
    s = score(sweep)
    finite = np.abs(s[np.isfinite(s)])
    if finite.size == 0:
        return 1.0
    if sweep.measure in ("stable_share", "grasp_score"):
        top = float(finite.max())
        return top if top > 0.0 else 1.0
    limit = float(np.percentile(finite, 98))
    return limit if limit > 0.0 else (float(finite.max()) or 1.0)


def _ramp(sweep: DesignSweep, values: np.ndarray, limit: float) -> np.ndarray:
    """Colours of scores (NaN: grey)."""
    if sweep.measure in ("stable_share", "grasp_score"):
        # 0 (never holds) is the pale red next to 0 of the signed ramp; a share is green.
        values = np.where(values > sign_level(sweep), values, -1e-12 * limit)
    return force_ramp(values, limit)


def cell_colours(sweep: DesignSweep) -> np.ndarray:
    """(ny, nx, 3) uint8 (row iy = y_values[iy]): grey where the design is invalid or the
    measure not available, white where the cell was not evaluated."""
    rgb = _ramp(sweep, score(sweep), colour_limit(sweep))
    evaluated = _evaluated(sweep)
    rgb[~evaluated] = COLOUR_NOT_EVALUATED
    return rgb


def _evaluated(sweep: DesignSweep) -> np.ndarray:
    ny, nx = sweep.values.shape
    flat = np.arange(ny * nx).reshape(ny, nx)
    return flat < sweep.done  # the sweep runs row by row


def _png_base64(rgb: np.ndarray) -> str:
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buffer, format="PNG", optimize=True)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _contour_path(sweep: DesignSweep) -> str:
    """SVG path (viewBox 0..nx x 0..ny, y down) of the sign line."""
    s = score(sweep)
    level = sign_level(sweep)
    finite = s[np.isfinite(s)]
    ny, nx = s.shape
    if finite.size == 0 or not (finite.min() < level < finite.max()) or min(nx, ny) < 2:
        return ""
    generator = contourpy.contour_generator(
        np.arange(nx) + 0.5, np.arange(ny) + 0.5, np.ma.masked_invalid(s)
    )
    parts = []
    for line in generator.lines(level):
        if len(line) < 2:
            continue
        points = " ".join(f"{x:.3f},{ny - y:.3f}" for x, y in line)
        parts.append(f"M{points}")
    return " ".join(parts)


def _hatch_path(sweep: DesignSweep) -> list[tuple[int, int, str]]:
    """(row from the top, column, reason) of every evaluated cell that is not ok."""
    ny, _ = sweep.values.shape
    bad = np.argwhere(~np.asarray(sweep.ok) & _evaluated(sweep))
    return [(ny - 1 - int(iy), int(ix), str(sweep.reasons[iy, ix])) for iy, ix in bad]


def _nice_ticks(low: float, high: float, target: int = 5) -> list[float]:
    span = high - low
    if not span > 0.0:
        return [low]
    raw = span / target
    magnitude = 10.0 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * magnitude >= raw)
    first = math.ceil(low / step - 1e-9) * step
    ticks = []
    value = first
    while value <= high + 1e-9 * span:
        ticks.append(round(value, 10) + 0.0)
        value += step
    return ticks


def _tick_positions(axis: Axis) -> list[tuple[float, str]]:
    """(fraction along the axis, label) of the ticks."""
    n = axis.size
    if axis.categorical:
        return [((i + 0.5) / n, str(v)) for i, v in enumerate(axis.shown)]
    shown = np.asarray(axis.shown, dtype=float)
    if n <= 5:
        return [((i + 0.5) / n, f"{v:.4g}") for i, v in enumerate(shown)]
    ticks = []
    for value in _nice_ticks(float(shown[0]), float(shown[-1])):
        index = float(np.interp(value, shown, np.arange(n, dtype=float)))
        ticks.append(((index + 0.5) / n, f"{value:g}"))
    return ticks


def reasons_summary(sweep: DesignSweep, limit: int = 2) -> str:
    """The invalid cells in a few words: "9 invalid designs (7: the RSSR loop cannot close at
    home; 2: ...)"; "" if none. Numbers in the reasons are folded so that alike reasons count
    together; the chosen cell's readout gives its exact reason."""
    cells = _hatch_path(sweep)
    if not cells:
        return ""
    kinds = Counter(_reason_kind(reason) for _, _, reason in cells)
    parts = "; ".join(f"{count}: {html.escape(kind)}" for kind, count in kinds.most_common(limit))
    more = "; …" if len(kinds) > limit else ""
    noun = "design" if len(cells) == 1 else "designs"
    return f"{len(cells)} invalid {noun} ({parts}{more})"


def _reason_kind(reason: str) -> str:
    """A reason without its numbers, its repeated words and its tail: what alike cells share."""
    text = re.sub(r"^invalid design: ", "", reason).replace("_", " ")
    text = re.sub(r"(\b[\w ]{3,40}): \1\b", r"\1", text)  # "near singular: near singular"
    text = re.sub(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", "#", text)
    text = re.sub(r"\s*\([^)]*\)", "", text)
    if len(text) > 80:
        text = text[:80].rsplit(" ", 1)[0] + " …"
    return text or reason[:80]


def _cell_name(sweep: DesignSweep, iy: int, ix: int) -> str:
    x_axis, y_axis = axes_of(sweep)
    return f"{sweep.x_field} = {x_axis.text(ix)}, {sweep.y_field} = {y_axis.text(iy)}"


def summary_html(sweep: DesignSweep, seconds: float | None = None) -> str:
    """Under the map: what the measure is, how the sweep went, its best cell, how many
    designs hold, and the invalid ones."""
    total = sweep.total
    noun = "design" if total == 1 else "designs"
    if sweep.cancelled:
        ran = f"<b>Cancelled</b> after {sweep.done} of {total} {noun}"
    else:
        ran = f"{total} {noun}"
    if seconds is not None:
        ran += f" in {seconds:.1f} s"
    lines = [f"{ran}. Each cell: {MEASURE_DEFINITIONS[sweep.measure]}."]
    best = sweep.best()
    if best is not None:
        iy, ix = best
        lines.append(f"Best: {_cell_name(sweep, iy, ix)}: {measure_text(sweep, iy, ix)}.")
    good = int(np.count_nonzero(holds(sweep)))
    words = {
        "stable_share": "hold somewhere on the slice",
        "home_margin": "hold at home (every f<sub>i</sub> &gt; 0)",
        "distal_ratio": "have ρ inside its band",
        "grasp_score": "hold at least one object",
    }[sweep.measure]
    evaluated = int(np.count_nonzero(_evaluated(sweep)))
    lines.append(f"{good} of {evaluated} evaluated designs {words}.")
    invalid = reasons_summary(sweep)
    if invalid:
        lines.append(invalid + "; choose a cell to read its reason.")
    return (
        '<div class="fv-sweep-summary" style="font-size:0.78em;line-height:1.3;'
        'padding:2px 0.75em 0">' + "<br>".join(lines) + "</div>"
    )


def _colour_bar(sweep: DesignSweep, limit: float) -> str:
    if sweep.measure in ("stable_share", "grasp_score"):
        values = np.linspace(0.0, limit, 11)
        top = (
            f"{100.0 * limit:.3g} %"
            if sweep.measure == "stable_share"
            else f"{round(limit * objects_count(sweep))} of {objects_count(sweep)}"
        )
        top_word, bottom, bottom_word = "holds", "0", "never"
        middle = ""
    else:
        values = np.linspace(-limit, limit, 11)
        if sweep.measure == "home_margin":
            top, top_word = f"+{limit:.2g}", "holds"
            bottom, bottom_word = f"−{limit:.2g}", "lets go"
        else:  # the depth into the band, min(rho, bound - rho) / bound: words say more
            top, top_word = "inside", "the band"
            bottom, bottom_word = "outside", ""
        middle = (
            '<div style="position:absolute;left:100%;top:50%;margin-left:21px;'
            'transform:translateY(-50%)">'
            + ("edge" if sweep.measure == "distal_ratio" else "0")
            + "</div>"
        )
    colours = _ramp(sweep, values, limit)
    stops = ", ".join(
        f"{css(tuple(int(c) for c in rgb))} {100.0 * k / 10:.0f}%" for k, rgb in enumerate(colours)
    )
    return (
        '<div style="position:absolute;left:100%;top:0;bottom:0;margin-left:8px;width:10px;'
        f'background:linear-gradient(to top, {stops});border:1px solid #888"></div>'
        '<div style="position:absolute;left:100%;top:0;margin-left:21px;line-height:1">'
        f"{top}<br><span style='font-size:9px'>{top_word}</span></div>{middle}"
        '<div style="position:absolute;left:100%;bottom:0;margin-left:21px;line-height:1">'
        f"<span style='font-size:9px'>{bottom_word}</span><br>{bottom}</div>"
    )


def _swatch(style: str, text: str) -> str:
    return (
        '<span style="display:inline-flex;align-items:center;gap:3px;margin-right:8px">'
        f'<span style="display:inline-block;flex:none;width:11px;height:11px;{style}"></span>'
        f"{text}</span>"
    )


def legend_html(sweep: DesignSweep) -> str:
    """What the marks mean (the colour bar says what the colours mean)."""
    line = {
        "stable_share": "never / somewhere stable",
        "home_margin": "min f<sub>i</sub> = 0",
        "distal_ratio": "ρ = 0 and ρ = bound",
        "grasp_score": "no object / some held",
    }[sweep.measure]
    grey = css(COLOUR_UNDEFINED)
    hatch = (
        f"background:{grey} linear-gradient(45deg,transparent 45%,#444 45%,#444 55%,"
        "transparent 55%)"
    )
    parts = [
        _swatch(hatch, "invalid design, or no measure"),
        _swatch("background:#fff;outline:1px solid #999", "not evaluated"),
        _swatch("border-radius:50%;border:2px solid #111;box-sizing:border-box", "current"),
        _swatch("border:2px solid #1565c0;box-sizing:border-box", "chosen"),
        (
            '<span style="display:inline-flex;align-items:center;gap:3px;margin-right:8px">'
            '<svg viewBox="-10 -10 20 20" style="width:12px;height:12px"><polygon points="'
            + _STAR
            + '" fill="#111"/></svg>best</span>'
        ),
        _swatch("border-top:2px solid #000;height:0", line),
    ]
    return (
        '<div class="fv-sweep-legend" style="font-size:0.75em;line-height:1.5;'
        'padding:0 0.75em">' + "".join(parts) + "</div>"
    )


def _star_points(outer: float = 9.0, inner: float = 3.8) -> str:
    points = []
    for k in range(10):
        radius = outer if k % 2 == 0 else inner
        angle = math.pi / 2.0 + k * math.pi / 5.0
        points.append(f"{radius * math.cos(angle):.2f},{-radius * math.sin(angle):.2f}")
    return " ".join(points)


_STAR = _star_points()


@dataclass(frozen=True, eq=False)
class SweepPicture:
    """A rendered sweep: its HTML and what is needed to place markers over it."""

    sweep: DesignSweep
    html: str
    limit: float
    x_axis: Axis
    y_axis: Axis

    def cell_position(self, iy: int, ix: int) -> tuple[float, float]:
        """(x across from the left, y down from the top) of a cell's centre, as fractions."""
        ny, nx = self.sweep.values.shape
        return (ix + 0.5) / nx, 1.0 - (iy + 0.5) / ny

    def design_position(self, x_value: object, y_value: object) -> tuple[float, float] | None:
        """Where a design with these field values lies on the map (None outside it)."""
        x = self.x_axis.fraction(x_value)
        y = self.y_axis.fraction(y_value)
        if x is None or y is None:
            return None
        return x, 1.0 - y

    def marker_html(
        self,
        current: tuple[float, float] | None,
        chosen: tuple[int, int] | None,
        note: str = "",
    ) -> str:
        """The overlay: a ring at the current design (``current``: fractions, see
        :meth:`design_position`), a blue square on the chosen cell, a star on the best cell;
        ``note`` (e.g. "computing …") veils the map. Laid over the picture (zero height, the
        same margins and plot area)."""
        ny, nx = self.sweep.values.shape
        inner = ""
        if chosen is not None:
            iy, ix = chosen
            x, y = self.cell_position(iy, ix)
            inner += (
                f'<div class="fv-sweep-chosen" data-iy="{iy}" data-ix="{ix}" '
                f'style="position:absolute;left:{100 * x:.3f}%;top:{100 * y:.3f}%;'
                f"width:max(12px,{100.0 / nx:.3f}%);height:max(12px,{100.0 / ny:.3f}%);"
                "transform:translate(-50%,-50%);box-sizing:border-box;"
                'border:2px solid #1565c0;box-shadow:0 0 0 1px #fff"></div>'
            )
        best = self.sweep.best()
        if best is not None:
            x, y = self.cell_position(*best)
            inner += (
                f'<svg class="fv-sweep-best" viewBox="-10 -10 20 20" style="position:absolute;'
                f"left:{100 * x:.3f}%;top:{100 * y:.3f}%;width:16px;height:16px;"
                'margin:-8px 0 0 -8px;overflow:visible"><polygon points="'
                + _STAR
                + '" fill="#111" stroke="#fff" stroke-width="1.6"/></svg>'
            )
        if current is not None:
            x, y = current
            inner += (
                f'<div class="fv-sweep-current" data-x="{x:.5f}" data-y="{y:.5f}" '
                f'style="position:absolute;left:{100 * x:.3f}%;top:{100 * y:.3f}%;width:14px;'
                "height:14px;margin:-7px 0 0 -7px;box-sizing:border-box;border-radius:50%;"
                'border:2px solid #111;box-shadow:0 0 0 1.5px #fff"></div>'
            )
        if note:
            inner += (
                '<div class="fv-sweep-busy" style="position:absolute;inset:0;'
                "background:rgba(255,255,255,0.6);display:flex;align-items:center;"
                'justify-content:center;text-align:center;font-weight:600;padding:0 8px">'
                f"{html.escape(note)}</div>"
            )
        return (
            '<div style="position:relative;height:0;z-index:3;pointer-events:none">'
            f'<div style="position:absolute;top:0;left:0;right:0;padding:{MARGIN_TOP}px '
            f'{MARGIN_RIGHT}px 0 {MARGIN_LEFT}px;font:11px/1.2 sans-serif">'
            f'<div style="position:relative;width:100%;aspect-ratio:{PLOT_ASPECT}">'
            f"{inner}</div></div></div>"
        )


def render_sweep(sweep: DesignSweep, seconds: float | None = None) -> SweepPicture:
    """Draw a sweep (a few ms for 31 x 31 cells)."""
    x_axis, y_axis = axes_of(sweep)
    ny, nx = sweep.values.shape
    limit = colour_limit(sweep)
    rgb = cell_colours(sweep)[::-1]  # row 0 of the picture is the top: the largest y value
    png = _png_base64(rgb)
    contour = _contour_path(sweep)
    ticks = []
    for fraction, label in _tick_positions(x_axis):
        ticks.append(
            f'<div style="position:absolute;left:{100 * fraction:.2f}%;top:100%;height:4px;'
            'width:1px;background:#333"></div>'
            f'<div style="position:absolute;left:{100 * fraction:.2f}%;top:100%;margin-top:4px;'
            f'transform:translateX(-50%);white-space:nowrap">{html.escape(label)}</div>'
        )
    for fraction, label in _tick_positions(y_axis):
        top = 100.0 * (1.0 - fraction)
        ticks.append(
            f'<div style="position:absolute;top:{top:.2f}%;right:100%;width:4px;height:1px;'
            'background:#333"></div>'
            f'<div style="position:absolute;top:{top:.2f}%;right:100%;margin-right:6px;'
            f'transform:translateY(-50%);white-space:nowrap">{html.escape(label)}</div>'
        )
    hatch = "".join(
        f"<g><title>{html.escape(sweep.x_field)} = {html.escape(x_axis.text(ix))}, "
        f"{html.escape(sweep.y_field)} = {html.escape(y_axis.text(ny - 1 - row))}: "
        f"{html.escape(reason)}</title>"
        f'<rect x="{ix}" y="{row}" width="1" height="1" fill="transparent"/>'
        f'<path vector-effect="non-scaling-stroke" d="M{ix},{row + 1}L{ix + 1},{row}'
        f'M{ix},{row + 0.5}L{ix + 0.5},{row}M{ix + 0.5},{row + 1}L{ix + 1},{row + 0.5}"/></g>'
        for row, ix, reason in _hatch_path(sweep)
    )
    svg_style = (
        'preserveAspectRatio="none" style="position:absolute;inset:0;width:100%;height:100%;'
        'overflow:visible"'
    )
    hatch_svg = (
        f'<svg class="fv-sweep-invalid" viewBox="0 0 {nx} {ny}" {svg_style}>'
        f'<g stroke="#505050" stroke-width="1" style="pointer-events:all">{hatch}</g></svg>'
        if hatch
        else ""
    )
    contour_svg = (
        f'<svg class="fv-sweep-sign" viewBox="0 0 {nx} {ny}" {svg_style}><path d="{contour}" '
        'fill="none" stroke="#000" stroke-width="2" vector-effect="non-scaling-stroke"/></svg>'
        if contour
        else ""
    )
    title = f"{MEASURE_LABELS[sweep.measure]}"
    plot = (
        f'<div class="fv-sweep-plot" data-nx="{nx}" data-ny="{ny}" style="position:relative;'
        f"width:100%;aspect-ratio:{PLOT_ASPECT};background:{css(COLOUR_UNDEFINED)};"
        'outline:1px solid #555">'
        f'<img alt="{html.escape(title)} over {sweep.x_field} and {sweep.y_field}" '
        f'src="data:image/png;base64,{png}" style="position:absolute;inset:0;width:100%;'
        'height:100%;display:block;image-rendering:pixelated">'
        f"{hatch_svg}{contour_svg}{''.join(ticks)}{_colour_bar(sweep, limit)}"
        '<div style="position:absolute;top:100%;left:0;right:0;margin-top:17px;'
        f'text-align:center">{html.escape(x_axis.title)} →</div>'
        '<div style="position:absolute;left:0;bottom:100%;margin:0 0 3px -30px;'
        f'white-space:nowrap">↑ {html.escape(y_axis.title)}</div>'
        "</div>"
    )
    body = (
        f'<div class="fv-sweep" style="position:relative;padding:{MARGIN_TOP}px '
        f"{MARGIN_RIGHT}px {MARGIN_BOTTOM}px {MARGIN_LEFT}px;font:11px/1.2 sans-serif;"
        'color:#222">'
        f'<div style="position:absolute;top:2px;left:{MARGIN_LEFT}px;right:{MARGIN_RIGHT}px;'
        'text-align:center;white-space:nowrap;overflow:hidden;text-overflow:ellipsis">'
        f"{html.escape(title)}</div>{plot}</div>"
    )
    return SweepPicture(
        sweep=sweep,
        html=body + legend_html(sweep) + summary_html(sweep, seconds),
        limit=limit,
        x_axis=x_axis,
        y_axis=y_axis,
    )


__all__ = [
    "MEASURE_DEFINITIONS",
    "MEASURE_LABELS",
    "Axis",
    "SweepPicture",
    "axes_of",
    "cell_colours",
    "change_text",
    "colour_limit",
    "holds",
    "measure_text",
    "render_sweep",
    "score",
    "sign_level",
    "value_text",
]

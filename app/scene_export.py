"""Exports for the review minutes: the scene (or a played animation) as one self-contained HTML
file, the force table and a closing's per-step forces as CSV, the stability map as PNG.

**HTML.** viser's scene serializer records the scene messages of a server and
:meth:`viser.infra.StateSerializer.as_html` wraps them, with viser's whole client (one
``index.html``, no external files), into one HTML document that opens offline, from disk, in any
browser, and plays an animation recorded with sleeps between its frames. The live review's scene
must not move for an export (everyone would see the sweep), so each export builds its own scene
on a private viser server (:class:`Studio`: loopback, an OS-chosen port, no page ever connects,
stopped when the export ends) from the review state: the hand (and the coupled finger if the
person shows it), with the person's display toggles and camera, then, for an animation, poses it
frame by frame with a sleep between frames:

* :func:`scene_html`: the current scene, still;
* :func:`sweep_html`: a joint swept over its stops, out and back (theta2 by default: the finger
  planes turning, the colours of the stability test changing with them);
* :func:`closing_html`: a played closing (:class:`app.closing_frames.ClosingFrames`).

**CSV / PNG.** :func:`forces_csv` (the readout's table: every finger's joints, status and
f1..f4), :func:`app.closing_frames.closing_csv` (a closing, step by step) and :func:`map_png`
(the stability map a person sees, drawn with matplotlib, with its axes in degrees, the f_i = 0
line and the pose marked).

Everything runs on the caller's thread (the review panel runs it on a worker, with progress and
Cancel) and reads only frozen snapshots: it never holds the review state's lock.
"""

from __future__ import annotations

import contextlib
import csv
import html
import io
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np
import viser

from .closing_frames import ClosingFrames
from .closing_scene import ClosingNodes, frame_view, show_closing_frame
from .colours import force_ramp
from .coupled_scene import COUPLED_BASE, GRID_CENTRE, CoupledFingerScene
from .hand_panel import verdict
from .hand_scene import HandScene
from .hand_state import JOINTS, HandView, _pose_tuple, compute_hand_view
from .spatial_finger_scene import TOGGLE_GROUPS
from .state import CoupledFingerView

#: Frames per second of an exported animation.
FPS = 25.0
#: Frames of a sweep, each way.
SWEEP_FRAMES = 60

Progress = Callable[[float, str], None]
Cancelled = Callable[[], bool]


class ExportCancelled(Exception):
    """The person pressed Cancel."""


@dataclass(frozen=True)
class CameraPose:
    """Where an exported scene opens (m, rad): a person's camera at the time of the export."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov: float = math.radians(50.0)

    @classmethod
    def of(cls, camera: viser.CameraHandle) -> CameraPose:
        return cls(
            position=tuple(float(v) for v in camera.position),  # type: ignore[arg-type]
            look_at=tuple(float(v) for v in camera.look_at),  # type: ignore[arg-type]
            up=tuple(float(v) for v in camera.up_direction),  # type: ignore[arg-type]
            fov=float(camera.fov),
        )


@contextlib.contextmanager
def studio() -> Iterator[viser.ViserServer]:
    """A private viser server to build an export's scene on (loopback, an OS-chosen port,
    stopped on leaving). viser prints a banner when it starts and stops; it is swallowed."""
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False, label="fingerviz")
    try:
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        server.scene.configure_environment_map(hdri=None)
        server.scene.add_light_ambient("/lights/ambient", intensity=1.2)
        server.scene.add_light_hemisphere("/lights/sky", intensity=1.0)
        server.scene.add_grid(
            "/grid", width=0.6, height=0.6, cell_size=0.01, section_size=0.05, plane="xy",
            position=GRID_CENTRE,
        )  # fmt: skip
        yield server
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def _build(
    server: viser.ViserServer,
    view: HandView,
    coupled: CoupledFingerView | None,
    toggles: dict[str, bool],
    camera: CameraPose | None,
    coupled_base: tuple[float, float, float],
) -> HandScene:
    hand = HandScene(server, view)
    for name, (group, _default) in TOGGLE_GROUPS.items():
        shown = bool(toggles.get(name, _default))
        for finger in hand.fingers:
            finger.groups[group].visible = shown
    demand = {
        "overlay": toggles.get("show_spherical", True),
        "arrows": toggles.get("show_arrows", True),
        "labels": toggles.get("show_labels", False),
    }
    hand.set_demand(demand, view)
    if coupled is not None:
        scene = CoupledFingerScene(server, coupled, base_position_m=coupled_base)
        scene.gizmo.visible = False
    if camera is None:
        camera = framed_camera(view)
    if camera is not None:
        initial = server.initial_camera
        initial.fov = camera.fov
        initial.up = camera.up
        initial.position = camera.position
        initial.look_at = camera.look_at
    return hand


def framed_camera(view: HandView) -> CameraPose:
    """The page's opening view: the hand filling a 1280 x 800 window."""
    from .session import VIEWS, fit_camera, hand_points_m

    direction, up = VIEWS["hand"]
    fov = math.radians(50.0)
    position, look_at = fit_camera(
        hand_points_m(view), np.array(direction), np.array(up), fov, 1280.0 / 800.0
    )
    return CameraPose(tuple(position), tuple(look_at), tuple(up), fov)  # type: ignore[arg-type]


def _html(serializer, title: str, caption: str) -> str:
    """The serializer's standalone HTML, titled, with a caption over the view (above an
    animation's playback bar, whose pause button and timeline stay reachable)."""
    page = serializer.as_html()
    page = page.replace("<title>Viser</title>", f"<title>{html.escape(title)}</title>", 1)
    note = (
        '<div id="fingerviz-caption" style="position:fixed;left:12px;bottom:52px;z-index:10;'
        "max-width:60%;padding:6px 10px;border-radius:6px;background:rgba(255,255,255,0.85);"
        'font:13px/1.35 sans-serif;color:#222;pointer-events:none">'
        f"<b>{html.escape(title)}</b><br>{html.escape(caption)}</div>"
    )
    return page.replace("<body>", "<body>" + note, 1)


def _stamp() -> str:
    return time.strftime("%Y-%m-%d %H:%M", time.localtime())


def design_words(design) -> str:
    from .review import design_words as words

    return words(design)


def _design_words(view: HandView) -> str:
    from .review import ReviewDocument

    return ReviewDocument(
        design=view.inputs.design, pose=view.inputs.q, f10=view.inputs.f10,
        preset=view.inputs.preset,
    ).summary()  # fmt: skip


def scene_html(
    view: HandView,
    coupled: CoupledFingerView | None,
    toggles: dict[str, bool],
    camera: CameraPose | None = None,
    *,
    coupled_base: tuple[float, float, float] = COUPLED_BASE,
) -> str:
    """The scene as it stands (the hand at its pose, coloured by the stability test), still."""
    with studio() as server:
        _build(server, view, coupled, toggles, camera, coupled_base)
        serializer = server.get_scene_serializer()
        return _html(
            serializer, "fingerviz review: the scene",
            f"{_design_words(view)}. Exported {_stamp()}. Drag to orbit, scroll to zoom.",
        )  # fmt: skip


def sweep_poses(view: HandView, fingers: tuple[int, ...], joint: str, frames: int) -> np.ndarray:
    """``(2 frames, 3, 4)`` rad: ``joint`` of ``fingers`` from its low stop to its high stop
    and back, the other joints as in ``view``."""
    if joint not in JOINTS:
        raise ValueError(f"joint must be one of {JOINTS}; got {joint!r}")
    low, high = view.design_data.slider_ranges[joint]
    values = np.linspace(low, high, frames)
    values = np.concatenate([values, values[::-1]])
    q = np.repeat(view.inputs.q_array[None], len(values), axis=0)
    column = JOINTS.index(joint)
    for finger in fingers:
        q[:, finger, column] = values
    return q


def sweep_html(
    view: HandView,
    fingers: tuple[int, ...],
    toggles: dict[str, bool],
    camera: CameraPose | None = None,
    *,
    joint: str = "theta2",
    frames: int = SWEEP_FRAMES,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> str:
    """``joint`` of ``fingers`` swept over its stops, out and back, as a played animation."""
    poses = sweep_poses(view, fingers, joint, frames)
    with studio() as server:
        hand = _build(server, view, None, toggles, camera, COUPLED_BASE)
        serializer = server.get_scene_serializer()
        for t, q in enumerate(poses):
            if cancelled is not None and cancelled():
                raise ExportCancelled()
            inputs = replace(view.inputs, q=_pose_tuple(q), preset="custom")
            hand.show(compute_hand_view(inputs, view.design_data))
            serializer.insert_sleep(1.0 / FPS)
            if progress is not None:
                progress((t + 1) / len(poses), f"frame {t + 1} of {len(poses)}")
        names = ", ".join(str(f + 1) for f in fingers)
        low, high = (math.degrees(v) for v in view.design_data.slider_ranges[joint])
        return _html(
            serializer, f"fingerviz review: {joint} sweep",
            f"{joint} of finger{'s' if len(fingers) > 1 else ''} {names} from {low:.1f}° to "
            f"{high:.1f}° and back ({len(poses) / FPS:.1f} s); colours: the stability test "
            f"(green holds, red ejects). {_design_words(view)}. Exported {_stamp()}.",
        )  # fmt: skip


def closing_html(
    view: HandView,
    frames: ClosingFrames,
    toggles: dict[str, bool],
    camera: CameraPose | None = None,
    *,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
) -> str:
    """A played closing: the hand posed frame by frame, the links touching the object green,
    the contact forces as arrows into it."""
    start = frame_view(view, frames.postures[0])
    with studio() as server:
        hand = _build(server, start, None, dict(toggles, show_arrows=False), camera,
                      COUPLED_BASE)  # fmt: skip
        nodes = ClosingNodes(server.scene, "/closing", frames)
        serializer = server.get_scene_serializer()
        for t in range(frames.count):
            if cancelled is not None and cancelled():
                raise ExportCancelled()
            show_closing_frame(hand, nodes, view, t)
            serializer.insert_sleep(1.0 / FPS)
            if progress is not None:
                progress((t + 1) / frames.count, f"frame {t + 1} of {frames.count}")
        serializer.insert_sleep(1.0)  # hold the final state a moment
        return _html(
            serializer, f"fingerviz review: {frames.title}",
            f"{frames.count} steps; {_closing_colours(frames)}, arrows: the contact forces. "
            f"{frames.summary}. The {design_words(view.inputs.design)}. Exported {_stamp()}.",
        )  # fmt: skip


def _closing_colours(frames: ClosingFrames) -> str:
    if frames.states is None:
        return "green: a link touching the object"
    return (
        "colours as in the Grasp tab: green, a link pushing on the object; amber, just "
        "touching; red, its contact lost while the actuator pulled (ejected); pale blue, not "
        "touching"
    )


# -- tables and pictures -------------------------------------------------------------------

FORCE_COLUMNS = (
    "finger", "theta1_deg", "theta2_deg", "theta6_deg", "theta7_deg", "f10_N", "status",
    "grasp", "f1_N", "f2_N", "f3_N", "f4_N", "reason",
)  # fmt: skip


def forces_csv(view: HandView) -> str:
    """The readout's table as CSV: one row per finger, joints in degrees, the status of its
    pose and f1..f4 in N (empty where the pose is not a valid grasp: no number is meaningful
    there), the reason when not ok."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(FORCE_COLUMNS)
    q = view.inputs.q_array
    for finger in range(3):
        shown = view.forces_shown(finger)
        forces = [
            f"{float(view.forces.f[finger, k]):.9g}" if shown else "" for k in range(4)
        ]  # fmt: skip
        reason = view.reasons[finger] if view.statuses[finger] != "ok" else (
            "" if shown else str(view.forces.reason[finger])
        )  # fmt: skip
        writer.writerow([
            finger + 1, *(f"{math.degrees(float(v)):.6f}" for v in q[finger]),
            f"{float(view.inputs.f10):g}", view.statuses[finger], verdict(view, finger),
            *forces, reason,
        ])  # fmt: skip
    return buffer.getvalue()


def map_png(picture, markers: list[tuple[float, float, str]], dpi: int = 150) -> bytes:
    """The stability map a person sees (:class:`app.stability_image.MapPicture`) as a PNG: the
    same colours (green holds, red ejects, grey undefined), the f_i = 0 line, axes in degrees,
    a colour bar and the pose marked."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import colors as mcolors
    from matplotlib.figure import Figure

    request = picture.request
    index = request.force_index + 1
    values = picture.forces
    rgb = force_ramp(values, picture.limit)
    t6 = np.degrees(picture.theta6s)
    t2 = np.degrees(picture.theta2s)
    figure = Figure(figsize=(6.4, 4.8), dpi=dpi)
    axes = figure.add_subplot()
    axes.imshow(rgb, origin="lower", aspect="auto", extent=(t6[0], t6[-1], t2[0], t2[-1]),
                interpolation="nearest")  # fmt: skip
    finite = np.isfinite(values)
    if finite.any() and np.nanmin(values) < 0.0 < np.nanmax(values):
        axes.contour(t6, t2, np.ma.masked_invalid(values), levels=[0.0], colors="black",
                     linewidths=1.2)  # fmt: skip
    for theta2, theta6, label in markers:
        axes.plot([math.degrees(theta6)], [math.degrees(theta2)], "o", ms=10, mfc="none",
                  mec="black", mew=2)  # fmt: skip
        if label:
            axes.annotate(label, (math.degrees(theta6), math.degrees(theta2)),
                          xytext=(6, 6), textcoords="offset points", weight="bold")  # fmt: skip
    axes.set_xlabel("θ6 (°)")
    axes.set_ylabel("θ2 (°)")
    axes.set_title(f"f{index} (N) at {request.slice_text()}, f10 = {request.f10:g} N; "
                   f"black: f{index} = 0", fontsize=10)  # fmt: skip
    ramp = force_ramp(np.linspace(-picture.limit, picture.limit, 256), picture.limit) / 255.0
    colour_map = mcolors.ListedColormap(ramp)
    norm = mcolors.Normalize(-picture.limit, picture.limit)
    bar = figure.colorbar(
        matplotlib.cm.ScalarMappable(norm=norm, cmap=colour_map), ax=axes, fraction=0.05
    )
    bar.set_label(f"f{index} (N): > 0 holds, < 0 ejects")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def review_filename(kind: str, extension: str) -> str:
    """A download's name: ``fingerviz-<kind>-<local time>.<extension>``."""
    return f"fingerviz-{kind}-{time.strftime('%Y%m%d-%H%M%S')}.{extension}"


__all__ = [
    "FORCE_COLUMNS",
    "CameraPose",
    "ExportCancelled",
    "closing_html",
    "forces_csv",
    "map_png",
    "review_filename",
    "scene_html",
    "studio",
    "sweep_html",
    "sweep_poses",
]

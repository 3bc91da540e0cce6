"""A guided tour of spherical underactuation, eight steps, for one person at a time.

The Tour tab of a person's page (:class:`TourPanel`). Each step sets the scene *for that person
only* and shows a few sentences whose numbers are computed from the design in use:

1. **The sphere and its centre C**: finger 1 alone, the palm hidden; the sphere of radius R
   about C, the four joint axes through C, the joints named.
2. **The spherical four-bar, exploded**: finger 1's four spherical links pulled apart from C,
   each an arc of a great circle, named with its arc (alpha, eta), the joints with their angles
   (theta2, theta3, theta5).
3. **What theta2 does**: theta2 animated over its stops; the plane in which the phalanges curl
   (normal to the coupler's axis O3O4, through C) turns with it.
4. **The planar four-bars to the phalanges**: the transmission shown, theta6 and theta7
   animated; the five-bar P2P3P4P5 and the RSSR P5P7P8O7 named.
5. **One actuator for four joints**: the free closing of finger 1
   (:func:`kinematics.grasp.close_finger` with no object): theta1 turns first, then theta6 and
   theta7 flex against their springs until the actuator stalls at f10.
6. **Closing on an object: shape adaptation**: the three fingers and the palm close on the
   core's documented "cylinder" case (:data:`kinematics.grasp.GRASP_CASES`); the planes of
   fingers 2 and 3 turn (theta2 yields) before their distal phalanges come down on the rod.
7. **Reading the colours**: theta2 animated with the force arrows and labels shown, where f1
   changes sign.
8. **Why the paper's design ejects its intermediate phalanx**: rho, the distal four-bar's
   ratio, against its bound k4 / (k4 + l2) (:func:`kinematics.design.distal_ratio`); theta6
   animated, f3 and f4 of opposite signs all along.

How the scene is set for one person: the tour draws its own hand (a
:class:`app.hand_scene.HandScene` on the person's ``client.scene``, under ``/tour/hand``) and
hides the shared hand and coupled finger for that person with client-scoped frames that
shadow them (:meth:`app.session.Session.hide_shared`, the mechanism of the display toggles);
the person's Grasp panel is set aside too (:meth:`app.grasp_panel.GraspPanel.suspend`: their
playback pauses at its frame, its hand, the shared object and the object's gizmo leave their
scene).
:meth:`TourStep.scene` documents, for each step, which of these nodes are visible; the tests
check them on the person's scene and that nobody else's scene changes. Leaving the tour removes
``/tour``, puts the person's display toggles back, their Grasp panel's playback (at its frame,
playing if it was, the object as their box says) and returns their camera to where it was.
Animations are computed once per design (cached, shared by everyone touring) on the tour's
worker thread, and played by it at :data:`FPS` until the step changes.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import viser

from kinematics.design import distal_ratio
from kinematics.grasp import close_finger
from kinematics.hand import HandParams
from kinematics.spherical_finger import (
    LINK_NAMES,
    POINT_NAMES,
    finger_geometry,
    finger_model,
    home_configuration,
)

from .closing_frames import ClosingFrames, case_closing
from .closing_scene import ClosingNodes, SceneOwner, frame_view
from .colours import COLOUR_SPHERICAL, COLOUR_STRUCTURE
from .errors import guarded
from .hand_meshes import SPHERICAL_ARCS, great_circle_arc, tube_mesh
from .hand_scene import HandScene
from .hand_state import HandView, _pose_tuple, compute_hand_view
from .units import mm_to_scene

LOG = logging.getLogger("fingerviz")

#: Frames per second of the tour's animations.
FPS = 12.0
#: How far (mm) the exploded view pulls each spherical link away from C.
EXPLODE_MM = 14.0
#: The groups of a tour finger (:class:`app.spatial_finger_scene.SpatialFingerNodes`).
GROUPS = ("links", "transmission", "overlay", "arrows", "labels", "names")
#: The shared nodes the tour hides for its person (they shadow them while it runs).
SHARED_HIDDEN: tuple[str, ...] = (
    "/hand/palm",
    *(f"/hand/finger_{i}/{group}" for i in (1, 2, 3) for group in GROUPS),
    "/coupled/finger_table_i",
    "/coupled/finger_table_ii",
    "/coupled/ghost_table_i",
    "/coupled/ghost_table_ii",
    "/coupled/target",
    "/coupled/miss",
)
#: Steps whose words quote their animation (computed on the tour's thread first).
_TEXT_NEEDS_ANIMATION = ("actuator", "closing")
#: The free closing touches nothing: its links keep the structure's colour.
_PLAIN = [[COLOUR_STRUCTURE] * 4 for _ in range(3)]
_EXPLODED_COLOURS = {
    "proximal": (90, 110, 140),
    "crank_1": (40, 150, 90),
    "crank_2": (40, 150, 90),
    "coupler": (215, 120, 40),
}


@dataclass(frozen=True)
class TourStep:
    """One step: what the person's scene shows, and what it says.

    Attributes:
        key: a short name.  title: the step's heading.
        fingers: the fingers (0-based) of the tour's hand that are shown.
        palm: whether its palm is shown.
        groups: the finger groups shown (:data:`GROUPS`), for the shown fingers.
        extras: the step's own nodes under ``/tour/step`` (sphere, labels, exploded view ...).
        animation: what plays (None: a still), see :func:`animation_views`.
        view: where the camera looks from (a key of :data:`VIEW_DIRECTIONS`); what it frames:
            the sphere about C ("sphere", "exploded"), the whole hand ("hand"), else finger 1
            over every frame of the step's animation.
    """

    key: str
    title: str
    fingers: tuple[int, ...]
    palm: bool
    groups: frozenset[str]
    extras: tuple[str, ...] = ()
    animation: str | None = None
    view: str = "finger"

    def scene(self) -> dict[str, bool]:
        """The documented scene of this step on the person's own scene: node name -> visible.
        (The shared nodes of :data:`SHARED_HIDDEN` are shadowed, hidden, at every step.)"""
        nodes: dict[str, bool] = {"/tour": True, "/tour/hand/palm": self.palm}
        for finger in range(3):
            root = f"/tour/hand/finger_{finger + 1}"
            nodes[root] = finger in self.fingers
            for group in GROUPS:
                nodes[f"{root}/{group}"] = group in self.groups
        for extra in self.extras:
            nodes[f"/tour/step/{extra}"] = True
        for name in SHARED_HIDDEN:
            nodes[name] = False
        return nodes


#: Unit vectors from what the camera looks at towards the camera (z up).
VIEW_DIRECTIONS = {
    "sphere": (0.85, -0.75, 0.35),
    "exploded": (0.85, -0.75, 0.35),
    "finger": (0.85, -0.75, 0.35),
    "above": (0.55, -0.45, 0.8),
    "side": (0.2, -1.0, 0.22),
    "hand": (0.62, -0.52, 0.58),
}

STEPS: tuple[TourStep, ...] = (
    TourStep("sphere", "The sphere and its centre C", (0,), False,
             frozenset({"links", "overlay"}), ("sphere", "joint_labels"), view="sphere"),
    TourStep("exploded", "The spherical four-bar, pulled apart", (0,), False,
             frozenset({"overlay"}), ("exploded",), view="exploded"),
    TourStep("theta2", "What θ2 does to the finger plane", (0,), False,
             frozenset({"links", "overlay"}), ("plane", "joint_labels"), animation="theta2",
             view="above"),
    TourStep("four_bars", "The planar four-bars to the phalanges", (0,), False,
             frozenset({"links", "transmission"}), ("transmission_labels",),
             animation="theta67", view="side"),
    TourStep("actuator", "One actuator for four joints", (0,), True,
             frozenset({"links", "transmission"}), ("actuator_labels",),
             animation="free_closing", view="side"),
    TourStep("closing", "Closing on an object: shape adaptation", (0, 1, 2), True,
             frozenset({"links", "transmission", "names"}), ("closing",),
             animation="cylinder", view="hand"),
    TourStep("colours", "Reading the colours", (0,), False,
             frozenset({"links", "arrows", "labels"}), (), animation="colours"),
    TourStep("ejection", "Why the paper's design ejects its intermediate phalanx", (0,), False,
             frozenset({"links", "transmission", "arrows", "labels"}), (),
             animation="theta6", view="side"),
)  # fmt: skip
INTRO = (
    f"{len(STEPS)} steps, each setting the scene for you only (nobody else's view changes): "
    "the sphere about C, the spherical four-bar, what θ2 does, the planar four-bars, one "
    "actuator for four joints, closing on an object, the colours, and why the paper's design "
    "ejects its intermediate phalanx. Leaving puts your view back as it was."
)


# -- what each step plays (computed once per design, shared by everyone) -----------------


def _home_inputs(view: HandView) -> HandView:
    """The review's hand with every finger at home and f10 = 1 N (the tour's starting view)."""
    home = home_configuration(view.inputs.design)
    inputs = replace(view.inputs, q=_pose_tuple(np.tile(home, (3, 1))), f10=1.0, preset="home")
    return compute_hand_view(inputs, view.design_data)


def _swing(low: float, high: float, centre: float, count: int) -> np.ndarray:
    """``count`` values: from ``centre`` to ``high``, down to ``low``, back to ``centre``
    (a smooth loop)."""
    phase = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    amplitude_up, amplitude_down = high - centre, centre - low
    wave = np.sin(phase)
    return centre + np.where(wave >= 0.0, amplitude_up, amplitude_down) * wave


@lru_cache(maxsize=16)
def _animation(params: HandParams, name: str) -> tuple[tuple[HandView, ...], ClosingFrames | None]:
    from .hand_state import compute_design_data

    data = compute_design_data(params)
    home = home_configuration(params.finger)
    q0 = np.tile(home, (3, 1))
    base = compute_hand_view(
        replace(_default_inputs(params), q=_pose_tuple(q0), f10=1.0, preset="home"), data
    )
    ranges = data.slider_ranges
    poses: list[np.ndarray] = []
    frames: ClosingFrames | None = None
    if name in ("theta2", "colours"):
        low, high = ranges["theta2"]
        for value in _swing(low, high, home[1], 48):
            q = q0.copy()
            q[0, 1] = value
            poses.append(q)
    elif name == "theta67":
        low6, high6 = ranges["theta6"]
        low7, high7 = ranges["theta7"]
        for phase in np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False):
            q = q0.copy()
            bend = 0.5 - 0.5 * math.cos(phase)
            q[0, 2] = low6 + 0.6 * bend * (high6 - low6)
            q[0, 3] = low7 + 0.7 * bend * (high7 - low7)
            poses.append(q)
    elif name == "theta6":
        low6, high6 = ranges["theta6"]
        for value in _swing(low6, high6, home[2], 48):
            q = q0.copy()
            q[0, 2] = min(max(value, low6), high6)
            poses.append(q)
    elif name == "free_closing":
        closing = close_finger(None, finger=0, hand=params, f10=1.0, start=home)
        for row in closing.q[:: max(1, len(closing.q) // 60)]:
            q = q0.copy()
            q[0] = row
            poses.append(q)
        last = q0.copy()
        last[0] = closing.q[-1]
        poses += [last] * 10  # hold the stalled pose a moment
    elif name == "cylinder":
        frames = case_closing("cylinder", params)
        views = [frame_view(base, frames.postures[t]) for t in range(frames.count)]
        views += [views[-1]] * 12
        return tuple(views), frames
    else:
        raise ValueError(f"unknown tour animation {name!r}")
    views = tuple(
        compute_hand_view(replace(base.inputs, q=_pose_tuple(q), preset="custom"), data)
        for q in poses
    )
    return views, frames


def _default_inputs(params: HandParams):
    from .hand_state import HandInputs

    return HandInputs(params=params, q=_pose_tuple(np.tile(home_configuration(params.finger),
                                                          (3, 1))))  # fmt: skip


def animation_views(params: HandParams, name: str):
    """(views, closing frames or None) of the animation ``name`` for the hand ``params``."""
    return _animation(params, name)


# -- the words of each step (numbers from the design in use) ------------------------------


def step_text(step: TourStep, view: HandView) -> str:
    """The few sentences of ``step`` for the design of ``view`` (markdown)."""
    design = view.inputs.design
    model = finger_model(design)
    deg = math.degrees
    home = home_configuration(design)
    if step.key == "sphere":
        return (
            f"The finger's base is a *spherical* four-bar: its four joint axes (purple) all "
            f"pass through one point, **C**. So every point of its four links moves on a sphere "
            f"about C: here the sphere of radius R = l1 / (2 sin(α/2)) = **{model.radius:.1f} "
            f"mm** through the joints O2, O3, O4, O5. C sits behind the finger; nothing "
            f"physical is at C, yet every link of the four-bar turns about it."
        )
    if step.key == "exploded":
        return (
            f"The four links pulled apart from C. Each is an arc of a great circle of that "
            f"sphere: the **ground** O2O5 (on the proximal link) and the **coupler** O3O4, of "
            f"arc η = {deg(design.eta):.0f}°, and the two **cranks** O2O3 and O5O4, of arc "
            f"α = {deg(design.alpha):.0f}°. At home the four form a spherical rectangle: "
            f"θ2 at O2 = {deg(home[1]):.1f}°. The straight chords you see elsewhere are the "
            f"contact surfaces (S1, S2 lie on the crank chords), not the links' shape."
        )
    if step.key == "theta2":
        low, high = (deg(v) for v in view.design_data.slider_ranges["theta2"])
        return (
            f"θ2 turns crank 1 about the axis C O2 (between its stops, {low:.0f}° to "
            f"{high:.0f}°). The coupler, which carries the two phalanges, does not translate: "
            f"it turns about C, and with it turns the **plane in which the phalanges curl** "
            f"(the translucent plane, normal to the coupler's axis O3O4). That is what lets a "
            f"finger close sideways, towards a point or around a rod, with no extra actuator."
        )
    if step.key == "four_bars":
        return (
            "The phalanges are driven by two planar loops in that plane. The **five-bar** "
            "P2-P3-P4-P5 links the lever at P2 (turned by the actuator) to the rocker at P5; "
            "the **RSSR** P5-P7-P8-O7 carries the rocker's turn to the distal phalanx. "
            "Watch θ6 (the intermediate phalanx) and θ7 (the distal one) bend while the "
            "rods follow: one input shared among the joints."
        )
    if step.key == "actuator":
        views, _ = animation_views(view.inputs.params, "free_closing")
        first, last = views[0].inputs.q_array[0], views[-1].inputs.q_array[0]
        return (
            f"**One actuator**, the rod P9-P11 between the palm and the lever, drives four "
            f"joints. Closing freely (nothing to touch, f10 = 1 N), θ1 turns first "
            f"({deg(first[0]):.0f}° → {deg(last[0]):.0f}°), against no spring, until its stop; "
            f"then θ6 and θ7 flex against their springs ({deg(last[2] - first[2]):+.1f}° and "
            f"{deg(last[3] - first[3]):+.1f}°) until the actuator stalls. Which joint moves "
            f"when is decided by springs, stops and contacts, not by a motor per joint."
        )
    if step.key == "closing":
        _, frames = animation_views(view.inputs.params, "cylinder")
        assert frames is not None
        turn = np.degrees(frames.postures[-1, :, 1] - frames.postures[0, :, 1])
        order = "; ".join(
            f"finger {i + 1}: {', '.join(c.order) or 'no contact'}"
            for i, c in enumerate(frames.closings)
        )
        return (
            f"The hand closes on a rod ({frames.title}). Each link stops where it meets the "
            f"object and the others go on: the finger **adapts its shape** ({order}). The "
            f"planes of fingers 2 and 3 turn by {turn[1]:+.1f}° and {turn[2]:+.1f}° (θ2 "
            f"yields) before their distal phalanges come down on it. Colours as in the Grasp "
            f"tab: green, a link pushing on the rod; amber, just touching; pale blue, not "
            f"touching. Result: {frames.summary.split(';')[0]}."
        )
    if step.key == "colours":
        return (
            "The colours are the paper's stability test f = J⁻ᵀ T⁻ᵀ t at the contact points "
            "S1..S4: **green**, that phalanx pushes on the object (holds); **red**, it would "
            "have to pull, so it loses contact (ejects); **amber**, on the edge. A pose that is "
            "no grasp is never graded: grey (singular), violet (near singular), magenta (links "
            "collide), brown (a joint past its stop). Watch f1 flip as θ2 swings."
        )
    if step.key == "ejection":
        ratio = distal_ratio(design)
        rho, bound = float(ratio.rho), float(ratio.bound)
        return (
            f"At every pose of the paper's design, f3 and f4 have opposite signs: one of the "
            f"two outer phalanges would let go. Why: θ6 and θ7 reach the actuator only through "
            f"the rocker, so τ7 = ρ τ6 with ρ = (dψ5/dθ7)/(dψ5/dθ6), and f3 f4 > 0 needs "
            f"0 < ρ < k4 / (k4 + l2) = **{bound:.3f}**. This design has ρ = **{rho:.4f}** at "
            f"home: outside, so f3 < 0 while f4 > 0 — the intermediate phalanx is ejected. "
            f"A shorter RSSR ratio (the rocker arms a2, c1) would fix it."
        )
    raise ValueError(f"unknown step {step.key!r}")


# -- the step's own nodes --------------------------------------------------------------------


def _local(point: np.ndarray, frame: np.ndarray) -> np.ndarray:
    inverse = np.linalg.inv(frame)
    return inverse[:3, :3] @ point + inverse[:3, 3]


#: Point labels each step adds, on the link that carries the point (so they move with it).
_POINT_LABELS = {
    "joint_labels": (("C", "proximal"), ("O2", "proximal"), ("O5", "proximal"),
                     ("O3", "coupler"), ("O4", "coupler")),
    "transmission_labels": (("P2", "lever"), ("P3", "lever"), ("P4", "five_bar_coupler"),
                            ("P5", "rocker"), ("P7", "rocker"), ("P8", "distal"),
                            ("O6", "intermediate"), ("O7", "distal")),
    "actuator_labels": (("P9", "actuator_rod"), ("P11", "actuator_cylinder"),
                        ("P2", "lever"), ("C", "proximal")),
}  # fmt: skip


class TourPanel:
    """The Tour tab of one person's GUI, and that person's tour scene."""

    def __init__(self, session, gui: viser.GuiApi) -> None:
        self.session = session
        self.scene = session.scene
        self.step_index: int | None = None
        self.root: viser.FrameHandle | None = None
        self.hand: HandScene | None = None
        self._step_nodes: list = []
        self._closing: ClosingNodes | None = None
        self._camera: tuple | None = None
        self._player: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.RLock()
        self.frames_played = 0  # for tests: how many animation frames were shown
        with gui.add_folder("Guided tour: spherical underactuation"):
            self.heading = gui.add_markdown(INTRO)
            self.start = gui.add_button("Start the tour")
            self.navigate = gui.add_button_group("Step", options=("Back", "Next"), visible=False)
            self.leave = gui.add_button("Leave the tour", visible=False)
            self.body = gui.add_markdown("")
        tell, who = session.tell, session.who
        on_start = guarded("the tour", tell, who=who)(lambda: self.go(0))
        self.start.on_click(lambda _e: on_start())
        on_nav = guarded("the tour", tell, who=who)(self._on_navigate)
        self.navigate.on_click(lambda _e: on_nav())
        on_leave = guarded("the tour", tell, who=who)(self.end)
        self.leave.on_click(lambda _e: on_leave())

    @property
    def active(self) -> bool:
        return self.step_index is not None

    @property
    def step(self) -> TourStep | None:
        return None if self.step_index is None else STEPS[self.step_index]

    def _on_navigate(self) -> None:
        if self.step_index is None:
            return
        delta = -1 if self.navigate.value == "Back" else 1
        target = self.step_index + delta
        if 0 <= target < len(STEPS):
            self.go(target)

    # -- entering, moving, leaving --------------------------------------------------------
    def go(self, index: int) -> None:
        """Show step ``index`` (0-based) for this person (entering the tour if needed)."""
        if not 0 <= index < len(STEPS):
            raise ValueError(f"the tour has steps 1 to {len(STEPS)}; got {index + 1}")
        with self._lock:
            self._stop_player()
            session = self.session
            view = _home_inputs(session.app.state.hand)
            with session.client.atomic():
                if self.step_index is None:
                    self._enter(view)
                self._clear_step()
                self.step_index = index
                step = STEPS[index]
                assert self.hand is not None
                self._set_visibility(step)
                self.hand.show(view)
                self._build_extras(step, view)
                self._frame(step, view)
                self._show_text(step, view)
            if step.animation is not None:
                self._start_player(step, session.app.state.hand.inputs.params, view)

    def _enter(self, view: HandView) -> None:
        session = self.session
        camera = session.client.camera
        try:
            self._camera = (tuple(camera.position), tuple(camera.look_at),
                            tuple(camera.up_direction), float(camera.fov))  # fmt: skip
        except AssertionError:  # no camera reported yet
            self._camera = None
        session.grasp_panel.suspend()  # its playback pauses, its object leaves the scene
        session.hide_shared(SHARED_HIDDEN)
        self.root = self.scene.add_frame("/tour", show_axes=False)
        self.hand = HandScene(SceneOwner(self.scene), view, root="/tour/hand")
        self.start.visible = False
        self.navigate.visible = True
        self.leave.visible = True

    def end(self) -> None:
        """Leave the tour: the person's scene, toggles and camera as they were."""
        with self._lock:
            self._stop_player()
            if self.step_index is None:
                return
            session = self.session
            with session.client.atomic():
                self._clear_step()
                if self.root is not None:
                    self.root.remove()
                self.root = None
                self.hand = None
                self.step_index = None
                session.show_shared()
                session.grasp_panel.resume()
                if self._camera is not None:
                    position, look_at, up, fov = self._camera
                    target = session.client.camera
                    target.up_direction = up
                    target.position = position
                    target.look_at = look_at
                    target.fov = fov
                self.start.visible = True
                self.navigate.visible = False
                self.leave.visible = False
                self.body.content = ""
                self.heading.content = INTRO

    def close(self) -> None:
        """The page closed: stop playing (its scene goes with it)."""
        self._stop_player()

    # -- scene of a step --------------------------------------------------------------------
    def _set_visibility(self, step: TourStep) -> None:
        hand = self.hand
        assert hand is not None
        hand.palm.visible = step.palm
        for index, finger in enumerate(hand.fingers):
            finger.frame.visible = index in step.fingers
            for group in GROUPS:
                finger.groups[group].visible = group in step.groups
        demand = {
            "overlay": "overlay" in step.groups,
            "arrows": "arrows" in step.groups,
            "labels": "labels" in step.groups,
        }
        hand.demand.update(demand)
        hand._shown = [None, None, None]

    def _clear_step(self) -> None:
        for node in reversed(self._step_nodes):  # children before their parents
            try:
                node.remove()
            except Exception:  # already gone with a parent
                LOG.debug("tour node already removed", exc_info=True)
        self._step_nodes.clear()
        if self._closing is not None:
            self._closing = None

    def _add(self, node):
        self._step_nodes.append(node)
        return node

    def _build_extras(self, step: TourStep, view: HandView) -> None:
        scene = self.scene
        assert self.hand is not None
        finger = self.hand.fingers[0]
        points = dict(zip(POINT_NAMES, view.pose.points[0], strict=True))
        frames = view.pose.link_frames[0]
        design = view.inputs.design
        self._add(scene.add_frame("/tour/step", show_axes=False))
        for extra in step.extras:
            if extra == "sphere":
                proximal = frames[LINK_NAMES.index("proximal")]
                centre = _local(points["C"], proximal)
                radius = finger_model(design).radius
                self._add(scene.add_frame("/tour/step/sphere", show_axes=False))
                self._add(scene.add_icosphere(
                    f"{finger.root}/links/proximal/tour_sphere", radius=float(radius) * 1e-3,
                    color=(170, 140, 220), opacity=0.18, subdivisions=4,
                    position=tuple(mm_to_scene(centre)),
                ))  # fmt: skip
                self._add(scene.add_label(
                    "/tour/step/sphere/radius", f"sphere of radius R = {radius:.1f} mm",
                    font_screen_scale=0.8, anchor="bottom-center",
                    position=tuple(mm_to_scene(points["C"] + np.array([0.0, 0.0, radius]))),
                ))  # fmt: skip
            elif extra in _POINT_LABELS:
                self._add(scene.add_frame(f"/tour/step/{extra}", show_axes=False))
                for name, link in _POINT_LABELS[extra]:
                    frame = frames[LINK_NAMES.index(link)]
                    group = "transmission" if link in ("lever", "five_bar_coupler", "rocker",
                        "rssr_rod", "actuator_cylinder", "actuator_rod") else "links"  # fmt: skip
                    self._add(scene.add_label(
                        f"{finger.root}/{group}/{link}/tour_{name}", name,
                        font_screen_scale=0.9, anchor="bottom-left",
                        position=tuple(mm_to_scene(_local(points[name], frame))),
                    ))  # fmt: skip
            elif extra == "plane":
                self._build_plane(finger, points, frames)
            elif extra == "exploded":
                self._build_exploded(points, view)
            elif extra == "closing":  # its object and forces: once the closing is computed
                self._add(scene.add_frame("/tour/step/closing", show_axes=False))

    def _build_plane(self, finger, points: dict, frames: np.ndarray) -> None:
        """The plane the phalanges curl in: through C, normal to the coupler's O3O4, fixed in
        the coupler (so it turns with theta2 at no cost)."""
        coupler = frames[LINK_NAMES.index("coupler")]
        normal = points["O4"] - points["O3"]
        normal /= np.linalg.norm(normal)
        along = points["tip"] - points["O6"]
        along -= np.dot(along, normal) * normal
        along /= np.linalg.norm(along)
        across = np.cross(normal, along)
        centre = points["C"]
        corners = [centre + a * along + b * across for a, b in
                   ((-45.0, -50.0), (125.0, -50.0), (125.0, 50.0), (-45.0, 50.0))]  # fmt: skip
        local = np.array([_local(c, coupler) for c in corners])
        faces = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]], dtype=np.uint32)
        self._add(self.scene.add_frame("/tour/step/plane", show_axes=False))
        self._add(self.scene.add_mesh_simple(
            f"{finger.root}/links/coupler/tour_plane", vertices=mm_to_scene(local).astype(
                np.float32), faces=faces, color=(120, 170, 230), opacity=0.28,
            cast_shadow=False, receive_shadow=False,
        ))  # fmt: skip

    def _build_exploded(self, points: dict, view: HandView) -> None:
        """Finger 1's four spherical links pulled apart from C, named, with their joints."""
        scene = self.scene
        design = view.inputs.design
        self._add(scene.add_frame("/tour/step/exploded", show_axes=False))
        centre = points["C"]
        names = {
            "proximal": f"ground O2O5 (η = {math.degrees(design.eta):.0f}°)",
            "crank_1": f"crank 1 O2O3 (α = {math.degrees(design.alpha):.0f}°)",
            "crank_2": f"crank 2 O5O4 (α = {math.degrees(design.alpha):.0f}°)",
            "coupler": f"coupler O3O4 (η = {math.degrees(design.eta):.0f}°)",
        }
        for link, (a, b) in SPHERICAL_ARCS.items():
            arc = great_circle_arc(centre, points[a], points[b])
            middle = arc[len(arc) // 2]
            offset = EXPLODE_MM * (middle - centre) / np.linalg.norm(middle - centre)
            arc = arc + offset
            tube = tube_mesh(arc, 2.6)
            colour = _EXPLODED_COLOURS[link]
            self._add(scene.add_mesh_simple(
                f"/tour/step/exploded/{link}", vertices=mm_to_scene(tube.vertices).astype(
                    np.float32), faces=np.asarray(tube.faces, dtype=np.uint32), color=colour,
                cast_shadow=False, receive_shadow=False,
            ))  # fmt: skip
            for end in (arc[0], arc[-1]):
                self._add(scene.add_icosphere(
                    f"/tour/step/exploded/{link}_joint_{len(self._step_nodes)}",
                    radius=0.0042, color=COLOUR_SPHERICAL, position=tuple(mm_to_scene(end)),
                ))  # fmt: skip
            self._add(scene.add_label(
                f"/tour/step/exploded/{link}_name", names[link], font_screen_scale=0.85,
                anchor="center-left", position=tuple(mm_to_scene(middle + 1.8 * offset)),
            ))  # fmt: skip
        geometry = finger_geometry(view.inputs.q_array[0], design)
        angles = geometry.passive_angles
        joint_words = {
            "O2": f"O2: θ2 = {math.degrees(view.inputs.q_array[0, 1]):.1f}°",
            "O3": f"O3: θ3 = {math.degrees(float(angles['theta3'])):.1f}°",
            "O5": f"O5: θ5 = {math.degrees(float(angles['theta5'])):.1f}°",
            "O4": "O4",
        }
        for joint, text in joint_words.items():
            self._add(scene.add_label(
                f"/tour/step/exploded/label_{joint}", text, font_screen_scale=0.85,
                anchor="top-center", position=tuple(mm_to_scene(points[joint])),
            ))  # fmt: skip
        self._add(scene.add_label(
            "/tour/step/exploded/label_C", "C", font_screen_scale=1.0, anchor="top-right",
            position=tuple(mm_to_scene(centre)),
        ))  # fmt: skip
        self._add(scene.add_icosphere(
            "/tour/step/exploded/C", radius=0.0035, color=COLOUR_SPHERICAL,
            position=tuple(mm_to_scene(centre)),
        ))  # fmt: skip

    def _frame(self, step: TourStep, view: HandView, views=None) -> None:
        """Point this person's camera at what the step shows (over every frame of its
        animation, once computed: ``views``)."""
        from .session import FRAME_PADDING_MM, fit_camera

        shown = list(step.fingers)
        if step.view in ("sphere", "exploded"):
            radius = finger_model(view.inputs.design).radius
            centre = view.pose.points[0, POINT_NAMES.index("C")]
            reach = radius + (EXPLODE_MM if step.view == "exploded" else 0.0)
            corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)])
            points = centre + 0.8 * reach * corners
        else:
            poses = [v.pose.points[shown] for v in (views or [view])]
            points = np.concatenate([p.reshape(-1, 3) for p in poses])
        padded = np.vstack([points + FRAME_PADDING_MM, points - FRAME_PADDING_MM])
        direction = np.array(VIEW_DIRECTIONS[step.view])
        up = np.array([0.0, 0.0, 1.0])
        fov, aspect, covered = self.session._camera_shape()
        position, look_at = fit_camera(
            mm_to_scene(padded), direction, up, fov, aspect, covered_right=covered
        )
        camera = self.session.client.camera
        with self.session.client.atomic():
            camera.up_direction = tuple(up)
            camera.position = tuple(position)
            camera.look_at = tuple(look_at)

    def _show_text(self, step: TourStep, view: HandView) -> None:
        index = STEPS.index(step)
        self.heading.content = f"**Step {index + 1} of {len(STEPS)}: {step.title}**"
        if step.key in _TEXT_NEEDS_ANIMATION:  # its numbers come from the animation
            self.body.content = "_computing the animation …_"
        else:
            self.body.content = step_text(step, view)
        back, forward = index > 0, index < len(STEPS) - 1
        options = tuple(o for o, shown in (("Back", back), ("Next", forward)) if shown)
        if tuple(self.navigate.options) != options:
            self.navigate.options = options

    # -- animation -------------------------------------------------------------------------
    def _start_player(self, step: TourStep, params: HandParams, view: HandView) -> None:
        stop = threading.Event()
        self._stop = stop
        hand = self.hand
        client = self.session.client

        def play() -> None:
            try:
                views, closing = animation_views(params, step.animation)  # type: ignore[arg-type]
                text = step_text(step, view) if step.key in _TEXT_NEEDS_ANIMATION else None
            except Exception:
                LOG.error("the tour's %s animation failed", step.animation, exc_info=True)
                return
            with self._lock:
                if stop.is_set() or hand is not self.hand:
                    return
                if text is not None:
                    self.body.content = text
                if step.view not in ("sphere", "exploded"):
                    self._frame(step, view, views)
                if closing is not None:
                    self._closing = ClosingNodes(self.scene, "/tour/step/closing", closing)
                    self._step_nodes += [
                        n for n in (self._closing.object, self._closing.arrows) if n is not None
                    ]
            t = 0
            while not stop.is_set():
                with self._lock:
                    if stop.is_set() or hand is not self.hand:
                        return
                    with client.atomic():
                        frame = t % len(views)
                        if closing is not None and self._closing is not None:
                            row = min(frame, closing.count - 1)
                            hand.show(views[frame], colours=closing.colours(row))
                            self._closing.show(row)
                        elif step.animation == "free_closing":
                            hand.show(views[frame], colours=_PLAIN)
                        else:
                            hand.show(views[frame])
                    self.frames_played += 1
                t += 1
                stop.wait(1.0 / FPS)

        self._player = threading.Thread(target=play, name="fingerviz-tour", daemon=True)
        self._player.start()

    def _stop_player(self) -> None:
        """Stop the animation. Not joined: a player still computing its frames finishes that
        on its own and then, seeing the stop (checked under the tour's lock, which every scene
        change holds), leaves the scene alone."""
        self._stop.set()
        self._player = None


__all__ = ["FPS", "SHARED_HIDDEN", "STEPS", "TourPanel", "TourStep", "animation_views", "step_text"]

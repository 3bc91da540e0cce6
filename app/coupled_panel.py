"""One person's GUI for the coupled 3R finger: target (mm), solver, readout (degrees).

The target and the solver choice are shared (the review state); the typed boxes are this
person's until they press Enter or Apply, and are parsed by :mod:`app.inputs` (a refused value
is shown only to them, and the box shows the value in use again). Writing a widget's value from
Python fires its callbacks in viser, so ``show`` raises a guard flag that the callbacks check.
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING

import numpy as np
import viser

from kinematics.coupled_finger import forward_kinematics

from .errors import guarded
from .inputs import BoxRange, InputRefused, parse_in_range
from .state import COUPLED_PARAMETER_SET_LABELS, CoupledFingerView
from .units import fixed

if TYPE_CHECKING:
    from .session import Session

TARGET_LIMIT_MM = 300.0
COUPLED_TARGET_RANGE = BoxRange(
    -TARGET_LIMIT_MM, TARGET_LIMIT_MM, why="within 300 mm of the base on each axis"
)
DPHI_RANGE = BoxRange(0.0, 0.5, low_open=True, why="the paper uses 0.01 rad")
#: The four targets of the paper's Table II (mm), in the table's order.
TABLE_II_TARGETS_MM = (
    (-8.0, 0.0, 106.0),
    (-62.0, 0.0, 107.0),
    (-81.7, 0.0, 16.0),
    (-24.1, 0.0, 67.4),
)


def _fmt_deg(angle_rad: float) -> str:
    return f"{fixed(math.degrees(angle_rad), 3)}°"


def coupled_readout_markdown(view: CoupledFingerView) -> str:
    """The readout: joint angles in degrees, status, tip error; one result per line."""
    result = view.shown
    q = np.asarray(result.q, dtype=float)
    tip = forward_kinematics(q, view.inputs.params)
    status = str(result.status)
    badge = "reached" if bool(result.ok) else f"not reached: {status.replace('_', ' ')}"
    lines = [
        f"**{badge}** — solver: {view.inputs.solver}",
        "",
        "| joint | angle |",
        "|---|---:|",
        f"| q0 (base rotation) | {_fmt_deg(q[0])} |",
        f"| q1 (proximal) | {_fmt_deg(q[1])} |",
        f"| q2 (intermediate) | {_fmt_deg(q[2])} |",
        f"| q3 = kq·q2 (distal) | {_fmt_deg(q[3])} |",
        "",
    ]
    results = [
        f"tip error: **{float(result.tip_error):.3g} mm**",
        f"tip at ({fixed(tip[0], 2)}, {fixed(tip[1], 2)}, {fixed(tip[2], 2)}) mm",
    ]
    ghost = view.ghost
    if ghost is not None:
        other = "exact" if view.inputs.solver == "paper" else "paper"
        gq = np.asarray(ghost.q, dtype=float)
        results.append(
            f"ghost ({other}): q1, q2, q3 = {_fmt_deg(gq[1])}, {_fmt_deg(gq[2])}, "
            f"{_fmt_deg(gq[3])}; tip error {float(ghost.tip_error):.3g} mm"
        )
    if view.paper is not None:
        results.append(
            f"paper's method: {int(view.paper.iterations)} iterations, "
            f"ε = {fixed(float(view.paper.epsilon), 3)} mm"
        )
    reason = str(result.reason)
    if reason:
        results.append(f"_{reason}_")
    lines.append("  \n".join(results))
    return "\n".join(lines)


class CoupledFingerPanel:
    """The coupled finger's folder in one person's GUI."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self.state = session.app.state
        self._local = threading.local()  # per-thread guard: see the module docstring
        self._target_shown: tuple[str, str, str] | None = None
        self._dphi_shown: str | None = None
        view = self.state.coupled
        with gui.add_folder("Coupled finger (Escorcia-Hernandez)"):
            self.parameter_set = gui.add_dropdown(
                "Parameters",
                options=tuple(COUPLED_PARAMETER_SET_LABELS.values()),
                initial_value=COUPLED_PARAMETER_SET_LABELS[view.inputs.parameter_set],
                hint="Table I of the paper, or the set (l4 = 30 mm) that reproduces its Table II",
            )
            self.solver = gui.add_dropdown(
                "IK solver",
                options=("exact", "paper"),
                initial_value=view.inputs.solver,
                hint="exact: machine-precision root of the coupled equation; "
                "paper: the iterative method of Eqs (14)-(25) with step dphi",
            )
            self.compare = gui.add_checkbox(
                "Compare both solvers",
                view.inputs.compare,
                hint="draw the other solver's pose as a translucent amber shell",
            )
            self.table_ii = gui.add_button(
                "Next Table II target",
                hint="step through the four targets of the paper's Table II "
                "(with the Table II parameter set and the paper's solver)",
            )
            with gui.add_form("Target (mm)") as self.target_form:
                self.target_x = gui.add_text("Target x (mm)", "")
                self.target_y = gui.add_text("Target y (mm)", "")
                self.target_z = gui.add_text("Target z (mm)", "")
                self.dphi = gui.add_text(
                    "Paper's dphi (rad)",
                    "",
                    hint="the phi step of the paper's iterative method (Eq 16); 0.01 in the "
                    "paper; 0 < dphi <= 0.5",
                )
                self.target_apply = gui.add_button("Apply target and dphi")
            self.show_workspace = gui.add_checkbox(
                "Show workspace",
                False,
                hint="a point cloud of fingertip positions reachable within the joint limits "
                "(yours only)",
            )
            self.readout = gui.add_markdown("")

        tell, who = session.tell, session.who
        restore = self._restore

        def guard(what: str):
            return guarded(what, tell, restore, who=who)

        on_target = guard("the coupled finger's target")(self._on_target_input)
        self.target_form.on_submit(lambda _e: on_target())
        self.target_apply.on_click(lambda _e: on_target())
        on_parameter_set = guard("the parameter set")(self._on_parameter_set)
        self.parameter_set.on_update(lambda _e: on_parameter_set())
        on_solver = guard("the IK solver")(self._on_solver)
        self.solver.on_update(lambda _e: on_solver())
        on_compare = guard("the solver comparison")(self._on_compare)
        self.compare.on_update(lambda _e: on_compare())
        on_table_ii = guard("the Table II preset")(self.next_table_ii_target)
        self.table_ii.on_click(lambda _e: on_table_ii())
        on_workspace = guard("the workspace toggle")(self._on_workspace)
        self.show_workspace.on_update(lambda _e: on_workspace())
        self.show(view)

    @property
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    # -- callbacks: change the state only ------------------------------------------------
    def _on_target_input(self) -> None:
        current = self.state.coupled.inputs
        boxes = (("x", self.target_x), ("y", self.target_y), ("z", self.target_z))
        try:
            target = tuple(
                parse_in_range(box.value, f"target {axis}", "mm", COUPLED_TARGET_RANGE)
                for axis, box in boxes
            )
            dphi = parse_in_range(self.dphi.value, "dphi", "rad", DPHI_RANGE)
        except InputRefused:
            self.show(self.state.coupled, force=True)
            raise
        changes: dict[str, object] = {}
        if target != current.target_mm:
            changes["target_mm"] = target
        if dphi != current.dphi:
            changes["dphi"] = dphi
        if changes:
            self.state.set_coupled(**changes)

    def _on_parameter_set(self) -> None:
        if self._syncing:
            return
        by_label = {label: key for key, label in COUPLED_PARAMETER_SET_LABELS.items()}
        self.state.set_coupled(parameter_set=by_label[self.parameter_set.value])

    def _on_solver(self) -> None:
        if self._syncing:
            return
        self.state.set_coupled(solver=self.solver.value)

    def _on_compare(self) -> None:
        if self._syncing:
            return
        self.state.set_coupled(compare=bool(self.compare.value))

    def _on_workspace(self) -> None:
        self.session.set_workspace_visible(bool(self.show_workspace.value))

    def next_table_ii_target(self) -> None:
        """The Table II preset: the next of the paper's four targets (cycling), with the set
        that reproduces the table and the paper's solver compared with the exact one."""
        inputs = self.state.coupled.inputs
        targets = [tuple(t) for t in TABLE_II_TARGETS_MM]
        stepping = inputs.parameter_set == "table_ii" and inputs.solver == "paper"
        if stepping and inputs.target_mm in targets:
            index = (targets.index(inputs.target_mm) + 1) % len(targets)
        else:  # entering the preset: the table's first row
            index = 0
        self.state.set_coupled(
            target_mm=targets[index], parameter_set="table_ii", solver="paper", compare=True
        )

    def _restore(self) -> None:
        """After a refused input: show the state (unchanged) again in the widgets."""
        self.show(self.state.coupled, force=True)

    # -- state -> widgets ----------------------------------------------------------------
    def show(self, view: CoupledFingerView, *, force: bool = False) -> None:
        self._local.syncing = True
        try:
            shown = tuple(f"{round(v, 3) + 0.0:g}" for v in view.inputs.target_mm)
            boxes = (self.target_x, self.target_y, self.target_z)
            previous = self._target_shown or ("", "", "")
            for box, text, before in zip(boxes, shown, previous, strict=True):
                if force or box.value == before:
                    _write(box, text, force)
            self._target_shown = shown  # type: ignore[assignment]
            dphi = f"{view.inputs.dphi:g}"
            if force or self.dphi.value == (self._dphi_shown or ""):
                _write(self.dphi, dphi, force)
            self._dphi_shown = dphi
            label = COUPLED_PARAMETER_SET_LABELS[view.inputs.parameter_set]
            if self.parameter_set.value != label:
                self.parameter_set.value = label
            if self.solver.value != view.inputs.solver:
                self.solver.value = view.inputs.solver
            if self.compare.value != view.inputs.compare:
                self.compare.value = view.inputs.compare
            content = coupled_readout_markdown(view)
            if self.readout.content != content:
                self.readout.content = content
        finally:
            self._local.syncing = False


def _write(box: viser.GuiTextHandle, text: str, force: bool) -> None:
    """Write ``text`` to a text box; with ``force`` even if the server thinks it is there
    already (the page may still show a refused value)."""
    if box.value != text:
        box.value = text
    elif force:
        box.value = text + " "
        box.value = text

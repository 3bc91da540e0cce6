"""GUI panel for the coupled 3R finger: target inputs (mm), solver, readout (degrees).

Callbacks only change the review state; :meth:`CoupledFingerPanel.show` writes a view back to
the widgets. Writing a widget's value from Python fires its callbacks in viser, so ``show``
raises a guard flag that the callbacks check, which breaks the loop.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import viser

from kinematics.coupled_finger import forward_kinematics

from .errors import guarded
from .state import COUPLED_PARAMETER_SET_LABELS, CoupledFingerView, ReviewState

TARGET_LIMIT_MM = 300.0
#: The four targets of the paper's Table II (mm), in the table's order.
TABLE_II_TARGETS_MM = (
    (-8.0, 0.0, 106.0),
    (-62.0, 0.0, 107.0),
    (-81.7, 0.0, 16.0),
    (-24.1, 0.0, 67.4),
)


def _fmt_deg(angle_rad: float) -> str:
    return f"{math.degrees(angle_rad):8.3f}°"


def coupled_readout_markdown(view: CoupledFingerView) -> str:
    """The readout text for a view: joint angles in degrees, status, reason, tip error."""
    result = view.shown
    q = np.asarray(result.q, dtype=float)
    tip = forward_kinematics(q, view.inputs.params) + 0.0  # + 0.0: no "-0.00" in the readout
    status = str(result.status)
    badge = "reached" if bool(result.ok) else f"not reached: {status.replace('_', ' ')}"
    lines = [
        f"**{badge}** — solver: {view.inputs.solver}",
        "",
        "| joint | angle |",
        "|---|---|",
        f"| q0 (base rotation) | {_fmt_deg(q[0])} |",
        f"| q1 (proximal) | {_fmt_deg(q[1])} |",
        f"| q2 (intermediate) | {_fmt_deg(q[2])} |",
        f"| q3 = kq·q2 (distal) | {_fmt_deg(q[3])} |",
        "",
        f"tip error: **{float(result.tip_error):.3g} mm**"
        f" · tip at ({tip[0]:.2f}, {tip[1]:.2f}, {tip[2]:.2f}) mm",
    ]
    ghost = view.ghost
    if ghost is not None:
        other = "exact" if view.inputs.solver == "paper" else "paper"
        gq = np.asarray(ghost.q, dtype=float)
        lines.append(
            f"ghost ({other}): q1..q3 = {math.degrees(gq[1]):.3f}°, {math.degrees(gq[2]):.3f}°, "
            f"{math.degrees(gq[3]):.3f}°; tip error {float(ghost.tip_error):.3g} mm"
        )
    if view.paper is not None:
        lines.append(
            f"paper's method: {int(view.paper.iterations)} iterations, "
            f"ε = {float(view.paper.epsilon):.3f} mm"
        )
    reason = str(result.reason)
    if reason:
        lines += ["", f"_{reason}_"]
    return "\n".join(lines)


class CoupledFingerPanel:
    """The coupled finger's folder in the GUI."""

    def __init__(self, server: viser.ViserServer, state: ReviewState) -> None:
        self.server = server
        self.state = state
        self._local = threading.local()  # per-thread guard: see the module docstring
        view = state.coupled
        with server.gui.add_folder("Coupled finger (Escorcia-Hernandez)"):
            self.parameter_set = server.gui.add_dropdown(
                "Parameters",
                options=tuple(COUPLED_PARAMETER_SET_LABELS.values()),
                initial_value=COUPLED_PARAMETER_SET_LABELS[view.inputs.parameter_set],
                hint="Table I of the paper, or the set (l4 = 30 mm) that reproduces its Table II",
            )
            self.solver = server.gui.add_dropdown(
                "IK solver",
                options=("exact", "paper"),
                initial_value=view.inputs.solver,
                hint="exact: machine-precision root of the coupled equation; "
                "paper: the iterative method of Eqs (14)-(25) with step dphi",
            )
            self.dphi = server.gui.add_number(
                "Paper's dphi (rad)",
                view.inputs.dphi,
                min=0.0005,
                max=0.5,
                step=0.0005,
                hint="the phi step of the paper's iterative method (Eq 16); 0.01 in the paper",
            )
            self.compare = server.gui.add_checkbox(
                "Compare both solvers",
                view.inputs.compare,
                hint="draw the other solver's pose as a translucent ghost",
            )
            self.table_ii = server.gui.add_button(
                "Next Table II target",
                hint="step through the four targets of the paper's Table II "
                "(with the Table II parameter set and the paper's solver)",
            )
            x, y, z = view.inputs.target_mm
            limits = {"min": -TARGET_LIMIT_MM, "max": TARGET_LIMIT_MM, "step": 0.1}
            self.target_x = server.gui.add_number("Target x (mm)", x, **limits)
            self.target_y = server.gui.add_number("Target y (mm)", y, **limits)
            self.target_z = server.gui.add_number("Target z (mm)", z, **limits)
            self.show_workspace = server.gui.add_checkbox(
                "Show workspace",
                False,
                hint="a point cloud of fingertip positions reachable within the joint limits",
            )
            self.readout = server.gui.add_markdown(coupled_readout_markdown(view))

        restore = self._restore
        on_target = guarded(server, "the coupled finger's target", restore)(self._on_target_input)
        on_parameter_set = guarded(server, "the parameter set", restore)(self._on_parameter_set)
        on_solver = guarded(server, "the IK solver", restore)(self._on_solver)
        for handle in (self.target_x, self.target_y, self.target_z):
            handle.on_update(lambda _event: on_target())
        self.parameter_set.on_update(lambda _event: on_parameter_set())
        self.solver.on_update(lambda _event: on_solver())
        on_dphi = guarded(server, "dphi", restore)(self._on_dphi)
        self.dphi.on_update(lambda _event: on_dphi())
        on_compare = guarded(server, "the solver comparison", restore)(self._on_compare)
        self.compare.on_update(lambda _event: on_compare())
        on_table_ii = guarded(server, "the Table II preset", restore)(self.next_table_ii_target)
        self.table_ii.on_click(lambda _event: on_table_ii())

    @property
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    # -- callbacks: change the state only ------------------------------------------------
    def _on_target_input(self) -> None:
        if self._syncing:
            return
        target = (self.target_x.value, self.target_y.value, self.target_z.value)
        self.state.set_coupled(target_mm=target)

    def _on_parameter_set(self) -> None:
        if self._syncing:
            return
        by_label = {label: key for key, label in COUPLED_PARAMETER_SET_LABELS.items()}
        self.state.set_coupled(parameter_set=by_label[self.parameter_set.value])

    def _on_solver(self) -> None:
        if self._syncing:
            return
        self.state.set_coupled(solver=self.solver.value)

    def _on_dphi(self) -> None:
        if self._syncing:
            return
        self.state.set_coupled(dphi=float(self.dphi.value))

    def _on_compare(self) -> None:
        if self._syncing:
            return
        self.state.set_coupled(compare=bool(self.compare.value))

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
        self.show(self.state.coupled)

    # -- state -> widgets ----------------------------------------------------------------
    def show(self, view: CoupledFingerView) -> None:
        self._local.syncing = True
        try:
            x, y, z = view.inputs.target_mm
            self.target_x.value = round(x, 3)
            self.target_y.value = round(y, 3)
            self.target_z.value = round(z, 3)
            self.parameter_set.value = COUPLED_PARAMETER_SET_LABELS[view.inputs.parameter_set]
            self.solver.value = view.inputs.solver
            self.dphi.value = view.inputs.dphi
            self.compare.value = view.inputs.compare
            self.readout.content = coupled_readout_markdown(view)
        finally:
            self._local.syncing = False

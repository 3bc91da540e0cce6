"""One person's design editor: staged edits of the finger design, applied together.

Two sections, built from the field table :data:`app.inputs.DESIGN_FIELDS`: "Table 1" (the
paper's parameters) and "Assumptions" (the choices the paper leaves open: the assembly modes,
the lever and rocker angles, delta7, the contact placement k1..k4, q3, q4). A person edits any
number of boxes (nothing happens while they type), then presses Enter in a box or Apply: every
edited field is parsed (:mod:`app.inputs`) and the new design is built in one go
(:func:`app.state.redesign`) and shared. Revert puts back the design in use.

Refusals: a box that is empty, not a number, not finite or outside its range shows the value in
use again, and nothing is applied; a design the core refuses (a loop that cannot close, alpha +
eta >= 180°) is not applied, its boxes show the design in use again, and the message names the
rule in the boxes' units (degrees for angles). The message goes to this person only.

Contacts follow their links (:func:`app.state.redesign`): a k_i left alone keeps its relative
place along its link when the link's length changes (Table 1's mid-link contacts stay mid-link);
a k_i typed explicitly is taken as typed.

When someone else applies a design, the boxes this person has not edited show the new values;
the ones they are editing are left as they are.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import viser

from .errors import guarded
from .hand_state import HandView
from .inputs import (
    DESIGN_FIELDS,
    SECTION_ASSUMPTIONS,
    SECTION_TABLE_1,
    DesignField,
    InputRefused,
    refusal,
)
from .state import redesign

if TYPE_CHECKING:
    from .session import Session

DESIGN_NOTE = (
    "Edit any boxes, then press **Enter** or **Apply**: the edits are applied together and "
    "shared. **Revert** shows the design in use again. A contact k_i you leave alone keeps its "
    "relative place along its link when the link's length changes; one you type is taken as "
    "typed."
)


class DesignPanel:
    """The design folder of one person's GUI."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self.state = session.app.state
        self.boxes: dict[str, viser.GuiInputHandle] = {}
        self._shown: dict[str, str] = {}  # what each box last showed of the design in use
        self._design_shown = None
        design = self.state.hand.inputs.design
        with gui.add_folder("Design", expand_by_default=False):
            gui.add_markdown(DESIGN_NOTE)
            self.forms: dict[str, viser.GuiFormHandle] = {}
            for section, expand in ((SECTION_TABLE_1, True), (SECTION_ASSUMPTIONS, False)):
                with gui.add_form(section, expand_by_default=expand) as form:
                    self.forms[section] = form
                    for field in DESIGN_FIELDS:
                        if field.section == section:
                            self.boxes[field.name] = self._add_box(gui, field, design)
            self.actions = gui.add_button_group("Design", options=("Apply", "Revert"))
            self.message = gui.add_markdown("")
        tell = session.tell
        on_apply = guarded("the design", tell, None, who=session.who)(self.apply)
        for form in self.forms.values():
            form.on_submit(lambda _e: on_apply())
        on_revert = guarded("revert", tell, None, who=session.who)(self.revert)

        def on_action(_event: object) -> None:
            if self.actions.value == "Apply":
                on_apply()
            else:
                on_revert()

        self.actions.on_click(on_action)

    def _add_box(self, gui: viser.GuiApi, field: DesignField, design) -> viser.GuiInputHandle:
        text = field.format(getattr(design, field.name))
        self._shown[field.name] = text
        if field.choices:
            return gui.add_dropdown(
                field.label, options=field.choices, initial_value=text, hint=field.hint or None
            )
        hint = field.hint or ""
        if field.box is not None:
            hint = (hint + "; " if hint else "") + f"accepts {field.box.describe(field.unit_text)}"
        return gui.add_text(field.label, text, hint=hint or None)

    # -- actions ---------------------------------------------------------------------------
    def edits(self) -> dict[str, str]:
        """The boxes whose text differs from the design in use: name -> text."""
        design = self.state.hand.inputs.design
        return {
            name: str(box.value)
            for name, box in self.boxes.items()
            if str(box.value).strip() != DESIGN_FIELDS_BY_NAME[name].format(getattr(design, name))
        }

    def apply(self) -> None:
        """Parse every edited box and apply the new design (all edits together)."""
        design = self.state.hand.inputs.design
        edits = self.edits()
        if not edits:
            self._say("Nothing to apply: the boxes show the design in use.")
            return
        changes: dict[str, float | str] = {}
        refused: list[str] = []
        messages: list[str] = []
        for name, text in edits.items():
            field = DESIGN_FIELDS_BY_NAME[name]
            if field.choices:
                changes[name] = text
                continue
            try:
                changes[name] = field.parse(text)
            except InputRefused as error:
                refused.append(name)
                messages.append(str(error))
        if refused:
            self._write_back(refused, design)
            text = "Nothing applied. " + "; ".join(messages)
            self._say(text)
            raise InputRefused(text)
        typed = ", ".join(
            f"{name} = {edits[name].strip()}{_unit(DESIGN_FIELDS_BY_NAME[name])}"
            for name in changes
        )
        try:
            new = redesign(design, **changes)
            self.state.set_design(new)
        except ValueError as error:
            self._write_back(list(changes), design)
            text = str(refusal(f"Nothing applied: the design with {typed}", error))
            self._say(text)
            raise InputRefused(text) from None
        self.show(self.state.hand, force=True)
        self._say(f"Applied: {typed}.")

    def revert(self) -> None:
        self.show(self.state.hand, force=True)
        self._say("Reverted to the design in use.")

    def _write_back(self, names: list[str], design) -> None:
        for name in names:
            field = DESIGN_FIELDS_BY_NAME[name]
            text = field.format(getattr(design, name))
            box = self.boxes[name]
            if box.value == text:  # the client may still show the refused text
                box.value = text + " "
            box.value = text
            self._shown[name] = text

    def _say(self, text: str) -> None:
        if self.message.content != text:
            self.message.content = text

    # -- state -> widgets ----------------------------------------------------------------
    def show(self, view: HandView, *, force: bool = False) -> None:
        """Write the design in use to the boxes this person is not editing (all if ``force``)."""
        design = view.inputs.design
        if design is self._design_shown and not force:
            return
        self._design_shown = design
        for name, box in self.boxes.items():
            field = DESIGN_FIELDS_BY_NAME[name]
            text = field.format(getattr(design, name))
            previous = self._shown.get(name)
            if force or str(box.value).strip() == (previous or "").strip():
                if box.value != text:
                    box.value = text
            self._shown[name] = text


DESIGN_FIELDS_BY_NAME = {field.name: field for field in DESIGN_FIELDS}


def _unit(field: DesignField) -> str:
    if field.choices:
        return ""
    return "°" if field.unit == "deg" else f" {field.unit}"

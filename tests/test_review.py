"""Review files, Undo and the activity line, exports: in-process, through the page's own controls.

Expected values come from the state the test sets up or from :mod:`kinematics` computed here;
a round trip is checked against the state it started from (never against numbers the code
under test printed), and each refusal against the key and rule it must name.
"""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import viser
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from PIL import Image

from app.closing_frames import CSV_COLUMNS, closing_csv, free_closing
from app.grasp_state import (
    OBJECT_KINDS,
    GraspObjectSpec,
    GraspSettings,
    MeshData,
    case_settings,
    check_clear,
)
from app.history import COALESCE_SECONDS, acting
from app.review import (
    DESIGN_ANGLES,
    DESIGN_NAMES,
    GRASP_CODEC,
    MAX_BYTES,
    VERSION,
    GraspSection,
    ReviewDocument,
    ReviewFileError,
    apply_review,
    display_name,
    read_review_file,
    register_grasp_codec,
)
from app.scene_export import FORCE_COLUMNS, forces_csv, map_png, scene_html, sweep_poses
from app.state import COUPLED_PARAMETER_SETS, CoupledFingerInputs, ReviewState
from kinematics.grasp import close_finger
from kinematics.hand import HandParams, grasp_configuration
from kinematics.spherical_finger import SphericalFingerParams, contact_forces
from tests.conftest import PageClient, free_port, settle

REPO = Path(__file__).resolve().parent.parent
HAND = HandParams()


def click(handle, value=None) -> None:
    """What a click in the page does: the handle's callbacks run with an event."""
    if value is not None:
        handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=handle))
    settle()


def upload(session, name: str, content: bytes) -> None:
    """A file uploaded with the page's Load review button."""
    click(session.review_panel.load, viser.UploadedFile(name, content))


def downloads(session) -> list[tuple[str, bytes]]:
    """Record what the server sends this page as downloads (instead of sending it)."""
    sent: list[tuple[str, bytes]] = []
    session.client.send_file_download = lambda name, content, *a, **k: sent.append((name, content))
    return sent


def valid_json(state: ReviewState | None = None) -> dict:
    state = state or ReviewState()
    return json.loads(ReviewDocument.from_inputs(state.inputs()).to_json())


# -- the format --------------------------------------------------------------------------


@st.composite
def review_documents(draw) -> ReviewDocument:
    """A random valid review: a design near Table 1 (some assumptions changed), every finger
    anywhere within its stops, any f10, preset and coupled-finger setting."""
    changes = {
        "l2": draw(st.floats(36.0, 46.0)),
        "l3": draw(st.floats(33.0, 43.0)),
        "alpha": math.radians(draw(st.floats(80.0, 89.0))),
        "eta": math.radians(draw(st.floats(36.0, 44.0))),
        "b2": draw(st.floats(54.0, 62.0)),
        "q3": draw(st.floats(-2.0, 2.0)),
        "rocker_angle": draw(st.floats(-0.05, 0.05)),
    }
    if draw(st.booleans()):
        changes["rssr_assembly"] = "crossed"
    try:
        design = SphericalFingerParams.table_1(**changes)
        hand = replace(HAND, finger=design)
    except ValueError:
        assume(False)
    limits = np.asarray(hand.joint_limits)
    fractions = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=12, max_size=12)))
    pose = limits[:, 0] + fractions.reshape(3, 4) * (limits[:, 1] - limits[:, 0])
    coupled = CoupledFingerInputs(
        parameter_set=draw(st.sampled_from(sorted(COUPLED_PARAMETER_SETS))),
        target_mm=tuple(draw(st.floats(-300.0, 300.0)) for _ in range(3)),
        solver=draw(st.sampled_from(("exact", "paper"))),
        dphi=draw(st.floats(1e-4, 0.5)),
        compare=draw(st.booleans()),
    )
    grasp = draw(grasp_settings(hand))
    return ReviewDocument(
        design=design, pose=tuple(map(tuple, pose)), f10=draw(st.floats(1e-3, 1000.0)),
        preset=draw(st.sampled_from(("custom", "home", "neutral", "cylindrical", "spherical"))),
        coupled=coupled, grasp=GraspSection.of(GRASP_CODEC.version, GRASP_CODEC.to_dict(grasp)),
    )  # fmt: skip


def _small_mesh(kind: str, size: float) -> MeshData:
    """A closed mesh as an upload gives it (trimesh-made, processed)."""
    import trimesh

    if kind == "ball":
        mesh = trimesh.creation.icosphere(subdivisions=1, radius=size)
    else:
        mesh = trimesh.creation.box(extents=(size, 1.4 * size, 0.8 * size))
    return MeshData(f"{kind}.stl", np.asarray(mesh.vertices), np.asarray(mesh.faces))


@st.composite
def grasp_settings(draw, hand: HandParams) -> GraspSettings:
    """Random grasp settings the panel would take: any kind (an uploaded mesh too), any sizes
    of every kind, a centre in front of the palm, any start preset, f10, mu, steps, case; the
    object clear of the hand where its closing starts (the rule the file must meet)."""
    size = st.floats(2.0, 25.0)
    mesh = draw(st.none() | st.builds(_small_mesh, st.sampled_from(("ball", "brick")),
                                      st.floats(4.0, 15.0)))  # fmt: skip
    kinds = ("sphere", "cylinder", "box", "mesh") if mesh is not None else OBJECT_KINDS[:3]
    spec = GraspObjectSpec(
        kind=draw(st.sampled_from(kinds)),
        centre_mm=(draw(st.floats(-30.0, 30.0)), draw(st.floats(-30.0, 30.0)),
                   draw(st.floats(55.0, 120.0))),
        sphere_radius_mm=draw(size), cylinder_radius_mm=draw(size),
        cylinder_half_length_mm=draw(st.floats(2.0, 90.0)),
        cylinder_axis=draw(st.sampled_from(("x", "y", "z"))),
        box_half_extents_mm=tuple(draw(size) for _ in range(3)), mesh=mesh,
        mesh_unit=draw(st.sampled_from(("mm", "cm"))) if mesh is not None else "mm",
    )  # fmt: skip
    settings = GraspSettings(
        object=spec, start=draw(st.sampled_from(("neutral", "cylindrical", "spherical"))),
        f10=draw(st.floats(1e-3, 1000.0)), mu=draw(st.floats(0.0, 10.0)),
        steps=draw(st.integers(10, 400)),
        case=draw(st.sampled_from(("custom", "sphere", "cylinder", "ejection"))),
    )  # fmt: skip
    try:
        check_clear(settings, hand)
    except ValueError:
        assume(False)
    return settings


@settings(
    max_examples=25, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)  # fmt: skip
@given(document=review_documents())
def test_save_then_load_gives_the_same_review_state(document: ReviewDocument) -> None:
    """A state saved and loaded into a fresh review state is the state it was: design, every
    finger's pose, f10, preset, the coupled finger, the grasp settings (object, every kind's
    sizes, an uploaded mesh's vertices and faces, start, f10, mu, steps, case; floats exactly,
    as JSON writes them)."""
    source = ReviewState()
    apply_review(source, document)
    saved = ReviewDocument.from_inputs(source.inputs()).to_json()
    target = ReviewState()
    loaded = ReviewDocument.from_json(saved.encode("utf-8"))
    apply_review(target, loaded)
    assert target.inputs() == source.inputs()
    assert target.hand.inputs.q == document.pose  # exactly the floats drawn
    assert target.hand.inputs.design == document.design
    assert target.coupled.inputs == document.coupled
    assert target.hand.inputs.preset == document.preset
    drawn = GRASP_CODEC.from_dict(document.grasp.settings, document.grasp.version)
    got = target.grasp.settings
    assert got == drawn and got.to_dict() == drawn.to_dict()
    if drawn.object.mesh is not None:  # the mesh by content, not by name
        np.testing.assert_array_equal(got.object.mesh.vertices, drawn.object.mesh.vertices)
        np.testing.assert_array_equal(got.object.mesh.faces, drawn.object.mesh.faces)
    assert loaded == document


def test_the_file_names_its_format_version_and_units() -> None:
    data = valid_json()
    assert data["format"] == "fingerviz-review" and data["version"] == VERSION
    assert data["units"] == {"length": "mm", "angle": "rad", "force": "N"}
    assert set(data["design"]) == set(DESIGN_NAMES)
    assert data["design"]["alpha"] == SphericalFingerParams().alpha  # radians, not degrees
    assert data["hand"]["pose"] == [list(r) for r in grasp_configuration("neutral", HAND)]


def _refusal(data: object) -> str:
    with pytest.raises(ReviewFileError) as caught:
        ReviewDocument.from_json(json.dumps(data) if not isinstance(data, bytes) else data)
    message = str(caught.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d["design"].update(l2=600.0), "design.l2: 600 mm must lie in (0, 500]"),
        (lambda d: d["design"].update(l2="41"), "design.l2: must be a number; got text '41'"),
        (lambda d: d["design"].update(l2=True), "design.l2: must be a number; got true"),
        (lambda d: d["design"].update(alpha=3.0), "design: alpha + eta must be < pi"),
        (lambda d: d["design"].update(b1=1.0), "design: "),
        (lambda d: d["design"].update(p8_side="left"), "design.p8_side: must be one of"),
        (lambda d: d["design"].pop("k4"), "design: missing key(s) 'k4'"),
        (lambda d: d["design"].update(l9=1.0), "design: unknown key(s) 'l9'"),
        (lambda d: d["hand"]["pose"][1].__setitem__(2, 5.0), "finger 2) theta6 = 286.48°"),
        (lambda d: d["hand"]["pose"].pop(), "hand.pose: must be 3 lists of 4 numbers"),
        (lambda d: d["hand"].update(f10=0.0), "hand.f10: 0 N must lie in (0, 1000]"),
        (lambda d: d["hand"].update(preset="fist"), "hand.preset: must be one of"),
        (lambda d: d["coupled"].update(solver="newton"), "coupled.solver: must be one of"),
        (lambda d: d["coupled"]["target_mm"].__setitem__(0, 1e20), "coupled.target_mm: x = "),
        (lambda d: d["coupled"].update(dphi=0.0), "coupled.dphi: 0 rad must lie in (0, 0.5]"),
        (lambda d: d["units"].update(angle="deg"), "units.angle: must be 'rad'; got 'deg'"),
        (lambda d: d.update(version=VERSION + 1), "newer than this fingerviz reads"),
        (lambda d: d.update(version=0), "version: 0 is not a version"),
        (lambda d: d.update(version="2"), "version: must be a whole number"),
        (lambda d: d.update(format="fingerviz-design"), 'not a review file: its "format"'),
        (lambda d: d.pop("format"), 'not a review file: it has no "format"'),
        (lambda d: d.update(extra=1), "unknown key(s) 'extra'"),
        (lambda d: d.update(grasp={"version": 1, "settings": []}), "grasp.settings: must be"),
    ],
)
def test_a_bad_file_is_refused_naming_the_key_and_the_rule(edit, words) -> None:
    data = valid_json()
    edit(data)
    assert words in _refusal(data)


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"", "the file is empty"),
        (b'{"format": "fingerviz-review", "version": 2, ', "not JSON (line 1"),
        (b"\xff\xfe{}", "not UTF-8"),
        (b'{"format": "fingerviz-review", "version": NaN}', "NaN is not a number"),
        (b'{"format": "fingerviz-review", "format": "x"}', "the key 'format' appears twice"),
        (b"[1, 2, 3]", "its JSON is a list of 3, not an object"),
        (b"<robot name='finger'><link name='base'/></robot>", "not JSON"),
        (b'{"name": "fingerviz", "version": "0.1.0"}', 'no "format": "fingerviz-review"'),
        (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
        (b" " * (MAX_BYTES + 1), "a review file is at most"),
    ],
)
def test_a_corrupted_or_foreign_file_is_refused(content: bytes, words: str) -> None:
    assert words in _refusal(content)


def test_a_truncated_saved_file_is_refused_at_every_cut() -> None:
    """Any prefix of a real file (a download cut short) is refused, never half loaded."""
    text = ReviewDocument.from_inputs(ReviewState().inputs()).to_json().encode()
    for cut in range(0, len(text) - 2, 97):
        with pytest.raises(ReviewFileError):
            ReviewDocument.from_json(text[:cut])


def _version_1(state: ReviewState) -> dict:
    """The same review in the first draft's layout (angles in degrees)."""
    data = valid_json(state)
    design = {
        name: (math.degrees(v) if name in DESIGN_ANGLES else v)
        for name, v in data["design"].items()
    }
    return {
        "format": "fingerviz-review", "version": 1, "design": design,
        "hand": {"pose_deg": [[math.degrees(v) for v in row] for row in data["hand"]["pose"]],
                 "f10": data["hand"]["f10"]},
        "coupled": {k: data["coupled"][k] for k in ("parameter_set", "target_mm", "solver")},
    }  # fmt: skip


def test_an_older_version_is_migrated_with_a_message() -> None:
    state = ReviewState()
    state.set_design(SphericalFingerParams.table_1(alpha=math.radians(83.0), l2=44.0))
    state.apply_grasp("spherical")
    state.set_coupled(target_mm=(-62.0, 0.0, 107.0), solver="paper")
    document = ReviewDocument.from_json(json.dumps(_version_1(state)))
    assert len(document.messages) == 1 and "version 1" in document.messages[0]
    assert "migrated to version 2" in document.messages[0]
    expected = state.inputs()
    np.testing.assert_allclose(document.pose, expected.hand.q, rtol=0, atol=1e-14)
    assert document.design.l2 == 44.0 and document.design.rssr_assembly == "open"
    assert math.isclose(document.design.alpha, math.radians(83.0), rel_tol=1e-14)
    assert document.preset == "custom"  # version 1 kept no preset
    assert document.coupled.target_mm == (-62.0, 0.0, 107.0)
    assert document.coupled.dphi == 0.01 and document.coupled.compare is False
    # a version-1 file with a bad value is refused, naming the key
    bad = _version_1(state)
    bad["hand"]["pose_deg"][0][0] = "x"
    assert "hand.pose_deg[0][0]: must be a number" in _refusal(bad)


def test_a_grasp_section_is_kept_through_a_round_trip_without_a_grasp_panel() -> None:
    data = valid_json()
    data["grasp"] = {"version": 1, "settings": {"object": "sphere", "radius_mm": 19.0}}
    register_grasp_codec(None)
    try:
        document = ReviewDocument.from_json(json.dumps(data))
        again = json.loads(document.to_json())
    finally:
        register_grasp_codec(GRASP_CODEC)
    assert any("grasp panel" in m for m in document.messages)
    assert again["grasp"] == data["grasp"]
    with pytest.raises(ReviewFileError, match=r"grasp\.settings: missing key"):
        ReviewDocument.from_json(json.dumps(data))  # with the grasp panel: refused


def test_the_file_holds_the_grasp_settings_in_use() -> None:
    state = ReviewState()
    state.apply_grasp_case("ejection")
    data = valid_json(state)
    settings = data["grasp"]["settings"]
    case = case_settings("ejection")
    assert data["grasp"]["version"] == 1 and settings["case"] == "ejection"
    assert settings["object"]["kind"] == case.object.kind
    assert settings["object"]["centre_mm"] == list(case.object.centre_mm)
    assert (settings["start"], settings["f10"], settings["mu"], settings["steps"]) == (
        case.start,
        case.f10,
        case.mu,
        case.steps,
    )


def _mesh_json(faces: int = 80) -> dict:
    mesh = _small_mesh("ball", 8.0)
    data = valid_json()
    data["grasp"]["settings"]["object"].update(
        kind="mesh", mesh={"name": "../../ball.stl", "vertices": mesh.vertices.tolist(),
                           "faces": mesh.faces.tolist()},
    )  # fmt: skip
    return data


def test_an_uploaded_mesh_is_stored_by_content_and_its_name_only_shown() -> None:
    data = _mesh_json()
    document = ReviewDocument.from_json(json.dumps(data))
    settings = document.to_inputs(ReviewState().inputs()).grasp
    assert settings.object.kind == "mesh" and settings.object.mesh.name == "ball.stl"
    np.testing.assert_array_equal(settings.object.mesh.faces, _small_mesh("ball", 8.0).faces)


def _grasp_edit(path: tuple, value):
    def edit(data: dict) -> None:
        target = data["grasp"]["settings"]
        for key in path[:-1]:
            target = target[key]
        if value is KeyError:
            del target[path[-1]]
        else:
            target[path[-1]] = value

    return edit


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (_grasp_edit(("f10",), 0.0), "grasp.settings.f10: 0 N must lie in (0, 1000]"),
        (_grasp_edit(("mu",), 11.0), "grasp.settings.mu: 11 must lie in [0, 10]"),
        (_grasp_edit(("steps",), 5), "grasp.settings.steps: must be a whole number in [10, 400]"),
        (_grasp_edit(("steps",), 50.5), "grasp.settings.steps: must be a whole number"),
        (_grasp_edit(("start",), "fist"), "grasp.settings.start: must be one of"),
        (_grasp_edit(("case",), "mug"), "grasp.settings.case: must be one of"),
        (_grasp_edit(("object", "kind"), "cone"), "grasp.settings.object.kind: must be one of"),
        (_grasp_edit(("object", "sphere_radius_mm"), True), "sphere_radius_mm: must be a number"),
        (_grasp_edit(("object", "sphere_radius_mm"), -1.0), "sphere_radius_mm: -1 mm must lie"),
        (_grasp_edit(("object", "centre_mm"), [0.0, 0.0, 400.0]), "centre_mm z: 400 mm must"),
        (_grasp_edit(("object", "cylinder_axis"), "w"), "cylinder_axis: must be one of x, y, z"),
        (_grasp_edit(("object", "mesh_unit"), "ft"), "mesh_unit: must be one of"),
        (_grasp_edit(("object", "kind"), "mesh"), "the object is a mesh, but the file holds none"),
        (_grasp_edit(("object", "colour"), "red"), "grasp.settings.object: unknown key(s)"),
        (_grasp_edit(("object", "sphere_radius_mm"), 60.0),
         "grasp.settings.object: the hand of this review cannot close on it: the object "
         "intersects"),
        (_grasp_edit(("f10",), KeyError), "grasp.settings: missing key(s) 'f10'"),
        (lambda d: d["grasp"].update(version=2), "grasp.version: 2 is newer"),
    ],
)  # fmt: skip
def test_a_bad_grasp_section_is_refused_naming_the_key_and_the_rule(edit, words) -> None:
    data = valid_json()
    edit(data)
    assert words in _refusal(data)


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda m: m["faces"].append([0, 1, 999]), "mesh.faces[80]: must be 3 vertex indices"),
        (lambda m: m["faces"].pop(), "mesh: MeshObject: the mesh is not watertight"),  # a hole
        (lambda m: m["vertices"].__setitem__(0, [0.0, "x", 0.0]), "mesh.vertices[0][1]: must"),
        (lambda m: m.update(faces=[[0, 1, 2]] * 2001), "mesh.faces: must be a list of 1 to 2000"),
        (lambda m: m.update(name=7), "mesh.name: must be text"),
    ],
)
def test_a_bad_mesh_is_refused(edit, words) -> None:
    data = _mesh_json()
    edit(data["grasp"]["settings"]["object"]["mesh"])
    assert words in _refusal(data)


def test_an_upload_name_is_only_shown() -> None:
    assert display_name("../../etc/passwd") == "passwd"
    assert display_name("C:\\reviews\\x.json") == "x.json"
    assert display_name("a\x00b\nc.json") == "abc.json"
    assert len(display_name("x" * 500)) == 60


# -- the command line ------------------------------------------------------------------------


def _run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "app", *args], cwd=REPO, capture_output=True, text=True,
        timeout=timeout, env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ('{"format": "fingerviz-review", "version": 2}', "missing key(s)"),
        ("not json at all", "not JSON"),
        (None, "cannot read"),
    ],
)
def test_a_bad_review_file_on_the_command_line_exits_with_one_line(tmp_path, content, words):
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content)
    result = _run("--review", str(path), "--port", str(free_port()))
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr and words in lines[0] and str(path) in lines[0]
    assert "serving" not in result.stdout


def test_a_review_file_on_the_command_line_starts_the_app_with_it(tmp_path) -> None:
    state = ReviewState()
    state.set_design(SphericalFingerParams.table_1(l2=45.0))
    path = tmp_path / "review.json"
    path.write_text(ReviewDocument.from_inputs(state.inputs()).to_json())
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "--review", str(path), "--port", str(free_port())],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            lines.append(line)
            if "serving at" in line or not line:
                break
        text = "".join(lines)
        assert f"review {path} loaded (design Table 1 with l2, k3" in text
        assert "serving at" in text
    finally:
        process.terminate()
        process.wait(20)


def test_read_review_file_refuses_a_large_file_unread(tmp_path) -> None:
    path = tmp_path / "big.json"
    path.write_bytes(b" " * (MAX_BYTES + 10))
    with pytest.raises(ReviewFileError, match="at most"):
        read_review_file(path)


# -- the page: save, load, undo, activity ---------------------------------------------------


def test_save_downloads_the_review_and_load_restores_it(page) -> None:
    app = page.app
    sent = downloads(page)
    app.state.set_design(SphericalFingerParams.table_1(l3=40.0))
    app.state.apply_grasp("cylindrical")
    saved = app.state.inputs()
    click(page.review_panel.save)
    ((name, content),) = sent
    assert name.startswith("fingerviz-review-") and name.endswith(".json")
    app.state.reset_hand()
    app.state.set_design(SphericalFingerParams())
    assert app.state.inputs() != saved
    upload(page, "../minutes/review.json", content)
    assert app.state.inputs() == saved
    assert "Loaded review.json" in page.review_panel.file_message.content
    assert page.messages[-1][0] == "Review loaded"


@pytest.mark.parametrize(
    "content",
    [b"{}", b"garbage", b'{"format": "fingerviz-review", "version": 9}', b"x" * (MAX_BYTES + 1)],
)
def test_a_refused_upload_keeps_the_review_and_says_why(page, content) -> None:
    app = page.app
    app.state.apply_grasp("spherical")
    before = app.state.inputs()
    changes = len(app.state.history.changes)
    upload(page, "bad.json", content)
    assert app.state.inputs() == before
    assert len(app.state.history.changes) == changes
    title, body = page.messages[-1]
    assert title == "Refused: Load review"
    assert body.startswith("bad.json refused:") and "review in use is kept" in body


def test_undo_reverts_a_loaded_review(page) -> None:
    app = page.app
    before = app.state.inputs()
    other = ReviewState()
    other.set_design(SphericalFingerParams.table_1(l2=44.0))
    other.set_f10(2.5)
    upload(page, "other.json", ReviewDocument.from_inputs(other.inputs()).to_json().encode())
    assert app.state.hand.inputs.design.l2 == 44.0
    assert "loaded other.json" in page.activity.line.content
    click(page.activity.undo)
    assert app.state.inputs() == before
    assert page.activity.undo.disabled


def test_undo_reverts_a_pose_change_and_a_preset_one_at_a_time(page) -> None:
    app = page.app
    start = app.state.inputs()
    with acting("Ann", "the theta2 slider"):
        app.state.set_joint("theta2", -1.7, (0,))
    after_slider = app.state.inputs()
    with acting("Ann", "the grasp preset"):
        app.state.apply_grasp("cylindrical")
    settle(app)
    assert "Ann: cylindrical grasp" in page.activity.line.content
    click(page.activity.undo)
    assert app.state.inputs() == after_slider
    assert "undid Ann's change (cylindrical grasp)" in page.activity.line.content
    click(page.activity.undo)
    assert app.state.inputs() == start
    click(page.activity.undo)  # nothing left: told, nothing changes
    assert app.state.inputs() == start
    assert page.messages[-1] == ("Undo", "There is nothing to undo.")


def test_a_drag_is_one_change_and_a_pause_starts_another() -> None:
    state = ReviewState()
    clock = [1000.0]
    state.history._clock = lambda: clock[0]
    start = state.inputs()
    for k in range(10):  # one drag: ten values 0.1 s apart
        clock[0] += 0.1
        with acting("Bo", "the theta6 slider"):
            state.set_joint("theta6", 2.4 + 0.02 * k, (1,))
    assert len(state.history.changes) == 1
    change = state.history.changes[0]
    assert change.before == start and change.after == state.inputs()
    home6, last6 = math.degrees(start.hand.q[1][2]), math.degrees(2.4 + 0.02 * 9)
    assert change.description == f"θ6 of finger 2 {home6:.1f}° → {last6:.1f}°"
    clock[0] += COALESCE_SECONDS + 0.1
    with acting("Bo", "the theta6 slider"):
        state.set_joint("theta6", 2.7, (1,))
    with acting("Cy", "the theta6 slider"):  # another person: another change
        state.set_joint("theta6", 2.8, (1,))
    assert len(state.history.changes) == 3
    state.undo()
    state.undo()
    state.undo()
    assert state.inputs() == start


def test_the_activity_line_names_the_person_on_every_page(running_app) -> None:
    from tests.test_app_hand import type_text

    with PageClient(running_app.url, 2) as pages:
        first, second = running_app.wait_for_sessions(2)
        type_text(first.review_panel.name, "Dana")
        first.review_panel.name_form.submit()
        assert first.name == "Dana"
        click(first.hand_panel.grasp, "spherical")
        for session in (first, second):
            assert "Dana: spherical grasp" in session.activity.line.content
            assert not session.activity.undo.disabled
        click(second.activity.undo)
        assert "undid Dana's change" in first.activity.line.content
        pages.settle()


def test_a_name_must_not_be_empty(page) -> None:
    page.review_panel.name.value = "   "
    page.review_panel.name_form.submit()
    assert page.name.startswith("client ")
    assert page.messages[-1][0] == "Refused: your name"


# -- exports -------------------------------------------------------------------------------


def test_the_force_table_is_the_cores_forces() -> None:
    state = ReviewState()
    state.apply_grasp("cylindrical")
    rows = list(csv_rows(forces_csv(state.hand)))
    assert rows[0] == list(FORCE_COLUMNS)
    q = np.asarray(state.hand.inputs.q)
    expected = contact_forces(q, state.hand.inputs.design, f10=1.0)
    for finger, row in enumerate(rows[1:]):
        assert float(row[2]) == pytest.approx(math.degrees(q[finger, 1]), abs=1e-6)
        got = [float(v) for v in row[8:12]]
        np.testing.assert_allclose(got, expected.f[finger], rtol=1e-8)


def test_a_force_table_has_no_numbers_where_the_pose_is_no_grasp() -> None:
    state = ReviewState()
    q = np.asarray(state.hand.inputs.q)
    q[2, 2] = q[2, 2] + math.radians(200.0)  # finger 3 past its theta6 stop
    state.set_pose(q)
    row = list(csv_rows(forces_csv(state.hand)))[3]
    assert row[6] == "outside_joint_limits" and row[8:12] == ["", "", "", ""]
    assert "theta6" in row[12]


def csv_rows(text: str):
    import csv

    return csv.reader(io.StringIO(text))


def test_the_closing_table_is_the_cores_closing() -> None:
    state = ReviewState()
    frames = free_closing(HAND, state.hand.inputs.q_array, 1.0)
    rows = list(csv_rows(closing_csv(frames.closings)))
    assert rows[0] == list(CSV_COLUMNS)
    direct = close_finger(None, finger=1, hand=HAND, f10=1.0, start=state.hand.inputs.q_array[1])
    mine = [r for r in rows[1:] if r[1] == "2"]
    assert len(mine) == len(direct.q)
    np.testing.assert_allclose([float(r[7]) for r in mine], direct.actuator_force, rtol=1e-5,
                               atol=1e-9)  # fmt: skip
    np.testing.assert_allclose([float(r[6]) for r in mine], direct.d0, atol=1e-6)


def test_the_map_png_shows_the_maps_colours(page) -> None:
    page.app.maps.wait_idle()
    deadline = time.monotonic() + 30
    while page.hand_panel._shown_picture is None and time.monotonic() < deadline:
        time.sleep(0.05)
    picture = page.hand_panel._shown_picture
    image = np.asarray(Image.open(io.BytesIO(map_png(picture, []))).convert("RGB"))
    assert image.shape[0] > 400 and image.shape[1] > 500
    from app.colours import force_ramp

    # the most common colours of the picture are the map's own (green and red shades)
    field = force_ramp(picture.forces, picture.limit).reshape(-1, 3)
    colours, counts = np.unique(image.reshape(-1, 3), axis=0, return_counts=True)
    top = colours[np.argsort(counts)[-12:]]
    shared = [c for c in top if np.any(np.all(np.abs(field.astype(int) - c) <= 2, axis=1))]
    assert len(shared) >= 3


def test_an_export_runs_off_the_gui_thread_and_sends_the_file(page) -> None:
    sent = downloads(page)
    click(page.review_panel.export_html, "Scene")
    page.review_panel._job.join(60)
    ((name, content),) = sent
    assert name.endswith(".html") and b"__VISER_EMBED_DATA__" in content
    assert b"<title>fingerviz review: the scene</title>" in content
    assert page.review_panel.export_message.content.startswith("Sent: ")
    assert not page.review_panel.progress.visible


def test_a_new_export_cancels_the_running_one(page) -> None:
    sent = downloads(page)
    panel = page.review_panel
    click(panel.export_html, "θ2 sweep")
    first = panel._job
    time.sleep(0.3)
    click(panel.export_data, "Forces CSV")  # instant: not a job
    click(panel.export_html, "Scene")  # the latest wins
    first.join(60)
    panel._job.join(60)
    names = [n for n, _ in sent]
    assert any("forces" in n for n in names) and any("scene" in n for n in names)
    assert not any("sweep" in n for n in names)


def test_cancel_stops_an_export(page) -> None:
    sent = downloads(page)
    panel = page.review_panel
    click(panel.export_html, "θ2 sweep")
    time.sleep(0.5)
    click(panel.cancel)
    panel._job.join(60)
    assert sent == [] and panel.export_message.content == "Export cancelled."


def test_a_sweep_covers_the_stops_out_and_back() -> None:
    state = ReviewState()
    poses = sweep_poses(state.hand, (1,), "theta2", 30)
    low, high = HAND.joint_limits[1]
    assert poses.shape == (60, 3, 4)
    assert poses[:, 1, 1].min() == pytest.approx(low) and poses[:, 1, 1].max() == pytest.approx(
        high
    )
    np.testing.assert_array_equal(
        poses[:, 0], np.broadcast_to(state.hand.inputs.q_array[0], (60, 4))
    )


def test_the_exported_scene_holds_the_hand_in_the_persons_toggles() -> None:
    state = ReviewState()
    page = scene_html(state.hand, None, {"show_transmission": False}, None)
    assert page.count("<title>") == 1 and "fingerviz review: the scene" in page
    assert "__VISER_EMBED_DATA__" in page and len(page) > 500_000


# -- the Grasp panel's closing in the exports -------------------------------------------------


def _close_finger_on(page, case: str, finger: int):
    """Choose a documented case and close one finger in the Grasp tab, as the person does."""
    panel = page.grasp_panel
    click(panel.cases, case)
    click(panel.close_finger, str(finger + 1))
    assert page.app.grasps.wait_idle(120.0)
    panel.stop_playing()
    result = page.app.state.grasp.result
    assert result is not None and result.fingers == (finger,)
    return result


def test_the_closing_exports_send_the_closing_the_grasp_panel_ran(page) -> None:
    """After "Close finger 1" on the ejection case, the Closing CSV is that closing, step by
    step (compared with the core's close_finger run here), and the Closing HTML plays it with
    the panel's colours (the intermediate phalanx ejected at the end)."""
    from app.colours import COLOUR_PULLS, grasp_state_colour
    from kinematics.grasp import GRASP_CASES

    sent = downloads(page)
    panel = page.review_panel
    _close_finger_on(page, "ejection", 0)
    case = GRASP_CASES["ejection"]
    core = close_finger(case.obj, 0, HAND, f10=case.f10, start=case.start)
    click(panel.export_data, "Closing CSV")
    panel._job.join(60)
    ((name, content),) = sent
    assert name.endswith(".csv") and "closing of the Grasp tab" in panel.export_message.content
    rows = list(csv_rows(content.decode()))[1:]
    assert {r[1] for r in rows} == {"1"}  # fingers 2 and 3 did not close
    assert len(rows) == len(core.q)
    forces = np.array([[float(v) for v in r[8:12]] for r in rows])
    np.testing.assert_allclose(forces, core.forces, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose([float(r[7]) for r in rows], core.actuator_force, rtol=1e-5,
                               atol=1e-9)  # fmt: skip
    frames = panel.closing()
    assert frames.count == len(core.q)
    assert frames.title.startswith("finger 1 closed on the cylinder")
    final = frames.colours(frames.count - 1)
    assert final[0][2] == COLOUR_PULLS  # ejected, as the panel shows it
    assert final[1] == [grasp_state_colour("free")] * 4  # finger 2 did not close
    sent.clear()
    click(panel.export_html, "Closing")
    panel._job.join(120)
    ((name, content),) = sent
    assert name.endswith(".html") and b"__VISER_EMBED_DATA__" in content
    assert b"fingerviz review: finger 1 closed on the cylinder" in content


def test_without_a_closing_the_exports_send_the_free_closing_and_say_so(page) -> None:
    sent = downloads(page)
    panel = page.review_panel
    click(panel.export_data, "Closing CSV")
    panel._job.join(60)
    assert len(sent) == 1 and "free closing" in panel.export_message.content
    rows = list(csv_rows(sent[0][1].decode()))[1:]
    assert {r[1] for r in rows} == {"1", "2", "3"}


def test_undo_reverts_a_change_of_the_grasp_settings(page) -> None:
    """The grasp's settings are part of the review: a case chosen in the Grasp tab is one
    change the activity line names, and Undo puts the settings before it back."""
    app = page.app
    before = app.state.grasp.settings
    click(page.grasp_panel.cases, "cylinder")
    assert app.state.grasp.settings == case_settings("cylinder")
    assert "grasp: the cylinder case" in page.activity.line.content
    click(page.activity.undo)
    assert app.state.grasp.settings == before
    assert page.grasp_panel.kind.value == "sphere"  # the panel shows the settings again


def test_a_mesh_at_the_upload_limit_saves_and_loads_back() -> None:
    """An uploaded mesh of nearly MAX_MESH_FACES triangles goes in a file well under
    MAX_BYTES and reads back the same (vertices exactly)."""
    import trimesh

    from app.grasp_state import MAX_MESH_FACES, with_object

    ball = trimesh.creation.uv_sphere(radius=15.0, count=[24, 22])
    assert MAX_MESH_FACES - 100 < len(ball.faces) <= MAX_MESH_FACES
    mesh = MeshData("ball.stl", np.asarray(ball.vertices), np.asarray(ball.faces))
    state = ReviewState()
    state.set_grasp(with_object(state.grasp.settings, kind="mesh", mesh=mesh))
    text = ReviewDocument.from_inputs(state.inputs()).to_json()
    size = len(text.encode())
    print(f"a review with a {len(ball.faces)}-triangle mesh: {size:,} bytes")
    assert size < MAX_BYTES / 3
    loaded = ReviewDocument.from_json(text).to_inputs(ReviewState().inputs())
    assert loaded.grasp == state.grasp.settings
    np.testing.assert_array_equal(loaded.grasp.object.mesh.vertices, mesh.vertices)

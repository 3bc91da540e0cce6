"""Every setter of the shared review state, driven with random valid and invalid values in a
random order (a hypothesis RuleBasedStateMachine), on a running app with its shared scene.

The contract (app/state.py's docstring): a setter either applies its change or raises the
documented refusal, ValueError (InputRefused for what a person typed) or TypeError (a value of
the wrong type), and then leaves the state exactly as it was (the same snapshot objects, no
listener told). After every step: the state is a valid snapshot (its inputs pass their own
checks, its views are the core's results for those inputs) and no scene node holds a
non-finite number (positions, orientations, colours, points, vertices, label texts).
"""

from __future__ import annotations

import math
import re
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from app.grasp_state import (
    GraspObjectSpec,
    GraspSettings,
    GraspView,
    default_grasp_settings,
    run_closing,
)
from app.hand_state import GRASP_CHOICES, JOINTS, PRESETS, HandInputs, compute_hand_view
from app.state import (
    COUPLED_PARAMETER_SETS,
    SOLVERS,
    CoupledFingerInputs,
    ReviewInputs,
    ReviewState,
    redesign,
)
from kinematics.grasp import GRASP_CASES
from kinematics.hand import GRASP_NAMES, HandParams
from kinematics.spherical_finger import SphericalFingerParams
from tests.conftest import free_port

DOCUMENTED = (ValueError, TypeError)  # InputRefused is a ValueError

#: Values of the wrong type or shape, anywhere.
JUNK = st.one_of(
    st.none(),
    st.text(max_size=6),
    st.just(""),
    st.just([]),
    st.just(()),
    st.just({}),
    st.lists(st.integers(), max_size=5),
    st.just(object()),
    st.just(b"\x00"),
    st.just(np.array([np.nan])),
    st.just(1j),
)
#: Numbers: ordinary, edge, huge, non-finite; plus number-likes (bools, numpy scalars, text).
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-10.0, 10.0),
    st.sampled_from([0.0, -0.0, 1e-320, 1e300, -1e300, 1e308, math.nan, math.inf, -math.inf]),
    st.integers(-(10**30), 10**30),
    st.booleans(),
    st.builds(np.float32, st.floats(width=32, allow_nan=True)),
    st.just("1.5"),
)
ANY = st.one_of(NUMBERS, JUNK)

_APP = None


def shared_app():
    """One app (a viser server and its shared scene) for every example."""
    global _APP
    if _APP is None:
        from app.server import FingervizApp

        _APP = FingervizApp(host="127.0.0.1", port=free_port())
    return _APP


@pytest.fixture(scope="module", autouse=True)
def _stop_app():
    yield
    global _APP
    if _APP is not None:
        _APP.stop()
        _APP = None


_NUMBER_TEXT = re.compile(r"\b(nan|inf|infinity)\b", re.IGNORECASE)


def _finite_everywhere(value, where: str) -> None:
    if isinstance(value, (bytes, bytearray, memoryview)):
        return  # mesh files (glb) are opaque data
    if isinstance(value, str):
        assert not _NUMBER_TEXT.search(value), f"{where}: text {value!r}"
        return
    if isinstance(value, (bool, np.bool_)) or value is None:
        return
    if isinstance(value, (int, float, np.number)):
        assert math.isfinite(float(value)), f"{where} = {value!r}"
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.all(np.isfinite(value)), f"{where}: non-finite array values"
        return
    if isinstance(value, (tuple, list)):
        for index, item in enumerate(value):
            _finite_everywhere(item, f"{where}[{index}]")
        return
    if hasattr(value, "__dict__"):
        for key, item in vars(value).items():
            _finite_everywhere(item, f"{where}.{key}")


def assert_scene_finite(app) -> int:
    handles = dict(app.server.scene._handle_from_node_name)
    for name, handle in handles.items():
        impl = handle._impl
        _finite_everywhere(impl.position, f"{name}.position")
        _finite_everywhere(impl.wxyz, f"{name}.wxyz")
        _finite_everywhere(vars(impl.props), f"{name}.props")
    return len(handles)


def assert_valid_snapshot(state: ReviewState) -> None:
    hand = state.hand
    inputs = hand.inputs
    assert isinstance(inputs, HandInputs)
    HandInputs(params=inputs.params, q=inputs.q, f10=inputs.f10, preset=inputs.preset)
    assert isinstance(inputs.f10, float) and math.isfinite(inputs.f10) and inputs.f10 > 0
    assert inputs.preset in PRESETS
    assert all(type(v) is float for row in inputs.q for v in row)
    assert hand.design_data.params == inputs.params
    again = compute_hand_view(inputs)
    assert again.statuses == hand.statuses
    np.testing.assert_array_equal(again.pose.fingertips, hand.pose.fingertips)
    coupled = state.coupled.inputs
    assert isinstance(coupled, CoupledFingerInputs)
    CoupledFingerInputs(**{f.name: getattr(coupled, f.name) for f in fields(coupled)})
    assert type(coupled.compare) is bool and type(coupled.dphi) is float
    assert all(type(v) is float for v in coupled.target_mm)
    assert coupled.parameter_set in COUPLED_PARAMETER_SETS and coupled.solver in SOLVERS
    grasp = state.grasp
    assert isinstance(grasp, GraspView) and isinstance(grasp.settings, GraspSettings)
    settings = grasp.settings
    assert GraspSettings.from_dict(settings.to_dict()) == settings  # passes its own checks
    assert type(settings.f10) is float and type(settings.mu) is float
    assert type(settings.steps) is int
    assert all(type(v) is float for v in settings.object.centre_mm)
    assert grasp.result is None or grasp.result.settings == settings


def _design_changes() -> st.SearchStrategy:
    names = [f.name for f in fields(SphericalFingerParams)]
    valid = st.fixed_dictionaries(
        {},
        optional={
            "l2": st.floats(30.0, 55.0),
            "l3": st.floats(25.0, 50.0),
            "k4": st.floats(5.0, 30.0),
            "rssr_assembly": st.sampled_from(["open", "crossed"]),
            "p8_side": st.sampled_from(["dorsal", "palmar"]),
        },
    )
    wild = st.dictionaries(st.sampled_from([*names, "nonsense"]), ANY, max_size=3)
    return st.one_of(valid, wild)


_RESULT = None


def one_finger_closing():
    """A real closing of finger 1 on the default grasp object with the default hand (computed
    once): a result the state takes when its settings and hand are in use, else drops."""
    global _RESULT
    if _RESULT is None:
        _RESULT = run_closing(default_grasp_settings(), HandParams(), fingers=(0,))
    return _RESULT


def _grasp_settings() -> st.SearchStrategy:
    """Keyword arguments of a GraspSettings (valid ones and wild ones)."""
    centre = st.one_of(
        st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(-20, 160)),
        st.lists(NUMBERS, min_size=3, max_size=3),
        JUNK,
    )
    obj = st.fixed_dictionaries(
        {"kind": st.one_of(st.sampled_from(["sphere", "cylinder", "box", "mesh"]), JUNK)},
        optional={
            "centre_mm": centre,
            "sphere_radius_mm": st.one_of(st.floats(1.0, 40.0), ANY),
            "cylinder_radius_mm": st.one_of(st.floats(1.0, 20.0), ANY),
            "cylinder_half_length_mm": st.one_of(st.floats(5.0, 80.0), ANY),
            "cylinder_axis": st.one_of(st.sampled_from(["x", "y", "z"]), JUNK),
            "box_half_extents_mm": st.one_of(
                st.tuples(st.floats(2, 30), st.floats(2, 30), st.floats(2, 30)), JUNK
            ),
            "mesh_unit": st.one_of(st.sampled_from(["mm", "cm", "m", "in"]), JUNK),
        },
    )
    return st.fixed_dictionaries(
        {"object": obj},
        optional={
            "start": st.one_of(st.sampled_from(GRASP_NAMES), JUNK),
            "f10": st.one_of(st.floats(0.01, 5.0), ANY),
            "mu": st.one_of(st.floats(0.0, 1.5), ANY),
            "steps": st.one_of(st.integers(10, 400), ANY),
            "case": st.one_of(st.sampled_from(["custom", *GRASP_CASES]), JUNK),
        },
    )


class StateMachine(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.app = shared_app()
        self.state: ReviewState = self.app.state
        defaults = ReviewState()
        self.state.restore(defaults.inputs())
        self.state.set_grasp(default_grasp_settings())
        self.notified = 0
        if not getattr(self.state, "_fuzz_counter", False):
            self.state.subscribe(lambda _s, _p: setattr(self, "notified", self.notified + 1))
            self.state._fuzz_counter = True  # type: ignore[attr-defined]
        self.app._fuzz_machine = self  # the listener above counts for the current machine
        # nodes per kind of state (the grasp object's kind, a closing shown or not): the same
        # kind of state always has the same number of scene nodes (none leak)
        self.nodes = {self._scene_kind(): assert_scene_finite(self.app)}
        self.seen: list[ReviewInputs] = [self.state.inputs()]  # snapshots to restore

    def _scene_kind(self) -> tuple:
        grasp = self.state.grasp
        return (
            type(grasp.settings.object).__name__ if hasattr(grasp.settings, "object") else None,
            grasp.result is not None,
        )

    def _call(self, setter, *args, **kwargs) -> None:
        """Run a setter; a refusal must be documented and change nothing."""
        hand, coupled, grasp = self.state.hand, self.state.coupled, self.state.grasp
        machine = self.app._fuzz_machine
        before = machine.notified
        changes = len(self.state.history.changes)
        try:
            setter(*args, **kwargs)
        except DOCUMENTED:
            assert self.state.hand is hand and self.state.coupled is coupled
            assert self.state.grasp is grasp
            assert machine.notified == before, "a refused input told the listeners"
            assert len(self.state.history.changes) == changes, "a refused input was recorded"
        # any other exception escapes and fails the test
        if self.state.inputs() != self.seen[-1]:
            self.seen.append(self.state.inputs())

    @rule(joint=st.one_of(st.sampled_from(JOINTS), JUNK), value=ANY,
          fingers=st.one_of(st.sampled_from([(0,), (1,), (2,), (0, 1, 2), (0, 2)]),
                            st.just(()), st.just((3,)), st.just((-1,)), st.just((0.0,)),
                            st.just((True,)), JUNK))  # fmt: skip
    def set_joint(self, joint, value, fingers) -> None:
        self._call(self.state.set_joint, joint, value, fingers)

    @rule(joint=st.sampled_from(JOINTS), fraction=st.floats(0.0, 1.0),
          finger=st.sampled_from([(0,), (1,), (2,), (0, 1, 2)]))  # fmt: skip
    def set_joint_in_range(self, joint, fraction, finger) -> None:
        low, high = self.state.hand.design_data.slider_ranges[joint]
        self._call(self.state.set_joint, joint, low + fraction * (high - low), finger)

    @rule(q=st.one_of(
        st.lists(st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4), min_size=3, max_size=3),
        st.lists(st.lists(NUMBERS, min_size=4, max_size=4), min_size=3, max_size=3),
        st.lists(st.lists(st.floats(-3.0, 3.0), min_size=0, max_size=5), max_size=4),
        JUNK), preset=st.one_of(st.sampled_from(PRESETS), JUNK))  # fmt: skip
    def set_pose(self, q, preset) -> None:
        self._call(self.state.set_pose, q, preset)

    @rule(f10=st.one_of(ANY, st.floats(0.01, 1000.0)))
    def set_f10(self, f10) -> None:
        self._call(self.state.set_f10, f10)

    @rule(name=st.one_of(st.sampled_from(GRASP_CHOICES), JUNK))
    def apply_grasp(self, name) -> None:
        self._call(self.state.apply_grasp, name)

    @rule()
    def reset_hand(self) -> None:
        self._call(self.state.reset_hand)

    @rule(changes=_design_changes())
    def set_design(self, changes) -> None:
        def redesign_and_set() -> None:
            self.state.set_design(redesign(self.state.hand.inputs.design, **changes))

        self._call(redesign_and_set)

    @rule(design=JUNK)
    def set_design_junk(self, design) -> None:
        self._call(self.state.set_design, design)

    @rule(changes=_design_changes(), what=st.one_of(st.text(max_size=8), ANY))
    def load_design(self, changes, what) -> None:
        def redesign_and_load() -> None:
            self.state.load_design(redesign(self.state.hand.inputs.design, **changes), what)

        self._call(redesign_and_load)

    @rule(design=JUNK)
    def load_design_junk(self, design) -> None:
        self._call(self.state.load_design, design, "junk")

    @rule()
    def undo(self) -> None:
        self._call(self.state.undo)

    @rule(changes=st.dictionaries(
        st.sampled_from(["parameter_set", "target_mm", "solver", "dphi", "compare", "bogus"]),
        st.one_of(ANY, st.sampled_from(["table_i", "table_ii", "exact", "paper"]),
                  st.lists(NUMBERS, min_size=3, max_size=3),
                  st.tuples(st.floats(-120, 120), st.floats(-120, 120), st.floats(-120, 120)),
                  st.floats(0.001, 0.5), st.booleans()),
        max_size=3))  # fmt: skip
    def set_coupled(self, changes) -> None:
        self._call(self.state.set_coupled, **changes)

    @rule(finger=st.one_of(st.sampled_from([0, 1, 2]), ANY),
          goal=st.one_of(st.tuples(st.floats(-150, 150), st.floats(-150, 150),
                                     st.floats(-50, 250)),
                           st.lists(NUMBERS, max_size=4), JUNK))  # fmt: skip
    def solve_target(self, finger, goal) -> None:
        self._call(self.state.solve_target, finger, goal)

    @rule(index=st.integers(0, 10**6))
    def restore_seen(self, index) -> None:
        """A snapshot the state held earlier (what Undo and a loaded review put back)."""
        self._call(self.state.restore, self.seen[index % len(self.seen)])

    @rule(hand=JUNK)
    def restore_junk(self, hand) -> None:
        self._call(self.state.restore, hand)

    @rule(kwargs=_grasp_settings())
    def set_grasp(self, kwargs) -> None:
        def build_and_set() -> None:
            values = dict(kwargs)
            values["object"] = GraspObjectSpec(**values["object"])
            self.state.set_grasp(GraspSettings(**values))

        self._call(build_and_set)

    @rule(settings=JUNK)
    def set_grasp_junk(self, settings) -> None:
        self._call(self.state.set_grasp, settings)

    @rule(name=st.one_of(st.sampled_from(tuple(GRASP_CASES)), JUNK))
    def apply_grasp_case(self, name) -> None:
        self._call(self.state.apply_grasp_case, name)

    @rule(real=st.booleans(), junk=JUNK)
    def set_grasp_result(self, real, junk) -> None:
        self._call(self.state.set_grasp_result, one_finger_closing() if real else junk)

    @invariant()
    def valid_snapshot_and_finite_scene(self) -> None:
        assert_valid_snapshot(self.state)
        self.app.flush_pages()
        count = assert_scene_finite(self.app)
        assert self.nodes.setdefault(self._scene_kind(), count) == count, (
            self._scene_kind(),
            self.nodes,
        )


#: 40 random programs of up to 15 steps each (up to 600 setter calls, each followed by the
#: invariants): 27 s measured on this project's shared 2-core machine when nothing fails (a
#: failure adds hypothesis's shrinking). Raise max_examples here to search harder locally.
StateMachine.TestCase.settings = settings(
    max_examples=40,
    stateful_step_count=15,
    deadline=None,
    derandomize=True,  # CI replays the same 40 runs (random ones found the overflows fixed here)
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
test_review_state_setters = StateMachine.TestCase


# -- the inputs the machine found, kept as plain tests ---------------------------------------


@pytest.mark.parametrize(
    ("setter", "args", "kwargs", "error"),
    [
        ("solve_target", (np.float32(0.0), []), {}, TypeError),  # a float finger
        ("solve_target", (0, []), {}, ValueError),  # an empty target
        ("solve_target", (0, ["1", "2", "3"]), {}, TypeError),  # text for numbers
        ("set_pose", ([[0.0] * 4] * 3, None), {}, TypeError),  # no preset
        ("set_pose", ([[0.0] * 4] * 3, "bogus"), {}, ValueError),  # an unknown preset
        ("set_pose", ([["0"] * 4] * 3,), {}, TypeError),  # text for angles
        ("set_coupled", (), {"compare": "1.5"}, TypeError),  # text for a flag
        ("set_coupled", (), {"dphi": True}, TypeError),  # a bool for a number
        ("set_coupled", (), {"target_mm": ("1", "2", "3")}, TypeError),
        ("set_f10", ("1.5",), {}, TypeError),
        ("set_joint", ("theta2", "0.1", (0,)), {}, TypeError),
        ("set_joint", ("theta2", 0.1, (0.0,)), {}, TypeError),  # a float finger
        ("set_grasp_result", (None,), {}, TypeError),
    ],
)
def test_a_refused_input_changes_nothing(setter, args, kwargs, error) -> None:
    state = ReviewState()
    hand, coupled, grasp = state.hand, state.coupled, state.grasp
    with pytest.raises(error):
        getattr(state, setter)(*args, **kwargs)
    assert state.hand is hand and state.coupled is coupled and state.grasp is grasp
    assert state.history.changes == []


def test_numpy_numbers_are_stored_as_python_numbers() -> None:
    state = ReviewState()
    state.set_coupled(
        dphi=np.float32(0.25), compare=np.bool_(True), target_mm=np.array([-8, 0, 100])
    )
    inputs = state.coupled.inputs
    assert type(inputs.dphi) is float and inputs.dphi == 0.25
    assert inputs.compare is True
    assert inputs.target_mm == (-8.0, 0.0, 100.0) and type(inputs.target_mm[0]) is float
    state.set_f10(np.int64(3))
    assert state.hand.inputs.f10 == 3.0 and type(state.hand.inputs.f10) is float
    state.set_pose(np.asarray(state.hand.inputs.q, dtype=np.float32), "custom")
    assert all(type(v) is float for row in state.hand.inputs.q for v in row)

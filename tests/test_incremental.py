"""One slider change re-evaluates only the fingers it moved: the results must be those of a
full evaluation (pose, forces, interference, statuses), at every kind of pose (valid, past a
stop, interfering, unassembled, near singular), and the incremental entry points refuse
misuse."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.hand_state import _pose_tuple, compute_hand_view, default_hand_inputs
from kinematics.hand import HandParams, grasp_configuration, hand_pose, hand_pose_update
from kinematics.interference import pose_interference


def assert_same(a: object, b: object, path: str = "") -> None:
    """Field by field, arrays bit for bit (NaN where NaN), text and scalars equal."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for item in dataclasses.fields(a):
            assert_same(getattr(a, item.name), getattr(b, item.name), f"{path}.{item.name}")
    elif isinstance(a, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        assert x.shape == y.shape, path
        if x.dtype.kind in "fc":
            assert np.array_equal(x, y, equal_nan=True), (path, x, y)
        else:
            assert x.tolist() == y.tolist(), (path, x, y)
    elif isinstance(a, tuple) and a and dataclasses.is_dataclass(a[0]):
        assert len(a) == len(b), path
        for x, y in zip(a, b, strict=True):
            assert_same(x, y, path + "[]")
    else:
        assert a == b, (path, a, b)


#: A walk of postures: each step moves one or two joints of one or two fingers, from small
#: steps (a drag) to large ones (past stops, into other fingers and the palm, unassembled).
steps = st.lists(
    st.tuples(
        st.lists(st.integers(0, 2), min_size=1, max_size=2, unique=True),
        st.integers(0, 3),
        st.floats(-1.2, 1.2, allow_nan=False),
    ),
    min_size=1,
    max_size=12,
)


@settings(max_examples=40, deadline=None)
@given(steps)
def test_incremental_view_is_the_full_view(walk):
    inputs = default_hand_inputs()
    view = compute_hand_view(inputs)
    for fingers, joint, delta in walk:
        q = inputs.q_array.copy()
        q[fingers, joint] += delta
        inputs = replace(inputs, q=_pose_tuple(q), preset="custom")
        full = compute_hand_view(inputs, view.design_data)
        fast = compute_hand_view(inputs, view.design_data, previous=view)
        for name in ("pose", "forces", "interference"):
            assert_same(getattr(full, name), getattr(fast, name), name)
        assert (full.statuses, full.reasons, full.colliding) == (
            fast.statuses,
            fast.reasons,
            fast.colliding,
        )
        view = fast


def test_the_walks_reach_every_status():
    """The property above is exercised where it matters: the random walk of a fixed seed
    passes through poses of every status the view gives (else its equality proves little)."""
    rng = np.random.default_rng(7)
    inputs = default_hand_inputs()
    view = compute_hand_view(inputs)
    seen = set()
    for _ in range(400):
        q = inputs.q_array.copy()
        q[int(rng.integers(3)), int(rng.integers(4))] += rng.normal(0.0, 0.6)
        inputs = replace(inputs, q=_pose_tuple(q), preset="custom")
        fast = compute_hand_view(inputs, view.design_data, previous=view)
        full = compute_hand_view(inputs, view.design_data)
        assert (fast.statuses, fast.reasons) == (full.statuses, full.reasons)
        assert_same(full.interference, fast.interference)
        seen |= set(fast.statuses)
        view = fast
    assert {"ok", "interference", "outside_joint_limits", "cannot_assemble"} <= seen


def test_a_change_of_f10_or_design_is_evaluated_in_full():
    inputs = default_hand_inputs()
    view = compute_hand_view(inputs)
    stronger = replace(inputs, f10=3.0)
    fast = compute_hand_view(stronger, view.design_data, previous=view)
    np.testing.assert_allclose(np.asarray(fast.forces.f), 3.0 * np.asarray(view.forces.f))
    assert_same(fast.forces, compute_hand_view(stronger).forces)


def test_hand_pose_update_equals_hand_pose_and_refuses_misuse():
    params = HandParams()
    q = np.array(grasp_configuration("spherical", params))
    before = hand_pose(q, params)
    q[2, 2] += 0.4
    assert_same(hand_pose_update(before, q, params, [2]), hand_pose(q, params))
    with pytest.raises(TypeError, match="previous must be a HandPose"):
        hand_pose_update(q, q, params, [0])
    with pytest.raises(ValueError, match="finger"):
        hand_pose_update(before, q, params, [3])
    with pytest.raises(ValueError, match="one posture"):
        hand_pose_update(hand_pose(np.stack([q, q]), params), q, params, [0])


def test_pose_interference_update_refuses_misuse():
    params = HandParams()
    q = np.array(grasp_configuration("neutral", params))
    pose = hand_pose(q, params)
    previous = pose_interference(pose, params)
    with pytest.raises(ValueError, match="changed"):
        pose_interference(pose, params, previous=previous)
    with pytest.raises(ValueError, match="only with previous"):
        pose_interference(pose, params, changed=(0,))
    with pytest.raises(ValueError, match="changed must be some of"):
        pose_interference(pose, params, previous=previous, changed=(5,))
    with pytest.raises(TypeError, match="InterferenceResult"):
        pose_interference(pose, params, previous=pose, changed=(0,))
    batch = hand_pose(np.stack([q, q]), params)
    with pytest.raises(ValueError, match="one posture"):
        pose_interference(batch, params, previous=previous, changed=(0,))

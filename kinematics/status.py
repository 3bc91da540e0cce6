"""Status codes shared by every result in the core (the 'physically infeasible' channel).

A result never carries NaN with an ``ok`` status: where a request cannot be met, the result's
``status`` says which of these applies and its ``reason`` says why, in words a user can act on.
The codes are plain strings (``Status.OK == "ok"``), so batched results can hold them in numpy
string arrays and compare them with ``==``.
"""

from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """Why a computation did or did not produce a usable answer."""

    OK = "ok"
    #: the target lies outside the set of points the chain can reach at all.
    UNREACHABLE = "unreachable"
    #: the chain could reach the target, but only with a joint outside its limits.
    OUTSIDE_JOINT_LIMITS = "outside_joint_limits"
    #: an iterative method stopped without meeting its stop test.
    NOT_CONVERGED = "not_converged"
    #: the pose is at (or numerically too close to) a singularity of J, T or a sub-loop.
    SINGULAR = "singular"
    #: the pose is regular, but so close to a singularity (a dead point, the actuator's dead
    #: centre, a force amplified beyond a documented bound) that its numbers are not reliable.
    NEAR_SINGULAR = "near_singular"
    #: a closed loop of the mechanism cannot be assembled at this pose.
    CANNOT_ASSEMBLE = "cannot_assemble"
    #: the pose assembles, but two links (or a link and the palm) occupy the same space: the
    #: pose is physically impossible (``kinematics.interference``).
    INTERFERENCE = "interference"

    def __str__(self) -> str:  # "ok", not "Status.OK"
        return self.value

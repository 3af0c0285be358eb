"""The checks of lesson 3-architectures can fail.

Each test breaks one thing the physics relies on, the way a plausible bug would (a Jacobian
of the wrong sign, a sampled model discretised by Euler, a belief that leaks into the true
scene, a transpose for a pseudo-inverse, a screw without its moment, ...), and asserts that
the check FAILS and names the sub-claim that breaks.
"""

from __future__ import annotations

import functools

import numpy as np

from app.control import ibvs
from app.control.endpoint import Endpoint
from app.core.features import StackedJacobian
from app.robot.joint_servo import JointPlant, ZohStep
from app.sim import architectures
from lessons.s3_architectures import LESSON

ARCHITECTURES = LESSON


# --- 3-architectures -------------------------------------------------------------------------


def test_look_and_move_fails_with_the_point_motion_jacobian(check_fails, monkeypatch) -> None:
    """Eq (47)'s Jacobian (a point moving before a still camera) used for a moving camera:
    the law's screw has the wrong sign and the dots run out of the image."""
    monkeypatch.setattr(ibvs, "StackedJacobian", functools.partial(StackedJacobian, sign=1.0))
    check_fails(ARCHITECTURES, "look-and-move-vs-direct", "look-and-move-converges")


def test_direct_fails_when_the_image_velocity_has_the_wrong_sign(check_fails, monkeypatch) -> None:
    """The velocity the direct law damps, ``v_hat = J^+ (f_k - f_{k-1}) / T``, taken with the
    point-motion sign: the velocity feedback pushes instead of damping, and the loop that a
    lower gain made stable diverges."""
    seen = architectures.ImageTask.rate_screw

    def wrong_sign(self, measured, previous, period):
        return -seen(self, measured, previous, period)

    monkeypatch.setattr(architectures.ImageTask, "rate_screw", wrong_sign)
    check_fails(ARCHITECTURES, "direct-stable-but-slower", "direct-converges")


def test_the_rate_bound_fails_when_the_model_is_discretised_by_euler(
    check_fails, monkeypatch
) -> None:
    """The direct loop's sampled model stepped by forward Euler (the position advances by
    ``T q'`` only; the held torque's ``T^2 / 2`` share is lost) instead of the exact
    zero-order hold: its bound T* is half the true one, and the loop it calls unstable
    converges."""

    def euler(x):
        return np.ones_like(x), np.zeros_like(x)

    monkeypatch.setattr(architectures, "phi_functions", euler)
    check_fails(ARCHITECTURES, "direct-camera-rate-bound", "fails-above-bound")


def test_ecl_fails_when_it_falls_back_on_the_kinematics(check_fails, monkeypatch) -> None:
    """An ECL task that does not really look at the tool (P from the kinematics, as EOL does)
    ends off target by the calibration error, like EOL."""
    estimate = architectures.PointTask.estimate

    def tool_not_seen(self, seen, features):
        if self.endpoint != Endpoint.ECL:
            return estimate(self, seen, features)
        self.endpoint = Endpoint.EOL
        try:
            return estimate(self, seen, features)
        finally:
            self.endpoint = Endpoint.ECL

    monkeypatch.setattr(architectures.PointTask, "estimate", tool_not_seen)
    check_fails(ARCHITECTURES, "eol-grows-ecl-zero", "ecl-end-mm")


def test_the_joint_step_fails_when_the_plant_is_stepped_by_euler(check_fails, monkeypatch) -> None:
    """The joints integrated by forward Euler instead of the exact zero-order hold: the
    simulated step overshoots more than the second-order formula says."""

    def euler(self, h):
        return ZohStep(
            h=float(h),
            decay=1.0 - self.damping * h / self.inertia,
            vel_per_torque=h / self.inertia,
            pos_per_vel=np.full(self.n, float(h)),
            pos_per_torque=np.zeros(self.n),
        )

    monkeypatch.setattr(JointPlant, "discretise", euler)
    check_fails(
        ARCHITECTURES,
        "joint-servo-second-order",
        "overshoot-vs-formula-pct",
        "low-damping-vs-sampled-pct",
    )

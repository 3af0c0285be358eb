"""The checks of lessons 3-architectures, 4a-point-to-point and 4a-point-to-line can fail.

Each test breaks one thing the physics relies on, the way a plausible bug would (a Jacobian
of the wrong sign, a sampled model discretised by Euler, a belief that leaks into the true
scene, a transpose for a pseudo-inverse, a screw without its moment, ...), and asserts that
the check FAILS and names the sub-claim that breaks.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from app.control import ibvs
from app.control import pbvs_point as pp
from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.features import StackedJacobian
from app.course.lesson import get_lesson
from app.course.runs import station
from app.course.runs.point_to_point import CameraMount, PointToPoint
from app.robot.joint_servo import JointPlant, ZohStep
from app.sim import architectures

ARCHITECTURES = get_lesson("3-architectures")
POINT_TO_POINT = get_lesson("4a-point-to-point")
POINT_TO_LINE = get_lesson("4a-point-to-line")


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

    def wrong_sign(self, sense, previous, period):
        return -seen(self, sense, previous, period)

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
    sense = architectures.PointTask.sense

    def tool_not_seen(self, arm):
        if self.endpoint != Endpoint.ECL:
            return sense(self, arm)
        self.endpoint = Endpoint.EOL
        try:
            return sense(self, arm)
        finally:
            self.endpoint = Endpoint.ECL

    monkeypatch.setattr(architectures.PointTask, "sense", tool_not_seen)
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


# --- 4a-point-to-point -----------------------------------------------------------------------


def test_eol_does_not_grow_when_the_calibration_error_is_lost(check_fails, monkeypatch) -> None:
    """The camera-pose error never reaches what the controller believes (the estimate is the
    true pose): EOL ends on S whatever the error, instead of off by it."""
    monkeypatch.setattr(station, "hand_eye_estimate", lambda T, mm, deg: np.array(T, float))
    check_fails(POINT_TO_POINT, "fixed-eol-grows-with-camera-error", "eol-growth-mm")


def test_eye_in_hand_eol_fails_when_the_belief_moves_the_camera(check_fails, monkeypatch) -> None:
    """The hand camera placed in the true scene through the *believed* kinematics (the belief
    leaks into the world): eq (23)'s end point then moves with the kinematic error."""
    true_pose = PointToPoint.T_world_cam

    def believed_pose(self):
        if self.kind[0] == CameraMount.EYE_IN_HAND:
            return self.arm.T_world_ee_believed() @ self.arm.T_ee_cam
        return true_pose(self)

    monkeypatch.setattr(PointToPoint, "T_world_cam", believed_pose)
    check_fails(POINT_TO_POINT, "eye-in-hand-eol-ignores-kinematics", "spread-hand-eye-0mm")


def test_ecl_fails_when_the_tool_is_drawn_from_the_model(check_fails, monkeypatch) -> None:
    """The camera's measurement of P made from the robot model (``x_e_hat(^eP)``) instead of
    the true fingertip: ECL then inherits the kinematic error."""
    measured = PointToPoint.measured

    def tool_from_model(self):
        S_cam, _ = measured(self)
        T_cam_world = geo.inverse(self.T_world_cam())
        return S_cam, geo.transform_points(T_cam_world, self.tool_believed()[None])[0]

    monkeypatch.setattr(PointToPoint, "measured", tool_from_model)
    check_fails(POINT_TO_POINT, "ecl-zero-under-both", "ecl-end-mm")


def test_the_full_screw_fails_with_a_transpose_for_the_inverse(check_fails, monkeypatch) -> None:
    """``A(P)^T`` where eq (27) needs the right inverse ``A(P)^+ = A^T (A A^T)^-1``: P no longer
    moves with ``u3``, and its error no longer shrinks by ``1 - kT`` per sample."""
    monkeypatch.setattr(pp, "A_plus", lambda P: geo.A_of_point(np.asarray(P, float)).T)
    check_fails(POINT_TO_POINT, "error-decays-exponentially", "per-sample-ratio-full-screw")


# --- 4a-point-to-line ------------------------------------------------------------------------


def test_the_line_rate_fails_when_e_pl_loses_its_degree(check_fails, monkeypatch) -> None:
    """E_pl (29) written with the unit direction of the line: the perpendicular itself, not
    |S2 - S1|^2 times it, so the distance decays at k instead of k |S2 - S1|^2."""

    def e_pl_unit(P, S1, S2):
        d = np.asarray(S2, float) - np.asarray(S1, float)
        d /= np.linalg.norm(d)
        return np.cross(d, np.cross(np.asarray(P, float) - S1, d))

    monkeypatch.setattr(pp, "E_pl", e_pl_unit)
    check_fails(POINT_TO_LINE, "converges-to-the-line", "per-sample-ratio-one-point")


def test_the_rod_lands_reversed_when_the_rotation_has_the_wrong_sign(
    check_fails, monkeypatch
) -> None:
    """Omega = +k1 k instead of (30)'s -k1 k turns the rod away from the line's direction: it
    ends on the line the other way round (the anti-parallel equilibrium), 180 deg off."""
    omega = pp.omega_ppl
    monkeypatch.setattr(pp, "omega_ppl", lambda k1, *points: -omega(k1, *points))
    check_fails(POINT_TO_LINE, "converges-to-the-line", "rod-angle-deg")


def test_the_spin_is_not_free_without_its_moment(check_fails, monkeypatch) -> None:
    """The turn about the line written as ``[0; a]``, a turn about an axis through the base
    origin (the moment ``-a x P1`` of eq 12 forgotten): it drags the rod off the line."""
    free = pp.free_screws_line

    def spin_about_the_origin(*args):
        slide, spin = free(*args)
        return slide, np.concatenate([np.zeros(3), spin[3:]])

    monkeypatch.setattr(pp, "free_screws_line", spin_about_the_origin)
    check_fails(POINT_TO_LINE, "free-motions-stay-free", "history-gap", "distance-on-line-mm")


@pytest.mark.parametrize(
    ("lesson", "names"),
    [
        (
            ARCHITECTURES,
            {
                "look-and-move-vs-direct",
                "direct-stable-but-slower",
                "direct-camera-rate-bound",
                "eol-grows-ecl-zero",
                "joint-servo-second-order",
            },
        ),
        (
            POINT_TO_POINT,
            {
                "fixed-eol-grows-with-camera-error",
                "eye-in-hand-eol-ignores-kinematics",
                "ecl-zero-under-both",
                "error-decays-exponentially",
            },
        ),
        (POINT_TO_LINE, {"converges-to-the-line", "free-motions-stay-free"}),
    ],
    ids=["3-architectures", "4a-point-to-point", "4a-point-to-line"],
)
def test_every_check_has_a_failure_test_here(lesson, names) -> None:
    assert {c.name for c in lesson.checks} == names

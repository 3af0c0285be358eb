"""The checks of lessons 4a-point-to-point and 4a-point-to-line can fail.

Each test breaks one thing the physics relies on, the way a plausible bug would (a Jacobian
of the wrong sign, a sampled model discretised by Euler, a belief that leaks into the true
scene, a transpose for a pseudo-inverse, a screw without its moment, ...), and asserts that
the check FAILS and names the sub-claim that breaks.
"""

from __future__ import annotations

import numpy as np

from app.control import pbvs_point as pp
from app.core import geometry as geo
from app.course.lesson import get_lesson
from app.sim.stages import station
from app.sim.stages.station import CameraMount, StationCamera

POINT_TO_POINT = get_lesson("4a-point-to-point")
POINT_TO_LINE = get_lesson("4a-point-to-line")


# --- 4a-point-to-point -----------------------------------------------------------------------


def test_eol_does_not_grow_when_the_calibration_error_is_lost(check_fails, monkeypatch) -> None:
    """The camera-pose error never reaches what the controller believes (the estimate is the
    true pose): EOL ends on S whatever the error, instead of off by it."""
    monkeypatch.setattr(station, "hand_eye_estimate", lambda T, mm, deg: np.array(T, float))
    check_fails(POINT_TO_POINT, "fixed-eol-grows-with-camera-error", "eol-growth-mm")


def test_eye_in_hand_eol_fails_when_the_belief_moves_the_camera(check_fails, monkeypatch) -> None:
    """The hand camera placed in the true scene through the *believed* kinematics (the belief
    leaks into the world): eq (23)'s end point then moves with the kinematic error."""
    true_pose = StationCamera.T_world_cam

    def believed_pose(self, world):
        if self.mount == CameraMount.EYE_IN_HAND:
            return world.arm.T_world_ee_believed() @ world.arm.T_ee_cam
        return true_pose(self, world)

    monkeypatch.setattr(StationCamera, "T_world_cam", believed_pose)
    check_fails(POINT_TO_POINT, "eye-in-hand-eol-ignores-kinematics", "spread-hand-eye-0mm")


def test_ecl_fails_when_the_tool_is_drawn_from_the_model(check_fails, monkeypatch) -> None:
    """The camera's measurement of P made from the robot model (``x_e_hat(^eP)``) instead of
    the true fingertip: ECL then inherits the kinematic error."""
    measured = StationCamera.measure

    def tool_from_model(self, world):
        S_cam, _ = measured(self, world)
        T_cam_world = geo.inverse(self.T_world_cam(world))
        P_believed = geo.transform_points(world.arm.T_world_ee_believed(), world.P_ee)
        return S_cam, geo.transform_points(T_cam_world, P_believed)

    monkeypatch.setattr(StationCamera, "measure", tool_from_model)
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

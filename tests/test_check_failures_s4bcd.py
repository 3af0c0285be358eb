"""The checks of lessons 4b, 4c and 4d can fail: each is fed a plausible bug in the physics it
relies on and must fail, naming the sub-claim that breaks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import app.course.runs.pbvs as pbvs_run
import app.estimation.ekf as ekf_module
import app.estimation.plate_pipeline as plate_pipeline
import app.estimation.plate_tradeoff as plate_tradeoff
import app.estimation.stereo as stereo_module
import lessons.s4d_calibration_sensitivity as lesson4d
from app.control import pbvs_pose
from app.core.camera import Intrinsics
from app.course.lesson import get_lesson
from app.world.stereo_rig import RigCamera

LESSON_4B = get_lesson("4b-pose-based")
LESSON_4C = get_lesson("4c-estimation")
LESSON_4D = get_lesson("4d-calibration-sensitivity")


# --- 4b: pose-based servoing ------------------------------------------------------------------
def test_straight_path_fails_with_the_translation_in_the_goals_frame(monkeypatch, check_fails):
    """(34) in e coordinates is ``eT = k2 t``, t the goal's origin in e. Taken in e*'s frame
    (``k2 R^T t``) the origin no longer heads straight for the goal: the path curves."""

    def translation_in_e_star(E, k1, k2):
        err = pbvs_pose.decompose(E)
        return np.concatenate([k2 * (E[:3, :3].T @ err.translation), k1 * err.theta_k])

    monkeypatch.setattr(pbvs_pose, "law_ee", translation_in_e_star)
    check_fails(LESSON_4B, "straight-3d-path", "pbvs-path-off-chord-mm")


def test_panda_fails_with_the_jacobian_in_the_wrong_frame(monkeypatch, check_fails):
    """The classic pinocchio slip: the hand's Jacobian in LOCAL_WORLD_ALIGNED (base axes at the
    hand's origin) where the screw is in the hand's own axes (LOCAL): the arm turns the wrong
    way and the target leaves the view."""
    jacobian = pin.computeFrameJacobian

    def world_aligned(model, data, q, frame_id, reference):
        return jacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)

    monkeypatch.setattr(pin, "computeFrameJacobian", world_aligned)
    check_fails(LESSON_4B, "panda-converges", "converged", "final-error-mm")


def test_leaving_the_image_goes_unseen_with_an_unbounded_sensor(monkeypatch, check_fails):
    """A camera whose field-of-view test is dropped (every pixel "in the image"): the pose is
    still estimated from points off the sensor and PBVS converges as if it could see them."""
    monkeypatch.setattr(Intrinsics, "in_image", lambda self, px: np.ones(np.shape(px)[:-1], bool))
    check_fails(LESSON_4B, "leaves-the-image", "pbvs-leaves-image")


def test_ecl_keeps_a_residual_when_the_observed_hand_is_not_inverted(monkeypatch, check_fails):
    """ECL's (32) is ``(c_x_e)^-1 o c_x_t o t_x_e*``; with ``c_x_e`` not inverted the error is
    not the goal's pose in e and the run never reaches the goal."""
    monkeypatch.setattr(
        pbvs_pose,
        "pose_error_ecl",
        lambda T_cam_ee, T_cam_target, star: T_cam_ee @ T_cam_target @ star,
    )
    check_fails(LESSON_4B, "eol-grows-ecl-zero", "ecl-mm")


# --- 4c: estimation -----------------------------------------------------------------------------
@pytest.fixture
def fresh_tradeoff():
    """The jitter-lag sweep is cached: compute it afresh, and leave no broken result behind."""
    plate_tradeoff._tradeoff.cache_clear()
    yield
    plate_tradeoff._tradeoff.cache_clear()


def test_the_ekf_misses_the_truth_with_the_jacobian_sign_flipped(monkeypatch, check_fails):
    """The EKF's measurement Jacobian with the sign of (47) flipped (the moving-camera form
    for a moving object): every correction pushes the wrong way and the filter runs off."""
    jacobian = ekf_module.jacobian_point_motion
    monkeypatch.setattr(ekf_module, "jacobian_point_motion", lambda *args: -jacobian(*args))
    check_fails(LESSON_4C, "noise-free-ground-truth", "ekf-position-mm", "ekf-rotation-deg")


def test_stereo_misses_the_truth_about_the_image_centre(monkeypatch, check_fails):
    """Image coordinates taken about the image centre instead of the calibrated principal
    point (camera 2's is (328, 236) px): the rays of (36) are off and so is every point."""

    def about_the_centre(self, px):
        intr = self.intrinsics_believed
        w, h = intr.resolution_px
        return (np.asarray(px, dtype=float) - [(w - 1) / 2, (h - 1) / 2]) * intr.pixel_size_m

    monkeypatch.setattr(RigCamera, "believed_uv", about_the_centre)
    check_fails(
        LESSON_4C, "noise-free-ground-truth", "stereo-point-position-mm", "stereo-pose-position-mm"
    )


def test_noise_that_never_reaches_the_edge_points(monkeypatch, check_fails):
    """The noise drawn for the opening's edge points but not added: the ellipse is fitted to
    exact points at every noise level and its error does not grow."""
    measure_edge = plate_pipeline.measure_edge
    monkeypatch.setattr(
        plate_pipeline,
        "measure_edge",
        lambda camera, T_cam_target, noise_px, rng: measure_edge(camera, T_cam_target, 0.0, rng),
    )
    check_fails(LESSON_4C, "error-grows-with-noise", "ellipse-position-rises")


def test_a_frame_late_camera_makes_the_per_frame_estimate_lag(
    monkeypatch, check_fails, fresh_tradeoff
):
    """A dropped latency: every image is one period (40 ms) old when it is measured. The
    per-frame estimate, which should not lag, is then late by about 40 ms."""
    measure = plate_pipeline.measure

    def one_frame_late(rig, run, k):
        e, rng = measure(rig, run, max(k - 1, 0))
        now, _ = measure(rig, run, k)
        e.k, e.t, e.T_world_target, e.T_cam_target = (
            now.k,
            now.t,
            now.T_world_target,
            now.T_cam_target,
        )
        return e, rng

    monkeypatch.setattr(plate_tradeoff, "measure", one_frame_late)
    check_fails(LESSON_4C, "ekf-jitter-vs-lag", "per-frame-lag-ms")


# --- 4d: calibration sensitivity -----------------------------------------------------------------
def test_eol_does_not_follow_a_mount_error_read_in_the_wrong_unit(monkeypatch, check_fails):
    """The mount's translation error reaching the estimate in micrometres instead of
    millimetres: PBVS EOL ends near the goal instead of on the identity line. (The sweep runs
    in-process here: its workers are fresh processes that would not see the broken input.)"""
    hand_eye_estimate = pbvs_run.hand_eye_estimate
    monkeypatch.setattr(lesson4d, "run_sweep", lambda task, values: [task(v) for v in values])
    monkeypatch.setattr(
        pbvs_run,
        "hand_eye_estimate",
        lambda T_mount, error_mm, error_deg: hand_eye_estimate(T_mount, error_mm / 1e3, error_deg),
    )
    check_fails(LESSON_4D, "eol-grows-ecl-ibvs-zero", "eol-at-largest-error-mm")


def test_stereo_reconstructs_a_mirror_point_with_the_sign_of_36_flipped(monkeypatch, check_fails):
    """The right-hand side ``b_i`` of (36) with the wrong sign: the rays meet at the point's
    mirror image behind the rig, and the error is no longer z^2 d / b."""
    point_equations = stereo_module.point_equations

    def flipped(uv, focal_m, T_cam_a):
        A, b = point_equations(uv, focal_m, T_cam_a)
        return A, -b

    monkeypatch.setattr(stereo_module, "point_equations", flipped)
    check_fails(LESSON_4D, "stereo-amplifies", "first-order-mismatch")

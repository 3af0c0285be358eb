"""The checks of lessons 5a-5f can fail: each is fed a plausible bug in the physics it relies
on (a wrong sign, the misprinted null-space vector, a wrong focal length, ...) and must fail,
naming the sub-claim that breaks (the fixture ``check_fails`` of tests/conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import ibvs, null_space
from app.control import stereo as stereo_control
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.features import jacobian_camera_motion, jacobian_point_motion
from app.course.lesson import get_lesson
from app.course.runs.stereo import believed_rig
from app.robot import devices
from app.sim import stereo_point_loop
from app.sim.latency import LatencyLine
from app.sim.stages import stereo as stereo_stages
from app.world.stereo_rig import StereoRig
from lessons import s5e1_stereo_point as lesson_5e1
from lessons.s5a_image_jacobian import checks as checks_5a
from lessons.s5a_image_jacobian import model as model_5a
from lessons.s5c_inverse_and_null_space import checks as checks_5c
from lessons.s5c_inverse_and_null_space import model as model_5c
from lessons.s5e2_stereo_line import checks as checks_5e2
from lessons.s5e2_stereo_line import scene as scene_5e2


# --- breaks of the IBVS law that 5d and 5f share ----------------------------------------------
def _depths_twice_the_truth():
    """``ResolvedRateIbvs.depths`` estimating every depth at twice the truth."""
    true_depths = ibvs.ResolvedRateIbvs.depths
    return lambda self, z: 2.0 * true_depths(self, z)


def _predicted_goal_image():
    """``ResolvedRateIbvs.set_intrinsics`` that also moves f_d to where the believed camera
    would see the goal (projected through the believed focal length and principal point)
    instead of keeping the image taught there: a calibration error then moves the goal."""
    set_intrinsics = ibvs.ResolvedRateIbvs.set_intrinsics

    def predicted_goal(self, intrinsics):
        taught = self.__dict__.setdefault("taught_px", self.desired_px.copy())
        true = Intrinsics()
        c_true, c_believed = (np.asarray(i.principal_point_px) for i in (true, intrinsics))
        self.desired_px = c_believed + intrinsics.focal_m / true.focal_m * (taught - c_true)
        set_intrinsics(self, intrinsics)

    return predicted_goal


# --- 5a-image-jacobian ------------------------------------------------------------------------

LESSON_5A = get_lesson("5a-image-jacobian")


def _wz_sign_flipped(uv, depth, focal_m):
    """(47) with the wz column's sign wrong: (v, -u) where (-v, u) belongs."""
    J = jacobian_point_motion(uv, depth, focal_m)
    J[:, 5] *= -1.0
    return J


def _one_depth(uv, depth, focal_m):
    """(48) stacked with the first point's depth for every point."""
    depth = np.asarray(depth, dtype=float).reshape(-1)
    return jacobian_point_motion(uv, np.full(len(depth), depth[0]), focal_m)


def _rotation_over_z(uv, depth, focal_m):
    """(47) with the depth in the rotation columns too (as if every column carried 1/z)."""
    J = jacobian_point_motion(uv, depth, focal_m)
    J[:, 3:] /= np.repeat(np.asarray(depth, dtype=float).reshape(-1), 2)[:, None]
    return J


def test_5a_finite_difference_fails_on_a_wrong_sign_in_a_column(monkeypatch, check_fails):
    monkeypatch.setattr(checks_5a, "jacobian_point_motion", _wz_sign_flipped)
    check_fails(LESSON_5A, "jacobian-equals-finite-difference", "moving-point-vs-47")


def test_5a_finite_difference_fails_on_47_used_for_a_moving_camera(monkeypatch, check_fails):
    monkeypatch.setattr(checks_5a, "jacobian_camera_motion", jacobian_point_motion)
    check_fails(LESSON_5A, "jacobian-equals-finite-difference", "moving-camera-vs-minus-47")


def test_5a_sign_fails_when_the_lessons_camera_uses_47(monkeypatch, check_fails):
    monkeypatch.setattr(model_5a, "jacobian_camera_motion", jacobian_point_motion)
    check_fails(LESSON_5A, "moving-camera-sign", "lesson-camera-is-minus-47")


def test_5a_sign_fails_on_a_camera_moved_in_world_axes(monkeypatch, check_fails):
    """The camera's screw applied in the world frame (exp(t v) T_world_cam) instead of its own."""

    def world_axes(T_world_cam, P_world, v, h=checks_5a.FD_STEP_S):
        def uv(t):
            T = geo.exp_screw(v, t) @ T_world_cam
            P = geo.transform_points(geo.inverse(T), P_world[None])[0]
            return model_5a.INTRINSICS.focal_m * P[:2] / P[2]

        return (uv(h) - uv(-h)) / (2.0 * h)

    monkeypatch.setattr(checks_5a, "moving_camera_velocity_fd", world_axes)
    check_fails(LESSON_5A, "moving-camera-sign", "camera-sees-minus-v")


def test_5a_stacking_fails_on_one_depth_for_the_whole_stack(monkeypatch, check_fails):
    monkeypatch.setattr(model_5a, "jacobian_point_motion", _one_depth)
    check_fails(LESSON_5A, "stacking-and-depth", "stack-is-row-pairs")


def test_5a_stacking_fails_on_depth_in_the_rotation_columns(monkeypatch, check_fails):
    monkeypatch.setattr(checks_5a, "jacobian_point_motion", _rotation_over_z)
    check_fails(LESSON_5A, "stacking-and-depth", "rotation-free-of-z")


# --- 5c-inverse-and-null-space ----------------------------------------------------------------

LESSON_5C = get_lesson("5c-inverse-and-null-space")


def _misprinted_null_space(u, v, depth, focal_m):
    """(53) with the fourth vector as the tutorial prints it."""
    N = null_space.null_space_vectors(u, v, depth, focal_m)
    N[3] = null_space.printed_fourth_vector(u, v, depth, focal_m)
    return N


def test_5c_null_space_fails_on_the_misprinted_n4(monkeypatch, check_fails):
    monkeypatch.setattr(checks_5c, "null_space_vectors", _misprinted_null_space)
    check_fails(LESSON_5C, "null-space-53", "n1-n4-in-null-space")


def test_5c_least_squares_fails_when_b_is_not_projected(monkeypatch, check_fails):
    """(49) written r = J+ f + b: the free vector is not projected onto the null space."""

    def unprojected(J, f_dot, b):
        return null_space.pseudo_inverse(J) @ f_dot + b

    monkeypatch.setattr(model_5c, "general_solution", unprojected)
    monkeypatch.setattr(checks_5c, "general_solution", unprojected)
    check_fails(LESSON_5C, "least-squares-50-52", "k6-b-has-no-effect", "k8-b-has-no-effect")


def test_5c_least_squares_fails_on_the_transpose_for_the_pseudo_inverse(monkeypatch, check_fails):
    """J^T in place of J^+ (the Jacobian-transpose law): not a solution of f_dot = J r_dot."""
    monkeypatch.setattr(null_space, "pseudo_inverse", lambda J: J.T)
    check_fails(LESSON_5C, "least-squares-50-52", "k2-exact", "k4-exact")


def test_5c_image_still_fails_on_the_misprinted_n4(monkeypatch, check_fails):
    monkeypatch.setattr(model_5c, "null_space_vectors", _misprinted_null_space)
    check_fails(LESSON_5C, "image-still-in-null-space", "n1-n4-still")


def test_5c_feddema_fails_on_an_inverted_condition_number(monkeypatch, check_fails):
    """sigma_min / sigma_max for the condition number: it then grows as the points spread."""

    def inverted(J):
        sv = null_space.singular_values(J)
        return float(sv[-1] / sv[0])

    monkeypatch.setattr(model_5c, "condition_number", inverted)
    check_fails(LESSON_5C, "feddema-condition", "falls-with-spread", "narrowest-over-4-widest")


# --- 5d-resolved-rate -------------------------------------------------------------------------

LESSON_5D = get_lesson("5d-resolved-rate")


def test_5d_straight_paths_fail_on_a_depth_estimate_twice_the_truth(monkeypatch, check_fails):
    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "depths", _depths_twice_the_truth())
    check_fails(LESSON_5D, "straight-image-paths", "image-straightness")


def test_5d_focal_error_fails_on_a_goal_image_predicted_not_taught(monkeypatch, check_fails):
    """f_d projected from the goal pose through the believed camera instead of recorded there:
    the focal error then moves the goal itself."""
    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "set_intrinsics", _predicted_goal_image())
    check_fails(LESSON_5D, "focal-error-20pct", "position-error-mm")


def test_5d_retreat_fails_on_a_goal_jacobian_of_the_wrong_sign(monkeypatch, check_fails):
    """The constant goal Jacobian built as (47) (a moving point) instead of -(47)."""
    goal_jacobian = ibvs.ResolvedRateIbvs.goal_jacobian
    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "goal_jacobian", lambda self: -goal_jacobian(self))
    check_fails(LESSON_5D, "retreat-180deg", "170-mean-converges")


def test_5d_visp_fails_on_a_focal_length_10pct_long(monkeypatch, check_fails):
    set_intrinsics = ibvs.ResolvedRateIbvs.set_intrinsics
    monkeypatch.setattr(
        ibvs.ResolvedRateIbvs, "set_intrinsics",
        lambda self, intrinsics: set_intrinsics(self, intrinsics.with_errors(0.1, 0.0)),
    )  # fmt: skip
    check_fails(LESSON_5D, "visp-191-iterations", "iterations")


def test_5d_reference_fails_on_the_camera_screw_applied_at_the_hand(monkeypatch, check_fails):
    """The ideal device moves the hand frame with the camera's screw (the frame is dropped)."""

    def at_the_hand(self, screw, T_ee_frame, duration):
        if duration > 0:
            self._T_world_ee = self._T_world_ee @ geo.exp_screw(screw, duration)
        return devices.ActReport()

    monkeypatch.setattr(devices.IdealDevice, "apply", at_the_hand)
    check_fails(LESSON_5D, "reference-step-by-step", "pose-diff", "velocity-diff")


def test_5d_panda_fails_on_the_jacobian_in_world_axes(monkeypatch, check_fails):
    """The resolved rate takes the hand's Jacobian in world axes as if it were in its own."""
    monkeypatch.setattr(devices.pin, "LOCAL", devices.pin.WORLD)
    check_fails(LESSON_5D, "panda-converges", "converged", "position-error-mm")


# --- 5e-stereo-point --------------------------------------------------------------------------

LESSON_5E1 = get_lesson("5e-stereo-point")


def test_5e_point_rank_fails_on_the_moving_camera_jacobian_for_the_tool(monkeypatch, check_fails):
    """The fixed cameras see the tool point move: (47), not the moving-camera -(47)."""
    monkeypatch.setattr(stereo_control, "jacobian_point_motion", jacobian_camera_motion)
    check_fails(LESSON_5E1, "stacked-rank-3", "finite-difference")


def test_5e_point_epipolar_fails_on_an_inverted_relative_rotation(monkeypatch, check_fails):
    """E = sk(t) R^T: the rotation of camera 1 in camera 2 taken the wrong way round."""

    def essential(self, i=0, j=1):
        T_ji = self[j].T_cam_world @ self[i].T_world_cam
        return geo.skew(T_ji[:3, 3]) @ T_ji[:3, :3].T

    monkeypatch.setattr(StereoRig, "essential", essential)
    check_fails(LESSON_5E1, "epipolar", "true-pairs", "along-the-runs")


def test_5e_point_convergence_fails_on_a_law_of_the_wrong_sign(monkeypatch, check_fails):
    """u = K J^+ (f - f_d): the error taken the wrong way round."""
    law = stereo_stages.point_velocity
    monkeypatch.setattr(
        stereo_stages,
        "point_velocity",
        lambda rig, px, f_goal, gain, rows: -law(rig, px, f_goal, gain, rows),
    )
    check_fails(LESSON_5E1, "reduced-converges", "all-4-converged", "drop-one-v-converged")


def test_5e_point_calibration_fails_on_a_goal_image_predicted_not_taught(monkeypatch, check_fails):
    """f_d projected from the 3D goal through the believed cameras (the check's errors) instead
    of measured at S: the servo then ends where the believed cameras put S, not at S."""

    def predicted(rig, goal):
        out = []
        for cam in believed_rig(rig, lesson_5e1.ERRORS_SET).cameras:
            P_cam = geo.transform_points(cam.T_cam_world_believed, np.asarray(goal)[None])
            uv = cam.intrinsics_believed.focal_m * P_cam[:, :2] / P_cam[:, 2:3]
            out.append(cam.intrinsics_believed.image_to_px(uv))
        return out

    monkeypatch.setattr(stereo_point_loop, "taught_goal_px", predicted)
    check_fails(LESSON_5E1, "calibration-free-goal", "error-m", "triangulated-S-off-mm")


def test_5e_point_delay_fails_on_a_dropped_latency(monkeypatch, check_fails):
    """The latency line told the delay but holding none: the swings the roots predict vanish."""
    set_delay = LatencyLine.set_delay
    monkeypatch.setattr(LatencyLine, "set_delay", lambda self, delay: set_delay(self, 0.0))
    check_fails(LESSON_5E1, "delay-gain-bound", "above-grows", "below-growth")


def test_5e_point_delay_fails_on_a_delay_one_sample_short(monkeypatch, check_fails):
    """d - 1 samples held where d were asked: the bound and the swings move."""
    set_delay = LatencyLine.set_delay
    monkeypatch.setattr(
        LatencyLine, "set_delay", lambda self, delay: set_delay(self, max(delay - 1.0, 0.0))
    )
    check_fails(LESSON_5E1, "delay-gain-bound", "above-growth", "above-period-samples")


# --- 5e-stereo-line ---------------------------------------------------------------------------

LESSON_5E2 = get_lesson("5e-stereo-line")


def test_5e_line_jacobian_fails_on_the_cross_product_the_wrong_way_round(monkeypatch, check_fails):
    """(59) with S2 x S1 where (57) has S1 x S2."""
    jacobian = stereo_control.triple_product_jacobian
    monkeypatch.setattr(
        stereo_control,
        "triple_product_jacobian",
        lambda s1, s2, J_p, lam: jacobian(s2, s1, J_p, lam),
    )
    check_fails(LESSON_5E2, "jacobian-59", "finite-difference")


def test_5e_line_calibration_free_fails_on_lines_projected_not_measured(monkeypatch, check_fails):
    """The stationing points' images predicted from their 3D coordinates (the lesson's S, at
    its default tilt) through the believed cameras instead of measured: the line is then
    where the calibration thinks it is."""
    measured = stereo_stages.Sight.__init__
    S = scene_5e2.stationing_points(
        scene_5e2.make_rig(), 35.0, scene_5e2.tool_points_ee(devices.PandaArm())
    )

    def projected_lines(self, rig, px_tool, px_station=None):
        measured(self, rig, px_tool, px_station)
        if px_station is None:
            return
        self.uv_station = []
        for cam in rig.cameras:
            P_cam = geo.transform_points(cam.T_cam_world_believed, S)
            self.uv_station.append(cam.intrinsics_believed.focal_m * P_cam[:, :2] / P_cam[:, 2:3])

    monkeypatch.setattr(stereo_stages.Sight, "__init__", projected_lines)
    check_fails(LESSON_5E2, "calibration-free", "zero-on-line", "2-dof-on-lines-mm")


def _tilt_within_the_plane(rig, tilt_deg):
    """L turned by tilt_deg about the normal of the plane through both centres and the pivot:
    it stays in that plane (the tilt about the wrong axis)."""
    C1, C2 = rig[0].centre_world, rig[1].centre_world
    b = (C2 - C1) / np.linalg.norm(C2 - C1)
    p = scene_5e2.PIVOT - C1
    p -= (p @ b) * b
    n = np.cross(b, p / np.linalg.norm(p))
    a = np.radians(tilt_deg)
    return np.cos(a) * b + np.sin(a) * np.cross(n, b)


@pytest.fixture
def line_tilted_in_its_plane(monkeypatch):
    monkeypatch.setattr(scene_5e2, "line_direction", _tilt_within_the_plane)
    monkeypatch.setattr(checks_5e2, "line_direction", _tilt_within_the_plane)


def test_5e_line_rank_fails_when_the_tilt_keeps_l_in_the_plane(
    line_tilted_in_its_plane, check_fails
):
    check_fails(LESSON_5E2, "singular-rank", "full-ranks")


def test_5e_line_singular_run_fails_when_the_tilt_keeps_l_in_the_plane(
    line_tilted_in_its_plane, check_fails
):
    check_fails(LESSON_5E2, "singular-run", "near-P1-on-L-mm")


# --- 5f-ibvs-vs-pbvs --------------------------------------------------------------------------
LESSON_5F = get_lesson("5f-ibvs-vs-pbvs")


def test_5f_calibration_fails_on_an_ibvs_goal_image_predicted_not_taught(monkeypatch, check_fails):
    """IBVS's f_d projected through the believed camera: a focal error then moves its goal, and
    IBVS misses as PBVS does."""
    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "set_intrinsics", _predicted_goal_image())
    check_fails(LESSON_5F, "calibration-ibvs-reaches-pbvs-misses", "ibvs-at-goal-mm")


def test_5f_straightness_fails_on_ibvs_depths_twice_the_truth(monkeypatch, check_fails):
    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "depths", _depths_twice_the_truth())
    check_fails(LESSON_5F, "straight-3d-vs-straight-image", "ibvs-image-paths-straighter")


# --- 5d: the dots tracked in the image ------------------------------------------------------


def test_tracked_features_fail_on_a_biased_centroid(monkeypatch, check_fails) -> None:
    """Binary moments of the region shifted by half a pixel (a centroid taken from the
    thresholded mask's bounding box corner, say): the tracker's accuracy claim breaks."""
    from app.tracking import blobs

    find_blob = blobs.find_blob

    def biased(window, settings):
        found = find_blob(window, settings)
        if isinstance(found, str):
            return found
        return blobs.Blob(found.centre + 0.5, found.area, found.ellipse, found.touches_border)

    monkeypatch.setattr(blobs, "find_blob", biased)
    check_fails(get_lesson("5d-resolved-rate"), "tracked-features-converge",
                "ideal-tracker-accuracy-px", "panda-tracker-accuracy-px")  # fmt: skip


def test_tracked_features_fail_when_the_tracker_loses_a_dot(monkeypatch, check_fails) -> None:
    """A search window too small for the dots: the tracker loses one and the run stops."""
    from app.course.runs import tracked_image

    small = tracked_image.DotSettings(window_px=12)
    monkeypatch.setattr(tracked_image, "DotSettings", lambda window_px: small)
    check_fails(get_lesson("5d-resolved-rate"), "tracked-features-converge",
                "ideal-converges", "panda-converges")  # fmt: skip


# --- 5d: ViSP's adaptive gain and continuous start ------------------------------------------


@pytest.fixture
def gain_on_the_feature_error(monkeypatch):
    """The adaptive gain evaluated on ``||s - s*||_inf`` (normalised coordinates) instead of
    ``||J+ e||_inf``, the velocity-space error vpServo gives vpAdaptiveGain: the gain rises
    sooner, and the run converges in 45 samples instead of ViSP's 91."""
    command = ibvs.ResolvedRateIbvs.command
    gain_at = ibvs.ResolvedRateIbvs.gain_at

    def keeping_the_feature_error(self, features_px, true_depth):
        uv = self.intrinsics.px_to_image(features_px)
        self.feature_error = (self.f_desired - uv.reshape(-1)) / self.intrinsics.focal_m
        return command(self, features_px, true_depth)

    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "command", keeping_the_feature_error)
    monkeypatch.setattr(
        ibvs.ResolvedRateIbvs, "gain_at", lambda self, x: gain_at(self, self.feature_error)
    )


@pytest.fixture
def continuous_start_in_samples(monkeypatch):
    """ViSP's continuous start with t counted in samples, exp(-mu k), instead of seconds,
    exp(-mu k T): the start term dies 25 times too fast, and the command jumps again."""
    from app.control import gain_schedule

    def in_samples(gain, x, x_initial, t, mu):
        return gain_schedule.continuous_start(gain, x, x_initial, round(t / 0.04), mu)

    monkeypatch.setattr(ibvs, "continuous_start", in_samples)


def test_5d_visp_adaptive_fails_on_the_gain_of_the_feature_error(
    gain_on_the_feature_error, check_fails
):
    check_fails(LESSON_5D, "visp-adaptive-91", "iterations")


def test_5d_visp_continuous_fails_on_t_counted_in_samples(continuous_start_in_samples, check_fails):
    check_fails(LESSON_5D, "visp-continuous-start-98", "iterations", "largest-velocity-step")


def test_5d_visp_continuous_fails_on_mu_applied_to_the_current_error(monkeypatch, check_fails):
    """exp(-mu t) applied to the current J+ e instead of the first, K x (1 - exp(-mu t)): a
    gain ramp, which also starts from zero, but is not ViSP's law (97 samples, not 98)."""
    from app.control import gain_schedule

    def ramp(gain, x, x_initial, t, mu):
        return gain_schedule.continuous_start(gain, x, x, t, mu)

    monkeypatch.setattr(ibvs, "continuous_start", ramp)
    check_fails(LESSON_5D, "visp-continuous-start-98", "iterations")


def test_5d_adaptive_reference_fails_on_the_gain_of_the_feature_error(
    gain_on_the_feature_error, check_fails
):
    check_fails(LESSON_5D, "reference-adaptive-step-by-step",
                "adaptive-velocity-diff", "continuous-velocity-diff")  # fmt: skip


def test_5d_adaptive_reference_fails_on_t_counted_in_samples(
    continuous_start_in_samples, check_fails
):
    result = check_fails(LESSON_5D, "reference-adaptive-step-by-step", "continuous-velocity-diff")
    assert "adaptive-velocity-diff" not in {c.name for c in result.failed}

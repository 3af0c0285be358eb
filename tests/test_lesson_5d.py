"""Lesson 5d-resolved-rate beyond its checks: parameters, live changes, guided steps."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.lesson import ParamError, get_lesson
from app.robot.devices import T_EE_CAM_DEFAULT

LESSON = get_lesson("5d-resolved-rate")


def test_issue_parameter_names_are_declared() -> None:
    names = {p.name for p in LESSON.params}
    required = {
        "robot", "start", "goal", "side", "gain", "period", "jacobian", "depth", "depth_value",
        "delay_frames", "noise_px", "focal_error", "principal_point_error_px",
        "hand_eye_error_mm", "hand_eye_error_deg", "max_steps",
    }  # fmt: skip
    assert required <= names
    assert not LESSON.param("start").live and not LESSON.param("robot").live
    assert LESSON.param("gain").live and LESSON.param("delay_frames").live


def test_target_sits_at_start_from_the_home_camera() -> None:
    for robot in ("panda", "ideal"):
        loop = LESSON.build(LESSON.resolve({"robot": robot}))
        expected = geo.parse_pose(LESSON.defaults()["start"])
        np.testing.assert_allclose(loop.scene.T_cam_target(), expected, atol=1e-12)


def test_desired_features_are_the_goal_image() -> None:
    loop = LESSON.build(LESSON.defaults())
    goal = geo.parse_pose(LESSON.defaults()["goal"])
    expected = loop.scene.camera.project(geo.transform_points(goal, loop.scene.points_target)).px
    np.testing.assert_allclose(loop.controller.desired_px, expected)


def test_live_gain_change_acts_on_the_running_loop() -> None:
    params = LESSON.resolve({"robot": "ideal"})
    loop = LESSON.build(params)
    loop.step()
    v_before = loop.recorder.latest("velocity_cam")[-1]
    LESSON.configure(loop, {**params, "gain": 1.0})
    loop.step()
    loop2 = LESSON.build(params)
    loop2.step()
    loop2.step()
    v_slow = loop2.recorder.latest("velocity_cam")[-1]
    v_fast = loop.recorder.latest("velocity_cam")[-1]
    np.testing.assert_allclose(v_fast, 2.0 * v_slow, rtol=1e-12)
    assert np.linalg.norm(v_before) > 0


def test_hand_eye_and_principal_point_errors_still_reach_the_goal() -> None:
    trace = LESSON.run(
        robot="panda", hand_eye_error_mm=20.0, hand_eye_error_deg=5.0,
        principal_point_error_px=20.0, tolerance_px=0.01,
    )  # fmt: skip
    m = trace.metrics()
    assert m["converged"], trace.stop_reason
    assert m["final_position_error_mm"] < 0.1


def test_delay_makes_the_loop_oscillate_then_diverge() -> None:
    """Section VII: each error coordinate obeys e[k+1] = e[k] - a e[k-d], a = K T.

    Its roots leave the unit circle at a = 2 sin(pi / (2 (2d + 1))): 0.445 for d = 3 and
    0.285 for d = 5; they turn complex (overshoot) at a = d^d / (d + 1)^(d + 1) (0.105, d = 3).
    """
    base = dict(robot="ideal", gain=6.0, max_steps=600)  # a = 0.24
    prompt = LESSON.run(**base)
    assert prompt.metrics()["converged"]
    assert np.all(np.diff(prompt.error_norm) < 0), "no delay: the error decreases monotonically"
    delayed = LESSON.run(**base, delay_frames=3)  # 0.105 < a < 0.445: overshoot, stable
    assert delayed.metrics()["converged"]
    assert np.any(np.diff(delayed.error_norm) > 0.5), "with delay the error must overshoot"
    unstable = LESSON.run(robot="ideal", gain=9.0, delay_frames=5, max_steps=600)  # a = 0.36
    assert not unstable.metrics()["converged"]
    assert unstable.error_norm.max() > 2 * unstable.error_norm[0] or (
        "left the image" in unstable.stop_reason
    )


def test_bad_values_are_refused_with_the_range() -> None:
    with pytest.raises(ParamError, match="0 to 10 1/s"):
        LESSON.resolve(texts={"gain": "11"})
    with pytest.raises(ParamError, match="one of current"):
        LESSON.resolve({"jacobian": "inverse"})
    with pytest.raises(ParamError, match="did you mean gain"):
        LESSON.resolve(texts={"gian": "1"})


def test_goal_jacobian_follows_a_live_depth_change() -> None:
    """The constant goal Jacobian is cached, and recomputed when its depths change."""
    params = LESSON.resolve({"robot": "ideal", "jacobian": "desired", "depth": "fixed"})
    loop = LESSON.build(params)
    obs = loop.scene.observe()
    v1 = loop.controller.command(obs.projection.px, obs.projection.depth)
    LESSON.configure(loop, {**params, "depth_value": 2.0})
    v2 = loop.controller.command(obs.projection.px, obs.projection.depth)
    fresh = LESSON.build({**params, "depth_value": 2.0})
    v3 = fresh.controller.command(obs.projection.px, obs.projection.depth)
    assert not np.allclose(v1, v2)
    np.testing.assert_array_equal(v2, v3)


def test_the_camera_calibrated_in_2e_serves_as_the_estimated_camera() -> None:
    """IBVS reaches the goal with what 2e's calibrations recovered (errors of a few mm)."""
    from app.course.runs.ibvs import calibrated_camera

    intrinsics, T_ee_cam = calibrated_camera(0.5)
    assert intrinsics != Intrinsics() and not np.allclose(T_ee_cam, T_EE_CAM_DEFAULT, atol=1e-4)
    metrics = LESSON.run(
        {"robot": "ideal", "estimated_camera": "calibrated (2e)", "calibration_noise_px": 0.5,
         "tolerance_px": 0.01, "max_steps": 3000}
    ).metrics()  # fmt: skip
    assert metrics["converged"]
    assert metrics["final_position_error_mm"] < 0.05 and metrics["final_rotation_error_deg"] < 0.01


def test_before_play_a_point_behind_the_camera_is_said_not_shown_as_nan() -> None:
    loop = LESSON.build(LESSON.resolve({"start": "0,0,-1,0,0,0"}))
    metric = loop.view().metric
    assert "behind the camera" in metric and "nan" not in metric

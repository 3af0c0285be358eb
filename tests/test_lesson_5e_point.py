"""Lesson 5e-stereo-point: each guided step can be done, the stacked law is what (56) says, and
the loop is the pipeline's: the device, the latency line, the noise and the believed cameras
act where they should."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.course.lesson import ParamError
from app.robot.devices import IdealDevice
from app.sim.stereo_point_loop import control, epipolar_residual, image_points, stacked_jacobian
from lessons.s5e1_stereo_point import (
    FEATURE_ROWS,
    LESSON,
    PERIOD_S,
    START,
    TOLERANCE_M,
    Features,
    make_rig,
)

GOAL = np.array([0.55, -0.08, 0.38])  # [m] the default goal


def test_the_goal_sits_on_the_epipolar_line_of_camera_1() -> None:
    """Step 2's claim: the moved goal's pair satisfies x2^T E x1 = 0."""
    loop = LESSON.build(LESSON.resolve({"goal_z": 0.5}))
    assert abs(epipolar_residual(loop.rig, loop.f_goal)) < 1e-12


def test_full_screw_law_moves_the_point_as_the_translation_law() -> None:
    """J6 = J3 A(P) (14): the point velocity A(P) J6^+ e equals J3^+ e."""
    rig = make_rig()
    P = START
    J6 = stacked_jacobian(rig, P)
    e = image_points(rig, GOAL) - image_points(rig, P)
    np.testing.assert_allclose(J6, J6[:, :3] @ geo.A_of_point(P), atol=1e-15)
    v_point = geo.A_of_point(P) @ np.linalg.pinv(J6) @ e
    v_law = control(rig, P, image_points(rig, GOAL), 1.0, FEATURE_ROWS[Features.ALL_4])
    np.testing.assert_allclose(v_point, v_law, rtol=1e-9)


def test_dropping_v2_leaves_a_square_invertible_law() -> None:
    rig = make_rig()
    J3 = stacked_jacobian(rig, START)[[0, 1, 2], :3]
    assert np.linalg.cond(J3) < 1e3


def test_the_ideal_device_moves_the_point_by_the_law_exactly() -> None:
    """The pipeline's run is the textbook one, to the bit: P[k+1] = P[k] + T u(P[k])."""
    trace = LESSON.run()
    rig, P = make_rig(), START.copy()
    f_goal = image_points(rig, GOAL)
    for row in np.column_stack([trace.x, trace.y, trace.z]):
        P = P + PERIOD_S * control(rig, P, f_goal, 2.0, FEATURE_ROWS[Features.ALL_4])
        np.testing.assert_array_equal(row, P)
    assert trace.stop_reason == "converged" and trace.error_3d_m[-1] < TOLERANCE_M


def test_the_panda_carries_the_point_as_the_ideal_device_and_keeps_its_hand() -> None:
    ideal = LESSON.run()
    loop = LESSON.start(LESSON.resolve({"robot": "panda"}))
    R0 = loop.cell.device.T_world_ee()[:3, :3].copy()
    panda = loop.run()
    n = min(len(ideal), len(panda))
    path = lambda tr: np.column_stack([tr.x, tr.y, tr.z])[:n]  # noqa: E731
    assert panda.stop_reason == "converged" and not panda.limited.any()
    assert np.abs(path(panda) - path(ideal)).max() < 1e-4  # [m]
    turned = geo.rotation_angle(R0.T @ loop.cell.device.T_world_ee()[:3, :3])
    assert np.degrees(turned) < 0.05
    assert loop.view().arm_q is not None and LESSON.start(LESSON.defaults()).view().arm_q is None


def test_the_latency_line_holds_the_point_then_applies_the_old_commands() -> None:
    """With d samples of delay the point rests for d samples, then moves by T u of sample 0."""
    d = 3
    loop = LESSON.start(LESSON.resolve({"delay_frames": d}))
    for _ in range(d + 1):
        assert loop.step()
    path = np.column_stack([loop.recorder.rows[a] for a in "xyz"])
    np.testing.assert_array_equal(path[:d], np.tile(START, (d, 1)))
    u0 = control(make_rig(), START, image_points(make_rig(), GOAL), 2.0, [0, 1, 2, 3])
    np.testing.assert_array_equal(path[d], START + PERIOD_S * u0)


def test_pixel_noise_is_seeded_and_moves_the_point() -> None:
    def path(seed, noise=0.5):
        loop = LESSON.start(LESSON.resolve({"noise_px": noise, "seed": seed}))
        for _ in range(30):
            loop.step()
        return np.column_stack([loop.recorder.rows[a] for a in "xyz"])

    np.testing.assert_array_equal(path(1), path(1))
    assert not np.array_equal(path(1), path(2))
    np.testing.assert_array_equal(path(1, 0.0), path(2, 0.0))  # no noise: the seed is unused


def test_calibration_errors_are_live_beliefs_and_the_truth_stays() -> None:
    params = LESSON.defaults()
    loop = LESSON.start(params)
    T_true = loop.rig[1].T_world_cam.copy()
    errors = LESSON.resolve({**params, "focal_error_pct": 10.0, "camera_position_error_mm": 20.0})
    LESSON.configure(loop, errors)
    cam = loop.believed[1]
    assert cam.intrinsics_believed.focal_m == pytest.approx(1.1 * cam.intrinsics.focal_m)
    assert 1e3 * np.linalg.norm(cam.T_world_cam_believed[:3, 3] - T_true[:3, 3]) == (
        pytest.approx(20.0)
    )
    np.testing.assert_array_equal(loop.rig[1].T_world_cam, T_true)
    assert loop.meta["params"]["focal_error_pct"] == 10.0


def test_the_run_reports_the_last_sample() -> None:
    loop = LESSON.start(LESSON.defaults())
    loop.run()
    metrics = loop.metrics()
    assert list(metrics) == ["t", "x", "y", "z", "error_3d_m", "epipolar", "error_image_m",
                             "stop_reason"]  # fmt: skip
    assert metrics["t"] == pytest.approx((loop.k - 1) * PERIOD_S)
    assert metrics["stop_reason"] == "converged"


def test_a_goal_outside_the_images_is_a_clear_error() -> None:
    with pytest.raises(ParamError, match="outside a camera's image"):
        LESSON.build(LESSON.resolve({"goal_z": 0.7, "goal_x": 0.3, "goal_y": 0.3}))


def test_a_point_outside_an_image_stops_the_run_and_is_shown() -> None:
    loop = LESSON.build(LESSON.defaults())
    far = np.array([0.42, 1.5, 0.55])  # far to the side: out of both images
    loop.cell.device = IdealDevice(geo.make_pose(None, far))
    assert not loop.step()
    assert loop.stop_reason.startswith("the tool point left camera 1's image at (")
    assert "outside a camera's image" in loop.view().readout

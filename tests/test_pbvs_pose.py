"""Pose-based motion (IV-B, eqs 32-34), the square-pose estimate, and the PBVS loop."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import pbvs_pose
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.robot.devices import IdealDevice
from app.sim.pipeline import LoopSettings
from app.sim.pose_loop import (
    ECL,
    PoseScene,
    PoseServoLoop,
    PoseSettings,
    chord_deviation,
    estimate_square_pose,
    straight_hold_screw,
)
from app.sim.trace import load
from app.world.scene import square_target

RNG = np.random.default_rng(4)


def random_pose(scale: float = 1.0) -> np.ndarray:
    R = geo.angle_axis_to_rotation(RNG.uniform(-1.5, 1.5, 3))
    return geo.make_pose(R, RNG.uniform(-scale, scale, 3))


# --- eqs 32-34 ------------------------------------------------------------------------------


def test_the_three_forms_of_32_agree_on_true_values_and_vanish_at_the_goal() -> None:
    T_world_ee, T_ee_cam, T_world_target, star = (random_pose() for _ in range(4))
    T_world_cam = T_world_ee @ T_ee_cam
    T_cam_target = geo.inverse(T_world_cam) @ T_world_target
    expected = geo.inverse(T_world_ee) @ T_world_target @ star  # e_x_e*, from the world
    fixed = pbvs_pose.pose_error_eol_fixed(T_world_ee, T_world_cam, T_cam_target, star)
    hand = pbvs_pose.pose_error_eol_eye_in_hand(T_ee_cam, T_cam_target, star)
    ecl = pbvs_pose.pose_error_ecl(geo.inverse(T_ee_cam), T_cam_target, star)
    for E in (fixed, hand, ecl):
        np.testing.assert_allclose(E, expected, atol=1e-12)
    at_goal = T_world_target @ star  # the end-effector at e*
    E = pbvs_pose.pose_error_eol_fixed(at_goal, T_world_cam, T_cam_target, star)
    np.testing.assert_allclose(E, np.eye(4), atol=1e-12)


def test_ecl_error_does_not_depend_on_where_the_camera_is() -> None:
    """The rewritten (32): any camera pose gives the same error (it drops out)."""
    T_world_ee, T_world_target, star = random_pose(), random_pose(), random_pose()
    errors = []
    for _ in range(3):
        T_cam_world = geo.inverse(random_pose(2.0))
        errors.append(
            pbvs_pose.pose_error_ecl(T_cam_world @ T_world_ee, T_cam_world @ T_world_target, star)
        )
    np.testing.assert_allclose(errors[0], errors[1], atol=1e-12)
    np.testing.assert_allclose(errors[0], errors[2], atol=1e-12)


def test_eol_error_is_moved_by_a_wrong_camera_pose() -> None:
    T_world_ee, T_world_cam, T_world_target, star = (random_pose() for _ in range(4))
    T_cam_target = geo.inverse(T_world_cam) @ T_world_target
    wrong = T_world_cam @ geo.make_pose(geo.angle_axis_to_rotation([0.0, 0.02, 0.0]))
    E = pbvs_pose.pose_error_eol_fixed(T_world_ee, T_world_cam, T_cam_target, star)
    E_wrong = pbvs_pose.pose_error_eol_fixed(T_world_ee, wrong, T_cam_target, star)
    assert np.abs(E - E_wrong).max() > 1e-3


def test_decompose_gives_angle_unit_axis_and_translation() -> None:
    axis = np.array([1.0, -2.0, 2.0]) / 3.0
    E = geo.make_pose(geo.angle_axis_to_rotation(0.7 * axis), [0.1, 0.2, -0.3])
    err = pbvs_pose.decompose(E)
    assert err.theta == pytest.approx(0.7, abs=1e-14)
    np.testing.assert_allclose(err.axis, axis, atol=1e-14)
    np.testing.assert_allclose(err.vector, [0.1, 0.2, -0.3, *(0.7 * axis)], atol=1e-14)
    zero = pbvs_pose.decompose(np.eye(4))
    assert zero.theta == 0.0 and np.linalg.norm(zero.axis) == 1.0


def test_law_in_the_base_is_the_law_in_e_expressed_in_the_base() -> None:
    """(33)-(34) in base coordinates = the e-frame law moved by the screw transformation."""
    for _ in range(5):
        T_world_ee, E = random_pose(), random_pose(0.3)
        base = pbvs_pose.law_base(E, T_world_ee, 0.7, 1.3)
        ee = pbvs_pose.law_ee(E, 0.7, 1.3)
        np.testing.assert_allclose(base, geo.screw_transform(T_world_ee, ee), atol=1e-12)


def test_34_moves_the_origin_straight_at_e_star_and_the_printed_order_does_not() -> None:
    """Finite difference of the base screw: the origin of e moves at k2 R_e t (eq 12).

    The tutorial prints ``T = k2 t - t_e x Omega``; with eq (12) that moves the origin by an
    extra ``2 Omega x t_e``, off the line to e*.
    """
    T_world_ee = geo.make_pose(geo.angle_axis_to_rotation([0.3, -0.2, 0.5]), [0.4, -0.3, 0.8])
    E = geo.make_pose(geo.angle_axis_to_rotation([0.2, 0.4, -0.3]), [0.05, -0.1, 0.2])
    k1, k2, dt = 0.8, 1.5, 1e-6
    u = pbvs_pose.law_base(E, T_world_ee, k1, k2)
    moved = geo.exp_screw(u, dt) @ T_world_ee  # a base screw moves the body from the left
    velocity = (moved[:3, 3] - T_world_ee[:3, 3]) / dt
    toward_star = k2 * T_world_ee[:3, :3] @ E[:3, 3]
    np.testing.assert_allclose(velocity, toward_star, atol=1e-5)
    omega, t_e = u[3:], T_world_ee[:3, 3]
    printed = np.concatenate([k2 * T_world_ee[:3, :3] @ E[:3, 3] - np.cross(t_e, omega), omega])
    moved = geo.exp_screw(printed, dt) @ T_world_ee
    off = (moved[:3, 3] - T_world_ee[:3, 3]) / dt - toward_star
    np.testing.assert_allclose(off, 2.0 * np.cross(omega, t_e), atol=1e-5)
    assert np.linalg.norm(off) > 0.1


def test_sampled_law_shrinks_both_errors_by_one_minus_k_t_on_a_straight_line() -> None:
    """Held as a linear move, each sample shrinks ||t|| by (1 - k2 T) and theta by
    (1 - k1 T), about a fixed axis; the origin's samples stay on the first line (exact)."""
    device = IdealDevice(random_pose())
    T_world_star = random_pose()
    k1, k2, period = 0.8, 1.6, 0.05
    E0 = pbvs_pose.decompose(geo.inverse(device.T_world_ee()) @ T_world_star)
    path = [device.T_world_ee()[:3, 3].copy()]
    for _ in range(20):
        E = geo.inverse(device.T_world_ee()) @ T_world_star
        device.apply(straight_hold_screw(pbvs_pose.law_ee(E, k1, k2), period), np.eye(4), period)
        path.append(device.T_world_ee()[:3, 3].copy())
    err = pbvs_pose.decompose(geo.inverse(device.T_world_ee()) @ T_world_star)
    n = len(path) - 1
    assert err.theta == pytest.approx(E0.theta * (1 - k1 * period) ** n, rel=1e-9)
    assert np.linalg.norm(err.translation) == pytest.approx(
        np.linalg.norm(E0.translation) * (1 - k2 * period) ** n, rel=1e-9
    )
    # The axis in e* coordinates stays put: R_E = exp(theta k) with the same k.
    assert abs(abs(err.axis @ E0.axis) - 1.0) < 1e-9
    assert chord_deviation(np.array(path)) < 1e-12


def test_straight_hold_ends_where_the_origin_velocity_points() -> None:
    T0 = random_pose()
    screw = np.array([0.1, -0.2, 0.3, 0.5, -0.4, 0.9])
    device = IdealDevice(T0)
    device.apply(straight_hold_screw(screw, 0.2), np.eye(4), 0.2)
    T1 = device.T_world_ee()
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3] + T0[:3, :3] @ screw[:3] * 0.2, atol=1e-12)
    R = T0[:3, :3] @ geo.angle_axis_to_rotation(screw[3:] * 0.2)
    np.testing.assert_allclose(T1[:3, :3], R, atol=1e-12)


def test_chord_deviation_analytic() -> None:
    line = np.outer(np.linspace(0, 1, 7), [1.0, 2.0, -1.0])
    assert chord_deviation(line) < 1e-15
    assert chord_deviation(np.array([[0, 0, 0], [0.5, 0.5, 0], [1, 0, 0.0]])) == pytest.approx(0.5)
    assert chord_deviation(np.zeros((1, 3))) == 0.0


# --- the pose estimate (IV-C) ---------------------------------------------------------------


@pytest.mark.parametrize(("method", "atol"), [("IPPE_SQUARE", 1e-9), ("ITERATIVE", 1e-6)])
def test_square_pose_is_exact_on_noise_free_pixels(method, atol) -> None:
    """Closed form to rounding; Levenberg-Marquardt to its own stopping rule (OpenCV stops
    at about 1e-7 rad from the fronto-parallel pose)."""
    camera = Camera(Intrinsics())
    points = square_target(0.2)
    for start in ("0.05,-0.03,0.8,20,-15,40", "0,0,1,0,0,0", "0.1,0.05,0.6,-30,25,170"):
        T = geo.parse_pose(start)
        px = camera.project(geo.transform_points(T, points)).px
        guess = T @ geo.make_pose(geo.angle_axis_to_rotation([0.02, -0.01, 0.03]), [0.01, 0, 0])
        est = estimate_square_pose(0.2, px, camera.intrinsics, method, guess)
        np.testing.assert_allclose(est, T, atol=atol)


def test_ippe_square_falls_back_where_it_returns_nan() -> None:
    """OpenCV 5.1's IPPE_SQUARE gives NaN on this mirror-symmetric view; the estimate holds."""
    camera = Camera(Intrinsics())
    T = geo.make_pose(geo.rotation_xyz(0.0, np.radians(-45.0), 0.0), [0.30508714, 0.0, 1.0991374])
    px = camera.project(geo.transform_points(T, square_target(0.2))).px
    est = estimate_square_pose(0.2, px, camera.intrinsics, "IPPE_SQUARE")
    np.testing.assert_allclose(est, T, atol=1e-7)


def test_square_pose_error_grows_with_pixel_noise() -> None:
    camera = Camera(Intrinsics())
    T = geo.parse_pose("0.05,-0.03,0.8,20,-15,40")
    px = camera.project(geo.transform_points(T, square_target(0.2))).px
    rng = np.random.default_rng(0)
    mean_error_mm = []
    for noise in (0.1, 0.5, 2.0):
        errs = []
        for _ in range(40):
            est = estimate_square_pose(0.2, px + rng.normal(0, noise, px.shape), camera.intrinsics)
            errs.append(np.linalg.norm(est[:3, 3] - T[:3, 3]))
        mean_error_mm.append(1e3 * float(np.mean(errs)))
    assert mean_error_mm[0] < mean_error_mm[1] < mean_error_mm[2]


def test_a_wrong_focal_length_scales_the_estimated_depth() -> None:
    """Fronto-parallel square: believed focal (1 + e) lambda gives depth (1 + e) z."""
    camera = Camera(Intrinsics())
    T = geo.parse_pose("0,0,0.8,0,0,0")
    px = camera.project(geo.transform_points(T, square_target(0.2))).px
    est = estimate_square_pose(0.2, px, camera.intrinsics.with_errors(0.1), "IPPE_SQUARE")
    assert est[2, 3] == pytest.approx(0.88, abs=1e-9)


def test_unknown_method_is_refused() -> None:
    with pytest.raises(ValueError, match="expected one of"):
        estimate_square_pose(0.2, np.zeros((4, 2)), Intrinsics(), "EPNP")


# --- the loop -------------------------------------------------------------------------------


def _loop(start: str, delay: float = 0.0, fixed: bool = False, setup: str = "eye-in-hand EOL"):
    device = IdealDevice(geo.make_pose(geo.rotation_xyz(0, np.pi / 2, 0), [0.3, 0, 0.8]))
    camera = Camera(Intrinsics())
    T_world_target = device.T_world_cam() @ geo.parse_pose(start)
    star = geo.inverse(device.T_ee_cam @ geo.parse_pose("0,0,0.75,0,0,0"))
    if fixed:
        T_world_cam = device.T_world_cam() @ geo.make_pose(None, [0.0, 0.0, -0.4])
        scene = PoseScene(device, camera, T_world_target, 0.2, star, T_world_cam,
                          geo.make_pose(None, [0.0, 0.0, 0.05]))  # fmt: skip
    else:
        scene = PoseScene(device, camera, T_world_target, 0.2, star)
    settings = LoopSettings(delay_frames=delay, max_steps=400)
    return PoseServoLoop(scene, setup, settings, PoseSettings(), seed=0, meta={})


def test_loop_converges_and_its_trace_round_trips(tmp_path) -> None:
    loop = _loop("0.1,-0.05,0.9,10,-5,30")
    trace = loop.run()
    assert trace.kind == "pbvs" and trace.stop_reason == "converged"
    m = trace.metrics()
    assert m["final_position_error_mm"] < 0.5 and m["ee_path_deviation_mm"] < 1e-2
    for suffix in (".npz", ".csv"):
        back = load(trace.save(tmp_path / f"run{suffix}"))
        assert back.kind == "pbvs" and list(back.columns) == list(trace.columns)
        for name, column in trace.columns.items():  # the extra columns come back too
            np.testing.assert_array_equal(back.columns[name], column, err_msg=name)
        assert back.metrics() == m
    assert "error_true_5" in trace.to_csv().splitlines()[4]


def test_loop_with_delay_holds_still_for_the_delayed_samples() -> None:
    loop = _loop("0.1,-0.05,0.9,10,-5,30", delay=2.0)
    T0 = loop.scene.device.T_world_ee().copy()
    loop.step()
    loop.step()
    np.testing.assert_array_equal(loop.scene.device.T_world_ee(), T0)
    loop.step()
    assert not np.allclose(loop.scene.device.T_world_ee(), T0)


def test_a_feature_out_of_view_stops_the_run_with_a_reason() -> None:
    loop = _loop("0.5,0,0.8,0,0,0")  # the target's right half is outside the image
    assert not loop.step()
    assert "left the image" in loop.stop_reason and len(loop.trace()) == 0


def test_ecl_loop_reaches_e_star_despite_a_wrong_camera_pose() -> None:
    loop = _loop("0.1,-0.05,0.9,10,-5,30", fixed=True, setup=ECL)
    loop.pose.T_mount = loop.scene.T_world_cam_fixed @ geo.make_pose(
        geo.angle_axis_to_rotation([0.0, 0.05, 0.0]), [0.02, 0.0, 0.0]
    )
    loop.pose.tolerance_mm, loop.pose.tolerance_deg = 1e-4, 1e-5
    m = loop.run().metrics()
    assert m["converged"] and m["final_position_error_mm"] < 1e-3


def test_setup_and_scene_must_match() -> None:
    loop = _loop("0.1,-0.05,0.9,10,-5,30")
    with pytest.raises(ValueError, match="does not match"):
        PoseServoLoop(loop.scene, "fixed EOL", LoopSettings(), PoseSettings())
    with pytest.raises(ValueError, match="setup must be one of"):
        PoseServoLoop(loop.scene, "eye-in-hand ECL", LoopSettings(), PoseSettings())

"""Lesson 5f-ibvs-vs-pbvs beyond its checks: one start, one goal, both loops, guided steps."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.course.lesson import get_lesson
from app.sim.trace import load

LESSON = get_lesson("5f-ibvs-vs-pbvs")


def _pair(**over):
    return LESSON.build(LESSON.resolve(over))


def _true_T_cam_target(loop) -> np.ndarray:
    return geo.inverse(loop.scene.device.T_world_cam()) @ loop.scene.T_world_target


@pytest.mark.parametrize("robot", ["ideal", "panda"])
def test_both_runs_start_at_the_same_pose_with_the_same_goal(robot) -> None:
    from lessons.s5f_ibvs_vs_pbvs.measure import goal_T_cam_target

    pair = _pair(robot=robot)
    start = geo.parse_pose(LESSON.defaults()["start"])
    for loop in pair.loops:
        np.testing.assert_allclose(_true_T_cam_target(loop), start, atol=1e-12)
    ibvs_goal, pbvs_goal = goal_T_cam_target(pair)
    np.testing.assert_allclose(pbvs_goal, ibvs_goal, atol=1e-12)
    # PBVS's e* shows the hand camera IBVS's goal image.
    ibvs = pair.first
    seen = ibvs.scene.camera.project(geo.transform_points(pbvs_goal, ibvs.scene.points_target))
    np.testing.assert_allclose(seen.px, ibvs.controller.desired_px, atol=1e-9)


def test_one_step_steps_both_and_the_pair_stops_when_both_have() -> None:
    pair = _pair(max_steps=30)
    assert pair.step() and pair.first.k == pair.second.k == 1 and pair.stop_reason is None
    while pair.step():
        pass
    assert pair.first.k == pair.second.k == 30
    assert pair.stopped and not pair.converged
    assert pair.stop_reason.startswith("IBVS: max_steps") and "PBVS: max_steps" in pair.stop_reason


def test_the_error_sliders_act_on_both_laws_live() -> None:
    pair = _pair()
    params = LESSON.resolve({"focal_error": 0.1, "hand_eye_error_mm": 4.0, "gain": 2.0})
    LESSON.configure(pair, params)
    ibvs, pbvs = pair.loops
    f_true = ibvs.scene.camera.intrinsics.focal_m
    assert ibvs.controller.settings.gain == 2.0 and pbvs.pose.k1 == pbvs.pose.k2 == 2.0
    for believed in (ibvs.recorder.meta["intrinsics_estimated"], pbvs.pose.intrinsics.as_dict()):
        assert believed["focal_m"] == pytest.approx(1.1 * f_true)
    for T_true, T_hat in ((ibvs.scene.device.T_ee_cam, ibvs.T_ee_cam_estimated),
                          (pbvs.scene.device.T_ee_cam, pbvs.T_mount_believed())):  # fmt: skip
        assert 1e3 * np.linalg.norm(T_true[:3, 3] - T_hat[:3, 3]) == pytest.approx(4.0)


def test_view_draws_both_cameras_paths_and_one_image() -> None:
    pair = _pair()
    for _ in range(20):
        pair.step()
    view = pair.view()
    assert {"camera", "PBVS camera"} <= {c.name for c in view.cameras}
    assert {"camera path", "PBVS camera path", "IBVS hand path", "PBVS hand path"} == {
        line.name for line in view.lines
    }
    assert len(view.images) == 1 and view.images[0].image_rgb.shape == (480, 640, 3)
    assert all(len(s[1]) == len(p.x) for p in view.plots for s in p.series)
    # The purple PBVS trails are in the image.
    purple = np.all(view.images[0].image_rgb == np.array([150, 90, 220], np.uint8), axis=2)
    assert purple.sum() > 20


def test_a_start_out_of_view_is_shown_not_raised() -> None:
    pair = _pair(start="0.6,0,0.8,0,0,0")
    assert not pair.step() and pair.stopped
    assert "left the image" in pair.stop_reason
    assert pair.view().images[0].image_rgb.shape == (480, 640, 3)


def test_csv_and_headless_record(tmp_path) -> None:
    """Both runs are one trace (each column under its label), that loads back as it was."""
    pair = _pair()
    assert len(pair.trace()) == 0 and "IBVS/T_cam_target_00" in pair.csv()
    pair.step()
    assert len(pair.trace()) == 1
    trace = _pair(max_steps=5).run()
    assert trace.kind == "pair"
    assert trace.metrics()["IBVS steps"] == trace.metrics()["PBVS steps"] == 5
    for suffix in (".csv", ".npz"):
        back = load(trace.save(tmp_path / f"run{suffix}"))
        assert back.metrics() == trace.metrics()
        assert back.part("PBVS").kind == "pbvs" and len(back.part("IBVS")) == 5
    with np.load(trace.save(tmp_path / "run.npz")) as npz:
        assert npz["IBVS/T_cam_target"].shape == npz["PBVS/T_cam_target"].shape == (5, 4, 4)
    with pytest.raises(ValueError, match="npz or .csv"):
        trace.save(tmp_path / "run.txt")


def test_interpolated_reference_tracks_a_straight_feature_trajectory() -> None:
    from lessons.s5f_ibvs_vs_pbvs.measure import peak_speeds

    plain, tracked = _pair(), _pair(reference="interpolated", reference_time_s=8.0)
    f_0 = tracked.first.scene.observe().projection.px.reshape(-1)
    plain.run()
    trace = tracked.first.run()
    f_star = plain.first.controller.desired_px.reshape(-1)
    # f_d(t_k) = f_0 + min(t_k / 8 s, 1) (f* - f_0), sample by sample
    s = np.minimum(trace.t / 8.0, 1.0)[:, None]
    np.testing.assert_allclose(trace.features_desired_px, f_0 + s * (f_star - f_0), atol=1e-9)
    assert trace.stop_reason == "converged" and trace.t[-1] >= 8.0
    assert trace.metrics()["final_position_error_mm"] < 1.0
    v_plain, w_plain = peak_speeds(plain.first)
    v_tracked, w_tracked = peak_speeds(tracked.first)
    assert v_tracked < 0.7 * v_plain and w_tracked < 0.5 * w_plain


def test_the_plots_camera_errors_grow_with_the_run_and_start_over_with_a_new_one() -> None:
    """The view computes each sample's camera error once; the rows equal the whole run's."""
    from lessons.s5f_ibvs_vs_pbvs.measure import camera_errors
    from lessons.s5f_ibvs_vs_pbvs.view import _RunErrors

    errors = _RunErrors()
    loop = LESSON.start(LESSON.defaults())
    ibvs = loop.loops[0]
    goal = np.eye(4)
    for _ in range(3):
        for _ in range(7):
            loop.step()
        rows = errors(ibvs, goal)
        whole = camera_errors(ibvs.recorder.latest("T_cam_target"), goal)
        np.testing.assert_array_equal(rows, whole)
    fresh = LESSON.start({**LESSON.defaults(), "gain": 1.0}).loops[0]
    for _ in range(30):
        fresh.step()
    np.testing.assert_array_equal(
        errors(fresh, goal), camera_errors(fresh.recorder.latest("T_cam_target"), goal)
    )

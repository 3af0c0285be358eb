"""Lesson 4c-estimation: its guided steps can be done, and what it shows is what it says."""

from __future__ import annotations

import re

import numpy as np
import pytest

from app.core import geometry as geo
from app.core.errors import pose_error
from app.course.lesson import ParamError, get_lesson
from app.estimation.plate_pipeline import STEREO, Estimator, measure
from app.estimation.plate_tradeoff import tradeoff
from app.world.plate_scene import INTRINSICS, PlateMotion, PlatePath
from lessons.s4c_estimation.sample import frame, plate_run

LESSON = get_lesson("4c-estimation")


def _run(samples: int, **values):
    params = LESSON.resolve(values)
    loop = LESSON.build(params)
    for _ in range(samples):
        loop.step()
    return loop, params


def test_heavy_smoothing_lags_and_loses_to_the_per_frame_estimate() -> None:
    """What step 9 says: 1/50 of the default process noise, over a 10 s run."""
    params = LESSON.resolve({"ekf_accel": 0.002, "ekf_angular_accel": 0.5})
    curve = tradeoff(plate_run(params))
    at = int(np.flatnonzero(curve["factor"] == 1.0)[0])
    assert curve["lag_ms"][at] > 50.0 > abs(curve["raw_lag_ms"])
    assert curve["jitter_mm"][at] < 0.2 * curve["raw_jitter_mm"]
    assert curve["error_mm"][at] > curve["raw_error_mm"]


def test_a_camera_orientation_error_grows_the_stereo_error_tenfold() -> None:
    """What the last step says: 0.5 deg on camera 2 takes the pose error from ~1 to > 10 mm."""
    exact = frame(_run(0, estimator="stereo_pose")[0]).errors["stereo_pose"][0]
    wrong = frame(_run(0, rotation_error_deg=0.5)[0]).errors["stereo_pose"][0]
    assert exact < 2.0 and wrong > 10.0


def test_a_wrong_focal_length_fools_the_refinement_not_the_dlt() -> None:
    """What step 6 says: the DLT (which estimates K) stays exact; the refinement, with K
    believed 10 % too long, puts the plate farther away, and still fits the image."""
    e = frame(_run(0, focal_error=0.1, noise_px=0.0)[0])
    assert e.dlt_calibration[0, 0] == pytest.approx(INTRINSICS[0].focal_px[0], rel=1e-9)
    assert pose_error(e.T_cam_target, e.dlt_pose)[0] < 1e-6  # [mm]
    z_true, z_refined = e.T_cam_target[2, 3], e.points6.T_cam_obj[2, 3]
    assert z_refined > 1.05 * z_true and e.errors["points6"][0] > 50.0
    assert e.points6.rms_px < 1.0


def test_single_camera_ghosts_are_placed_from_camera_1() -> None:
    loop, _ = _run(3, estimator="points6", noise_px=0.0)
    view = loop.view()
    ghost = next(f for f in view.frames if f.name == "estimate")
    truth = next(f for f in view.frames if f.name == "target")
    np.testing.assert_allclose(ghost.T_world, truth.T_world, atol=1e-9)


@pytest.mark.parametrize("estimator", list(Estimator))
def test_every_estimator_draws_its_images_plots_and_numbers(estimator) -> None:
    loop, _ = _run(5, estimator=estimator)
    view = loop.view()
    assert len(view.images) == (2 if estimator in STEREO else 1)
    assert all(p.image_rgb.shape == (480, 640, 3) for p in view.images)
    assert view.plots and all(len(s[1]) == len(p.x) for p in view.plots for s in p.series)
    assert view.readout and estimator.label in view.metric and "no estimate" not in view.metric


def test_out_of_view_is_shown_not_raised() -> None:
    """Close to the cameras the swaying plate leaves the image: the estimators say why."""
    params = LESSON.resolve({"distance_m": 0.5})
    run = plate_run(params)
    rig = run.rig()
    k = next(k for k in range(250) if np.isnan(measure(rig, run, k)[0].px[0]).any())
    loop = LESSON.build(params)
    loop.k = k  # jump to that sample (the filter starts there)
    e = frame(loop)
    assert e.notes
    for estimator in Estimator:
        loop.params["estimator"] = estimator
        view = loop.view()
        if estimator in e.notes:
            assert "no estimate" in view.metric and "no estimate" in view.readout


def test_live_parameters_act_at_the_next_frame_and_runs_are_deterministic() -> None:
    params = LESSON.defaults()
    a = LESSON.build(params)
    b = LESSON.build(params)
    for _ in range(5):
        a.step()
        b.step()
    assert a.csv() == b.csv()
    LESSON.configure(a, {**params, "noise_px": 0.0})
    a.step()
    assert a.rows[-1]["points6_mm"] < 1e-6 < b.rows[-1]["points6_mm"]


def test_the_plate_and_its_path() -> None:
    path = plate_run(LESSON.defaults()).path
    T = path.T_world_target(0.0)
    offset, turn = path.offsets([0.0])
    np.testing.assert_allclose(T[:3, 3], path.rest_position() + offset[0])
    still = PlatePath(PlateMotion.STILL, path.speed, path.distance_m)
    np.testing.assert_allclose(still.T_world_target(3.0), still.T_world_target(0.0))
    drift = PlatePath(PlateMotion.DRIFT, path.speed, path.distance_m)
    positions = drift.positions_in(np.eye(4), np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(positions[2] - positions[1], positions[1] - positions[0])
    R = [drift.T_world_target(t)[:3, :3] for t in (1.0, 2.0, 3.0)]
    np.testing.assert_allclose(R[2] @ R[1].T, R[1] @ R[0].T, atol=1e-12)  # a constant turn
    assert geo.rotation_angle(R[1] @ R[0].T) > 0.01


def test_bad_values_are_refused_with_a_message() -> None:
    with pytest.raises(ParamError, match="estimator"):
        LESSON.resolve({"estimator": "magic"})
    with pytest.raises(ParamError, match=re.escape("one of ellipse | plane | points6 | ekf")):
        LESSON.resolve(texts={"estimator": "4 points"})  # neither a key nor a label
    # the label the dropdown shows is taken for its key
    assert LESSON.resolve(texts={"estimator": "4 coplanar points"})["estimator"] == "plane"
    with pytest.raises(ParamError, match="out of range"):
        LESSON.resolve({"noise_px": -1.0})


def test_the_record_has_every_estimator() -> None:
    loop, _ = _run(3)
    header = next(line for line in loop.csv().splitlines() if not line.startswith("#"))
    header = header.split(",")
    for key in Estimator:
        assert f"{key}_mm" in header and f"{key}_deg" in header


def test_the_estimators_are_keys_with_the_labels_the_browser_shows() -> None:
    """``--set estimator=plane``; the dropdown shows "4 coplanar points"."""
    param = LESSON.param("estimator")
    assert param.choice_values == ("ellipse", "plane", "points6", "ekf", "stereo_point",
                                   "stereo_pose")  # fmt: skip
    assert param.choice_label("plane") == "4 coplanar points"
    assert param.choice_from_label("6+ points") is Estimator.POINTS6
    assert LESSON.resolve(texts={"estimator": "stereo_pose"})["estimator"] is Estimator.STEREO_POSE

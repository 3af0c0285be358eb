"""Lesson 2e-configurations beyond its checks: live changes, the view, guided steps, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from app.calibration.calibrate import DISTORTION_MODELS, HAND_EYE_METHODS
from app.calibration.choices import Distortion, HandEyeMethod
from app.calibration.workcell import DEFAULT_SETTING
from app.core.camera import Intrinsics
from app.course.lesson import ParamError, get_lesson
from app.world.configurations import CONFIGURATIONS
from lessons.s2e_configurations.choices import Configuration
from lessons.s2e_configurations.motion import HOLD_S, MOVE_S, arm_q, calibrations, tour_position

LESSON = get_lesson("2e-configurations")


def _live(loop, **changes):
    """Change parameters the way the runner does: configure, then the next tick."""
    params = {**loop.params, **changes}
    LESSON.configure(loop, LESSON.resolve(params))
    return loop.params


def test_live_change_recalibrates_at_the_next_tick() -> None:
    loop = LESSON.build(LESSON.defaults())
    assert calibrations(loop).intrinsic.n_views == 12
    _live(loop, views=20, noise_px=0.5)
    loop.step()
    cal = calibrations(loop)
    fresh = calibrations(LESSON.build(LESSON.resolve({"views": 20, "noise_px": 0.5})))
    assert cal.intrinsic.n_views == 20
    np.testing.assert_array_equal(cal.intrinsic.K, fresh.intrinsic.K)  # a pure function
    _live(loop, motions=14)
    assert calibrations(loop).hand_eye.n_stations == 15


def test_results_are_the_estimated_camera() -> None:
    """What a later run would believe: an Intrinsics and a T_ee_cam, close to the truth."""
    cal = calibrations(LESSON.build(LESSON.defaults()))
    est = cal.intrinsic.intrinsics
    assert isinstance(est, Intrinsics)
    np.testing.assert_allclose(est.K, cal.intrinsic.K, rtol=1e-12)
    truth = cal.intrinsic.truth
    assert abs(est.focal_px[0] / truth.focal_px[0] - 1) < 0.01
    mm, deg = cal.hand_eye.errors
    assert cal.hand_eye.T_ee_cam.shape == (4, 4) and mm < 10 and deg < 1


def test_view_shows_every_camera_with_its_image() -> None:
    loop = LESSON.build(LESSON.defaults())
    loop.step()
    view = loop.view()
    assert [c.name for c in view.cameras] == ["eye-in-hand", "fixed", "agile"]
    assert all(c.image_rgb.shape == (480, 640, 3) for c in view.cameras)
    assert [p.name for p in view.images][-1] == "coverage"
    assert all(p.image_rgb.dtype == np.uint8 for p in view.images)
    assert view.arm_q is not None and view.arm_q.shape == (7,)
    assert "f_x [px]" in view.readout and "ᵉx_c" in view.readout
    for plot in view.plots:
        assert all(len(series[1]) == len(plot.x) for series in plot.series)
    for conf in ("fixed", "agile"):
        _live(loop, configuration=conf)
        assert loop.view().cameras  # every configuration draws


def test_a_tour_holds_each_station() -> None:
    """During a hold the arm is exactly at the station the calibration used."""
    loop = LESSON.build(LESSON.resolve({"arm": "hand-eye stations"}))
    stations = calibrations(loop).stations
    for i in range(3):
        t = (i + 0.5) * (MOVE_S + HOLD_S) + MOVE_S / 2
        assert tour_position(loop, t) == (i, 1.0)
        np.testing.assert_array_equal(arm_q(loop, t), stations[i].q)


def test_degenerate_settings_are_shown_not_raised() -> None:
    loop = LESSON.build(LESSON.resolve({"views": 2, "motions": 1}))
    loop.step()
    cal = calibrations(loop)
    assert not cal.hand_eye.ok and "at least 3" in cal.hand_eye.message
    view = loop.view()
    assert "not calibrated" in view.readout
    assert "e_x_c: not calibrated" in view.metric
    one = LESSON.build(LESSON.resolve({"motion_set": "one axis", "arm": "hand-eye stations"}))
    for _ in range(40):
        one.step()
    assert calibrations(one).hand_eye.axes_spread_deg < 1e-6
    assert one.view().images


def test_bad_values_are_refused_with_the_range() -> None:
    with pytest.raises(ParamError, match="2 to 30"):
        LESSON.resolve({"views": 1})
    with pytest.raises(ParamError, match="one of eye-in-hand"):
        LESSON.resolve({"configuration": "on the ceiling"})
    with pytest.raises(ParamError, match="did you mean"):
        LESSON.resolve(texts={"view": "3"})


def test_errors_chain_as_the_step_says() -> None:
    """Clean stations, noisy intrinsics: the calibrated PnP passes the error into e_x_c."""
    base = {"he_noise_px": 0.0, "noise_px": 2.0}
    chained = calibrations(LESSON.build(LESSON.resolve(base))).hand_eye.errors
    direct = calibrations(LESSON.build(LESSON.resolve({**base, "pnp_intrinsics": "true"})))
    assert chained[0] > 5 * direct.hand_eye.errors[0]


def test_the_choices_are_the_keys_the_workcell_takes() -> None:
    """The lesson's enums name exactly what app.calibration and app.world accept."""
    assert tuple(Configuration) == CONFIGURATIONS
    assert tuple(Distortion) == tuple(DISTORTION_MODELS)
    assert tuple(HandEyeMethod) == tuple(HAND_EYE_METHODS)
    defaults = LESSON.defaults()
    assert {k: defaults[k] for k in DEFAULT_SETTING} == DEFAULT_SETTING
    assert LESSON.resolve(texts={"motion_set": "one axis"})["motion_set"] == "one axis"

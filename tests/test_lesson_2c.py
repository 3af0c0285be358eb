"""Lesson 2c-projection beyond its checks: the view, live changes, degenerate settings, steps."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.core import geometry as geo
from app.core.camera import PERSPECTIVE, fit_affine
from app.course.lesson import ParamError, get_lesson
from app.imaging import palette
from lessons.s2c_projection import analysis as s2c
from lessons.s2c_projection.view import panel_images

LESSON = get_lesson("2c-projection")


def test_parameters_are_declared_and_live() -> None:
    names = {p.name for p in LESSON.params}
    assert {"distance_m", "depth_m", "fit_at", "patch_m", "data", "overlay"} <= names
    assert all(p.live for p in LESSON.params), "a static scene: every change acts at once"


def test_default_view_shows_three_images_the_scene_and_two_plots() -> None:
    loop = LESSON.build(LESSON.defaults())
    assert loop.step()
    view = loop.view()
    assert [p.name for p in view.images] == ["perspective", "scaled orthographic", "affine"]
    for panel in view.images:
        assert panel.image_rgb.shape == (480, 640, 3) and panel.image_rgb.dtype == np.uint8
    assert len(view.cameras) == 1 and view.cameras[0].image_rgb is view.images[0].image_rgb
    assert len(view.plots) == 2
    for plot in view.plots:
        assert np.all(np.diff(plot.x) > 0)
        assert all(len(values) == len(plot.x) for _, values in plot.series)
    assert "scaled orthographic (17)" in view.readout and "fitted [A | c]" in view.readout
    assert "px" in view.metric


def test_box_sits_in_front_of_the_camera_in_3d() -> None:
    view = LESSON.build(LESSON.defaults()).view()
    cam = view.cameras[0].T_world_cam
    edges = [line for line in view.lines if line.name.startswith("box edge")]
    assert len(edges) == 12
    corners_w = np.vstack([line.points_world for line in edges])
    corners_cam = geo.transform_points(geo.inverse(cam), corners_w)
    z = corners_cam[:, 2]
    assert_allclose([z.min(), z.max()], [0.8, 1.2], atol=1e-12)  # distance 1 m, depth 0.4 m


def test_numbers_agree_with_the_equations_written_out() -> None:
    """The lesson's errors are (16) vs (17) per corner, and its fit is fit_affine on the cube."""
    params = LESSON.defaults()
    a = s2c.Analysis(params)
    P = s2c.box_corners(params)
    lam, pixel = s2c.INTRINSICS.focal_m, s2c.INTRINSICS.pixel_size_m[0]
    uv16 = lam * P[:, :2] / P[:, 2:3]
    uv17 = lam / params["distance_m"] * P[:, :2]
    expected = np.linalg.norm(uv16 - uv17, axis=1) / pixel
    m = LESSON.run().metrics()
    assert m["ortho_rms_px"] == pytest.approx(np.sqrt(np.mean(expected**2)), rel=1e-12)
    assert m["ortho_max_px"] == pytest.approx(expected.max(), rel=1e-12)
    Q = s2c.calibration_points(params)
    assert len(Q) == 27
    assert_allclose(Q.mean(axis=0), s2c.fit_point(params), atol=1e-15)
    fit = fit_affine(Q, PERSPECTIVE.project_uv(Q, lam))
    assert_allclose(a.fit.model.A, fit.model.A, rtol=1e-13)
    uv18 = P @ fit.model.A.T + fit.model.c
    affine = np.linalg.norm(uv18 - uv16, axis=1) / pixel
    assert m["affine_rms_px"] == pytest.approx(np.sqrt(np.mean(affine**2)), rel=1e-12)


def test_images_are_drawn_where_the_models_project() -> None:
    """A box corner's pixel carries its model's colour (catches a flipped axis or offset)."""
    a = s2c.Analysis(LESSON.resolve({"overlay": False}))
    images = panel_images(a)
    to_px = s2c.INTRINSICS.image_to_px
    models = (None, a.ortho, a.fit.model)
    colours = (palette.PERSPECTIVE_MODEL, palette.ORTHOGRAPHIC_MODEL, palette.AFFINE_MODEL)
    for image, model, colour in zip(images, models, colours, strict=True):
        for p in to_px(a.uv(model)):
            col, row = int(round(p[0])), int(round(p[1]))
            patch = image[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3).astype(int)
            assert np.min(np.abs(patch - colour).sum(axis=1)) < 60, (model, p)


def test_a_live_change_redraws_and_an_unchanged_setting_is_cached() -> None:
    params = LESSON.defaults()
    loop = LESSON.build(params)
    first = loop.view()
    assert loop.view() is first
    LESSON.configure(loop, {**params, "distance_m": 3.0})
    loop.step()
    second = loop.view()
    assert second is not first
    assert loop.metrics()["ortho_rms_px"] < 0.2 * LESSON.run().metrics()["ortho_rms_px"]
    # one row per setting: the start (distance 1 m), then the change
    assert [row["depth_ratio"] for row in loop.rows] == [
        pytest.approx(0.4 / 1.0),
        pytest.approx(0.4 / 3.0),
    ]


def test_a_box_reaching_the_camera_is_shown_not_raised() -> None:
    params = LESSON.resolve({"distance_m": 0.2, "depth_m": 1.0})
    loop = LESSON.build(params)
    assert loop.step()
    view = loop.view()
    m = loop.metrics()
    assert np.isnan(m["ortho_rms_px"]) and m["nearest_m"] == pytest.approx(-0.3)
    assert "Cannot compare" in view.readout and "distance_m" in view.readout
    assert "no comparison" in view.metric
    red = np.all(view.images[0].image_rgb == palette.WARNING_ON_DARK, axis=2)
    assert red.any(), "the warning is written on the images"
    for plot in view.plots:  # the depth sweep keeps only the settings in front of the camera
        assert all(np.isfinite(values).all() for _, values in plot.series)
    rows = [line for line in loop.csv().splitlines() if not line.startswith("#")]
    assert len(rows) == 2  # the header and the one setting: recorded, not raised


def test_bad_values_are_refused_with_the_range() -> None:
    with pytest.raises(ParamError, match="0.2 to 5 m"):
        LESSON.resolve(texts={"distance_m": "0.1"})
    with pytest.raises(ParamError, match="one of perspective | orthographic"):
        LESSON.resolve({"data": "weak-perspective"})


def test_numbers_quoted_by_the_steps_are_the_lessons() -> None:
    def m(**over):
        return LESSON.run(**over).metrics()

    start, far = m(), m(distance_m=4.0)
    assert round(start["ortho_rms_px"]) == 45 and far["ortho_rms_px"] < 3.0
    assert far["depth_ratio"] == pytest.approx(0.1)
    ortho = m(distance_m=1.0, data="orthographic")
    assert ortho["fit_residual_px"] < 1e-12
    on_axis = m(offset_x_m=0.0, offset_y_m=0.0)
    assert round(on_axis["ortho_rms_px"], 1) == round(on_axis["affine_rms_px"], 1) == 21.2
    off_axis = m(offset_x_m=0.5, offset_y_m=0.0)
    assert round(off_axis["ortho_rms_px"]) == 88 and round(off_axis["affine_rms_px"]) == 27
    big = m(patch_m=0.4)
    assert round(start["affine_max_px"]) == 34 and round(big["affine_max_px"]) == 25
    assert start["affine_at_fit_px"] < 1.0 < big["affine_at_fit_px"]
    assert m(patch_m=1.0)["affine_rms_px"] > start["affine_rms_px"]  # "and is worse"


def _at_p0_px(readout: str) -> float:
    return float(readout.split("affine error at P0 ", 1)[1].split(" px", 1)[0])


def test_the_readout_shows_the_error_at_p0_that_step_7_names() -> None:
    """Issue 12: step 7 says the error at P0 rises from a fraction of a pixel to several
    pixels; the readout shows it (the fitted affine camera against (16) at P0)."""
    step7 = LESSON.steps[6]
    assert "readout's affine error at P0" in step7.try_this
    before = LESSON.run(**step7.setup)
    after = LESSON.run(**step7.setup, **step7.tries)
    shown = [_at_p0_px(loop.view().readout) for loop in (before, after)]
    assert shown == [round(loop.metrics()["affine_at_fit_px"], 2) for loop in (before, after)]
    assert shown[0] < 1.0 and shown[1] > 2.0

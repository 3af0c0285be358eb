"""Lesson 2d-features beyond its checks: parameters, live changes, the view, guided steps."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.core import geometry as geo
from app.course.lesson import ParamError, get_lesson
from lessons.s2d_features.scene import shot, take
from tests.walk_steps import uplot_draws_nothing

LESSON = get_lesson("2d-features")


def _params(**over):
    return LESSON.resolve(over)


def test_pose_sliders_are_live_numbers() -> None:
    for name in ("x", "y", "z", "rx", "ry", "rz", "supersample", "noise", "motion"):
        p = LESSON.param(name)
        assert p.live, name
    assert LESSON.param("z").kind == "float" and LESSON.param("rz").unit == "deg"
    assert not LESSON.param("seed").live


def test_the_pose_is_the_sliders() -> None:
    loop = LESSON.build(_params(x=0.01, y=-0.02, z=0.7, rx=10.0, ry=-5.0, rz=30.0))
    expected = geo.pose_from_xyz_deg((0.01, -0.02, 0.7, 10.0, -5.0, 30.0))
    np.testing.assert_allclose(shot(loop).T_cam_target, expected, atol=1e-15)


def test_view_shows_image_table_and_scene() -> None:
    loop = LESSON.build(LESSON.defaults())
    assert loop.step()
    view = loop.view()
    assert view.images and view.images[0].image_rgb.shape == (480, 640, 3)
    assert view.cameras[0].image_rgb is view.images[0].image_rgb
    assert view.planes and view.planes[0].side == pytest.approx(0.30)
    for label in ("P1 (x1, y1)", "d12", "α12", "area A", "μ20", "ellipse centre",
                  "(Hough)", "Image of the circle's centre"):  # fmt: skip
        assert label in view.readout, label
    assert view.readout.count("✓") == 12 and "✗" not in view.readout
    assert "worst difference / tolerance" in view.metric
    # The table has as many cells in every row (no stray '|' in a label).
    rows = [r for r in view.readout.splitlines() if r.startswith("|")]
    assert len({r.count("|") for r in rows}) == 1


def test_live_depth_change_scales_the_area() -> None:
    params = _params(rx=0.0, ry=0.0, rz=0.0, z=0.6)
    loop = LESSON.build(params)
    area_near = shot(loop).measured.area
    LESSON.configure(loop, {**params, "z": 1.2})
    area_far = shot(loop).measured.area
    assert area_near / area_far == pytest.approx(4.0, rel=2e-3)


def test_a_cut_shape_is_shown_not_raised() -> None:
    loop = LESSON.build(_params(x=0.03, z=0.3, rx=0.0, ry=0.0, rz=0.0))
    view = loop.view()
    assert "cut by the image border" in view.readout
    assert "of 12 parameters" in view.metric


def test_sweep_moves_the_target_and_records_a_deterministic_csv() -> None:
    params = _params(motion="sweep", noise=3.0, seed=5)
    a = LESSON.build(params)
    for _ in range(6):
        a.step()
    b = LESSON.build(params)
    for _ in range(6):
        b.step()
    assert a.csv() == b.csv()
    assert len(a.rows) == 6 and a.rows[0]["d12_px"] != a.rows[-1]["d12_px"]
    m = a.metrics()
    assert m["images"] == 6 and np.isfinite(m["worst_ratio_over_run"])
    view = a.view()
    assert len(view.plots[0].x) == 6
    assert "noise 3 grey levels" in view.metric


def test_the_still_view_is_cached_until_a_parameter_changes() -> None:
    loop = LESSON.build(LESSON.defaults())
    first = shot(loop)
    loop.step()
    assert shot(loop) is first
    LESSON.configure(loop, {**LESSON.defaults(), "supersample": 2})
    assert shot(loop) is not first


def test_bad_values_are_refused_with_the_range() -> None:
    with pytest.raises(ParamError, match="0.3 to 2 m"):
        LESSON.resolve(texts={"z": "5"})
    with pytest.raises(ParamError, match="one of still"):
        LESSON.resolve({"motion": "spin"})
    with pytest.raises(ParamError, match="whole number"):
        LESSON.resolve({"supersample": 2.5})


def test_what_the_steps_promise_happens() -> None:
    """The numbers the steps point at: rz turns alpha12 by the same angle, keeps d12."""
    base = take(geo.pose_from_xyz_deg((0, 0, 0.6, 0, 0, 10)))
    turned = take(geo.pose_from_xyz_deg((0, 0, 0.6, 0, 0, 100)))
    a0, a1 = base.measured, turned.measured
    assert np.degrees(a1.orientation - a0.orientation) == pytest.approx(90.0, abs=0.05)
    assert a1.distance == pytest.approx(a0.distance, abs=0.1)
    g0, g1 = base.analytic, turned.analytic  # exactly, from geometry
    assert np.degrees(g1.orientation - g0.orientation) == pytest.approx(90.0, abs=1e-9)
    assert g1.distance == pytest.approx(g0.distance, rel=1e-12)
    hough = [s.difference["line_hough"] for s in (base, turned)]
    fine = [s.difference["line"] for s in (base, turned)]
    assert min(hough) > max(fine)


def test_the_plots_stay_drawn_when_a_parameter_is_lost() -> None:
    """Issue 12: the 'measured - projected' plot went blank after motion = sweep. A parameter
    not in the image is NaN, and uPlot (viser's client) blanks an auto-ranged chart whose
    series starts with NaN; both plots now have a fixed range over the finite values."""
    lost = {"z": 0.4, "rx": 50.0, "rz": 45.0, "supersample": 1, "noise": 8.0}  # P1 is lost
    params = _params(**lost)
    loop = LESSON.build(params)
    for _ in range(3):
        loop.step()
    LESSON.configure(loop, _params(**lost, motion="sweep"))
    for _ in range(10):
        loop.step()
    plots = loop.view().plots
    first = dict((label, values) for label, values in plots[0].series)
    assert np.isnan(first["P1 [px]"][0]) and np.isfinite(first["P1 [px]"][-1])
    for plot in plots:
        finite = np.concatenate([v[np.isfinite(v)] for _, v in plot.series])
        low, high = plot.y_range
        assert low == 0.0 and finite.max() <= high <= 2.0 * max(finite.max(), 1.0)
        assert not uplot_draws_nothing(plot)
    assert uplot_draws_nothing(dataclasses.replace(plots[0], y_range=None)), "the hazard"


def test_step_8_ticks_on_the_sweep_it_asks_for_not_on_earlier_images() -> None:
    """Its condition counted all images: switched to sweep after 20 still ones it ticked at
    once. It asks for 20 images of the sweep, all within the tolerance."""
    step = LESSON.steps[7]
    params = LESSON.defaults()
    loop = LESSON.build(params)
    for _ in range(25):
        loop.step()
    params = LESSON.resolve({"motion": "sweep"})
    LESSON.configure(loop, params)
    loop.step()
    assert not step.done(loop, params)
    while not step.done(loop, params):
        assert loop.k < 60, "the sweep's images should tick it"
        loop.step()
    assert sum(row["sweep"] for row in loop.rows) == 20

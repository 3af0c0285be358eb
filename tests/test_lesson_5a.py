"""Lesson 5a-image-jacobian beyond its checks: the fields, the readout, the steps, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.core.features import jacobian_point_motion
from app.core.jacobian_fields import COLUMN_NAMES, column_fields, image_grid
from app.course.lesson import ParamError, get_lesson
from app.imaging import palette
from lessons.s5a_image_jacobian import model, view

LESSON = get_lesson("5a-image-jacobian")
LAM = model.INTRINSICS.focal_m


def test_fields_are_the_columns_of_47_written_out() -> None:
    """Each field is its column of (47) at every grid point (catches a swapped column)."""
    grid = image_grid(3.2e-3, 2.4e-3, 5, 4)
    assert grid.shape == (20, 2)
    assert_allclose(grid.mean(axis=0), 0.0, atol=1e-18)
    z = 1.7
    fields = column_fields(grid, z, LAM)
    u, v = grid[:, 0], grid[:, 1]
    expected = {
        0: (LAM / z + 0 * u, 0 * u),
        1: (0 * u, LAM / z + 0 * u),
        2: (-u / z, -v / z),
        3: (-u * v / LAM, (-(LAM**2) - v**2) / LAM),
        4: ((LAM**2 + u**2) / LAM, u * v / LAM),
        5: (-v, u),
    }
    for j, (du, dv) in expected.items():
        assert_allclose(fields[j, :, 0], du, rtol=1e-14, atol=1e-18)
        assert_allclose(fields[j, :, 1], dv, rtol=1e-14, atol=1e-18)
    assert_allclose(column_fields(grid, z, LAM, sign=-1.0), -fields, rtol=0, atol=0)


def test_the_column_choices_are_the_screws_components_in_order() -> None:
    assert [c.value for c in model.Column][1:] == list(COLUMN_NAMES)


def test_default_view_shows_the_mosaic_the_matrix_and_the_points() -> None:
    loop = LESSON.build(LESSON.defaults())
    assert loop.step()
    view = loop.view()
    assert [p.name for p in view.images] == ["jacobian fields"]
    assert view.images[0].image_rgb.shape == (480, 960, 3)
    assert view.images[0].image_rgb.dtype == np.uint8
    assert "[mm/s per m/s]" in view.readout and "[mm/s per rad/s]" in view.readout
    assert "2 x 6, rank 2" in view.readout
    # the readout's numbers are (47) at the default point, in mm
    P = np.array([0.1, -0.05, 1.0])
    J = jacobian_point_motion(LAM * P[None, :2] / P[2], P[2:], LAM)
    for cols in (slice(0, 3), slice(3, 6)):
        for name, row in zip("uv", J[:, cols], strict=True):
            assert name + "".join(f"{1e3 * x + 0.0:9.3f}" for x in row) in view.readout
    single = LESSON.build(LESSON.resolve({"column": "wz"})).view()
    assert single.images[0].image_rgb.shape == (480, 640, 3)
    assert len(view.points) == 1 and len(view.cameras) == 1


def test_the_point_arrow_is_drawn_where_the_point_is() -> None:
    a = model.Analysis(LESSON.resolve({"u_px": 150.0, "v_px": 333.0}))
    assert_allclose(model.INTRINSICS.image_to_px(a.uv[0]), [150.0, 333.0], atol=1e-12)
    image = view.field_image(a, 0)
    px = model.INTRINSICS.image_to_px(a.uv[0])
    r, c = int(round(px[1])), int(round(px[0]))
    assert tuple(image[r, c]) == palette.ERROR


def test_arrows_flip_with_the_motion_and_shrink_with_depth() -> None:
    base = LESSON.defaults()
    near = model.Analysis(base)
    cam = model.Analysis({**base, "motion": "camera"})
    far = model.Analysis({**base, "z_m": 2.0})
    assert_allclose(cam.J, -near.J, rtol=0, atol=0)
    assert_allclose(2.0 * far.J[:, :3], near.J[:, :3], rtol=1e-14)
    assert_allclose(far.J[:, 3:], near.J[:, 3:], rtol=1e-14)
    assert not np.array_equal(view.field_image(near, 0), view.field_image(cam, 0))


def test_stacked_points_outside_the_image_are_shown_not_raised() -> None:
    params = LESSON.resolve({"u_px": 639.0, "v_px": 479.0, "z_m": 0.2, "n_points": 6})
    loop = LESSON.build(params)
    loop.run()
    view = loop.view()
    # pixels (639, 479) in; (439, 359) in; (819, 379), (659, 629), (489, 579), (839, 619) out
    assert "4 of the stacked points lie outside the image" in view.readout
    assert "12 x 6, rank 6" in view.readout
    assert (model.points_cam(loop.params)[:, 2] > 0).all()


def test_bad_values_are_refused_with_the_range() -> None:
    with pytest.raises(ParamError, match="0.2 to 5 m"):
        LESSON.resolve(texts={"z_m": "0"})
    with pytest.raises(ParamError, match="one of all six"):
        LESSON.resolve({"column": "Tw"})
    with pytest.raises(ParamError, match="out of range"):
        LESSON.resolve({"n_points": 7})

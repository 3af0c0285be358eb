"""The stereo rig (app/world/stereo_rig.py): geometry, beliefs, measurements, reconstruction."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.views.stereo import rig_views
from app.estimation.stereo import triangulate_rig
from app.world.stereo_rig import StereoRig

AIM = (1.0, 0.0, 0.5)
INTRINSICS = (Intrinsics(), Intrinsics(focal_m=0.006, principal_point_px=(328.0, 236.0)))


def _rig(**errors) -> StereoRig:
    rig = StereoRig.verging((0.0, 0.0, 0.5), AIM, 0.4, INTRINSICS)
    return rig.replace_camera(1, rig[1].with_errors(**errors)) if errors else rig


def _points(n: int = 20) -> np.ndarray:
    rng = np.random.default_rng(1)
    return np.asarray(AIM) + rng.uniform(-0.1, 0.1, (n, 3))


def test_the_cameras_verge_on_the_aim_point_a_baseline_apart() -> None:
    rig = _rig()
    assert rig.baseline_m == pytest.approx(0.4)
    assert rig[0].T_world_cam[1, 3] > 0 > rig[1].T_world_cam[1, 3]  # camera 1 on the left
    for cam in rig.cameras:
        px = cam.project(np.array([AIM])).px[0]
        np.testing.assert_allclose(px, cam.intrinsics.principal_point_px, atol=1e-9)
        assert cam.T_world_cam[2, 0] == pytest.approx(0.0, abs=1e-12)  # level: x is horizontal


def test_calibration_errors_are_beliefs_of_the_stated_size() -> None:
    cam = _rig(rotation_error_deg=0.5, position_error_mm=3.0, focal_error=0.1)[1]
    T, B = cam.T_world_cam, cam.T_world_cam_believed
    assert np.degrees(geo.rotation_angle(T[:3, :3].T @ B[:3, :3])) == pytest.approx(0.5)
    assert 1e3 * np.linalg.norm(B[:3, 3] - T[:3, 3]) == pytest.approx(3.0)
    assert cam.intrinsics_believed.focal_m == pytest.approx(1.1 * cam.intrinsics.focal_m)
    assert cam.intrinsics is INTRINSICS[1]  # the truth is untouched


def test_exact_calibration_reconstructs_exactly_and_an_error_grows_the_error() -> None:
    P = _points()
    errors = []
    for deg in (0.0, 0.25, 0.5, 1.0):
        rig = _rig(rotation_error_deg=deg)
        out = triangulate_rig(rig, rig.measure(P))
        errors.append(np.linalg.norm(out.points_a - P, axis=1).mean())
    assert errors[0] < 1e-12
    assert np.all(np.diff(errors) > 0)


def test_points_out_of_view_are_nan_and_the_noise_stream_does_not_depend_on_them() -> None:
    rig = _rig()
    P = _points(6)
    seen = rig.measure(P, 1.0, np.random.default_rng(7))
    P_far = P.copy()
    P_far[2] = (-1.0, 0.0, 0.5)  # behind both cameras
    partly = rig.measure(P_far, 1.0, np.random.default_rng(7))
    for a, b in zip(seen, partly, strict=True):
        assert np.all(np.isnan(b[2]))
        np.testing.assert_array_equal(np.delete(a, 2, axis=0), np.delete(b, 2, axis=0))
    assert np.all(np.isnan(triangulate_rig(rig, partly).points_a[2]))


def test_views_give_a_frustum_per_camera_and_a_panel_per_image() -> None:
    rig = _rig()
    image = np.zeros((4, 4, 3), np.uint8)
    frusta, panels = rig_views(rig, [image, None])
    assert [f.name for f in frusta] == ["camera 1", "camera 2"]
    assert [p.name for p in panels] == ["camera 1 image"] and frusta[0].image_rgb is image


def test_a_rig_needs_a_baseline() -> None:
    with pytest.raises(ValueError, match="baseline"):
        StereoRig.verging((0, 0, 0.5), AIM, 0.0)


def test_the_fundamental_matrix_holds_every_true_pair_and_gives_epipolar_lines() -> None:
    """q2^T F q1 = 0 for the true pixels of one point (different intrinsics in the two
    cameras); F q1 is camera 2's epipolar line of q1: every point on camera 1's ray of q1
    projects onto it."""
    rig = _rig()
    P = _points()
    q1, q2 = (np.column_stack([px, np.ones(len(px))]) for px in rig.measure(P))
    F = rig.fundamental(0, 1)
    scale = np.linalg.norm(F @ q1.T, axis=0)[:2].max()
    assert np.abs(np.einsum("ij,jk,ik->i", q2, F, q1)).max() < 1e-9 * scale
    C1 = rig[0].centre_world
    ray = C1 + np.outer([0.5, 1.0, 2.0], P[0] - C1)  # points of camera 1's ray through P[0]
    line = F @ q1[0]
    q_ray = np.column_stack([rig[1].measure(ray), np.ones(3)])
    assert np.abs(q_ray @ line / np.hypot(*line[:2])).max() < 1e-9  # [px]
    np.testing.assert_allclose(rig.fundamental(1, 0), F.T, atol=1e-12 * np.abs(F).max())

"""The checks of Section II's lessons (2a-2e) can fail: each is fed a plausible bug (a wrong
composition, a wrong Euler order, a sign error in a Jacobian, a camera model with the wrong
reference depth, a calibration without noise, ...) and must fail, naming the sub-claim that
breaks. The bugs are planted with ``monkeypatch`` where the lesson looks the function up."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.calibration import noise_sweep, workcell
from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import AffineProjection, ScaledOrthographicProjection
from app.imaging import feature_shot
from app.imaging.render_features import FeatureRenderer
from app.world.configurations import PanTiltHead
from lessons import s2a_transforms as s2a
from lessons import s2b_velocity as s2b
from lessons import s2c_projection as s2c
from lessons import s2d_features as s2d
from lessons import s2e_configurations as s2e
from lessons.s2c_projection import analysis as s2c_analysis
from lessons.s2c_projection.analysis import DataCamera

# --- 2a-transforms ---------------------------------------------------------------------------


def test_2a_composition_fails_when_8_forgets_to_rotate_the_offset(monkeypatch, check_fails):
    """t_xz = t_yz + t_xy: the translation of (8) without R_xy."""

    def compose_rt(R_x_y, t_x_y, R_y_z, t_y_z):
        return np.asarray(R_x_y) @ R_y_z, np.asarray(t_y_z, dtype=float) + t_x_y

    monkeypatch.setattr(geo, "compose_rt", compose_rt)
    result = check_fails(s2a.LESSON, "composition-7-8", "translation-8")
    assert {c.name for c in result.failed} == {"translation-8"}  # (7) and (6) still hold


def test_2a_rpy_fails_with_the_wrong_euler_order(monkeypatch, check_fails):
    """R = Rx(roll) Ry(pitch) Rz(yaw) in place of Rz Ry Rx: r -> pose no longer inverts
    pose -> r, and at pitch 90 deg it is roll + yaw, not yaw - roll, that counts."""
    monkeypatch.setattr(geo, "rpy_to_rotation", lambda r, p, y: geo.rotation_xyz(r, p, y))
    check_fails(s2a.LESSON, "rpy-round-trip", "r-pose-r", "pose-r-pose", "gimbal-lock")


def test_2a_inverse_fails_when_the_offset_is_not_rotated_back(monkeypatch, check_fails):
    """An inverse with origin -t in place of -R^T t."""

    def inverse(T):
        out = np.eye(4)
        out[:3, :3] = T[:3, :3].T
        out[:3, 3] = -T[:3, 3]
        return out

    monkeypatch.setattr(geo, "inverse", inverse)
    check_fails(s2a.LESSON, "inverse-identity", "pose-times-inverse", "frames-agree")


# --- 2b-velocity -----------------------------------------------------------------------------


def test_2b_point_velocity_fails_with_the_skew_matrix_transposed(monkeypatch, check_fails):
    """sk(P) transposed (sk(P) w = w x P): (13) and (14), which use it, break; (9)-(12) not."""
    skew = geo.skew
    monkeypatch.setattr(geo, "skew", lambda p: skew(p).T)
    result = check_fails(s2b.LESSON, "point-velocity-12-14", "eq-13", "eq-14")
    assert {c.name for c in result.failed} == {"eq-13", "eq-14"}


def test_2b_screw_transform_fails_without_the_lever_arm(monkeypatch, check_fails):
    """A screw moved to another frame as a free vector, T = R T_b, without -(R W_b) x t."""

    def screw_transform(T_a_b, screw_b):
        R = T_a_b[:3, :3]
        return np.concatenate([R @ screw_b[:3], R @ screw_b[3:]])

    monkeypatch.setattr(geo, "screw_transform", screw_transform)
    result = check_fails(s2b.LESSON, "screw-transform", "screw-transform")
    assert {c.name for c in result.failed} == {"screw-transform"}  # the written-out formula holds


def test_2b_arrows_fail_when_the_cross_product_is_reversed(monkeypatch, check_fails):
    """Arrows drawn as P x Omega + T (the cross product the wrong way round)."""
    monkeypatch.setattr(
        s2b, "point_velocities", lambda screw, P: np.cross(P, screw[3:]) + screw[:3]
    )
    check_fails(s2b.LESSON, "arrows-are-velocities", "chord-vs-arrow")


# --- 2c-projection ---------------------------------------------------------------------------


def test_2c_orthography_fails_its_closed_form_about_the_nearest_depth(monkeypatch, check_fails):
    """(17) with the reference depth of the nearest corner, not of the centroid: still exact
    for a flat box and still growing with the depth, but not lambda |(x,y)| |1/z - 1/z_bar|."""

    def about_nearest(cls, P_cam):
        return cls(float(np.asarray(P_cam, dtype=float).reshape(-1, 3)[:, 2].min()))

    monkeypatch.setattr(ScaledOrthographicProjection, "about_centroid", classmethod(about_nearest))
    result = check_fails(s2c.LESSON, "orthographic-error-monotone", "closed-form")
    assert "flat-box-exact" not in {c.name for c in result.failed}


def test_2c_affine_fit_fails_on_data_from_another_orthographic_camera(monkeypatch, check_fails):
    """The calibration points imaged by orthography about the cube's own centroid (not the
    box's): the fit is still exact on its data, but it is not the box's (17)."""

    def data_model(self):
        if self.params["data"] == DataCamera.ORTHOGRAPHIC:
            return ScaledOrthographicProjection.about_centroid(self.patch)
        return None

    monkeypatch.setattr(s2c_analysis.Analysis, "data_model", property(data_model))
    result = check_fails(s2c.LESSON, "affine-fit-exact-on-affine-data", "fit-is-s-I", "image-is-17")
    assert "residual" not in {c.name for c in result.failed}


def test_2c_affine_fit_fails_to_meet_a_taylor_expansion_with_the_wrong_sign(
    monkeypatch, check_fails
):
    """d pi / dz written +lambda x0 / z0^2 (the sign of the third column of A0 flipped): the
    regression no longer tends to it, though it still passes through pi(P0)."""

    def linearization(P0_cam, focal_m):
        x0, y0, z0 = P0_cam
        k = focal_m / z0
        A = k * np.array([[1.0, 0.0, x0 / z0], [0.0, 1.0, y0 / z0]])
        return AffineProjection(A, k * np.array([x0, y0]) - A @ np.array([x0, y0, z0]))

    monkeypatch.setattr(s2c_analysis, "perspective_linearization", linearization)
    result = check_fails(
        s2c.LESSON, "affine-fit-best-near-fit-point", "fit-tends-to-taylor", "fit-order-2"
    )
    assert "taylor-exact-at-p0" not in {c.name for c in result.failed}


# --- 2d-features -----------------------------------------------------------------------------


def test_2d_agreement_fails_with_a_focal_length_half_a_percent_off(monkeypatch, check_fails):
    """F(pose) through a K whose focal length is 0.5 % too long (the rendered camera is
    right): every position-like parameter moves by more than its tolerance."""
    homography = fp.homography

    def wrong_focal(T_cam_target, K):
        K = K.copy()
        K[0, 0] *= 1.005
        K[1, 1] *= 1.005
        return homography(T_cam_target, K)

    monkeypatch.setattr(fp, "homography", wrong_focal)
    result = check_fails(s2d.LESSON, "image-agrees-with-projection", "p1", "p2", "centroid")
    assert "all-measured" not in {c.name for c in result.failed}


def test_2d_centre_check_fails_when_the_ellipse_is_centred_on_the_centre_image(
    monkeypatch, check_fails
):
    """The projected ellipse put at the image of the circle's centre (the misconception the
    lesson warns of): the measured ellipse is not there."""
    project = fp.project_features

    def centre_image_as_centre(target, H):
        f = project(target, H)
        if f.ellipse is not None:
            f.ellipse = dataclasses.replace(f.ellipse, centre=f.circle_centre_image)
        return f

    monkeypatch.setattr(fp, "project_features", centre_image_as_centre)
    result = check_fails(
        s2d.LESSON, "ellipse-centre-is-not-the-centre-image", "fitted-is-conic-centre"
    )
    assert "centre-image-is-off" not in {c.name for c in result.failed}


def test_2d_anti_aliasing_fails_when_the_renderer_drops_the_supersampling(monkeypatch, check_fails):
    """The renderer ignores S and always takes 4 x 4 samples: nothing changes without
    anti-aliasing."""
    render = FeatureRenderer.render
    monkeypatch.setattr(
        FeatureRenderer,
        "render",
        lambda self, T, supersample=4, noise=0.0, rng=None: render(self, T, 4, noise, rng),
    )
    check_fails(s2d.LESSON, "anti-aliasing-sets-the-tolerance", "grows-without-anti-aliasing")


def test_2d_anti_aliasing_fails_with_the_tolerance_of_4_x_4_samples(monkeypatch, check_fails):
    """The edge bound computed for S = 4 whatever S is: one-sample images exceed it."""
    bound = feature_shot.edge_bound_px
    monkeypatch.setattr(feature_shot, "edge_bound_px", lambda S, target=None: bound(4, target))
    check_fails(s2d.LESSON, "anti-aliasing-sets-the-tolerance", "coarse-within-tolerance")


# --- 2e-configurations -----------------------------------------------------------------------


@pytest.fixture
def fresh_calibrations():
    """The workcell's calibrations and sweeps are cached: computed anew with the bug, and
    forgotten after it."""
    caches = (workcell.calibrate, noise_sweep.intrinsic_sweep, noise_sweep.hand_eye_sweep)
    for cached in caches:
        cached.cache_clear()
    yield
    for cached in caches:
        cached.cache_clear()


def test_2e_intrinsics_fail_with_corners_half_a_pixel_off(
    monkeypatch, check_fails, fresh_calibrations
):
    """Every measured corner shifted by (+0.5, +0.5) px (pixel corners taken for pixel
    centres): the principal point comes out half a pixel off, more than detection allows."""
    noisy = workcell.noisy_corners
    monkeypatch.setattr(workcell, "noisy_corners", lambda c, n, rng: noisy(c, n, rng) + 0.5)
    check_fails(s2e.LESSON, "intrinsics-under-noise", "clean-c")


def test_2e_hand_eye_fails_with_the_hand_poses_inverted(
    monkeypatch, check_fails, fresh_calibrations
):
    """A X = X B fed e_x_0 in place of 0_x_e (the eye-to-hand form for an eye-in-hand
    camera): e_x_c is far off even without noise."""
    solve = workcell.calibrate_hand_eye

    def inverted(T_world_ee, T_cam_board, method, truth):
        return solve([geo.inverse(T) for T in T_world_ee], T_cam_board, method, truth)

    monkeypatch.setattr(workcell, "calibrate_hand_eye", inverted)
    check_fails(s2e.LESSON, "hand-eye-recovered", "rms-mm", "rms-deg", "clean-mm", "clean-deg")


def test_2e_errors_grow_too_fast_when_the_noise_is_a_variance(
    monkeypatch, check_fails, fresh_calibrations
):
    """The corner noise drawn with std noise_px^2 (the variance taken for the std): the
    errors still grow, but by the square of the noise range."""
    noisy = workcell.noisy_corners
    monkeypatch.setattr(workcell, "noisy_corners", lambda c, n, rng: noisy(c, n * n, rng))
    result = check_fails(
        s2e.LESSON, "error-grows-with-noise", "focal-proportional", "hand-eye-mm-proportional"
    )
    assert not any(c.name.endswith("-increasing") for c in result.failed)


def test_2e_agile_head_fails_with_the_tilt_sign_flipped(monkeypatch, check_fails):
    """The head tilts down where it should tilt up: the hand leaves the image centre (the
    fixed camera is not concerned)."""
    aim = PanTiltHead.aim

    def flipped(self, point_world):
        pan, tilt = aim(self, point_world)
        return pan, -tilt

    monkeypatch.setattr(PanTiltHead, "aim", flipped)
    result = check_fails(s2e.LESSON, "fixed-camera-image-still", "agile-centred")
    assert "fixed-still" not in {c.name for c in result.failed}

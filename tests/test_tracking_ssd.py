"""The area-based trackers of tutorial VI-B (eqs 61-64): pyramid, normalisation, discrete search,
continuous SSD (forward-additive and inverse-compositional) and the tracker, against textures
rendered with exactly known sub-pixel motion (app/imaging/texture_images.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.imaging.texture_images import Texture, cover, quantise, sequence, translating, truth
from app.tracking import pyramid
from app.tracking.continuous import (
    Aligner,
    Gradient,
    Method,
    Model,
    central_gradients,
    mask_gradients,
    mask_mean,
    solve_64,
)
from app.tracking.discrete_search import (
    Measure,
    coarse_to_fine,
    interpolate_minimum,
    interpolate_minimum_2d,
    search,
    spiral,
    translated_window,
)
from app.tracking.normalise import (
    Normalise,
    Weighting,
    jacobian,
    normalised,
    remove_mean,
    standardise,
    weights,
    zncc,
)
from app.tracking.ssd import SsdSettings, SsdTracker
from app.tracking.window import acquire

TEXTURE = Texture.random(3)
SIDE = 96  # [px] the test images
C0 = np.array([47.5, 47.5])  # a 32 x 32 window's centre in them
RECT = (32.0, 32.0, 32, 32)


def image(offset=(0.0, 0.0), linear=None, texture=TEXTURE, side=SIDE) -> np.ndarray:
    return texture.render((side, side), offset, linear)


# --- the synthetic images ---------------------------------------------------------------------


def test_the_texture_is_exact_at_every_pixel_and_moves_exactly() -> None:
    A = np.array([[1.05, 0.1], [-0.08, 0.97]])
    img = image((2.3, -1.7), A)
    y, x = np.mgrid[0:SIDE:7, 0:SIDE:5]
    assert np.abs(img[y, x] - TEXTURE.at(x, y, (2.3, -1.7), A)).max() < 1e-9
    # the texture point at c0 in frame 0 is at o + A c0 in the moved frame, with the same value
    c, M = truth(C0, (0, 0), None, (2.3, -1.7), A)
    assert np.allclose(M, A) and np.isclose(TEXTURE.at(*c, (2.3, -1.7), A), TEXTURE.at(*C0))
    # an integer translation is a shift of the array
    assert np.abs(image((3.0, 2.0))[2:, 3:] - image()[:-2, :-3]).max() < 1e-9
    assert abs(img.std() - TEXTURE.sd) < 0.25 * TEXTURE.sd


def test_light_noise_cover_and_quantisation_are_as_asked() -> None:
    seq = sequence(TEXTURE, (SIDE, SIDE), RECT, [(0, 0), (0, 0)], contrast=[1, 1.5],
                   brightness=[0, 20], covered=[0, 0.5], eight_bit=False)  # fmt: skip
    a, b = seq.frames
    left = slice(32, 48)  # the covered half of the window (columns 32-47)
    assert np.allclose(b[:, 60:], 1.5 * a[:, 60:] + 20)
    assert np.all(b[32:64, left] == TEXTURE.mean)
    assert quantise(np.array([-3.0, 2.5, 300.0])).tolist() == [0, 2, 255]
    assert cover(np.zeros((4, 4)), (1, 1, 2, 2), 7.0).sum() == 28.0


# --- the pyramid ----------------------------------------------------------------------------


def test_reduce_sums_groups_of_four_and_drops_an_odd_edge() -> None:
    a = np.arange(35.0).reshape(5, 7)
    r = pyramid.reduce(a)
    assert r.shape == (2, 3)
    assert r[0, 0] == a[0, 0] + a[0, 1] + a[1, 0] + a[1, 1] and r[1, 2] == a[2:4, 4:6].sum()


def test_level_coordinates_follow_the_pixel_centres() -> None:
    """On a linear ramp, the mean of a group is the ramp at the group's centre: a pixel of
    level l sits at from_level((j, i), l) at full resolution, exactly."""
    y, x = np.mgrid[0:64, 0:64].astype(float)
    ramp = 0.3 * x - 0.7 * y + 5.0
    for level, img in enumerate(pyramid.build(ramp, 4)):
        i, j = 3, 5
        x0, y0 = pyramid.from_level((j, i), level)
        assert math.isclose(img[i, j], 0.3 * x0 - 0.7 * y0 + 5.0, abs_tol=1e-9)
    p = np.array([10.3, 20.7])
    assert np.allclose(pyramid.from_level(pyramid.to_level(p, 3), 3), p)
    assert np.allclose(pyramid.to_level(p, 1), (p - 0.5) / 2)
    assert [pyramid.range_factor(n) for n in (1, 2, 3, 4)] == [1, 3, 7, 15]


def test_a_cropped_pyramid_lines_up_with_the_whole_one() -> None:
    img = image()
    whole = pyramid.build(img, 3)
    crop, (ox, oy) = pyramid.crop_build(img, 3, 13, 22, 70, 80)
    assert ox % 4 == 0 and oy % 4 == 0 and ox <= 13 and oy <= 22
    for level in range(3):
        k = 1 << level
        h, w = crop[level].shape
        assert np.allclose(crop[level], whole[level][oy // k : oy // k + h, ox // k : ox // k + w])


# --- normalisation --------------------------------------------------------------------------


def test_zncc_is_blind_to_contrast_and_brightness_and_is_one_minus_half_the_ssd() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(8, 9)), rng.normal(size=(8, 9))
    assert math.isclose(zncc(a, 1.7 * a + 40.0), 1.0) and math.isclose(zncc(a, -a), -1.0)
    sa, sb = standardise(a)[0], standardise(b)[0]
    assert math.isclose(np.mean((sa - sb) ** 2), 2.0 * (1.0 - zncc(a, b)))
    assert np.allclose(normalised(a + 9.0, Normalise.MEAN), remove_mean(a))
    assert np.allclose(normalised(3 * a + 9, Normalise.ZNCC), normalised(a, Normalise.ZNCC))
    w = weights((8, 9), Weighting.GAUSSIAN)
    assert math.isclose(zncc(a, 2.0 * a - 1.0, w), 1.0) and w.max() <= 1.0
    assert weights((8, 9), Weighting.UNIFORM) is None


@pytest.mark.parametrize("kind", [Normalise.MEAN, Normalise.ZNCC])
@pytest.mark.parametrize("weighted", [False, True])
def test_the_jacobian_of_a_normalised_window_is_its_derivative(kind, weighted) -> None:
    rng = np.random.default_rng(1)
    x, J, p = rng.normal(size=30) + 5, rng.normal(size=(30, 3)), rng.normal(size=3)
    w = rng.uniform(0.2, 1.0, 30) if weighted else None
    eps = 1e-6
    fd = (normalised(x + eps * J @ p, kind, w) - normalised(x - eps * J @ p, kind, w)) / (2 * eps)
    assert np.allclose(jacobian(J, x, kind, w) @ p, fd, atol=1e-7)


# --- derivatives: what is exact ---------------------------------------------------------------


def _quadratic(x, y):
    return 3.0 + 0.5 * x - 1.2 * y + 0.03 * x * x + 0.05 * x * y - 0.02 * y * y


def _quadratic_gradient(x, y):
    return 0.5 + 0.06 * x + 0.05 * y, -1.2 + 0.05 * x - 0.04 * y


def test_the_tutorials_masks_are_exact_for_quadratics_at_the_cell_centres() -> None:
    y, x = np.mgrid[0:9, 0:11].astype(float)
    gx, gy = mask_gradients(_quadratic(x, y))
    tx, ty = _quadratic_gradient(x[:-1, :-1] + 0.5, y[:-1, :-1] + 0.5)
    assert np.abs(gx - tx).max() < 1e-12 and np.abs(gy - ty).max() < 1e-12
    # W_t's mask [1 1; 1 1] / 4: the mean of the cell, exact for a bilinear function
    assert np.allclose(mask_mean(x * y), (x[:-1, :-1] + 0.5) * (y[:-1, :-1] + 0.5))
    # the masks as printed give twice the derivative: without the 1/2, (64) would double d
    printed = (x[:-1, 1:] - x[:-1, :-1]) + (x[1:, 1:] - x[1:, :-1])
    assert np.allclose(printed, 2.0)


def test_central_differences_are_exact_for_quadratics_and_their_gain_on_a_wave() -> None:
    y, x = np.mgrid[0:9, 0:11].astype(float)
    gx, gy = central_gradients(_quadratic(x, y))
    tx, ty = _quadratic_gradient(x[1:-1, 1:-1], y[1:-1, 1:-1])
    assert np.abs(gx - tx).max() < 1e-12 and np.abs(gy - ty).max() < 1e-12
    f = 0.15  # [cycles/px]
    wave = np.cos(2 * np.pi * f * x)
    gc, _ = central_gradients(wave)
    gm, _ = mask_gradients(wave)
    true_c = -2 * np.pi * f * np.sin(2 * np.pi * f * x[1:-1, 1:-1])
    true_m = -2 * np.pi * f * np.sin(2 * np.pi * f * (x[:-1, :-1] + 0.5))
    gain_c = np.sin(2 * np.pi * f) / (2 * np.pi * f)
    gain_m = np.sin(np.pi * f) / (np.pi * f)
    assert np.allclose(gc, gain_c * true_c) and np.allclose(gm, gain_m * true_m)


# --- eq (64) and Gauss-Newton -----------------------------------------------------------------


@pytest.mark.parametrize("gradient", list(Gradient))
def test_one_step_of_64_recovers_a_fraction_of_a_pixel(gradient) -> None:
    d = np.array([0.08, -0.05])
    ref = acquire(image(), C0, (32, 32)).pixels
    cur = acquire(image(-d), C0, (32, 32)).pixels  # the texture moved by -d: so must c
    step = solve_64(ref, cur, gradient=gradient)
    assert np.abs(step - (-d)).max() < 0.1 * np.abs(d).max(), step


@pytest.mark.parametrize("gradient", list(Gradient))
def test_inverse_composition_starts_with_the_tutorials_step(gradient) -> None:
    """For a translation the first inverse-compositional update is (64) with c+ = c- + d."""
    off = np.array([0.4, 0.3])
    aligner = Aligner(image(), C0, (32, 32), gradient=gradient)
    reg = aligner.register(image(off), C0, iterations=1)
    big = (34, 34) if gradient == Gradient.CENTRAL else (32, 32)
    ref = acquire(image(), C0, big).pixels
    cur = acquire(image(off), C0, big).pixels
    if gradient == Gradient.CENTRAL:  # the current window's border is not used
        cur[[0, -1], :], cur[:, [0, -1]] = ref[[0, -1], :], ref[:, [0, -1]]
    assert np.allclose(reg.centre, C0 + solve_64(ref, cur, gradient=gradient), atol=1e-9)


def _register(method, model, normalise=Normalise.NONE, gradient=Gradient.CENTRAL, img1=None,
              start=C0, A=None):  # fmt: skip
    aligner = Aligner(image(), C0, (32, 32), model=model, method=method, gradient=gradient,
                      normalise=normalise)  # fmt: skip
    return aligner.register(img1, start, A, iterations=60, tolerance_px=1e-5)


@pytest.mark.parametrize("gradient", list(Gradient))
def test_forward_additive_and_inverse_compositional_agree_on_a_translation(gradient) -> None:
    rng = np.random.default_rng(4)
    for _ in range(6):
        off = rng.uniform(-1.5, 1.5, 2)
        img1 = image(off)
        fa = _register(Method.FORWARD_ADDITIVE, Model.TRANSLATION, gradient=gradient, img1=img1)
        ic = _register(Method.INVERSE_COMPOSITIONAL, Model.TRANSLATION, gradient=gradient,
                       img1=img1)  # fmt: skip
        assert fa.ok and ic.ok and fa.converged and ic.converged
        assert np.abs(fa.centre - ic.centre).max() < 0.005, (fa.centre, ic.centre)
        assert np.abs(ic.centre - (C0 + off)).max() < 0.03


def test_forward_additive_and_inverse_compositional_agree_on_an_affine_warp() -> None:
    A = np.array([[1.04, 0.06], [-0.05, 0.97]])
    off = C0 - A @ C0 + (0.6, -0.8)  # turned and stretched about the window's centre, moved
    c_true, _ = truth(C0, (0, 0), None, off, A)
    img1 = image(off, A)
    fa = _register(Method.FORWARD_ADDITIVE, Model.AFFINE, img1=img1)
    ic = _register(Method.INVERSE_COMPOSITIONAL, Model.AFFINE, img1=img1)
    assert fa.converged and ic.converged
    assert np.abs(fa.centre - ic.centre).max() < 0.005
    assert np.abs(fa.linear - ic.linear).max() < 5e-4
    assert np.abs(ic.centre - c_true).max() < 0.03 and np.abs(ic.linear - A).max() < 2e-3


def test_where_bilinear_sampling_is_exact_both_land_on_the_truth() -> None:
    """On a bilinear image (a + b x + c y + d x y) the bilinear samples are exact, the residual
    vanishes at the truth, and both iterations end there."""
    y, x = np.mgrid[0:SIDE, 0:SIDE].astype(float)
    d = np.array([0.37, -0.61])

    def bilinear(x, y):
        return 100.0 + 0.8 * x - 0.5 * y + 0.02 * x * y

    img0, img1 = bilinear(x, y), bilinear(x - d[0], y - d[1])
    for method in Method:
        al = Aligner(img0, C0, (32, 32), method=method)
        reg = al.register(img1, C0, iterations=100, tolerance_px=1e-10)
        assert np.abs(reg.centre - (C0 + d)).max() < 1e-8, (method, reg.centre - C0)


@pytest.mark.parametrize("kind", list(Normalise))
def test_normalisation_against_brightness_and_contrast(kind) -> None:
    """ZNCC lands where it lands in unchanged light under I' = a I + b (to 1e-6 px: what is
    left is the bilinear sampling's error, ~0.01 px); mean removal does under I' = I + b
    only; plain SSD under neither: a brightness change biases it by tenths of a pixel."""
    off = np.array([0.7, -0.4])

    def found(a, b):
        reg = _register(Method.INVERSE_COMPOSITIONAL, Model.TRANSLATION, kind,
                        img1=a * image(off) + b)  # fmt: skip
        return reg.centre

    same = found(1.0, 0.0)
    assert np.abs(same - (C0 + off)).max() < 0.02
    shift = {name: float(np.abs(found(a, b) - same).max())
             for name, a, b in (("offset", 1.0, 12.0), ("gain", 1.25, 12.0))}  # fmt: skip
    if kind == Normalise.ZNCC:
        assert shift["offset"] < 1e-6 and shift["gain"] < 1e-6, shift
    elif kind == Normalise.MEAN:
        assert shift["offset"] < 1e-6 and shift["gain"] > 0.03, shift
    else:
        assert shift["offset"] > 0.1 and shift["gain"] > 0.3, shift


def test_too_little_texture_is_a_singular_normal_matrix() -> None:
    y, x = np.mgrid[0:SIDE, 0:SIDE].astype(float)
    stripes = 128 + 50 * np.cos(2 * np.pi * x / 9.0)  # no structure along y: the aperture
    for img in (np.full((SIDE, SIDE), 90.0), stripes):
        for method in Method:
            reg = Aligner(img, C0, (32, 32), method=method).register(img, C0)
            assert not reg.ok and "singular" in reg.reason, reg.reason
        r = SsdTracker(img, RECT).update(img)
        assert not r.ok and "singular" in r.reason


# --- discrete search ----------------------------------------------------------------------------


def test_translated_windows_are_the_bilinear_windows_of_eq_60() -> None:
    img = image()
    for c in ((47.5, 47.5), (40.25, 51.8), (30.0, 20.0)):
        ref = acquire(img, c, (20, 24)).pixels
        assert np.abs(translated_window(img, c, (20, 24)) - ref).max() < 1e-12
        q = quantise(img)
        ref8 = acquire(q, c, (20, 24)).pixels
        assert np.abs(translated_window(q, c, (20, 24)) - ref8).max() < 1e-3
    assert translated_window(img, (5.0, 50.0), (20, 20)) is None


def test_candidates_are_ordered_from_most_to_least_likely() -> None:
    D = spiral(3, (1, -1))
    assert len(D) == 49 and len({tuple(d) for d in D}) == 49
    assert tuple(D[0]) == (1, -1)
    dist = np.hypot(*(D - (1, -1)).T)
    assert np.all(np.diff(dist) >= -1e-9)


def test_interpolating_the_scores_is_exact_for_a_parabola_and_a_v() -> None:
    for true in (-0.4, -0.1, 0.0, 0.23, 0.5):
        p = [(k - true) ** 2 + 3.0 for k in (-1, 0, 1)]
        v = [abs(k - true) * 2.0 + 1.0 for k in (-1, 0, 1)]
        assert math.isclose(interpolate_minimum(*p, Measure.SSD), true, abs_tol=1e-12)
        assert math.isclose(interpolate_minimum(*v, Measure.SAD), true, abs_tol=1e-12)
    # a tilted bowl: the 2D quadratic through the 3 x 3 scores finds its minimum exactly
    m, H = np.array([0.3, -0.2]), np.array([[2.0, 0.8], [0.8, 1.0]])
    b, a = np.mgrid[-1:2, -1:2]
    d = np.stack([a - m[0], b - m[1]], axis=-1)
    bowl = 5.0 + 0.5 * np.einsum("...i,ij,...j", d, H, d)
    assert np.allclose(interpolate_minimum_2d(bowl, Measure.SSD), m, atol=1e-12)


@pytest.mark.parametrize("measure", list(Measure))
def test_discrete_search_is_exact_to_the_integer(measure) -> None:
    template = acquire(image(), C0, (32, 32)).pixels
    for d in ((3, -2), (0, 0), (-5, 4), (6, 6)):
        r = search(image(d), template, C0, spiral(6), measure, subpixel=False)
        assert tuple(r.integer) == d and r.score < 1e-9 and r.evaluated == 169
        assert r.on_border == (max(map(abs, d)) == 6)


def test_sub_pixel_refinement_of_the_discrete_minimum() -> None:
    template = acquire(image(), C0, (32, 32)).pixels
    rng = np.random.default_rng(5)
    errors = {m: [] for m in Measure}
    for _ in range(12):
        d = rng.uniform(-4, 4, 2)
        for m in Measure:
            r = search(image(d), template, C0, spiral(6), m)
            assert np.abs(r.integer - d).max() < 0.75  # the nearest integer, or next to it
            errors[m].append(np.abs(r.displacement - d).max())
    assert max(errors[Measure.SSD]) < 0.04, errors  # a quadratic through the 3 x 3 SSD scores
    assert max(errors[Measure.SAD]) < 0.2, errors  # equiangular fits through the SAD scores


def test_early_termination_stops_at_an_acceptable_candidate() -> None:
    template = acquire(image(), C0, (32, 32)).pixels
    d = (2, -1)
    full = search(image(d), template, C0, spiral(6), accept=0.0)
    early = search(image(d), template, C0, spiral(6), accept=0.05)
    assert full.evaluated == full.candidates == 169 and not full.stopped_early
    assert early.stopped_early and early.evaluated < 30 and tuple(early.integer) == d
    # a lax threshold accepts the prior (0, 0); the search goes downhill from it to (1, 0)
    lax = search(image((0.6, 0.0)), template, C0, spiral(6), accept=0.6, subpixel=False)
    assert lax.stopped_early and lax.evaluated <= 16 and tuple(lax.integer) == (1, 0)


def test_coarse_to_fine_finds_the_full_searchs_answer_for_fewer_candidates() -> None:
    img0 = image(side=128)
    c = np.array([63.5, 63.5])
    for levels in (2, 3):
        imgs0 = pyramid.build(img0, levels)
        templates = [translated_window(im, pyramid.to_level(c, lv), (32 >> lv, 32 >> lv))
                     for lv, im in enumerate(imgs0)]  # fmt: skip
        for d in ((7, -5), (-9, 3)):
            found = coarse_to_fine(pyramid.build(image(d, side=128), levels), templates, c, 12)
            full = search(image(d, side=128), templates[0], c, spiral(12))
            assert tuple(found.result.integer) == tuple(full.integer) == d
            assert found.evaluated < full.evaluated / 3, (found.evaluated, full.evaluated)


# --- the tracker --------------------------------------------------------------------------------


def _track(seq, **settings):
    tracker = SsdTracker(seq.frames[0], seq.rect, SsdSettings(**settings))
    errors, results = [], []
    for k in range(1, len(seq)):
        r = tracker.update(seq.frames[k])
        results.append(r)
        errors.append(np.abs(r.centre - seq.centres[k]).max() if r.ok else np.inf)
    return np.array(errors), results


SEQ = translating(TEXTURE, (SIDE, SIDE), RECT, (0.63, -0.41), 16, noise_sd=1.0)


@pytest.mark.parametrize(
    "settings",
    [{}, {"method": "forward-additive"}, {"gradient": "masks"}, {"model": "affine"},
     {"levels": 3}, {"normalise": "zncc"}, {"weighting": "gaussian"}],
)  # fmt: skip
def test_continuous_ssd_holds_a_translating_texture_within_five_hundredths(settings) -> None:
    errors, results = _track(SEQ, **settings)
    assert errors.max() < 0.05, (settings, errors.max())
    assert all(r.residual < 0.2 and r.window.shape == (32, 32) for r in results)


def test_discrete_search_tracks_the_same_texture_to_a_tenth() -> None:
    errors, results = _track(SEQ, search="discrete")
    assert errors.max() < 0.1 and all(r.evaluated >= r.candidates == 289 for r in results)
    errors3, results3 = _track(SEQ, search="discrete", levels=3)
    assert errors3.max() < 0.1 and results3[0].evaluated < 80


def test_the_affine_model_follows_a_turning_and_shrinking_texture() -> None:
    n = 12
    angle = np.linspace(0, np.radians(8), n)
    scale = np.linspace(1.0, 0.93, n)
    A = np.array([[[s * np.cos(a), -s * np.sin(a)], [s * np.sin(a), s * np.cos(a)]]
                  for a, s in zip(angle, scale, strict=True)])  # fmt: skip
    offsets = np.column_stack([np.linspace(0, 3, n), np.linspace(0, -2, n)])
    seq = sequence(TEXTURE, (SIDE, SIDE), RECT, offsets, A)
    tracker = SsdTracker(seq.frames[0], RECT, SsdSettings(model="affine"))
    for k in range(1, n):
        r = tracker.update(seq.frames[k])
        assert r.ok, r.reason
        assert np.abs(r.centre - seq.centres[k]).max() < 0.05
        assert np.abs(r.linear - seq.linears[k]).max() < 3e-3
    plain = SsdTracker(seq.frames[0], RECT, SsdSettings(max_residual=0.3))
    assert not all(plain.update(f).ok for f in seq.frames[1:])  # a translation cannot follow


def test_a_lost_window_says_why() -> None:
    still = image()
    # beyond its range
    r = SsdTracker(still, RECT, SsdSettings(search="discrete", range_px=3)).update(image((5, 0)))
    assert not r.ok and "edge of the ±3 px search range" in r.reason
    r = SsdTracker(still, RECT, SsdSettings(range_px=2)).update(image((4, 0)))
    assert not r.ok and "beyond its range of 2 px" in r.reason
    # leaving the image: a window by the left edge on a texture moving left, 1 px a frame
    seq = translating(TEXTURE, (SIDE, SIDE), (2.0, 32.0, 32, 32), (-1.0, 0.0), 6)
    for settings in ({}, {"search": "discrete"}, {"levels": 2, "model": "affine"}):
        _, results = _track(seq, **settings)
        assert [r.ok for r in results] == [True, True, False, False, False]
        assert all(r.reason == "the window left the image" for r in results[2:]), settings
    # covered: the residual
    covered = cover(image((0.3, 0.2)), (30, 30, 20, 36), TEXTURE.mean)
    r = SsdTracker(still, RECT).update(covered)
    assert not r.ok and r.reason.startswith("residual") and "above 0.5" in r.reason
    # a lost update keeps the last good state
    tracker = SsdTracker(still, RECT)
    tracker.update(covered)
    assert np.allclose(tracker.centre, C0)


def test_the_window_convention_and_bad_arguments() -> None:
    tracker = SsdTracker(image(), (10.0, 20.0, 31, 24))
    assert np.allclose(tracker.centre, (25.0, 31.5))
    with pytest.raises(ValueError, match="not inside the 96x96 image"):
        SsdTracker(image(), (80.0, 10.0, 32, 32))
    with pytest.raises(ValueError, match="translation | affine"):
        SsdSettings(model="projective")
    with pytest.raises(ValueError, match="translations only"):
        SsdSettings(model="affine", search="discrete")
    with pytest.raises(ValueError, match="too small for levels=4"):
        SsdTracker(image(), (30.0, 30.0, 24, 24), SsdSettings(levels=4))
    with pytest.raises(ValueError, match="grey image"):
        SsdTracker(np.zeros((96, 96, 3)), RECT)


def test_a_predicted_centre_carries_the_window_beyond_its_range() -> None:
    seq = translating(TEXTURE, (128, 160), (20, 48, 32, 32), (5.0, 0.0), 10)
    errors, _ = _track(seq, search="discrete", range_px=3)
    assert np.isinf(errors[0])  # 5 px a frame, a 3 px search: lost at once
    tracker = SsdTracker(seq.frames[0], seq.rect, SsdSettings(search="discrete", range_px=3))
    for k in range(1, len(seq)):
        r = tracker.update(seq.frames[k], predicted_centre=tracker.centre + (5.0, 0.0))
        assert r.ok and np.abs(r.centre - seq.centres[k]).max() < 0.1


@pytest.mark.parametrize("kind", ["alpha-beta", "kalman"])
def test_the_settings_predictor_learns_the_velocity(kind) -> None:
    seq = translating(TEXTURE, (128, 192), (20, 48, 32, 32), (2.5, 0.5), 40)
    tracker = SsdTracker(seq.frames[0], seq.rect, SsdSettings(predictor=kind, range_px=6))
    for k in range(1, len(seq)):
        r = tracker.update(seq.frames[k])
        assert r.ok, (k, r.reason)
    assert np.abs(r.centre - seq.centres[-1]).max() < 0.05
    assert np.abs(r.predicted - seq.centres[-1]).max() < 0.3  # the prediction is on it
    assert np.allclose(tracker.predictor.velocity, np.array([2.5, 0.5]) / 0.04, atol=1.0)


def test_the_previous_template_follows_the_window_and_drifts() -> None:
    errors, results = _track(SEQ, template="previous")
    assert all(r.ok for r in results) and errors.max() < 0.1


def test_the_pyramid_extends_the_motion_one_step_of_64_holds() -> None:
    """The tutorial's scheme (one solve of (64) per level): the largest motion an update brings
    within half a pixel grows about as 2^levels - 1 (measured along 8 directions)."""
    side, margin = 128, 40
    big = image(side=side + 2 * margin)

    def frame(d):  # the texture moved by the integer d: a shifted view
        return big[margin - d[1] : margin - d[1] + side, margin - d[0] : margin - d[0] + side]

    rect = (side / 2 - 16, side / 2 - 16, 32, 32)
    c = np.array([side / 2 - 0.5, side / 2 - 0.5])
    ranges = []
    for levels in (1, 2, 3):
        tracker = SsdTracker(frame((0, 0)), rect, SsdSettings(levels=levels, iterations=1,
                                                                range_px=60))  # fmt: skip
        held = []
        for u in ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, -1)):
            k = 0
            while k < 30:
                d = ((k + 1) * u[0], (k + 1) * u[1])
                tracker.centre = c.copy()
                r = tracker.update(frame(d), predicted_centre=c)
                if not (r.ok and np.abs(r.centre - c - d).max() < 0.5):
                    break
                k += 1
            held.append(k * math.hypot(*u))
        ranges.append(min(held))
    assert ranges[0] >= 0.9, ranges
    assert ranges[1] >= 2.0 * ranges[0] and ranges[2] >= 4.0 * ranges[0], ranges


# --- robust weights: a patch partly covered (issue 13) -------------------------------------------

from app.tracking import continuous  # noqa: E402
from app.tracking.continuous import (  # noqa: E402
    Robust,
    robust_light,
    robust_scale,
    robust_weights,
)
from app.tracking.sequence import parse_settings, settings_help  # noqa: E402

DARK = 40.0  # [grey] the flat patch (the texture: mean 128, sd 32)


def covered(fraction, where="side", value=DARK, velocity=(0.63, -0.41), frames=12, light=(1, 0)):
    """The translating texture (1 grey of noise, 8 bits) with a flat patch of ``value`` in
    front of the window from frame 1 on (frame 0 is the template's), covering ``fraction`` of
    its width, all its height: its left side or a stripe through its middle; light
    ``I' = a I + b`` from frame 1 on."""
    a, b = light
    n = frames
    seq = translating(TEXTURE, (SIDE, SIDE), RECT, velocity, n, eight_bit=False,
                      contrast=np.r_[1.0, np.full(n - 1, a)],
                      brightness=np.r_[0.0, np.full(n - 1, b)])  # fmt: skip
    rng = np.random.default_rng(7)
    out = []
    for k, img in enumerate(seq.frames):
        if k:
            cx, cy = seq.centres[k]
            x0 = cx - 16.0 if where == "side" else cx - 16.0 * fraction
            img = cover(img, (x0, cy - 16.0, 32.0 * fraction, 32.0), value)
        out.append(quantise(img + rng.normal(0.0, 1.0, img.shape)))
    seq.frames = out
    return seq


def test_the_weights_are_psi_over_u_and_the_scale_the_median_absolute_residual() -> None:
    u = np.array([0.0, 1.0, 1.345, 2.69, -5.0, 4.685, 10.0])
    assert np.allclose(robust_weights(u, Robust.HUBER), [1, 1, 1, 0.5, 1.345 / 5, 1.345 / 4.685,
                                                         0.1345])  # fmt: skip
    t = np.minimum(np.abs(u) / 4.685, 1.0)
    assert np.allclose(robust_weights(u, Robust.TUKEY), (1 - t * t) ** 2)
    assert robust_weights(u, Robust.TUKEY)[-2:].tolist() == [0.0, 0.0]  # rejected from c on
    assert np.all(robust_weights(u, Robust.NONE) == 1.0)
    # psi(u) = w u: Huber's is u inside k, k sign(u) outside; Tukey's redescends to 0
    assert np.isclose((robust_weights(u, Robust.HUBER) * u)[-1], 1.345)
    rng = np.random.default_rng(0)
    r = rng.normal(0.0, 2.0, 20000)
    assert abs(robust_scale(r) - 2.0) < 0.05  # a Gaussian's sd
    r[:6000] = 90.0  # 30 % outliers: the median is still an inlier's (inflated, not broken)
    assert 2.0 < robust_scale(r) < 2.0 * 1.8
    assert robust_scale(np.zeros(10), floor=0.3) == 0.3


def test_the_light_is_fitted_robustly_with_up_to_half_the_points_outliers() -> None:
    rng = np.random.default_rng(1)
    T = rng.normal(128.0, 32.0, 1024)
    W = 1.25 * T - 14.0 + rng.normal(0.0, 1.0, T.size)
    W[:420] = DARK  # 41 % of the window: a flat patch
    a, b = robust_light(T, W, contrast=True, near=1.0)  # 1.25 is within the +-20 % searched
    assert abs(a - 1.25) < 0.01 and abs(b + 14.0) < 1.5
    a, b = robust_light(T, W + 30.0 - 0.25 * T, contrast=False)  # W = T + 16 on the inliers
    assert a == 1.0 and abs(b - 16.0) < 0.3


@pytest.mark.parametrize("where", ["side", "stripe"])
@pytest.mark.parametrize("fraction", [0.25, 0.33, 0.4])
def test_tukey_holds_a_covered_window_that_plain_ssd_loses(fraction, where) -> None:
    """The issue's claim: a flat patch covering 25-40 % of the window (one side, or a stripe
    through the middle): plain SSD is lost at every frame (its residual, or pulled beyond
    its range), and where nothing loses it, pulled by 0.3 px and more (0.39 px for a quarter
    as a stripe, over 0.5 px elsewhere); Tukey is within 0.1 px (0.05 here) and rejects
    about the covered fraction (within 0.05: the patch is rounded to whole pixels and the
    window's bilinear samples mix its edges' columns)."""
    seq = covered(fraction, where)
    errors, results = _track(seq)
    assert np.all(np.isinf(errors)), [r.reason for r in results]
    tracker = SsdTracker(seq.frames[0], seq.rect, SsdSettings(max_residual=1e9))
    pulled = []
    for k in range(1, len(seq)):
        r = tracker.update(seq.frames[k])
        pulled.append(np.hypot(*(r.centre - seq.centres[k])) if r.ok else np.inf)
        tracker.centre = seq.centres[k].copy()  # put back on the truth, as the lesson does
    assert max(pulled) > 0.3, pulled
    errors, results = _track(seq, robust="tukey")
    assert errors.max() < 0.05, errors
    rejected = np.array([r.rejected for r in results])
    assert np.abs(rejected - fraction).max() < 0.05, rejected
    assert all(r.residual < 0.15 for r in results)  # over the inliers: the noise's


@pytest.mark.parametrize(
    "settings",
    [{"method": "forward-additive"}, {"model": "affine"}, {"gradient": "masks"}, {"levels": 2},
     {"normalise": "mean"}, {"normalise": "zncc"}, {"weighting": "gaussian"},
     {"normalise": "zncc", "method": "forward-additive"}, {"predictor": "kalman"}],
)  # fmt: skip
def test_robust_weights_hold_with_every_option(settings) -> None:
    seq = covered(0.4, "stripe", frames=8)
    errors, results = _track(seq, robust="tukey", **settings)
    assert errors.max() < 0.06, (settings, errors)
    # the covered fraction, and up to 1.5 columns of mixed points at each edge (the 2 x 2
    # masks' points are the 31 x 31 cells: a stripe of 13 px touches up to 15 of their columns)
    assert all(0.37 < r.rejected < 0.4 + 3 / 31 for r in results), [r.rejected for r in results]


def test_zncc_over_the_inliers_under_a_light_change_and_a_cover() -> None:
    """ZNCC's statistics over the whole window would be the occluder's too; over the inliers
    (the light fitted robustly) the window holds under I' = 1.3 I + 20 and a third covered,
    where plain ZNCC is lost."""
    seq = covered(0.33, "stripe", light=(1.3, 20.0))
    errors, _ = _track(seq, normalise="zncc")
    assert np.all(np.isinf(errors))
    for method in ("inverse-compositional", "forward-additive"):
        errors, results = _track(seq, normalise="zncc", robust="tukey", method=method)
        assert errors.max() < 0.05 and all(abs(r.rejected - 0.33) < 0.06 for r in results)
    drawn = results[-1].residual_image  # in the fit's light: the noise off the patch
    assert np.abs(drawn[:, :8]).mean() < 0.08 and np.abs(drawn[:, 14:18]).mean() > 2.0


def test_the_scale_is_re_estimated_at_every_iteration(monkeypatch) -> None:
    """Why re-estimated: the first iteration's residual holds the misalignment (here 1.8 px a
    frame), so a scale fixed there stays inflated and lets the patch in."""
    seq = covered(0.4, "side", velocity=(1.5, 1.0), frames=8)
    errors, _ = _track(seq, robust="tukey")
    assert errors.max() < 0.05
    first = {}
    real_scale, real_register = continuous.robust_scale, continuous.Aligner._register_robust

    def fixed(r, floor=0.0):  # the first iteration's, for the whole registration
        return first.setdefault("s", real_scale(r, floor))

    def register(self, *args, **kw):
        first.clear()
        return real_register(self, *args, **kw)

    monkeypatch.setattr(continuous, "robust_scale", fixed)
    monkeypatch.setattr(continuous.Aligner, "_register_robust", register)
    errors, _ = _track(seq, robust="tukey")
    assert errors.max() > 0.1  # lost, or pulled by the patch


def test_robust_weights_cost_nothing_without_a_cover() -> None:
    errors, results = _track(SEQ, robust="tukey")
    plain, plain_results = _track(SEQ)
    assert errors.max() < 0.05 and all(r.rejected < 0.05 for r in results)
    assert all(p.rejected == 0.0 and p.weights is None for p in plain_results)
    assert results[0].weights.shape == (32, 32) and results[0].weights.max() <= 1.0
    # huber never rejects by its weight alone: its weights are above 0.5 within 2k
    _, huber = _track(SEQ, robust="huber")
    assert all(r.rejected < 0.05 for r in huber)


def test_a_window_too_much_covered_is_lost_not_wrong() -> None:
    # beyond the median's breakdown (half the window) the scale is the patch's: lost
    for fraction in (0.55, 0.7):
        errors, results = _track(covered(fraction, "side", frames=5), robust="tukey")
        assert np.all(np.isinf(errors)), fraction
    # a stated limit below it
    errors, results = _track(covered(0.33, frames=4), robust="tukey", max_rejected=0.25)
    assert np.all(np.isinf(errors))
    assert all("of the window's pixels rejected, above 25 %" in r.reason for r in results)


def test_robust_settings_and_the_command_line() -> None:
    with pytest.raises(ValueError, match="robust=tukey weights the continuous fit"):
        SsdSettings(robust="tukey", search="discrete")
    with pytest.raises(ValueError, match="none | huber | tukey"):
        SsdSettings(robust="cauchy")
    with pytest.raises(ValueError, match="max_rejected"):
        SsdSettings(max_rejected=0.0)
    s = parse_settings(SsdSettings, ["robust=tukey", "max_rejected=0.4"])
    assert s.robust == Robust.TUKEY and s.max_rejected == 0.4
    text = "\n".join(settings_help(SsdSettings))
    assert "robust=none" in text and "huber | tukey" in text and "max_rejected=0.5" in text

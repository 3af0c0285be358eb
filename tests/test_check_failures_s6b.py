"""The checks of lesson 6b can fail: each is fed a plausible bug in what it relies on (nearest-
pixel sampling, a score without its f, an interpolation the wrong way, a light that is not
applied, ZNCC without its division, a pyramid whose coordinates are not scaled back, robust
weights that weigh every pixel alike, a cover that is not drawn) and must fail, naming the
sub-claim that breaks (the fixture ``check_fails`` of tests/conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.course.lesson import get_lesson
from app.tracking import continuous, discrete_search, pyramid
from app.tracking.normalise import Normalise
from lessons.s6b_ssd_tracking import scene

LESSON = get_lesson("6b-ssd-tracking")


def test_subpixel_fails_with_nearest_pixel_sampling(monkeypatch, check_fails) -> None:
    exact = discrete_search.translated_window

    def nearest(image, centre, shape, clamp=False):  # sampled at the nearest whole pixels
        h, w = shape
        c = np.round(np.asarray(centre, float) - (np.array([w, h]) - 1) / 2.0)
        return exact(image, c + (np.array([w, h]) - 1) / 2.0, shape, clamp)

    monkeypatch.setattr(continuous, "translated_window", nearest)
    check_fails(LESSON, "subpixel-displacement-recovered", "continuous-within-0.05px")


@pytest.mark.filterwarnings("ignore:invalid value encountered in sqrt")
def test_subpixel_fails_with_a_score_that_forgets_f(monkeypatch, check_fails) -> None:
    def plain_sum(template, candidate, measure, weight=None):  # f(x) = x: no square, no abs
        return (template - candidate).sum(axis=(-2, -1))

    monkeypatch.setattr(discrete_search, "score", plain_sum)
    check_fails(LESSON, "subpixel-displacement-recovered", "discrete-exact-to-the-integer")


def test_subpixel_fails_with_the_interpolation_the_wrong_way(monkeypatch, check_fails) -> None:
    right = discrete_search.interpolate_minimum_2d
    monkeypatch.setattr(discrete_search, "interpolate_minimum_2d", lambda s, m: -right(s, m))
    check_fails(LESSON, "subpixel-displacement-recovered", "discrete-subpixel-within-0.1px")


def test_light_bias_fails_when_the_light_is_not_applied(monkeypatch, check_fails) -> None:
    real = scene.light
    monkeypatch.setattr(scene, "light", lambda t, p: (1.0, 0.0, real(t, p)[2]))
    check_fails(LESSON, "normalisation-removes-light-bias", "ssd-biased")


def test_light_bias_fails_with_zncc_that_does_not_divide(monkeypatch, check_fails) -> None:
    normalised = continuous.Aligner._normalised

    def mean_only(self, W):  # "zncc" that removes the mean and forgets the variance
        if self.normalise == Normalise.ZNCC:
            return W - W.mean()
        return normalised(self, W)

    monkeypatch.setattr(continuous.Aligner, "_normalised", mean_only)
    check_fails(LESSON, "normalisation-removes-light-bias", "zncc-as-in-steady-light")


def test_light_bias_fails_with_the_bias_formula_signed_wrong(monkeypatch, check_fails) -> None:
    bias = continuous.Aligner.light_bias
    monkeypatch.setattr(continuous.Aligner, "light_bias", lambda self, a, b: -bias(self, a, b))
    check_fails(LESSON, "normalisation-removes-light-bias", "bias-as-predicted")


def test_pyramid_fails_when_levels_are_not_scaled_back(monkeypatch, check_fails) -> None:
    def unscaled(point, level):  # a coarse answer taken as a full-resolution one
        return np.asarray(point, dtype=float) + ((1 << level) - 1) / 2.0

    monkeypatch.setattr(pyramid, "from_level", unscaled)
    check_fails(LESSON, "pyramid-extends-range", "levels-2", "levels-3", "levels-4")


def test_pyramid_fails_without_the_one_solve_limit(monkeypatch, check_fails) -> None:
    """A level that iterates where one solve is asked: one level then holds far more than a
    pixel, and the ratios the tutorial predicts are gone."""
    register = continuous.Aligner.register

    def iterate_anyway(self, image, centre, linear=None, iterations=20, *args, **kw):
        return register(self, image, centre, linear, max(iterations, 20), *args, **kw)

    monkeypatch.setattr(continuous.Aligner, "register", iterate_anyway)
    check_fails(LESSON, "pyramid-extends-range", "one-solve-holds-about-a-pixel")


def test_robust_fails_when_the_weights_weigh_every_pixel_alike(monkeypatch, check_fails) -> None:
    """Weights of 1 everywhere: least squares again, the covered pixels counted in."""
    monkeypatch.setattr(continuous, "robust_weights", lambda u, kind: np.ones(np.shape(u)))
    check_fails(
        LESSON,
        "robust-weights-hold-a-covered-patch",
        "tukey-within-0.1px",
        "rejected-as-covered",
        "tukey-zncc-within-0.1px",
    )


def test_robust_fails_with_an_rms_scale_for_the_median(monkeypatch, check_fails) -> None:
    """The scale from the residuals' sd (not their median): the occluder's residuals inflate
    it, and Tukey rejects nothing."""
    monkeypatch.setattr(
        continuous,
        "robust_scale",
        lambda r, floor=0.0: max(float(np.sqrt(np.mean(np.square(r)))), floor),
    )
    check_fails(
        LESSON, "robust-weights-hold-a-covered-patch", "tukey-within-0.1px", "rejected-as-covered"
    )


def test_robust_fails_when_the_cover_is_not_drawn(monkeypatch, check_fails) -> None:
    monkeypatch.setattr(scene, "cover", lambda image, rect, value: image)
    check_fails(
        LESSON,
        "robust-weights-hold-a-covered-patch",
        "ssd-lost",
        "ssd-biased-without-the-residual-test",
        "rejected-as-covered",
    )

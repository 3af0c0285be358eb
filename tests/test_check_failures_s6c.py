"""The checks of lesson 6c can fail: each is fed a plausible bug in what it relies on (a
predictor that forgets its velocity, the Jacobian's sign, a unit slip in the velocity update,
a misprinted formula, an observer that does not extrapolate or never gives up) and must fail,
naming the sub-claim that breaks (the fixture ``check_fails`` of tests/conftest.py)."""

from __future__ import annotations

import numpy as np

from app.core.features import jacobian_point_motion
from app.course.lesson import get_lesson
from app.tracking import observer, predict
from lessons.s6c_prediction import checks as checks_6c
from lessons.s6c_prediction import scene as scene_6c

LESSON = get_lesson("6c-prediction")


def _no_extrapolation(self):
    """``predict`` that keeps the last estimate: the window stays where the dot was."""
    self.predicted = self.position.copy()
    return self.predicted.copy()


def _point_motion_jacobian_px(points_px):
    """J_v with (47)'s sign (a point moving before a still camera) for the eye-in-hand camera."""
    intr = scene_6c.INTRINSICS
    uv = intr.px_to_image(np.asarray(points_px, dtype=float))
    J = jacobian_point_motion(uv, np.full(len(uv), scene_6c.DEPTH_M), intr.focal_m)
    return J * np.tile(1.0 / np.asarray(intr.pixel_size_m), len(uv))[:, None]


def test_6c_faster_target_fails_when_the_filter_does_not_extrapolate(monkeypatch, check_fails):
    monkeypatch.setattr(predict.AlphaBeta, "predict", _no_extrapolation)
    check_fails(LESSON, "prediction-holds-a-faster-target", "alpha-beta-twice-as-fast")


def test_6c_faster_target_fails_with_the_point_motion_jacobian(monkeypatch, check_fails):
    """The DESIGN's warning: the tutorial's u applied with (47)'s sign moves the window the
    wrong way; the commanded prediction then holds less than no prediction."""
    monkeypatch.setattr(scene_6c, "image_jacobian_px", _point_motion_jacobian_px)
    check_fails(LESSON, "prediction-holds-a-faster-target", "commanded-twice-as-fast")


def _velocity_update_without_T(self, measured):
    """The velocity update ``v += beta r`` (px, not px/s: the 1/T forgotten)."""
    r = np.asarray(measured, dtype=float).reshape(-1) - self.predicted
    self.position = self.predicted + self.alpha * r
    self.velocity = self.velocity + self.beta * r
    self.coasted = 0
    return self.position.copy()


def test_6c_velocity_fails_when_the_update_forgets_the_period(monkeypatch, check_fails):
    monkeypatch.setattr(predict.AlphaBeta, "correct", _velocity_update_without_T)
    check_fails(LESSON, "velocity-estimates-converge", "alpha-beta-converged-px-per-frame",
                "alpha-beta-within-C-rho^n")  # fmt: skip


def test_6c_velocity_fails_on_a_misprinted_noise_formula(monkeypatch, check_fails):
    """sigma_v without the factor 2 of 2 beta^2 / T^2."""

    def misprinted(alpha, beta, period_s, noise_std):
        sx, sv = predict.alpha_beta_noise(alpha, beta, period_s, noise_std)
        return sx, sv / np.sqrt(2.0)

    monkeypatch.setattr(checks_6c, "alpha_beta_noise", misprinted)
    check_fails(LESSON, "velocity-estimates-converge", "noise-floor-is-benedict-bordner")


def test_6c_lag_fails_when_the_lag_formula_takes_the_wrong_instant(monkeypatch, check_fails):
    """The update-instant lag (1 - alpha) a T^2 / beta taken for the innovation, and the
    innovation for the update-instant lag."""

    def swapped(alpha, beta, period_s, accel):
        lag = predict.alpha_beta_lag(alpha, beta, period_s, accel)
        return {**lag, "predict": lag["update"], "update": lag["predict"]}

    monkeypatch.setattr(checks_6c, "alpha_beta_lag", swapped)
    check_fails(LESSON, "alpha-beta-lag-is-aT2-over-beta", "beta0.3-predict-lag",
                "beta0.15-update-lag")  # fmt: skip


def test_6c_lag_fails_when_alpha_beta_gamma_learns_no_acceleration(monkeypatch, check_fails):
    correct = predict.AlphaBetaGamma.correct

    def no_acceleration(self, measured):
        out = correct(self, measured)
        self.acceleration = np.zeros_like(self.acceleration)
        return out

    monkeypatch.setattr(predict.AlphaBetaGamma, "correct", no_acceleration)
    check_fails(LESSON, "alpha-beta-lag-is-aT2-over-beta", "alpha-beta-gamma-no-lag")


def test_6c_observer_fails_when_coasting_does_not_extrapolate(monkeypatch, check_fails):
    """A coasting observer that puts the window back at the last filtered position."""
    coast = predict.AlphaBeta.coast

    def back_to_the_last_position(self):
        coast(self)
        self.position = self.position - self.period_s * self.velocity

    monkeypatch.setattr(predict.AlphaBeta, "coast", back_to_the_last_position)
    check_fails(LESSON, "observer-coasts-through-occlusion", "coasting-within-bound",
                "re-acquired")  # fmt: skip


def test_6c_observer_fails_when_it_never_gives_up(monkeypatch, check_fails):
    missed = observer.Observer._missed

    def never_gives_up(self, why):
        self.max_coast = 10**9
        return missed(self, why)

    monkeypatch.setattr(observer.Observer, "_missed", never_gives_up)
    check_fails(LESSON, "observer-coasts-through-occlusion", "long-gives-up", "says-why")

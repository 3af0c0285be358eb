"""Jitter and lag measures (app/estimation/jitter_lag.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.estimation.jitter_lag import jitter, lag


def _truth(t: np.ndarray) -> np.ndarray:
    return np.column_stack([0.1 * np.sin(2 * np.pi * t / 7.0), 0.05 * np.cos(2 * np.pi * t / 5)])


def test_jitter_of_white_noise_is_its_std_and_a_smooth_error_has_almost_none() -> None:
    rng = np.random.default_rng(1)
    e = rng.normal(0.0, 0.002, (20000, 3))
    assert jitter(e) == pytest.approx(0.002, rel=0.02)
    T = 0.04
    t = np.arange(0, 70, T)  # whole periods of both components
    w1, w2 = 2 * np.pi / 7.0, 2 * np.pi / 5.0
    smooth = np.sqrt(((0.1 * w1**2) ** 2 / 2 + (0.05 * w2**2) ** 2 / 2) / 2 / 6) * T**2
    assert jitter(_truth(t)) == pytest.approx(smooth, rel=1e-3)  # rms(x'') T^2 / sqrt(6)
    assert smooth < 0.02 * 0.002  # a smooth path has almost none
    assert jitter(np.full((50, 2), 0.3)) == 0.0  # a bias is not jitter
    assert np.isnan(jitter(np.zeros((2, 3))))


def test_lag_of_a_delayed_copy_is_its_delay() -> None:
    t = np.arange(0, 20, 0.04)
    for delay in (0.0, 0.1234, -0.05, 0.61):
        est = _truth(t - delay)
        assert lag(t, est, _truth) == pytest.approx(delay, abs=1e-4)


def test_lag_ignores_noise_and_missing_samples() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(0, 20, 0.04)
    est = _truth(t - 0.2) + rng.normal(0.0, 0.002, (len(t), 2))
    est[::7] = np.nan
    assert lag(t, est, _truth) == pytest.approx(0.2, abs=0.01)

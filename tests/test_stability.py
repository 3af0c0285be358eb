"""The simulated loop loses stability where tutorial VII's discrete-time model says
(app.sim.stability against app.control.discrete_loop): lesson 5d's IBVS on the ideal device,
started 1 mm / 0.1 deg from its goal, for d = 0..5 samples of delay and a fractional one; and
lesson 3's joint servo in the plant, which moves the bound by what its model predicts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.control.discrete_loop import (
    joint_servo_stability_bound,
    spectral_radius,
    stability_bound,
)
from app.course.lesson import resolve_params
from app.course.runs import ibvs
from app.sim.stability import (
    NEAR_GOAL,
    growth_rate,
    joint_servo_ibvs_loop,
    measure_bound,
    probe,
)

SAMPLES = 100  # per run: the transient of the faster poles is gone after ~50


def ideal_ibvs(gain_T: float, delay_frames: float):
    """5d's run on the ideal device near the goal, with K = gain_T / T and a delay that may be
    fractional (both set on the loop: 5d's sliders stop at 10 1/s and whole samples)."""
    params = resolve_params(ibvs.PARAMS, ibvs.LESSON_ID, {
        "robot": "ideal", "start": NEAR_GOAL, "max_steps": 20000, "tolerance_px": 1e-6,
    })  # fmt: skip
    loop = ibvs.build(params)
    loop.settings.stop_on_convergence = False
    loop.settings.delay_frames = delay_frames
    loop.controller.settings.gain = gain_T / loop.settings.period
    return loop


def continuous_guess(delay: float) -> float:
    """What the continuous loop x' = -K x(t - tau) with tau = (D + 1/2) T (the hold adds half
    a sample) would say, K tau < pi / 2: a first guess that is not the formula tested."""
    return math.pi / (2.0 * delay + 1.0)


@pytest.mark.parametrize("d", range(6))
def test_simulated_ibvs_loses_stability_at_the_analytic_bound(d: int) -> None:
    """The lesson's future check: within 3 % for d = 0..5 (measured: within the bisection's
    0.5 %, and the rates' zero within 1e-4)."""
    m = measure_bound(ideal_ibvs, d, continuous_guess(d), SAMPLES)
    analytic = stability_bound(d)
    assert m.bracket_width < 0.005
    assert m.stable < analytic < m.unstable
    assert abs(m.bound / analytic - 1) < 0.03
    assert abs(m.interpolated / analytic - 1) < 1e-4
    assert len(m.runs) <= 14


def test_the_runs_decay_at_the_analytic_rate() -> None:
    """Each full run's fitted ln rho is the model's: the simulated loop near the goal is the
    linear loop (d = 2, a fractional 1.5, gains below and above the bound)."""
    for delay in (2, 1.5):
        b = stability_bound(delay)
        for g in (0.8 * b, 0.99 * b, 1.02 * b):
            run = probe(ideal_ibvs, g, delay, SAMPLES)
            assert run.ended == "ran"
            assert run.growing == (g > b)
            assert run.rate == pytest.approx(math.log(spectral_radius(g, delay)), rel=0.02)


def test_a_fractional_delay_moves_the_simulated_bound_as_the_polynomial_says() -> None:
    """1.5 samples: 2 (sqrt 2 - 1) = 0.828, between 1 sample's 1 and 2 samples' 0.618."""
    m = measure_bound(ideal_ibvs, 1.5, stability_bound(1.5), SAMPLES)
    assert abs(m.bound / stability_bound(1.5) - 1) < 0.03


def test_growth_rate_of_a_ringing_sequence() -> None:
    """rho^k cos(w k + phi) on 8 coordinates with different phases, as ||e|| (what the runs
    record): the windowed energy removes the ripple."""
    for rho, w in ((0.995, math.pi / 5), (1.004, math.pi / 11), (0.99, math.pi)):
        k = np.arange(100)
        phases = np.linspace(0, 2, 8)
        e = np.sqrt(np.sum((rho ** k[:, None] * np.cos(w * k[:, None] + phases)) ** 2, axis=1))
        window = round(math.pi / w)
        assert growth_rate(e, window) == pytest.approx(math.log(rho), rel=1e-3)
    with pytest.raises(ValueError):
        growth_rate(np.ones(4), 3)


def test_runs_far_from_the_bound_end_early() -> None:
    fast = probe(ideal_ibvs, 1.0, 0, SAMPLES)  # deadbeat
    assert (fast.ended, fast.growing) == ("died", False)
    wild = probe(ideal_ibvs, 3.0, 0, SAMPLES)
    assert (wild.ended, wild.growing) == ("grew", True)
    assert wild.samples < 20


@pytest.mark.parametrize(("d", "moved"), [(0, 0.3745), (1, -0.0798)])
def test_the_joint_servo_of_lesson_3_moves_the_bound(d: int, moved: float) -> None:
    """Dynamic look-and-move on the Panda (10 Hz, zeta 0.7 joint servo at 1 kHz, 25 Hz
    camera): the measured bound leaves the ideal one by +37 % (d = 0) and -8 % (d = 1), as
    the joint-servo model predicts (within 1 %)."""
    m = measure_bound(joint_servo_ibvs_loop, d, stability_bound(d), SAMPLES,
                      error_column="error")  # fmt: skip
    predicted = joint_servo_stability_bound(d, 0.04, 1e-3, 2 * math.pi * 10.0, 0.7)
    assert predicted / stability_bound(d) - 1 == pytest.approx(moved, abs=1e-3)
    assert abs(m.bound / stability_bound(d) - 1) > 0.05
    assert abs(m.bound / predicted - 1) < 0.01


def test_a_converged_run_decays_and_a_short_loop_is_refused() -> None:
    def converging(gain_T: float, delay_frames: float):
        loop = ideal_ibvs(gain_T, delay_frames)
        loop.settings.stop_on_convergence = True
        loop.settings.tolerance_px = 0.5
        return loop

    run = probe(converging, 0.5, 1, SAMPLES)
    assert (run.ended, run.growing) == ("died", False)

    def short(gain_T: float, delay_frames: float):
        loop = ideal_ibvs(gain_T, delay_frames)
        loop.settings.max_steps = 10
        return loop

    with pytest.raises(ValueError, match="stops after 10"):
        probe(short, 0.5, 1, SAMPLES)

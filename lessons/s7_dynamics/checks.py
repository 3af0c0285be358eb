"""Lesson 7-dynamics' checks: the simulated loop loses stability where tutorial VII's
discrete-time model says (:mod:`app.sim.stability` against :mod:`app.control.discrete_loop`).

The builders and the model functions are module attributes, so that a test can break one and
see its check fail (tests/test_check_failures_s7.py)."""

from __future__ import annotations

import math

import numpy as np

from app.control.discrete_loop import (
    fastest_gain,
    fastest_pole,
    joint_servo_stability_bound,
    spectral_radii,
    spectral_radius,
    stability_bound,
)
from app.course.lesson import Check, CheckResult, Claim
from app.course.runs.dynamics import ideal_ibvs, joint_ibvs
from app.sim.stability import measure_bound

__all__ = ["CHECKS"]

SIMULATED_BOUND = "simulated-bound-matches-analytic"
POLES_CROSS = "poles-cross-the-circle-at-the-bound"
FASTEST = "fastest-gain-smallest-radius"
JOINT_MOVES = "joint-loop-moves-the-bound"

DELAYS = range(6)  # d = 0..5 whole samples
SAMPLES = 100  # per run: the faster poles' transient is gone after ~50
TOLERANCE = 0.03  # relative
STEP_ACROSS = 1e-3  # "just below / above" the bound, relative
SCAN_POINTS = 4001
PERIOD = 0.04  # T [s]
JOINT_PERIOD = 1e-3  # h [s]: lesson 3's 1 kHz joint servo
JOINT_WN = 2.0 * math.pi * 10.0  # [rad/s] its 10 Hz bandwidth
JOINT_ZETA = 0.7

make_ideal = ideal_ibvs  # (gain_T, delay_frames) -> the loop whose bound is measured
make_joint = joint_ibvs


def continuous_guess(d: int) -> float:
    """The continuous loop's K tau < pi / 2 with tau = (d + 1/2) T: a first guess for the
    bisection that is not the formula tested."""
    return math.pi / (2.0 * d + 1.0)


def check_simulated_bound() -> CheckResult:
    claims, parts = [], []
    for d in DELAYS:
        m = measure_bound(make_ideal, d, continuous_guess(d), SAMPLES)
        analytic = stability_bound(d)
        claims.append(Claim.below(f"d{d}-bound", abs(m.bound / analytic - 1.0), TOLERANCE))
        parts.append(f"d = {d}: {m.bound:.4f} vs {analytic:.4f}")
    return CheckResult.of("measured (K T)* " + "; ".join(parts), *claims)


def check_poles_cross() -> CheckResult:
    claims, parts = [], []
    for d in DELAYS:
        g = stability_bound(d)
        below = spectral_radius(g * (1.0 - STEP_ACROSS), d)
        above = spectral_radius(g * (1.0 + STEP_ACROSS), d)
        claims += [Claim.below(f"d{d}-below", below, 1.0), Claim.above(f"d{d}-above", above, 1.0)]
        parts.append(f"d = {d}: rho {below:.5f} / {above:.5f}")
    return CheckResult.of(f"at (K T)* -/+ {STEP_ACROSS:g}: " + "; ".join(parts), *claims)


def check_fastest() -> CheckResult:
    claims, parts = [], []
    for d in DELAYS:
        gains = np.linspace(0.0, stability_bound(d), SCAN_POINTS)[1:-1]
        radii = spectral_radii(gains, d)
        best = float(gains[int(np.argmin(radii))])
        g = fastest_gain(d)
        rho = spectral_radius(g, d)
        step = gains[1] - gains[0]
        claims += [
            Claim.within(f"d{d}-scan-minimum", best, g, step),
            Claim.at_most(f"d{d}-smallest", rho, float(radii.min()) + 1e-6),
            Claim.within(f"d{d}-radius", rho, fastest_pole(d), 1e-3),
        ]
        parts.append(f"d = {d}: K T = {g:.4f} (scan {best:.4f}), rho = {rho:.4f}")
    return CheckResult.of("; ".join(parts), *claims)


def check_joint() -> CheckResult:
    claims, parts = [], []
    for d in (0, 1):
        ideal = stability_bound(d)
        m = measure_bound(make_joint, d, ideal, SAMPLES, error_column="error")
        model = joint_servo_stability_bound(d, PERIOD, JOINT_PERIOD, JOINT_WN, JOINT_ZETA)
        moved, predicted = m.bound / ideal - 1.0, model / ideal - 1.0
        claims += [
            Claim.below(f"d{d}-matches-model", abs(m.bound / model - 1.0), TOLERANCE),
            Claim.above(f"d{d}-moved", abs(moved), 0.05),
            Claim.holds(f"d{d}-same-direction", moved * predicted > 0, moved),
        ]
        parts.append(f"d = {d}: measured {m.bound:.4f} ({moved:+.1%} from {ideal:.4f}), "
                     f"model {model:.4f} ({predicted:+.1%})")  # fmt: skip
    return CheckResult.of("with the joint servo: " + "; ".join(parts), *claims)


CHECKS = (
    Check(SIMULATED_BOUND, "the simulated IBVS loop near its goal loses stability at "
          "2 sin(pi / (2 (2d + 1))) within 3 % for d = 0..5", check_simulated_bound),
    Check(POLES_CROSS, "the spectral radius is below 1 just under the bound and above 1 "
          "just over it, d = 0..5", check_poles_cross),
    Check(FASTEST, "K T = d^d / (d + 1)^(d + 1) gives the smallest spectral radius, "
          "d / (d + 1)", check_fastest),
    Check(JOINT_MOVES, "lesson 3's joint servo in the plant moves the measured bound "
          "(d = 0: +37 %, d = 1: -8 %) as its model says, within 3 %", check_joint),
)  # fmt: skip

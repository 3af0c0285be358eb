"""Each check of section VII's lessons fails when what it relies on is broken."""

from __future__ import annotations

import math

from app.control.discrete_loop import spectral_radius, stability_bound
from app.course.runs.dynamics import ideal_ibvs, joint_ibvs
from lessons.s7_dynamics import LESSON as DYNAMICS
from lessons.s7_dynamics import checks as dynamics_checks


def test_a_hotter_controller_than_declared_moves_the_simulated_bound(check_fails, monkeypatch):
    """The loop's gain 10 % above what the bisection thinks it set."""
    monkeypatch.setattr(dynamics_checks, "make_ideal", lambda g, d: ideal_ibvs(1.1 * g, d))
    check_fails(DYNAMICS, "simulated-bound-matches-analytic", "d0-bound", "d2-bound", "d5-bound")


def test_a_radius_of_the_wrong_delay_does_not_cross_at_the_bound(check_fails, monkeypatch):
    monkeypatch.setattr(dynamics_checks, "spectral_radius", lambda g, d: spectral_radius(g, d + 1))
    check_fails(DYNAMICS, "poles-cross-the-circle-at-the-bound", "d1-below", "d3-below")


def test_half_the_bound_is_not_the_fastest_gain(check_fails, monkeypatch):
    monkeypatch.setattr(dynamics_checks, "fastest_gain", lambda d: 0.5 * stability_bound(d))
    check_fails(DYNAMICS, "fastest-gain-smallest-radius", "d2-scan-minimum", "d2-radius")


def test_a_faster_joint_servo_than_the_model_moves_the_bound_elsewhere(check_fails, monkeypatch):
    """The simulated joints at 20 Hz, the model at 10 Hz."""
    monkeypatch.setattr(
        dynamics_checks, "make_joint", lambda g, d: joint_ibvs(g, d, 0.04, 1e-3, 20.0)
    )
    assert math.isclose(dynamics_checks.JOINT_WN, 2 * math.pi * 10.0)
    check_fails(DYNAMICS, "joint-loop-moves-the-bound", "d0-matches-model")

"""The linearised servo loop with latency (tutorial VII, app.control.discrete_loop) against
independent numbers: the recursion the latency line really makes, dense scans of the spectral
radius, the closed forms' own conditions, and the joint servo's simulated steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.control.discrete_loop import (
    characteristic_polynomial,
    closed_loop_poles,
    crossing_frequency,
    fastest_gain,
    fastest_pole,
    joint_servo_loop_matrix,
    joint_servo_stability_bound,
    joint_servo_step,
    numeric_fastest_gain,
    numeric_stability_bound,
    root_locus,
    spectral_radii,
    spectral_radius,
    split_delay,
    stability_bound,
)
from app.robot.joint_servo import JointPlant, JointSim, design_pd
from app.sim.latency import LatencyLine

WHOLE = range(6)
FRACTIONAL = (0.1, 0.25, 0.5, 0.8, 1.3, 2.5, 4.75)


def latency_line_errors(gain_T: float, delay: float, n: int) -> np.ndarray:
    """The scalar loop e_{k+1} = e_k + T (mean applied command), u_k = -K e_k, through the
    real LatencyLine (width 1), T = 1: what the act stage does with its pieces."""
    line = LatencyLine(delay, width=1)
    e = [1.0]
    for _ in range(n):
        pieces = line.push(np.array([-gain_T * e[-1]]))
        e.append(e[-1] + sum(float(u[0]) * fraction for u, fraction in pieces))
    return np.array(e)


@pytest.mark.parametrize("delay", [*WHOLE, *FRACTIONAL])
def test_the_polynomial_is_the_recursion_the_latency_line_makes(delay: float) -> None:
    """Once the line is full, the sequence of errors satisfies sum_i c_i e_{k+n-i} = 0 with
    the characteristic polynomial's coefficients c: the fractional law
    e_{k+1} = e_k - g ((1 - f) e_{k-d} + f e_{k-d-1}) is LatencyLine's."""
    g = 0.6 * stability_bound(delay)
    c = characteristic_polynomial(g, delay)
    e = latency_line_errors(g, delay, 60)
    n = c.size - 1
    start = int(math.ceil(delay)) + 1  # the line has been fed: no "rest" command left

    def worst(coeffs: np.ndarray) -> float:
        return max(abs(np.dot(coeffs, e[k + n - np.arange(n + 1)])) for k in range(start, 30))

    assert worst(c) < 1e-13
    d, f = split_delay(delay)
    if f > 0 and f != 0.5:  # the pieces the other way round would be another loop
        swapped = c.copy()
        swapped[-2:] = g * f, g * (1 - f)
        assert worst(swapped) > 1e-4


def test_polynomial_coefficients_and_continuity_in_the_delay() -> None:
    np.testing.assert_array_equal(characteristic_polynomial(0.3, 0), [1, -0.7])
    np.testing.assert_array_equal(characteristic_polynomial(0.3, 2), [1, -1, 0, 0.3])
    np.testing.assert_allclose(characteristic_polynomial(0.4, 1.25), [1, -1, 0.3, 0.1])
    # f -> 0: z times the whole-delay polynomial (one extra pole at 0) ...
    np.testing.assert_allclose(
        characteristic_polynomial(0.3, 2 + 1e-12),
        np.append(characteristic_polynomial(0.3, 2), 0),
        atol=1e-12,
    )
    # ... and f -> 1: the polynomial of one more whole sample (the same degree).
    np.testing.assert_allclose(
        characteristic_polynomial(0.3, 3 - 1e-12), characteristic_polynomial(0.3, 3), atol=1e-12
    )
    assert split_delay(2.75) == (2, 0.75)
    for bad in (-0.5, math.nan, math.inf):
        with pytest.raises(ValueError):
            characteristic_polynomial(0.3, bad)


@pytest.mark.parametrize("d", range(11))
def test_closed_form_bound_equals_bisection_to_1e12(d: int) -> None:
    """2 sin(pi / (2 (2d + 1))) against bisection on the spectral radius of np.roots."""
    closed = stability_bound(d)
    assert closed == pytest.approx(2.0 * math.sin(math.pi / (2.0 * (2 * d + 1))), abs=0)
    assert abs(numeric_stability_bound(d) - closed) < 1e-12 * closed


@pytest.mark.parametrize("d", WHOLE)
def test_poles_cross_the_unit_circle_at_the_bound(d: int) -> None:
    """At the bound the dominant poles are e^(+-j pi/(2d+1)); just below all poles are inside,
    just above the pair is outside (the crossing is outward)."""
    b = stability_bound(d)
    poles = closed_loop_poles(b, d)
    assert abs(abs(poles[0]) - 1.0) < 1e-12
    w = crossing_frequency(d)
    assert np.min(np.abs(poles - np.exp(1j * w))) < 1e-9
    assert np.min(np.abs(poles - np.exp(-1j * w))) < 1e-9
    assert spectral_radius(b * (1 - 1e-6), d) < 1.0 < spectral_radius(b * (1 + 1e-6), d)
    if d == 0:
        assert poles[0] == pytest.approx(-1.0)


@pytest.mark.parametrize("delay", [*WHOLE, *FRACTIONAL])
def test_the_stable_gains_are_exactly_the_interval_below_the_bound(delay: float) -> None:
    """A dense scan: every gain in (0, g*) is stable, every gain in (g*, 1.5 g*) is not."""
    b = stability_bound(delay)
    gains = np.linspace(1e-3 * b, 1.5 * b, 1500)
    radii = spectral_radii(gains, delay)
    assert np.all(radii[gains < b * (1 - 1e-9)] < 1.0)
    assert np.all(radii[gains > b * (1 + 1e-9)] > 1.0)


def test_fractional_bounds_worked_by_hand() -> None:
    """d = 0, fraction f: p = z^2 + (g (1 - f) - 1) z + g f. Jury: g f < 1 and
    p(-1) = 2 - g (1 - 2 f) > 0, so g* = min(1/f, 2/(1 - 2f)) (f < 1/2), 1/f (f >= 1/2):
    a small fraction of a sample *raises* the bound of the loop without delay (4 at f = 1/4).
    d = 1, f = 1/2: p = z^3 - z^2 + g/2 (z + 1), crossing at z = e^(j pi/4), g* = 2 (sqrt2 - 1)."""
    assert stability_bound(0.1) == pytest.approx(2 / 0.8, rel=1e-12)
    assert stability_bound(0.25) == pytest.approx(4.0, rel=1e-12)
    assert stability_bound(0.5) == pytest.approx(2.0, rel=1e-12)
    assert stability_bound(0.8) == pytest.approx(1 / 0.8, rel=1e-12)
    assert stability_bound(1.5) == pytest.approx(2 * (math.sqrt(2) - 1), rel=1e-12)


@pytest.mark.parametrize("d", WHOLE)
def test_fastest_gain_minimises_the_spectral_radius(d: int) -> None:
    """d^d / (d+1)^(d+1) against a dense scan of (0, g*): the scan's best gain is within a
    grid step of it, no gain beats rho = d/(d+1) (Gauss-Lucas), and there the pole at
    d/(d+1) is double (p and p' vanish)."""
    g_fast, r = fastest_gain(d), fastest_pole(d)
    assert g_fast == pytest.approx(d**d / (d + 1) ** (d + 1), rel=1e-15)
    gains = np.linspace(0.0, stability_bound(d), 20001)[1:-1]
    radii = spectral_radii(gains, d)
    step = gains[1] - gains[0]
    assert abs(gains[np.argmin(radii)] - g_fast) <= step
    assert radii.min() >= r - 1e-7  # np.roots resolves a double root to ~sqrt(eps)
    assert spectral_radius(g_fast, d) == pytest.approx(r, abs=1e-7)
    c = characteristic_polynomial(g_fast, d)
    assert abs(np.polyval(c, r)) < 1e-15
    if d > 0:  # d = 0: the single pole 1 - g at 0, deadbeat
        assert abs(np.polyval(np.polyder(c), r)) < 1e-15
    assert numeric_fastest_gain(d) == pytest.approx(g_fast, rel=1e-6)


@pytest.mark.parametrize("delay", (0.25, 0.5, 1.5, 3.3))
def test_fractional_fastest_gain_against_a_dense_scan(delay: float) -> None:
    gains = np.linspace(0.0, stability_bound(delay), 4001)[1:-1]
    radii = spectral_radii(gains, delay)
    g_fast = fastest_gain(delay)
    assert abs(gains[np.argmin(radii)] - g_fast) <= gains[1] - gains[0]
    assert spectral_radius(g_fast, delay) <= radii.min() + 1e-9


def test_root_locus_branches_start_at_the_open_loop_poles_and_are_continuous() -> None:
    d = 3
    gains = np.linspace(0.0, 1.5 * stability_bound(d), 600)
    locus = root_locus(d, gains)
    assert locus.shape == (gains.size, d + 1)
    np.testing.assert_allclose(np.sort(np.abs(locus[0])), [0, 0, 0, 1], atol=1e-12)
    for row, g in zip(locus[::50], gains[::50], strict=True):
        np.testing.assert_allclose(np.polyval(characteristic_polynomial(g, d), row), 0,
                                   atol=1e-9)  # fmt: skip
    # away from the breakaway point the branches move a little per gain step
    jumps = np.abs(np.diff(locus, axis=0))
    assert np.median(jumps) < 0.01
    # the branch that leaves the circle does so at the bound
    outside = np.abs(locus).max(axis=1) > 1.0
    first = gains[np.argmax(outside)]
    assert first == pytest.approx(stability_bound(d), rel=2 * (gains[1] - gains[0]) / first)


@pytest.mark.parametrize("delay", [*WHOLE, *FRACTIONAL])
def test_batched_radii_equal_np_roots(delay: float) -> None:
    gains = np.linspace(0.0, 2.0 * stability_bound(delay), 37)
    expected = [spectral_radius(g, delay) for g in gains]
    np.testing.assert_allclose(spectral_radii(gains, delay), expected, rtol=1e-9, atol=1e-12)


def test_closed_forms_refuse_fractional_delays() -> None:
    with pytest.raises(ValueError):
        fastest_pole(1.5)
    with pytest.raises(ValueError):
        crossing_frequency(0.5)


# --- the joint servo in the plant ----------------------------------------------------------


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_joint_servo_step_is_the_simulated_servo(friction: float) -> None:
    """(A, B) against JointSim.servo on one joint: two held references in a row (the joint
    speed is the state that stays continuous when the reference changes)."""
    inertia, h = 0.5, 1e-3
    plant = JointPlant([inertia], [friction], [1e9], [-1e9], [1e9])
    gains = design_pd(plant, 10.0, 0.7)
    sim = JointSim(plant, [0.0], h)
    A, B = joint_servo_step(2 * math.pi * 10.0, 0.7, h, friction / inertia)
    x, q_ref = np.zeros(3), np.zeros(1)
    for v, n in ((0.3, 17), (-0.2, 23)):
        _, q_ref = sim.servo(gains, q_ref, np.array([v]), n)
        for _ in range(n):
            x = A @ x + B * v
        np.testing.assert_allclose(x, [sim.q[0], q_ref[0] - sim.q[0], sim.qd[0]], atol=1e-13)


def test_joint_servo_loop_tends_to_the_ideal_loop() -> None:
    """A fast joint servo (300 Hz at 10 us) leaves the bound of the ideal device."""
    for delay in (1, 0.5):
        fast = joint_servo_stability_bound(delay, 0.04, 1e-5, 2 * math.pi * 300.0, 0.7)
        assert fast == pytest.approx(stability_bound(delay), rel=1e-3)


def test_lesson_3s_joint_servo_moves_the_bound() -> None:
    """10 Hz, zeta 0.7, 1 kHz under a 25 Hz camera: the bound rises by 37 % without delay
    (the servo's lag acts like a small fraction of a sample, which raises it: see
    test_fractional_bounds_worked_by_hand) and falls with one or more samples of delay."""
    wn = 2 * math.pi * 10.0
    moved = [joint_servo_stability_bound(d, 0.04, 1e-3, wn, 0.7) / stability_bound(d) - 1
             for d in (0, 1, 5)]  # fmt: skip
    assert moved[0] == pytest.approx(0.3745, abs=1e-3)
    assert moved[1] == pytest.approx(-0.0798, abs=1e-3)
    assert moved[2] == pytest.approx(-0.0071, abs=1e-3)
    M = joint_servo_loop_matrix(0.5, 2.5, 0.04, 1e-3, wn, 0.7)
    assert M.shape == (3 + 3, 3 + 3)

"""The joint-level models against analytic values: the plant's exact discretisation, the PD
loop's second-order behaviour, and the sampled model of the direct visual loop."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.devices import PANDA_HOME_Q, load_panda_model
from app.robot.joint_servo import (
    JointPlant,
    JointSim,
    damping_ratio,
    design_pd,
    natural_frequency,
    overshoot,
    panda_joint_plant,
    peak_time,
    phi_functions,
    sampled_equivalent,
    step_response,
)
from app.sim.architectures import direct_loop_matrix, direct_period_limit, direct_spectral_radius


def one_joint(inertia=0.5, friction=0.3, limit=1e9, lower=-1e9, upper=1e9) -> JointPlant:
    return JointPlant([inertia], [friction], [limit], [lower], [upper])


def test_phi_functions_are_continuous_and_exact() -> None:
    """Against long Taylor series (small x) and the closed forms (x >= 0.3)."""
    x = np.array([1e-7, 9.99e-5, 1.001e-4, 1e-3, 0.3, 5.0])
    phi1, phi2 = phi_functions(x)
    k = np.arange(12)
    fact = np.cumprod(np.r_[1.0, np.arange(1.0, 14.0)])
    series1 = np.array([np.sum((-v) ** k / fact[k + 1]) for v in x])  # sum (-x)^k / (k+1)!
    series2 = np.array([np.sum((-v) ** k / fact[k + 2]) for v in x])  # sum (-x)^k / (k+2)!
    np.testing.assert_allclose(phi1[:4], series1[:4], rtol=1e-13)
    np.testing.assert_allclose(phi2[:4], series2[:4], rtol=1e-12)
    np.testing.assert_allclose(phi1[4:], (1 - np.exp(-x[4:])) / x[4:], rtol=1e-14)
    np.testing.assert_allclose(phi2[4:], (x[4:] - 1 + np.exp(-x[4:])) / x[4:] ** 2, rtol=1e-13)


@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.parametrize("friction", [0.0, 1e-9, 0.3, 5.0])
def test_held_torque_matches_the_continuous_solution(friction: float, fast: bool) -> None:
    """I q'' + b q' = tau from rest: q' = tau/b (1 - e^-at), q = tau/b (t - (1 - e^-at)/a),
    a = b / I (a series in a t when that is tiny)."""
    I, tau, h, n = 0.5, 2.0, 1e-3, 700  # noqa: N806
    sim = JointSim(one_joint(I, friction), [0.0], h)
    log = sim.hold_torque([tau], n, fast=fast)
    t = np.append(log.t, sim.t)
    q = np.append(log.q[:, 0], sim.q[0])
    qd = np.append(log.qd[:, 0], sim.qd[0])
    a = friction / I
    if a * t[-1] < 1e-6:  # q = tau/I (t^2/2 - a t^3/6 + a^2 t^4/24), error ~ (a t)^3
        q_exact = tau / I * (t**2 / 2 - a * t**3 / 6 + a**2 * t**4 / 24)
        qd_exact = tau / I * (t - a * t**2 / 2 + a**2 * t**3 / 6)
    else:
        qd_exact = tau / friction * (1 - np.exp(-a * t))
        q_exact = tau / friction * (t - (1 - np.exp(-a * t)) / a)
    np.testing.assert_allclose(qd, qd_exact, rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(q, q_exact, rtol=1e-11, atol=1e-15)


def test_design_gives_the_asked_natural_frequency_and_damping() -> None:
    model, _ = load_panda_model()
    plant = panda_joint_plant(model, PANDA_HOME_Q)
    gains = design_pd(plant, 7.5, 0.45)
    np.testing.assert_allclose(natural_frequency(plant, gains), 2 * np.pi * 7.5, rtol=1e-14)
    np.testing.assert_allclose(damping_ratio(plant, gains), 0.45, rtol=1e-14)
    with pytest.raises(ValueError, match="friction"):
        design_pd(plant, 0.5, 0.05)  # joint 7's friction alone damps more than that


def test_panda_plant_is_the_models_inertia_at_home() -> None:
    import pinocchio as pin

    model, _ = load_panda_model()
    plant = panda_joint_plant(model, PANDA_HOME_Q)
    M = pin.crba(model, model.createData(), PANDA_HOME_Q)
    np.testing.assert_allclose(plant.inertia, np.diag(M), rtol=1e-14)
    assert np.all(plant.inertia > 0) and plant.n == 7
    np.testing.assert_array_equal(plant.torque_limit, [87, 87, 87, 87, 12, 12, 12])


@pytest.mark.parametrize("zeta", [0.3, 1.0, 2.5])
def test_step_response_formula_solves_the_ode(zeta: float) -> None:
    wn, dt = 40.0, 1e-5
    t = np.arange(0.0, 0.3, dt)
    y = step_response(t, wn, zeta)
    yd = np.gradient(y, dt)
    ydd = np.gradient(yd, dt)
    residual = ydd + 2 * zeta * wn * yd + wn**2 * y - wn**2
    assert abs(y[0]) < 1e-12 and abs(yd[1]) < 1e-2 * wn
    assert np.abs(residual[5:-5]).max() < 1e-4 * wn**2


def _step(h: float, zeta: float = 0.7, bandwidth_hz: float = 10.0, t_end: float = 0.25):
    plant = one_joint(0.5, 0.02)
    gains = design_pd(plant, bandwidth_hz, zeta)
    sim = JointSim(plant, [0.0], h)
    log, _ = sim.servo(gains, [1.0], [0.0], int(round(t_end / h)))
    return log.t, log.q[:, 0], 2 * np.pi * bandwidth_hz


def test_sampled_step_converges_to_the_second_order_formulas() -> None:
    """The PD loop sampled at h matches the continuous formulas to O(wn h)."""
    zeta = 0.7
    deviation = []
    for h in (1e-3, 1e-4):
        t, y, wn = _step(h, zeta)
        i = int(np.argmax(y))
        assert abs((y[i] - 1) - overshoot(zeta)) < 0.02 * overshoot(zeta)
        assert abs(t[i] - peak_time(wn, zeta)) <= 3 * h
        deviation.append(np.abs(y - step_response(t, wn, zeta)).max())
    assert deviation[0] < 0.5 * wn * 1e-3
    assert 8.0 < deviation[0] / deviation[1] < 12.0, deviation  # first order in h


def _two_peaks(t: np.ndarray, y: np.ndarray) -> list[tuple[float, float]]:
    """The first two maxima (time, value), refined by a parabola through three samples."""
    out = []
    for i in range(1, len(y) - 1):
        if y[i] > y[i - 1] and y[i] >= y[i + 1]:
            a, b, c = y[i - 1 : i + 2]
            d = 0.5 * (a - c) / (a - 2 * b + c)
            out.append((t[i] + d * (t[1] - t[0]), b - 0.25 * (a - c) * d))
            if len(out) == 2:
                return out
    raise AssertionError("fewer than two peaks")


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_natural_frequency_and_damping_recovered_from_the_response(h: float) -> None:
    """zeta from the log decrement of two peaks, wn from their spacing: the sampled loop's
    deviation from the designed (wn, zeta) is the half-period delay's (sampled_equivalent)."""
    zeta_true = 0.15
    t, y, wn_true = _step(h, zeta_true, 5.0, 0.4)
    (t1, y1), (t2, y2) = _two_peaks(t, y)
    delta = np.log((y1 - 1) / (y2 - 1))
    zeta = delta / np.sqrt(4 * np.pi**2 + delta**2)
    wn = 2 * np.pi / (t2 - t1) / np.sqrt(1 - zeta**2)
    wn_pred, zeta_pred = sampled_equivalent(wn_true, zeta_true, h)
    assert abs(zeta - zeta_true) < wn_true * h  # O(wn h) from the continuous design ...
    assert abs(wn - wn_true) < wn_true**2 * h
    assert abs((zeta - zeta_true) - (zeta_pred - zeta_true)) < 0.05 * abs(zeta_pred - zeta_true)
    assert abs((wn - wn_true) - (wn_pred - wn_true)) < 0.05 * abs(wn_pred - wn_true)


def test_ramp_tracking_error_is_friction_over_kp() -> None:
    """With velocity feed-forward, q_r = v t is followed with the steady lag b v / Kp."""
    plant = one_joint(0.5, 0.4)
    gains = design_pd(plant, 5.0, 0.9)
    sim = JointSim(plant, [0.0], 1e-3)
    v = 0.3
    log, q_ref_end = sim.servo(gains, [0.0], [v], 3000)
    assert q_ref_end[0] == pytest.approx(v * 3.0, rel=1e-12)
    lag = v * log.t[-1] - log.q[-1, 0]
    assert lag == pytest.approx(0.4 * v / gains.kp[0], rel=1e-6)


def test_fast_paths_equal_the_period_by_period_loop() -> None:
    model, _ = load_panda_model()
    plant = panda_joint_plant(model, PANDA_HOME_Q)
    gains = design_pd(plant, 10.0, 0.7)
    dq_ref = np.array([0.1, -0.05, 0.08, 0.02, -0.1, 0.05, 0.03])  # [rad/s]
    sims, results = [], []
    for fast in (True, False):
        sim = JointSim(plant, PANDA_HOME_Q, 1e-3)
        sim.qd = np.full(7, 0.01)
        servo_log, ref = sim.servo(gains, PANDA_HOME_Q + 0.001, dq_ref, 40, fast=fast)
        held_log = sim.hold_torque([3.0, -2.0, 1.0, 0.5, 0.2, -0.1, 0.05], 40, fast=fast)
        sims.append(sim)
        results.append((servo_log, held_log, ref))
    (a1, b1, r1), (a2, b2, r2) = results
    for fast_log, slow_log in ((a1, a2), (b1, b2)):
        for name in ("q", "qd", "tau"):
            np.testing.assert_allclose(
                getattr(fast_log, name), getattr(slow_log, name), rtol=0, atol=1e-11
            )
        np.testing.assert_allclose(fast_log.t, slow_log.t, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_allclose(sims[0].q, sims[1].q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sims[0].qd, sims[1].qd, rtol=0, atol=1e-11)


def test_torques_saturate_and_hard_stops_hold() -> None:
    plant = one_joint(0.1, 0.0, limit=2.0, lower=-0.1, upper=0.2)
    gains = design_pd(plant, 10.0, 0.7)
    sim = JointSim(plant, [0.0], 1e-3)
    log, _ = sim.servo(gains, [1.0], [0.0], 500)  # the set-point is beyond the stop
    assert log.saturated and np.abs(log.tau).max() == pytest.approx(2.0)
    assert log.stopped_at_limit == (0,)
    assert sim.q[0] == pytest.approx(0.2) and sim.qd[0] == 0.0


def test_state_may_hold_several_runs() -> None:
    """Leading dimensions broadcast: three set-points at once equal three separate runs."""
    plant = one_joint(0.5, 0.2)
    gains = design_pd(plant, 8.0, 0.5)
    together = JointSim(plant, np.zeros((3, 1)), 1e-3)
    log, _ = together.servo(gains, np.array([[0.1], [0.2], [-0.3]]), np.zeros(1), 200)
    for r, target in enumerate((0.1, 0.2, -0.3)):
        alone = JointSim(plant, [0.0], 1e-3)
        single, _ = alone.servo(gains, [target], [0.0], 200)
        np.testing.assert_allclose(log.q[:, r], single.q, rtol=0, atol=1e-15)


def test_direct_loop_matrix_is_the_sampled_loop() -> None:
    """The 3x3 matrix reproduces a one-joint simulation of tau = c(-K y - (y_k - y_k-1)/T)."""
    I, b, c, K, T, h = 0.4, 0.05, 6.0, 1.5, 0.04, 1e-3  # noqa: N806
    sim = JointSim(one_joint(I, b), [0.3], h)
    n = int(round(T / h))
    A = direct_loop_matrix(c * T / I, K * T, b * T / I)
    x = np.array([0.3, 0.3, 0.0])  # at rest: y_-1 = y_0
    previous = 0.3
    for _ in range(30):
        y = sim.q[0]
        np.testing.assert_allclose([y, previous, T * sim.qd[0]], x, rtol=1e-10, atol=1e-13)
        tau = c * (-K * y - (y - previous) / T)
        sim.hold_torque([tau], n)
        previous = y
        x = A @ x


def test_direct_period_limit_is_where_the_largest_pole_reaches_one() -> None:
    model, _ = load_panda_model()
    plant = panda_joint_plant(model, PANDA_HOME_Q)
    gains = design_pd(plant, 10.0, 0.7)
    limit = direct_period_limit(plant, gains, 1.0, 1.0)
    assert direct_spectral_radius(plant, gains, 1.0, 1.0, 0.999 * limit) < 1.0
    assert direct_spectral_radius(plant, gains, 1.0, 1.0, 1.001 * limit) > 1.0
    # A weaker velocity gain tolerates a slower camera.
    assert direct_period_limit(plant, gains, 0.2, 1.0) > 2 * limit
    assert direct_period_limit(plant, gains, 1.0, 0.0) == 0.0

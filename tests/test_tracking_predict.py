"""Feature prediction (tutorial VI-C): the tracking filters against their steady-state formulas
and against simulation, the commanded-motion prediction against the true projection, the
observer through occlusions, and the moving-dots images the lesson tracks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.features import jacobian_camera_motion, jacobian_point_motion
from app.imaging.moving_dots import (
    DotsScene,
    Occluder,
    Rendering,
    Shuttle,
    Sinusoid,
    disc_coverage,
)
from app.tracking.blobs import DotTracker
from app.tracking.observer import Hold, Observer, TrackState
from app.tracking.predict import (
    AlphaBeta,
    AlphaBetaGamma,
    CommandedMotion,
    ConstantVelocityKalman,
    Predictor,
    PredictorKind,
    alpha_beta_convergence_bound,
    alpha_beta_covariance,
    alpha_beta_error_matrix,
    alpha_beta_lag,
    alpha_beta_noise,
    alpha_beta_stable,
    coast_std,
    jacobian_prediction,
    kalata_gains,
    make_predictor,
    riccati_steady_state,
    tracking_index,
)

T = 0.04  # [s]


# --- make_predictor -------------------------------------------------------------------------
def test_make_predictor_builds_each_kind_and_refuses_bad_input() -> None:
    assert make_predictor("none", [1.0, 2.0], T) is None
    ab = make_predictor(PredictorKind.ALPHA_BETA, [1.0, 2.0], T, alpha=0.5, beta=0.2)
    abg = make_predictor("alpha-beta-gamma", [1.0, 2.0], T)
    kf = make_predictor("kalman", [1.0, 2.0], T)
    for p in (ab, abg, kf):
        assert isinstance(p, Predictor)
        np.testing.assert_array_equal(p.position, [1.0, 2.0])
        np.testing.assert_array_equal(p.velocity, [0.0, 0.0])
        assert p.predict().shape == (2,) and p.correct([1.0, 2.0]).shape == (2,)
        p.coast()
    assert isinstance(kf, ConstantVelocityKalman)
    assert kf.accel_std == pytest.approx(0.5 * 1.0 / T**2)  # the default tracking index 0.5
    with pytest.raises(ValueError, match="unknown predictor 'beta'"):
        make_predictor("beta", [0.0], T)
    with pytest.raises(ValueError, match="unknown tuning gamma; valid: alpha, beta, v0"):
        make_predictor("alpha-beta", [0.0], T, gamma=0.1)
    with pytest.raises(ValueError, match="none takes no tuning"):
        make_predictor("none", [0.0], T, alpha=0.1)
    with pytest.raises(ValueError, match="unstable"):
        make_predictor("alpha-beta", [0.0], T, alpha=1.0, beta=2.5)
    with pytest.raises(ValueError, match="unstable"):
        make_predictor("alpha-beta-gamma", [0.0], T, alpha=0.5, beta=0.5, gamma=2.0)
    with pytest.raises(ValueError, match="period"):
        make_predictor("alpha-beta", [0.0], 0.0)
    with pytest.raises(ValueError, match="one of accel_std or tracking_index"):
        ConstantVelocityKalman([0.0], T, accel_std=1.0, tracking_index=1.0)


# --- alpha-beta -------------------------------------------------------------------------------
def test_the_stability_region_is_where_the_error_dynamics_contract() -> None:
    """Jury's 0 < alpha < 2, 0 < beta < 4 - 2 alpha is where M's spectral radius is < 1."""
    for alpha in np.linspace(-0.2, 2.2, 49):
        for beta in np.linspace(-0.2, 4.2, 45):
            M = alpha_beta_error_matrix(alpha, beta, T)
            radius = max(abs(np.linalg.eigvals(M)))
            if abs(radius - 1.0) < 1e-9:
                continue  # on the boundary
            assert alpha_beta_stable(alpha, beta) == (radius < 1.0), (alpha, beta, radius)


@pytest.mark.parametrize(("alpha", "beta"), [(0.6, 0.3), (0.2, 0.02), (1.2, 1.5), (0.84, 0.47)])
def test_a_ramp_leaves_no_lag_and_the_error_decays_within_C_rho_n(alpha, beta) -> None:
    """From rest on a ramp of speed V the error [x; T v] after n periods is M^n e_0 exactly,
    within the Sylvester bound C rho^n |e_0|, and tends to zero (no steady lag)."""
    V = 250.0  # [px/s]
    ab = AlphaBeta([0.0], T, alpha, beta)
    M = alpha_beta_error_matrix(alpha, beta, 1.0)  # in [x; T v]
    e0 = np.array([0.0, T * V])
    for n in range(1, 400):
        ab.predict()
        ab.correct([V * n * T])
        e = np.array([V * n * T - ab.position[0], T * (V - ab.velocity[0])])
        np.testing.assert_allclose(e, np.linalg.matrix_power(M, n) @ e0, atol=1e-9)
        assert np.linalg.norm(e) <= alpha_beta_convergence_bound(alpha, beta, n) * T * V + 1e-9
    assert abs(ab.velocity[0] - V) < 1e-6 and abs(ab.position[0] - V * 399 * T) < 1e-6


def test_the_convergence_bound_covers_a_double_eigenvalue() -> None:
    alpha = 0.6
    beta = 2.0 - alpha - 2.0 * math.sqrt(1.0 - alpha)  # critically damped: one double root
    M = alpha_beta_error_matrix(alpha, beta, 1.0)
    for n in range(0, 60):
        norm = np.linalg.norm(np.linalg.matrix_power(M, n), 2)
        assert norm <= alpha_beta_convergence_bound(alpha, beta, n) * (1 + 1e-6) + 1e-12


@pytest.mark.parametrize(("alpha", "beta", "accel"), [(0.6, 0.3, 400.0), (0.3, 0.05, -90.0),
                                                     (1.1, 0.9, 2500.0)])  # fmt: skip
def test_the_steady_lag_behind_an_acceleration_is_aT2_over_beta(alpha, beta, accel) -> None:
    """Innovation (predict instant) a T^2 / beta, update-instant lag (1 - alpha) a T^2 / beta,
    velocity lag a T (alpha / beta - 1/2), against a simulated parabola."""
    ab = AlphaBeta([0.0], T, alpha, beta)
    for k in range(1, 3000):
        x_pred = ab.predict()[0]
        z = 0.5 * accel * (k * T) ** 2
        ab.correct([z])
    want = alpha_beta_lag(alpha, beta, T, accel)
    assert z - x_pred == pytest.approx(want["predict"], rel=1e-7)
    assert z - ab.position[0] == pytest.approx(want["update"], rel=1e-7)
    assert accel * k * T - ab.velocity[0] == pytest.approx(want["velocity"], rel=1e-7)
    assert want["predict"] == pytest.approx(accel * T**2 / beta)


def test_the_noise_formulas_are_the_lyapunov_solution_and_the_simulation() -> None:
    """Benedict-Bordner's closed forms, the fixed point of P = M P M^T + K K^T s^2, and a
    Monte Carlo run (4000 independent coordinates of one filter) agree."""
    alpha, beta, sn = 0.6, 0.3, 0.5
    sx, sv = alpha_beta_noise(alpha, beta, T, sn)
    P = alpha_beta_covariance(alpha, beta, T, sn)
    assert math.sqrt(P[0, 0]) == pytest.approx(sx, rel=1e-12)
    assert math.sqrt(P[1, 1]) == pytest.approx(sv, rel=1e-12)
    rng = np.random.default_rng(1)
    n = 4000
    ab = AlphaBeta(np.zeros(n), T, alpha, beta)
    V = 100.0
    for k in range(1, 80):
        ab.predict()
        ab.correct(V * k * T + sn * rng.standard_normal(n))
    ex, ev = V * k * T - ab.position, V - ab.velocity
    assert np.std(ex) == pytest.approx(sx, rel=0.05)
    assert np.std(ev) == pytest.approx(sv, rel=0.05)
    assert np.mean(ex * ev) == pytest.approx(P[0, 1], rel=0.1)


# --- alpha-beta-gamma ------------------------------------------------------------------------
def test_alpha_beta_gamma_has_no_lag_under_acceleration_and_lags_a_jerk() -> None:
    """Constant acceleration: no steady lag; constant jerk j: the innovation settles at
    j T^3 / (2 gamma)."""
    g = AlphaBetaGamma([0.0], T, 0.7, 0.4, 0.05)
    for k in range(1, 500):
        pred = g.predict()[0]
        z = 0.5 * 300.0 * (k * T) ** 2
        g.correct([z])
    assert abs(z - pred) < 1e-8 and g.acceleration[0] == pytest.approx(300.0, rel=1e-9)
    g = AlphaBetaGamma([0.0], T, 0.7, 0.4, 0.05)
    jerk = 2000.0
    for k in range(1, 600):
        pred = g.predict()[0]
        z = jerk * (k * T) ** 3 / 6.0
        g.correct([z])
    assert z - pred == pytest.approx(jerk * T**3 / (2 * 0.05), rel=1e-6)


# --- Kalman ----------------------------------------------------------------------------------
@pytest.mark.parametrize("lam", [0.02, 0.5, 3.0])
def test_the_kalman_gain_converges_to_riccati_and_to_kalatas_alpha_beta(lam) -> None:
    sn = 0.7
    sa = lam * sn / T**2
    assert tracking_index(sa, T, sn) == pytest.approx(lam)
    kf = ConstantVelocityKalman([0.0], T, noise_std=sn, accel_std=sa)
    for _ in range(1, 3000):
        kf.predict()
        kf.correct([0.0])
    P, K = riccati_steady_state(T, sa, sn)
    alpha, beta = kalata_gains(lam)
    np.testing.assert_allclose(kf.gain[0], K, rtol=1e-8)
    assert K[0] == pytest.approx(alpha, rel=1e-9) and K[1] * T == pytest.approx(beta, rel=1e-9)
    assert lam**2 == pytest.approx(beta**2 / (1 - alpha), rel=1e-9)  # Kalata's relation
    assert alpha_beta_stable(alpha, beta)
    # P^- satisfies the Riccati equation
    F = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([T * T / 2, T])
    Pu = P - np.outer(K, P[0])
    np.testing.assert_allclose(F @ Pu @ F.T + sa**2 * np.outer(G, G), P, rtol=1e-9)


def test_kalata_limits() -> None:
    """Small lambda: slow, small gains (alpha ~ sqrt(2 lambda)); large lambda: alpha -> 1."""
    a, b = kalata_gains(1e-4)
    assert a == pytest.approx(math.sqrt(2e-4), rel=0.02) and b < 1e-3
    a, b = kalata_gains(1e3)
    assert a > 0.999 and b == pytest.approx(2.0, rel=0.01)


def test_the_kalman_filter_per_coordinate_is_the_joint_filter_with_diagonal_noise() -> None:
    rng = np.random.default_rng(2)
    per = ConstantVelocityKalman([1.0, -2.0, 3.0], T, noise_std=0.4, tracking_index=0.3)
    joint = ConstantVelocityKalman([1.0, -2.0, 3.0], T, noise_std=0.4, tracking_index=0.3,
                                   joint=True)  # fmt: skip
    for k in range(1, 60):
        z = np.array([1.0 + 5 * k * T, -2.0 - 3 * k * T, 3.0]) + 0.4 * rng.standard_normal(3)
        np.testing.assert_allclose(per.predict(), joint.predict(), atol=1e-10)
        np.testing.assert_allclose(per.correct(z), joint.correct(z), atol=1e-10)
        np.testing.assert_allclose(per.velocity, joint.velocity, atol=1e-9)
    np.testing.assert_allclose(per.position_std, joint.position_std, rtol=1e-9)
    np.testing.assert_allclose(per.velocity_std, joint.velocity_std, rtol=1e-9)


def test_the_joint_kalman_filter_is_consistent_with_correlated_noise() -> None:
    """On the model it assumes (white acceleration, correlated measurement noise) the joint
    filter's normalised estimation error squared averages the state dimension (4)."""
    rng = np.random.default_rng(3)
    sa = 20.0
    R = np.array([[0.5, 0.4], [0.4, 0.5]])
    L = np.linalg.cholesky(R)
    kf = ConstantVelocityKalman([0.0, 0.0], T, noise_std=math.sqrt(0.5), accel_std=sa,
                                joint=True, noise_cov=R)  # fmt: skip
    x, v = np.zeros(2), np.zeros(2)
    nees = []
    for k in range(3000):
        a = sa * rng.standard_normal(2)
        x, v = x + T * v + 0.5 * T * T * a, v + T * a
        kf.predict()
        kf.correct(x + L @ rng.standard_normal(2))
        e = np.concatenate([x - kf.position, v - kf.velocity])
        if k > 50:
            nees.append(e @ np.linalg.solve(kf.covariance, e))
    assert np.mean(nees) == pytest.approx(4.0, rel=0.12)
    with pytest.raises(ValueError, match="2x2"):
        ConstantVelocityKalman([0.0, 0.0], T, accel_std=1.0, joint=True, noise_cov=np.eye(3))


def test_the_kalman_covariance_bounds_a_constant_velocity_target() -> None:
    """With no acceleration at all (Q assumed > 0 = the truth) the filter's own covariance is
    an upper bound of its actual errors; the velocity converges to the truth."""
    rng = np.random.default_rng(4)
    n, sn, V = 3000, 0.5, 200.0
    kf = ConstantVelocityKalman(np.zeros(n), T, noise_std=sn, tracking_index=0.5)
    for k in range(1, 60):
        kf.predict()
        kf.correct(V * k * T + sn * rng.standard_normal(n))
    ev = V - kf.velocity
    assert np.sqrt(np.mean(ev**2)) <= 1.05 * kf.velocity_std[0]
    assert abs(np.mean(ev)) < 3 * kf.velocity_std[0] / math.sqrt(n)


# --- the commanded motion (VI-C) -------------------------------------------------------------
def test_the_jacobian_prediction_is_the_true_projection_to_first_order() -> None:
    """f + tau J_v u against the projection of static points after the camera moved with the
    screw u for tau: the error falls as tau^2 with the eye-in-hand Jacobian (47 negated);
    with (47) itself, the sign the tutorial's u has for a moving point, it is first order."""
    cam = Camera(Intrinsics())
    P = np.array([[0.1, -0.05, 0.8], [-0.2, 0.1, 1.3], [0.05, 0.15, 0.6]])
    u = np.array([0.05, -0.02, 0.04, 0.2, -0.3, 0.25])  # [m/s, rad/s] in the camera frame
    proj = cam.project(P)
    f = proj.uv.reshape(-1)
    J = jacobian_camera_motion(proj.uv, proj.depth, cam.intrinsics.focal_m)
    J_wrong = jacobian_point_motion(proj.uv, proj.depth, cam.intrinsics.focal_m)
    errors, wrong = [], []
    for tau in (0.04, 0.02, 0.01):
        T_c_c2 = geo.exp_screw(u, tau)  # the camera's new frame in its old one
        truth = cam.project(geo.transform_points(geo.inverse(T_c_c2), P)).uv.reshape(-1)
        errors.append(np.max(np.abs(jacobian_prediction(f, J, u, tau) - truth)))
        wrong.append(np.max(np.abs(jacobian_prediction(f, J_wrong, u, tau) - truth)))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.1)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.1)
    px = cam.intrinsics.pixel_size_m[0]
    assert errors[0] / px < 0.2  # a fraction of a pixel at 40 ms
    assert wrong[0] / wrong[1] == pytest.approx(2.0, rel=0.1)  # first order: the wrong way
    assert wrong[0] > 50 * errors[0]


def test_the_commanded_predictor_applies_J_u_each_period_and_coasts_on_it() -> None:
    p = CommandedMotion([10.0, 20.0], T)
    J = np.array([[2.0, 0.0], [0.0, -1.0]])
    p.command(J, [50.0, 30.0])
    np.testing.assert_allclose(p.predict(), [10.0 + T * 100.0, 20.0 - T * 30.0])
    np.testing.assert_allclose(p.correct([15.0, 19.0]), [15.0, 19.0])
    p.coast()
    p.predict()
    p.predict()
    np.testing.assert_allclose(p.position, [15.0 + 2 * T * 100.0, 19.0 - 2 * T * 30.0])


# --- the observer (VI-D) ---------------------------------------------------------------------
def _constant_velocity_run(obs, V, frames, hidden, noise=0.0, rng=None):
    """Feed the observer a target at V [unit/s] from 0, hidden in the frames of ``hidden``;
    the observations."""
    out = []
    for k in range(1, frames):
        pred = obs.predict()
        truth = V * k * T
        z = None if k in hidden else truth + (noise * rng.standard_normal(truth.shape) if noise
                                              else 0.0)  # fmt: skip
        out.append((k, truth, pred, obs.update(z, "covered")))
    return out


def test_the_observer_coasts_exactly_on_a_constant_velocity_target_and_resumes() -> None:
    obs = Observer.of("alpha-beta", [0.0, 0.0], T, max_coast=8, name="dot 0")
    V = np.array([200.0, -50.0])
    run = _constant_velocity_run(obs, V, 80, hidden=range(40, 45))
    states = [o.state for _, _, _, o in run]
    assert states[38] == TrackState.TRACKING
    assert all(s == TrackState.COASTING for s in states[39:44])
    assert all(s == TrackState.TRACKING for s in states[44:])
    coasting = [(truth, pred) for k, truth, pred, o in run if o.state == TrackState.COASTING]
    assert max(np.max(np.abs(t - p)) for t, p in coasting) < 1e-6  # converged: exact
    events = [o.event for _, _, _, o in run if o.event]
    assert events == [
        "dot 0 disappeared (covered): coasting on its prediction",
        "dot 0 re-acquired after coasting 5 periods",
    ]


def test_through_a_brief_occlusion_the_prediction_stays_within_its_stated_bound() -> None:
    """With noise sigma_n on the measurements the coasting miss after k periods has the std
    coast_std(alpha_beta_covariance, T, k); 3 of those bound it in >= 99 % of 2000
    independent coordinates, and the std agrees within 10 %."""
    rng = np.random.default_rng(5)
    n, sn, alpha, beta = 2000, 0.3, 0.6, 0.3
    obs = Observer.of("alpha-beta", np.zeros(n), T, max_coast=8, alpha=alpha, beta=beta)
    V = np.full(n, 250.0)
    run = _constant_velocity_run(obs, V, 46, hidden=range(40, 45), noise=sn, rng=rng)
    P = alpha_beta_covariance(alpha, beta, T, sn)
    for _, truth, pred, o in run:
        if o.state != TrackState.COASTING:
            continue
        bound = coast_std(P, T, o.coasted)
        miss = pred - truth
        assert np.std(miss) == pytest.approx(bound, rel=0.1)
        assert np.mean(np.abs(miss) < 3 * bound) >= 0.99
    assert run[-1][3].state == TrackState.TRACKING


def test_a_long_occlusion_makes_the_observer_give_up_hold_and_reacquire() -> None:
    obs = Observer.of("alpha-beta", [0.0], T, max_coast=3, name="dot 2")
    run = _constant_velocity_run(obs, np.array([100.0]), 41, hidden=range(20, 40))
    by_k = {k: (pred, o) for k, _, pred, o in run}
    assert by_k[22][1].state == TrackState.COASTING and by_k[22][1].coasted == 3
    gave_up = by_k[23][1]
    assert gave_up.state == TrackState.LOST and not gave_up.ok
    assert (
        gave_up.event
        == gave_up.reason
        == (
            "dot 2 gave up: 4 periods without a measurement, more than max_coast = 3 "
            "(last: covered)"
        )
    )
    # lost: the window is held at the last prediction
    assert by_k[30][0][0] == pytest.approx(by_k[23][0][0])
    back = by_k[40][1]
    assert back.state == TrackState.TRACKING
    assert back.event == (
        "dot 2 re-acquired after 20 periods unseen (gave up at 4); its filter starts again"
    )
    np.testing.assert_allclose(obs.velocity, [0.0])  # a fresh filter knows no velocity
    np.testing.assert_allclose(obs.position, [100.0 * 40 * T])


def test_the_gate_refuses_a_far_measurement_and_none_holds() -> None:
    obs = Observer(lambda x: None, [5.0, 5.0], max_coast=2, gate=3.0)
    assert isinstance(obs.predictor, Hold)
    np.testing.assert_allclose(obs.predict(), [5.0, 5.0])
    o = obs.update([9.0, 5.0])
    assert o.state == TrackState.COASTING
    assert "measured 4.0 px from its prediction, beyond the 3 gate" in o.reason
    obs.predict()
    assert obs.update([np.nan, 5.0], "lost").reason.endswith("coasting for 2 periods (lost)")
    obs.predict()
    assert obs.update([6.0, 5.0]).state == TrackState.TRACKING
    with pytest.raises(ValueError, match="max_coast"):
        Observer(lambda x: None, [0.0], max_coast=-1)


# --- the moving dots -------------------------------------------------------------------------
@pytest.mark.parametrize(("centre", "r"), [((10.3, 10.7), 5.0), ((10.5, 10.5), 0.3),
                                           ((10.0, 10.0), 4.5), ((9.87, 10.21), 2.7)])  # fmt: skip
def test_the_exact_disc_coverage_sums_to_its_area_and_matches_fine_sampling(centre, r) -> None:
    box = (0, 0, 22, 22)
    exact = disc_coverage(centre, r, box)
    fine = disc_coverage(centre, r, box, supersample=64)
    assert exact.sum() == pytest.approx(math.pi * r * r, rel=1e-12)
    assert np.max(np.abs(exact - fine)) < 2.0 / 64
    assert exact.min() >= 0.0 and exact.max() <= 1.0
    ys, xs = np.mgrid[0:22, 0:22]
    c = np.array([(exact * xs).sum(), (exact * ys).sum()]) / exact.sum()
    np.testing.assert_allclose(c, centre, atol=0.005)  # the pixel-centre moments' bias


def test_a_pixel_inside_the_disc_is_covered_and_one_cut_in_half_is_half() -> None:
    cover = disc_coverage((5.0, 5.0), 3.0, (0, 0, 11, 11))
    assert cover[5, 5] == pytest.approx(1.0) and cover[0, 0] == 0.0
    # a big disc whose edge runs through the middle of a column of pixels is nearly a
    # half-plane there (the arc bows out by y^2 / 2r <= 2.5^2 / 2000 px over the box)
    cover = disc_coverage((5.0 - 1000.0, 5.0), 1000.0, (3, 3, 5, 5))
    np.testing.assert_allclose(cover[:, 2], 0.5, atol=3.2e-3)
    np.testing.assert_allclose(cover[:, :2], 1.0, atol=1e-9)
    np.testing.assert_allclose(cover[:, 3:], 0.0, atol=1e-9)


def _finite_difference(traj, t, h=1e-5):
    return (traj.s(t + h) - traj.s(t - h)) / (2 * h), (traj.speed(t + h) - traj.speed(t - h)) / (
        2 * h
    )


@pytest.mark.parametrize(
    "traj", [Shuttle.constant(400, 250, 100), Shuttle.accelerating(400, 400), Sinusoid(400, 300)]
)
def test_the_trajectories_start_at_rest_and_are_consistent(traj) -> None:
    assert traj.s(0.0) == 0.0 and traj.speed(0.0) == 0.0
    for t in np.linspace(0.013, 2 * traj.period_s, 97):
        ds, dv = _finite_difference(traj, t)
        assert ds == pytest.approx(traj.speed(t), abs=1e-3)
        assert dv == pytest.approx(traj.accel(t), abs=1e-2) or abs(traj.accel(t)) > 0  # a switch
        assert -1e-9 <= traj.s(t) <= 400 + 1e-9
    assert traj.s(traj.period_s) == pytest.approx(0.0, abs=1e-9)


def test_the_shuttles_reach_their_speeds() -> None:
    c = Shuttle.constant(400, 250, 100)
    assert c.accel_px_s2 == pytest.approx(250**2 / 200) and c.peak_px_s == 250
    assert c.speed(1.2) == 250 and c.accel(1.2) == 0.0
    a = Shuttle.accelerating(400, 400)
    assert a.accel_px_s2 == pytest.approx(400.0) and a.peak_px_s == pytest.approx(400.0)
    assert a.speed(a.leg_s / 2) == pytest.approx(400.0)
    assert a.accel(0.3) == 400.0 and a.accel(a.leg_s / 2 + 0.3) == -400.0


def test_the_occluder_covers_while_on_and_the_noise_is_reproducible() -> None:
    occ = Occluder((200, 100, 100, 40), start_s=1.0, duration_s=0.2, every_s=3.0)
    assert not occ.on(0.99) and occ.on(1.0) and occ.on(1.19) and not occ.on(1.2)
    assert occ.on(4.1) and not occ.on(3.9)
    scene = DotsScene(Shuttle.constant(300, 200, 80), (110.0, 120.0), occluder=occ,
                      noise_std=3.0, seed=7)  # fmt: skip
    assert scene.occluded(1.1).all() and not scene.occluded(0.5).any()
    img = scene.image(1.1, 3)
    assert img.dtype == np.float32 and img.shape == (480, 640)
    assert abs(float(img[100:140, 200:300].mean()) - occ.level) < 0.5
    np.testing.assert_array_equal(scene.image(0.7, 5), scene.image(0.7, 5))
    assert not np.array_equal(scene.image(0.7, 5), scene.image(0.7, 6))


def test_the_dot_tracker_finds_the_rendered_dots_to_hundredths_of_a_pixel() -> None:
    """blobs.DotTracker as its docstring says: coverage-weighted moments, exact to a few
    hundredths of a pixel on area-exact and supersampled discs; a dot beyond its window is
    lost with a reason."""
    for rendering in (Rendering.EXACT, Rendering.SUPERSAMPLED):
        offsets = np.array([[0.0, 0.0], [40.0, 0.0]])
        scene = DotsScene(Shuttle.constant(300, 200, 80), (110.3, 120.6), (1.0, 0.4), offsets,
                          5.0, rendering=rendering)  # fmt: skip
        tracker = DotTracker(scene.image(0.0), scene.centres(0.0))
        for t in np.linspace(0.1, 1.5, 15):
            res = tracker.update(scene.image(t), scene.centres(t) + 0.7)
            assert res.ok, res.reason
            assert np.max(np.abs(res.centres - scene.centres(t))) < 0.03
            assert np.allclose(res.areas, math.pi * 25, rtol=0.02)
        far = tracker.update(scene.image(1.5), scene.centres(1.5) + [0.0, 30.0])
        assert far.lost == (0, 1) and "dot 0" in far.reason

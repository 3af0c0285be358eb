"""Point-feature positioning laws of tutorial IV-A (eqs 20-31), against independent numbers:
finite differences of the error functions, closed-loop integrations of a rigid hand with exact
exponentials (``pin.exp6``) compared with the analytic decay, and the algebra of the right
inverse."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from app.control import pbvs_point as pp


def rotation(rng) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    return Q if np.linalg.det(Q) > 0 else -Q


def pose(rng, spread=1.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation(rng)
    T[:3, 3] = rng.uniform(-spread, spread, 3)
    return T


def sk(p) -> np.ndarray:
    return np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]], dtype=float)


def move_base(T, u, dt):
    """The pose after holding the base screw ``u`` (about the base origin) for ``dt``."""
    return pin.exp6(np.asarray(u) * dt).homogeneous @ T


def move_hand(T, u, dt):
    """The pose after holding the end-effector screw ``u`` for ``dt``."""
    return T @ pin.exp6(np.asarray(u) * dt).homogeneous


def point(T, p) -> np.ndarray:
    return T[:3, :3] @ p + T[:3, 3]


# --- the right inverse ---------------------------------------------------------------------


def test_right_inverse_is_a_right_inverse_and_gives_the_minimum_norm() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        M = rng.normal(size=(3, 6))
        Mp = pp.right_inverse(M)
        assert_allclose(M @ Mp, np.eye(3), atol=1e-12)
        y = rng.normal(size=3)
        x = Mp @ y
        assert_allclose(x, np.linalg.lstsq(M, y, rcond=None)[0], atol=1e-12)  # min-norm
        null = np.linalg.svd(M)[2][3:]  # any other solution adds a null-space part
        other = x + null.T @ rng.normal(size=3)
        assert_allclose(M @ other, y, atol=1e-12)
        assert np.linalg.norm(other) > np.linalg.norm(x)


def test_right_inverse_refuses_what_has_none() -> None:
    with pytest.raises(ValueError, match="more columns"):
        pp.right_inverse(np.eye(3))
    M = np.ones((3, 6))
    with pytest.raises(ValueError, match="dependent"):
        pp.right_inverse(M)


def test_A_plus_has_its_closed_form() -> None:
    """``A A^T = (1 + |P|^2) I - P P^T``, whose inverse is ``(I + P P^T) / (1 + |P|^2)``."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        P = rng.uniform(-1, 1, 3)
        W = (np.eye(3) + np.outer(P, P)) / (1.0 + P @ P)
        expected = np.vstack([W, sk(P) @ W])  # A^T = [I; sk(P)]
        assert_allclose(pp.A_plus(P), expected, atol=1e-13)
        u3 = rng.normal(size=3)
        u = pp.full_screw(P, u3)
        assert_allclose(u[:3] + np.cross(u[3:], P), u3, atol=1e-13)  # (26): P_dot = u3


# --- point to point ------------------------------------------------------------------------


def test_E_pp_changes_as_A_P_says_and_E_pp_ee_is_it_in_hand_axes() -> None:
    """(20) along a motion with base screw u: dE/dt = A(x_e(^eP)) u (eqs 15, 26), central
    differences of the exact motion; (22) = R_e^T (20)."""
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(10):
        T, S, P_e, u = (
            pose(rng),
            rng.uniform(-1, 1, 3),
            rng.uniform(-0.2, 0.2, 3),
            rng.normal(size=6),
        )
        fd = (pp.E_pp(move_base(T, u, h), S, P_e) - pp.E_pp(move_base(T, u, -h), S, P_e)) / (2 * h)
        P = point(T, P_e)
        assert_allclose(fd, u[:3] - sk(P) @ u[3:], atol=1e-8)
        assert_allclose(pp.E_pp_ee(T, S, P_e), T[:3, :3].T @ pp.E_pp(T, S, P_e), atol=1e-14)


def test_the_laws_with_exact_estimates_are_minus_k_times_the_true_error() -> None:
    rng = np.random.default_rng(4)
    k = 1.7
    T_we, T_wc, T_ec = pose(rng), pose(rng), pose(rng, 0.1)
    S, P_e = rng.uniform(-1, 1, 3), rng.uniform(-0.2, 0.2, 3)
    E = pp.E_pp(T_we, S, P_e)
    S_c = point(np.linalg.inv(T_wc), S)
    P_c = point(np.linalg.inv(T_wc), point(T_we, P_e))
    assert_allclose(pp.u3_fixed_eol(k, T_we, T_wc, S_c, P_e), -k * E, atol=1e-13)  # (21)
    assert_allclose(pp.u3_fixed_ecl(k, T_wc, P_c, S_c), -k * E, atol=1e-13)  # (24)
    T_wh = T_we @ T_ec  # a camera on the hand
    S_h = point(np.linalg.inv(T_wh), S)
    P_h = point(np.linalg.inv(T_wh), point(T_we, P_e))
    E_e = pp.E_pp_ee(T_we, S, P_e)
    assert_allclose(pp.u3_hand_eol(k, T_ec, S_h, P_e), -k * E_e, atol=1e-13)  # (23)
    assert_allclose(pp.u3_hand_ecl(k, T_ec, P_h, S_h), -k * E_e, atol=1e-13)  # (25)


def test_eol_moves_its_equilibrium_ecl_does_not() -> None:
    """With a wrong camera pose, (21) vanishes where x_e(^eP) = x_c_hat(^cS); (24), (25) vanish
    when the camera sees P on S, and only the believed rotation touches them (homogeneous)."""
    rng = np.random.default_rng(5)
    T_wc, T_wc_hat = pose(rng), pose(rng)
    S_c = rng.uniform(-0.3, 0.3, 3) + [0, 0, 1]
    P_e = rng.uniform(-0.2, 0.2, 3)
    S_hat = point(T_wc_hat, S_c)
    T_we = np.eye(4)
    T_we[:3, 3] = S_hat - P_e  # the hand where EOL is satisfied
    assert_allclose(pp.u3_fixed_eol(2.0, T_we, T_wc_hat, S_c, P_e), 0.0, atol=1e-13)
    assert np.linalg.norm(point(T_we, P_e) - point(T_wc, S_c)) > 0.1  # ... off the true S
    assert_allclose(pp.u3_fixed_ecl(2.0, T_wc_hat, S_c, S_c), 0.0, atol=0)
    assert_allclose(pp.u3_hand_ecl(2.0, T_wc_hat, S_c, S_c), 0.0, atol=0)
    P_c = S_c + rng.normal(size=3) * 0.05
    shifted = T_wc_hat.copy()
    shifted[:3, 3] += [0.3, -0.2, 0.1]  # a translation error does not enter ECL
    for law in (pp.u3_fixed_ecl, pp.u3_hand_ecl):
        a, b = law(2.0, T_wc_hat, P_c, S_c), law(2.0, shifted, P_c, S_c)
        assert_allclose(a, b, atol=1e-14)
        assert np.linalg.norm(a) == pytest.approx(2.0 * np.linalg.norm(P_c - S_c), rel=1e-12)


def _integrate(T, law, move, seconds, dt):
    """The closed loop in continuous time, by the midpoint rule: each step holds the screw
    of the pose half a step ahead, exactly (``exp6``), so the poses are accurate to O(dt^2)."""
    out = [T]
    for _ in range(int(round(seconds / dt))):
        T = move(T, law(move(T, law(T), dt / 2)), dt)
        out.append(T)
    return out


@pytest.mark.parametrize("screw", ["3-DOF", "full"])
def test_fixed_camera_error_decays_as_exp_minus_kt(screw) -> None:
    """(21) or (27) with exact estimates: ||E(t)|| = ||E0|| exp(-k t) (dt -> 0), and the
    direction of E stays put (P goes straight to S)."""
    rng = np.random.default_rng(6)
    k, dt, seconds = 2.0, 1e-3, 1.0
    T0, S, P_e = pose(rng, 0.5), rng.uniform(-0.5, 0.5, 3), np.array([0.0, 0.0, 0.1])
    T_wc = pose(rng)
    S_c = point(np.linalg.inv(T_wc), S)

    def law(T):
        u3 = pp.u3_fixed_eol(k, T, T_wc, S_c, P_e)
        return np.r_[u3, 0, 0, 0] if screw == "3-DOF" else pp.full_screw(point(T, P_e), u3)

    poses = _integrate(T0, law, move_base, seconds, dt)
    E = np.array([pp.E_pp(T, S, P_e) for T in poses])
    t = dt * np.arange(len(poses))
    assert_allclose(np.linalg.norm(E, axis=1), np.linalg.norm(E[0]) * np.exp(-k * t), rtol=1e-5)
    assert_allclose(
        E / np.linalg.norm(E, axis=1)[:, None],
        np.tile(E[0] / np.linalg.norm(E[0]), (len(E), 1)),
        atol=1e-6,
    )
    turned = np.linalg.norm(pin.log3(poses[-1][:3, :3] @ T0[:3, :3].T))
    assert (turned < 1e-12) if screw == "3-DOF" else (turned > 0.01)


@pytest.mark.parametrize("screw", ["3-DOF", "full"])
def test_eye_in_hand_error_decays_as_exp_minus_kt(screw) -> None:
    """(23) or (28), the camera on the hand: the same exp(-k t) in the world."""
    rng = np.random.default_rng(7)
    k, dt, seconds = 1.5, 1e-3, 1.0
    T0, S, P_e, T_ec = (
        pose(rng, 0.5),
        rng.uniform(-0.5, 0.5, 3),
        np.array([0.0, 0.0, 0.1]),
        pose(rng, 0.1),
    )

    def law(T):
        S_c = point(np.linalg.inv(T @ T_ec), S)
        u3 = pp.u3_hand_eol(k, T_ec, S_c, P_e)
        return np.r_[u3, 0, 0, 0] if screw == "3-DOF" else pp.full_screw(P_e, u3)

    poses = _integrate(T0, law, move_hand, seconds, dt)
    E = np.array([np.linalg.norm(pp.E_pp(T, S, P_e)) for T in poses])
    t = dt * np.arange(len(poses))
    assert_allclose(E, E[0] * np.exp(-k * t), rtol=1e-5)


def test_eye_in_hand_eol_ends_at_the_hand_eye_offset() -> None:
    """(23) at rest: ^eP = ^e x_c_hat(^cS), so S sits at ^e x_c(^c x_e_hat(^eP)) on the hand."""
    rng = np.random.default_rng(8)
    T0, S, P_e = pose(rng, 0.5), rng.uniform(-0.5, 0.5, 3), np.array([0.0, 0.0, 0.1])
    T_ec = pose(rng, 0.1)
    T_ec_hat = T_ec @ pin.exp6(np.r_[0.01, -0.005, 0.008, 0.01, 0.02, -0.01]).homogeneous

    def law(T):
        return np.r_[pp.u3_hand_eol(3.0, T_ec_hat, point(np.linalg.inv(T @ T_ec), S), P_e), 0, 0, 0]

    T_end = _integrate(T0, law, move_hand, 8.0, 5e-3)[-1]  # exp(-24): at rest
    S_c_end = point(np.linalg.inv(T_ec_hat), P_e)
    predicted = np.linalg.norm(point(T_ec, S_c_end) - P_e)
    assert np.linalg.norm(point(T_end, P_e) - S) == pytest.approx(predicted, abs=1e-9)
    assert predicted > 5e-3


# --- point to line -------------------------------------------------------------------------


def _line(rng):
    S1 = rng.uniform(-0.5, 0.5, 3)
    return S1, S1 + rng.normal(size=3) * 0.3


def test_E_pl_is_the_scaled_perpendicular_and_blind_along_the_line() -> None:
    rng = np.random.default_rng(9)
    for _ in range(10):
        S1, S2 = _line(rng)
        d = S2 - S1
        P = rng.uniform(-1, 1, 3)
        foot = S1 + (P - S1) @ d / (d @ d) * d
        assert_allclose(pp.E_pl(P, S1, S2), (d @ d) * (P - foot), atol=1e-13)
        assert pp.distance_to_line(P, S1, S2) == pytest.approx(np.linalg.norm(P - foot))
        assert_allclose(pp.E_pl(P + 0.7 * d, S1, S2), pp.E_pl(P, S1, S2), atol=1e-13)
        assert_allclose(pp.E_pl(S1 + 2.3 * d, S1, S2), 0.0, atol=1e-13)


def test_E_pl_rate_is_the_derivative_and_has_rank_2() -> None:
    rng = np.random.default_rng(10)
    h = 1e-6
    for _ in range(10):
        S1, S2 = _line(rng)
        T, P_e, u = pose(rng), rng.uniform(-0.2, 0.2, 3), rng.normal(size=6)
        J = pp.E_pl_rate(point(T, P_e), S1, S2)
        fd = (
            pp.E_pl(point(move_base(T, u, h), P_e), S1, S2)
            - pp.E_pl(point(move_base(T, u, -h), P_e), S1, S2)
        ) / (2 * h)
        assert_allclose(J @ u, fd, atol=1e-8)
        s = np.linalg.svd(J, compute_uv=False)
        assert s[1] > 1e-3 * s[0] and s[2] < 1e-12 * s[0]


def test_one_point_to_line_distance_decays_as_exp_minus_k_L2_t() -> None:
    """The law after (29): P moves along the perpendicular, its distance ~ exp(-k |d|^2 t)."""
    rng = np.random.default_rng(11)
    S1, S2 = _line(rng)
    L2 = (S2 - S1) @ (S2 - S1)
    k, dt = 3.0 / L2, 1e-3
    T0, P_e = pose(rng, 0.5), np.array([0.05, 0.0, 0.1])
    poses = _integrate(T0, lambda T: pp.u_pl(k, point(T, P_e), S1, S2), move_base, 1.0, dt)
    dist = np.array([pp.distance_to_line(point(T, P_e), S1, S2) for T in poses])
    t = dt * np.arange(len(poses))
    assert_allclose(dist, dist[0] * np.exp(-k * L2 * t), rtol=1e-5)
    along = [(point(T, P_e) - S1) @ (S2 - S1) for T in poses]  # no motion along the line
    assert np.ptp(along) < 1e-6  # O(dt^2) per step: the held screw moves P on an arc


def test_axis_of_30_is_the_sine_of_the_angle_and_zero_when_parallel() -> None:
    rng = np.random.default_rng(12)
    S1, S2 = _line(rng)
    d = (S2 - S1) / np.linalg.norm(S2 - S1)
    P1 = rng.uniform(-1, 1, 3)
    for sign in (1.0, -1.0):
        assert_allclose(pp.axis_ppl(P1, P1 + sign * 0.2 * d, S1, S2), 0.0, atol=1e-15)
    P2 = P1 + rng.normal(size=3)
    p = (P2 - P1) / np.linalg.norm(P2 - P1)
    k = pp.axis_ppl(P1, P2, S1, S2)
    assert np.linalg.norm(k) == pytest.approx(np.sqrt(1 - (p @ d) ** 2), rel=1e-12)
    assert abs(k @ d) < 1e-15 and abs(k @ p) < 1e-15


def test_31_cancels_the_rotation_at_P1() -> None:
    """P1_dot = Omega x P1 + T = -k2 E_pl(P1), whatever Omega."""
    rng = np.random.default_rng(13)
    S1, S2 = _line(rng)
    P1 = rng.uniform(-1, 1, 3)
    for _ in range(5):
        Omega = rng.normal(size=3)
        T = pp.translation_ppl(4.0, Omega, P1, S1, S2)
        assert_allclose(np.cross(Omega, P1) + T, -4.0 * pp.E_pl(P1, S1, S2), atol=1e-13)


def test_two_points_converge_the_angle_and_the_distance_as_predicted() -> None:
    """(30)-(31) on a rigid hand: the angle obeys theta_dot = -k1 sin(theta), i.e.
    tan(theta/2) = tan(theta0/2) exp(-k1 t); P1's distance decays as exp(-k2 |d|^2 t)."""
    rng = np.random.default_rng(14)
    S1, S2 = _line(rng)
    L2 = (S2 - S1) @ (S2 - S1)
    k1, k2, dt = 2.0, 1.5 / L2, 1e-3
    P1_e, P2_e = np.array([0.0, 0.0, 0.2]), np.array([0.0, 0.0, 0.1])
    T0 = pose(rng, 0.5)

    def law(T):
        return pp.u_ppl(k1, k2, point(T, P1_e), point(T, P2_e), S1, S2)

    poses = _integrate(T0, law, move_base, 1.5, dt)
    t = dt * np.arange(len(poses))
    d = (S2 - S1) / np.sqrt(L2)
    p = np.array([point(T, P2_e) - point(T, P1_e) for T in poses]) / 0.1
    theta = np.arccos(np.clip(p @ d, -1, 1))
    assert_allclose(np.tan(theta / 2), np.tan(theta[0] / 2) * np.exp(-k1 * t), rtol=1e-5)
    dist = np.array([pp.distance_to_line(point(T, P1_e), S1, S2) for T in poses])
    assert_allclose(dist, dist[0] * np.exp(-k2 * L2 * t), rtol=1e-5)


def test_E_ppl_rate_has_rank_4_and_the_free_screws_span_its_null_space() -> None:
    rng = np.random.default_rng(15)
    h = 1e-6
    P1_e, P2_e = np.array([0.0, 0.0, 0.2]), np.array([0.0, 0.0, 0.1])
    for _ in range(10):
        S1, S2 = _line(rng)
        T, u = pose(rng), rng.normal(size=6)
        P1, P2 = point(T, P1_e), point(T, P2_e)
        J = pp.E_ppl_rate(P1, P2, S1, S2)

        def E(Tm, S1=S1, S2=S2):
            return pp.E_ppl(point(Tm, P1_e), point(Tm, P2_e), S1, S2)

        assert_allclose(
            J @ u, (E(move_base(T, u, h)) - E(move_base(T, u, -h))) / (2 * h), atol=1e-8
        )
        s = np.linalg.svd(J, compute_uv=False)
        assert s[3] > 1e-4 * s[0] and s[4] < 1e-12 * s[0]
        slide, spin = pp.free_screws_line(P1, S1, S2, P2)
        assert_allclose(J @ slide, 0.0, atol=1e-13)
        assert_allclose(J @ spin, 0.0, atol=1e-13)
        assert np.linalg.matrix_rank(np.vstack([J, slide, spin]), tol=1e-9) == 6
        slide1, spin1 = pp.free_screws_line(P1, S1, S2)  # one point: a turn about P1
        J1 = pp.E_pl_rate(P1, S1, S2)
        assert_allclose(J1 @ slide1, 0.0, atol=1e-13)
        assert_allclose(J1 @ spin1, 0.0, atol=1e-13)
        assert_allclose(spin1[:3] + np.cross(spin1[3:], P1), 0.0, atol=1e-14)  # P1 stays


def test_degenerate_lines_and_rods_are_refused_with_a_reason() -> None:
    S = np.array([0.3, 0.1, 0.5])
    with pytest.raises(ValueError, match="S2 - S1"):
        pp.E_pl(np.zeros(3), S, S)
    with pytest.raises(ValueError, match="P2 - P1"):
        pp.axis_ppl(np.ones(3), np.ones(3), S, S + 1)

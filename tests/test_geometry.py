"""Poses, rotations and velocity screws (tutorial Section II-A and II-B, eqs 1-15).

Every reference value here is written out independently of ``app.core.geometry`` (explicit
rotation matrices, the tutorial's formulas, finite differences, Euler integration).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.core import geometry as geo

# --- independent helpers ---------------------------------------------------------------


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def random_rotation(rng) -> np.ndarray:
    """A random proper rotation from a QR decomposition (no engine code involved)."""
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def random_pose(rng) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.uniform(-1.0, 1.0, 3)
    return T


def hat(screw) -> np.ndarray:
    """The 4x4 twist matrix of a body screw [T; Omega]: d/dt T_w_b = T_w_b @ hat(v)."""
    T, w = screw[:3], screw[3:]
    M = np.zeros((4, 4))
    M[:3, :3] = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    M[:3, 3] = T
    return M


def moved_points(T_a_b, P_b):
    """Eq (2) written out, point by point: ``R P + t``."""
    return np.array([T_a_b[:3, :3] @ p + T_a_b[:3, 3] for p in P_b])


@pytest.fixture
def rng():
    return np.random.default_rng(20240531)


# --- poses (eqs 1-8) -------------------------------------------------------------------


def test_inverse_composes_to_identity(rng):
    for _ in range(20):
        T = random_pose(rng)
        Ti = geo.inverse(T)
        assert_allclose(T @ Ti, np.eye(4), atol=1e-14)
        assert_allclose(Ti @ T, np.eye(4), atol=1e-14)
        assert_allclose(Ti, np.linalg.inv(T), atol=1e-13)
        assert_allclose(Ti[3], [0.0, 0.0, 0.0, 1.0], atol=0)


def test_compose_is_associative(rng):
    for _ in range(10):
        A, B, C = random_pose(rng), random_pose(rng), random_pose(rng)
        left = geo.compose(geo.compose(A, B), C)
        right = geo.compose(A, geo.compose(B, C))
        assert_allclose(left, right, atol=1e-14)
        assert_allclose(geo.compose(A, B, C), left, atol=1e-14)


def test_compose_is_eqs_7_and_8(rng):
    for _ in range(10):
        T_x_y, T_y_z = random_pose(rng), random_pose(rng)
        T_x_z = geo.compose(T_x_y, T_y_z)
        R_xy, t_xy = T_x_y[:3, :3], T_x_y[:3, 3]
        R_yz, t_yz = T_y_z[:3, :3], T_y_z[:3, 3]
        assert_allclose(T_x_z[:3, :3], R_xy @ R_yz, atol=1e-14)  # (7)
        assert_allclose(T_x_z[:3, 3], R_xy @ t_yz + t_xy, atol=1e-14)  # (8)
        assert_allclose(T_x_z[3], [0.0, 0.0, 0.0, 1.0], atol=0)
        # (3)-(6): transforming twice is transforming by the composition.
        P_z = rng.normal(size=(5, 3))
        twice = geo.transform_points(T_x_y, geo.transform_points(T_y_z, P_z))
        assert_allclose(geo.transform_points(T_x_z, P_z), twice, atol=1e-14)


def test_transform_points_is_eq_2(rng):
    T = random_pose(rng)
    P = rng.normal(size=(7, 3))
    assert_allclose(geo.transform_points(T, P), moved_points(T, P), atol=1e-15)


def test_make_pose_places_rotation_and_translation(rng):
    R = random_rotation(rng)
    T = geo.make_pose(R, [1.0, -2.0, 3.0])
    assert_allclose(T[:3, :3], R, atol=0)
    assert_allclose(T[:3, 3], [1.0, -2.0, 3.0], atol=0)
    assert_allclose(geo.make_pose(), np.eye(4), atol=0)


# --- rotations -------------------------------------------------------------------------


def test_rotation_xyz_is_rx_ry_rz(rng):
    for _ in range(10):
        a = rng.uniform(-np.pi, np.pi, 3)
        assert_allclose(geo.rotation_xyz(*a), Rx(a[0]) @ Ry(a[1]) @ Rz(a[2]), atol=1e-15)
    # right-handed: +90 deg about z takes x to y
    assert_allclose(geo.rotation_xyz(0, 0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_rotation_xyz_round_trip_away_from_gimbal_lock(rng):
    for _ in range(200):
        rx, rz = rng.uniform(-np.pi + 1e-6, np.pi - 1e-6, 2)
        ry = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3)
        back = geo.rotation_to_xyz(geo.rotation_xyz(rx, ry, rz))
        assert_allclose(back, [rx, ry, rz], atol=1e-11)


@pytest.mark.parametrize("ry", [np.pi / 2, -np.pi / 2])
def test_rotation_xyz_gimbal_lock_round_trips_the_matrix(ry):
    R = geo.rotation_xyz(0.4, ry, -1.1)
    angles = geo.rotation_to_xyz(R)
    assert angles[1] == pytest.approx(ry, abs=1e-12)
    assert angles[2] == 0.0  # the engine puts the whole free angle in rx
    # only rx +/- rz is defined at the lock: rx = 0.4 - 1.1 for +90, 0.4 + 1.1 for -90
    assert angles[0] == pytest.approx(0.4 + np.sign(ry) * -1.1, abs=1e-12)
    assert_allclose(geo.rotation_xyz(*angles), R, atol=1e-15)


@pytest.mark.parametrize("offset", [1e-5, 1e-6, 1e-8, 1e-10])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_rotation_xyz_round_trip_just_off_gimbal_lock(offset, sign):
    """Within 1.4e-6 rad of +/-90 deg an arcsin decomposition loses rz (6.8e-7 error at 1e-6)."""
    ry = sign * (np.pi / 2 - offset)
    R = geo.rotation_xyz(0.3, ry, -0.7)
    angles = geo.rotation_to_xyz(R)
    assert_allclose(geo.rotation_xyz(*angles), R, atol=1e-12)
    assert angles[1] == pytest.approx(ry, abs=1e-12)


def test_rpy_is_craig_zyx_and_round_trips(rng):
    for _ in range(200):
        roll, yaw = rng.uniform(-np.pi + 1e-6, np.pi - 1e-6, 2)
        pitch = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3)
        R = geo.rpy_to_rotation(roll, pitch, yaw)
        assert_allclose(R, Rz(yaw) @ Ry(pitch) @ Rx(roll), atol=1e-15)
        assert_allclose(geo.rotation_to_rpy(R), [roll, pitch, yaw], atol=1e-10)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_rpy_gimbal_lock_round_trips_the_matrix(pitch):
    R = geo.rpy_to_rotation(0.5, pitch, 0.9)
    rpy = geo.rotation_to_rpy(R)
    assert abs(rpy[1]) == pytest.approx(np.pi / 2, abs=1e-7)
    assert_allclose(geo.rpy_to_rotation(*rpy), R, atol=1e-12)


def test_angle_axis_round_trip_and_rodrigues(rng):
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        theta = rng.uniform(0.0, np.pi - 1e-3)
        R = geo.angle_axis_to_rotation(theta * axis)
        K = hat(np.r_[0, 0, 0, axis])[:3, :3]
        rodrigues = np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K
        assert_allclose(R, rodrigues, atol=1e-14)
        assert_allclose(geo.rotation_to_angle_axis(R), theta * axis, atol=1e-11)
        assert geo.rotation_angle(R) == pytest.approx(theta, abs=1e-12)


@pytest.mark.parametrize("theta", [0.0, 1e-9, np.pi - 1e-6, np.pi])
def test_angle_axis_edges(theta):
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    R = geo.angle_axis_to_rotation(theta * axis)
    back = geo.angle_axis_to_rotation(geo.rotation_to_angle_axis(R))
    assert_allclose(back, R, atol=1e-12)
    assert geo.rotation_angle(R) == pytest.approx(theta, abs=1e-12)


# --- pose strings ----------------------------------------------------------------------


def test_parse_pose_values():
    T = geo.parse_pose("0.1, -0.2, 0.3, 90, 0, 0")
    assert_allclose(T[:3, 3], [0.1, -0.2, 0.3], atol=0)
    assert_allclose(T[:3, :3], Rx(np.pi / 2), atol=1e-15)
    T = geo.parse_pose("0,0,1;10;-20;30")  # ';' is accepted as a separator
    assert_allclose(T[:3, :3], Rx(np.radians(10)) @ Ry(np.radians(-20)) @ Rz(np.radians(30)))


def test_format_parse_round_trip(rng):
    for _ in range(50):
        T = geo.make_pose(
            geo.rotation_xyz(*rng.uniform([-3, -1.5, -3], [3, 1.5, 3])), rng.uniform(-2, 2, 3)
        )
        text = geo.format_pose(T)
        back = geo.parse_pose(text)
        # 6 digits: 1e-6 m and 1e-6 deg (1.7e-8 rad) of rounding
        assert_allclose(back[:3, 3], T[:3, 3], atol=6e-7)
        assert_allclose(back[:3, :3], T[:3, :3], atol=1e-7)
        assert geo.format_pose(back) == text
    for text in ("0.15,-0.1,1,10,-10,50", "0,0,0.75,0,0,180", "0,0,0,0,0,0"):
        assert geo.format_pose(geo.parse_pose(text)) == text


@pytest.mark.parametrize(
    "text",
    ["", "1,2,3", "1,2,3,4,5,6,7", "1,2,3,4,5,x", "a,b,c,d,e,f", "1,2,3,4,5,nan", "1,inf,3,4,5,6"],
)
def test_parse_pose_bad_input_raises_value_error(text):
    with pytest.raises(ValueError, match="pose"):
        geo.parse_pose(text)


# --- velocity of a rigid object (eqs 9-15) and screw transformation ------------------


def test_skew_is_cross_product(rng):
    for _ in range(20):
        p, w = rng.normal(size=3), rng.normal(size=3)
        S = geo.skew(p)
        assert_allclose(S @ w, np.cross(p, w), atol=1e-15)
        assert_allclose(S, -S.T, atol=0)


def test_A_of_point_is_velocity_of_a_point_under_a_screw_about_the_origin(rng):
    """Eq (14): a frame at identity moving with screw v carries P; P_dot = T + Omega x P."""
    h = 1e-6
    for _ in range(10):
        P = rng.uniform(-1, 1, 3)
        v = rng.normal(size=6)
        plus = moved_points(geo.exp_screw(v, h), [P])[0]
        minus = moved_points(geo.exp_screw(v, -h), [P])[0]
        fd = (plus - minus) / (2 * h)
        assert_allclose(geo.A_of_point(P) @ v, fd, rtol=0, atol=1e-8)
        # eqs (9)-(12) written out
        x, y, z = P
        Tx, Ty, Tz, wx, wy, wz = v
        eq_9_11 = [z * wy - y * wz + Tx, x * wz - z * wx + Ty, y * wx - x * wy + Tz]
        assert_allclose(geo.A_of_point(P) @ v, eq_9_11, atol=1e-14)


def screw_transform_tutorial(T_a_b, screw_b):
    """Section II-B as printed: T = R eT - (R eOmega) x t, Omega = R eOmega."""
    R, t = T_a_b[:3, :3], T_a_b[:3, 3]
    W = R @ screw_b[3:]
    return np.r_[R @ screw_b[:3] - np.cross(W, t), W]


def test_screw_transform_and_adjoint_equal_section_II_B(rng):
    for _ in range(20):
        T = random_pose(rng)
        v = rng.normal(size=6)
        expected = screw_transform_tutorial(T, v)
        assert_allclose(geo.screw_transform(T, v), expected, atol=1e-14)
        assert_allclose(geo.adjoint(T) @ v, expected, atol=1e-14)
        # the adjoint is a homomorphism: Ad(A B) = Ad(A) Ad(B), Ad(T^-1) = Ad(T)^-1
        B = random_pose(rng)
        assert_allclose(geo.adjoint(T @ B), geo.adjoint(T) @ geo.adjoint(B), atol=1e-13)
        assert_allclose(geo.adjoint(geo.inverse(T)) @ geo.adjoint(T), np.eye(6), atol=1e-13)


def test_screw_transform_against_finite_difference_of_the_composed_motion(rng):
    """Frame b at T_a_b moves with body screw v_b; points fixed in b, seen in frame a."""
    h = 1e-6
    for _ in range(10):
        T_a_b = random_pose(rng)
        v_b = rng.normal(size=6)
        P_b = rng.uniform(-1, 1, (4, 3))
        plus = moved_points(T_a_b @ geo.exp_screw(v_b, h), P_b)
        minus = moved_points(T_a_b @ geo.exp_screw(v_b, -h), P_b)
        fd = (plus - minus) / (2 * h)
        v_a = geo.screw_transform(T_a_b, v_b)
        P_a = moved_points(T_a_b, P_b)
        for p, vel in zip(P_a, fd, strict=True):
            assert_allclose(geo.A_of_point(p) @ v_a, vel, atol=1e-8)  # eq (15)
        # the same screw from the matrix derivative: dT/dh T^-1 = [[sk(W), T], [0, 0]]
        dT = (T_a_b @ geo.exp_screw(v_b, h) - T_a_b @ geo.exp_screw(v_b, -h)) / (2 * h)
        assert_allclose(dT @ np.linalg.inv(T_a_b), hat(v_a), atol=1e-8)


# --- exponential and logarithm -----------------------------------------------------------


def test_exp_screw_against_fine_euler_integration(rng):
    """d/dt T = T hat(v) for a constant body screw, 10^4 explicit Euler steps over 1 s."""
    for _ in range(3):
        v = rng.uniform(-1, 1, 6)
        n = 10_000
        dt = 1.0 / n
        H = hat(v) * dt
        T = np.eye(4)
        for _ in range(n):
            T = T + T @ H
        exact = geo.exp_screw(v, 1.0)
        assert_allclose(exact, T, atol=2e-4)  # Euler's global error is ~ dt |v|^2 / 2
        assert_allclose(exact[3], [0, 0, 0, 1], atol=0)
        assert_allclose(exact[:3, :3].T @ exact[:3, :3], np.eye(3), atol=1e-14)


def test_exp_screw_special_cases_and_one_parameter_group(rng):
    assert_allclose(geo.exp_screw([0.1, -0.2, 0.3, 0, 0, 0], 2.0)[:3, 3], [0.2, -0.4, 0.6])
    spin = geo.exp_screw([0, 0, 0, 0, 0, 0.7], 1.5)
    assert_allclose(spin[:3, :3], Rz(1.05), atol=1e-15)
    assert_allclose(spin[:3, 3], 0.0, atol=0)
    # a screw: rotation about z and translation along z is a helix
    helix = geo.exp_screw([0, 0, 0.2, 0, 0, np.pi], 1.0)
    assert_allclose(helix[:3, :3], Rz(np.pi), atol=1e-15)
    assert_allclose(helix[:3, 3], [0, 0, 0.2], atol=1e-15)
    v = rng.normal(size=6)
    assert_allclose(
        geo.exp_screw(v, 0.3) @ geo.exp_screw(v, 0.45), geo.exp_screw(v, 0.75), atol=1e-14
    )
    assert_allclose(geo.exp_screw(v, -0.3), geo.inverse(geo.exp_screw(v, 0.3)), atol=1e-14)


def test_log_pose_inverts_exp_screw(rng):
    for _ in range(50):
        v = rng.normal(size=6)
        w_norm = np.linalg.norm(v[3:])
        if w_norm > 3.0:
            v[3:] *= 3.0 / w_norm  # log is the principal branch: |Omega| < pi
        assert_allclose(geo.log_pose(geo.exp_screw(v, 1.0)), v, atol=1e-10)
        T = random_pose(rng)
        assert_allclose(geo.exp_screw(geo.log_pose(T), 1.0), T, atol=1e-10)


def test_pose_from_to_xyz_deg(rng):
    values = [0.1, 0.2, -0.3, 30.0, -45.0, 120.0]
    T = geo.pose_from_xyz_deg(values)
    assert_allclose(T[:3, :3], Rx(np.pi / 6) @ Ry(-np.pi / 4) @ Rz(2 * np.pi / 3), atol=1e-15)
    assert_allclose(geo.pose_to_xyz_deg(T), values, atol=1e-12)

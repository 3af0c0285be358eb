"""Point-feature positioning: kinematic error functions and their regulators (tutorial IV-A).

A positioning task is a kinematic error function ``E`` of the end-effector pose, fulfilled
where ``E = 0`` (Definition 4.1); a regulator turns the *estimated* error into a velocity
command that drives it to zero (eqs 20-31).

Conventions (app/core/geometry.py): ``T_a_b`` maps b-coordinates to a-coordinates; points are
3-vectors [m]. A velocity screw is ``[T; Omega]`` [m/s, rad/s]:

* a screw **in base coordinates** acts about the base origin: a point P of the end-effector
  moves with ``P_dot = Omega x P + T = A(P) u`` (eqs 12-14);
* a screw **in end-effector coordinates** is the same with every vector in the hand's axes
  and the rotation about the hand's origin.

``u3`` is a translational velocity [m/s] (the task space ``R^3``): the velocity of the tool
point ``P`` itself, in base axes (fixed cameras) or in end-effector axes (eye-in-hand). A hat
marks what the controller estimates: ``T_world_ee_hat`` from the robot's kinematics,
``T_world_cam_hat`` / ``T_ee_cam_hat`` from the camera calibration, ``S_cam_hat`` /
``P_cam_hat`` from the camera's reconstruction of a point in its own frame.

Gains ``k`` are in 1/s, except that (29) carries ``|S2 - S1|^2``: there ``k`` is in
1/(m^2 s) and a point's distance to the line decays at the rate ``k |S2 - S1|^2``.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo

__all__ = [
    "A_plus",
    "E_pl",
    "E_pl_rate",
    "E_pp",
    "E_pp_ee",
    "E_ppl",
    "E_ppl_rate",
    "axis_ppl",
    "distance_to_line",
    "free_screws_line",
    "full_screw",
    "omega_ppl",
    "right_inverse",
    "translation_ppl",
    "u3_fixed_ecl",
    "u3_fixed_eol",
    "u3_hand_ecl",
    "u3_hand_eol",
    "u_pl",
    "u_ppl",
]

SINGULAR = 1e-12  # M M^T with an eigenvalue below this (relative) has no inverse


def _vec(x) -> np.ndarray:
    return np.asarray(x, dtype=float).reshape(3)


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not n > 1e-12:
        raise ValueError(f"{what} is zero: it has no direction")
    return v / n


def _apply(T_a_b: np.ndarray, P_b) -> np.ndarray:
    """The point ``P_b`` in frame a: ``R P + t`` (eq 1)."""
    return T_a_b[:3, :3] @ _vec(P_b) + T_a_b[:3, 3]


# --- the right inverse (before eq 27) ------------------------------------------------------


def right_inverse(M: np.ndarray) -> np.ndarray:
    """``M^+ = M^T (M M^T)^-1`` of an m x n matrix with n > m and full row rank (IV-A).

    ``M M^+ = I_m``, and ``M^+ y`` is the minimum-norm solution of ``M x = y``. Raises
    ``ValueError`` if the rows of ``M`` are (numerically) dependent.
    """
    M = np.asarray(M, dtype=float)
    m, n = M.shape
    if n <= m:
        raise ValueError(f"a right inverse needs more columns than rows, got {m}x{n}")
    G = M @ M.T
    w = np.linalg.eigvalsh(G)
    if not w[0] > SINGULAR * max(w[-1], 1e-300):
        raise ValueError("the rows of M are dependent: M M^T has no inverse")
    return M.T @ np.linalg.inv(G)


def A_plus(P) -> np.ndarray:
    """``A(P)^+``, the 6x3 right inverse of ``A(P) = [I_3 | -sk(P)]`` (eqs 14, 27)."""
    return right_inverse(geo.A_of_point(_vec(P)))


def full_screw(P, u3) -> np.ndarray:
    """``u = A(P)^+ u3`` (eq 27 in base coordinates; eq 28 with ``^eP`` and ``^e u3``).

    The minimum-norm screw whose motion gives the point ``P`` the velocity ``u3``:
    ``A(P) u = u3`` (eq 26). It is expressed in the frame ``P`` and ``u3`` are given in.
    """
    return A_plus(P) @ _vec(u3)


# --- point to point (eqs 20-25) ------------------------------------------------------------


def E_pp(T_world_ee: np.ndarray, S_world, P_ee) -> np.ndarray:
    """``E_pp(x_e; S, ^eP) = x_e(^eP) - S`` [m], in base coordinates (eq 20)."""
    return _apply(T_world_ee, P_ee) - _vec(S_world)


def E_pp_ee(T_world_ee: np.ndarray, S_world, P_ee) -> np.ndarray:
    """``^eE_pp = ^eP - ^e x_0(S)`` [m], the same error in end-effector axes (eq 22)."""
    return _vec(P_ee) - _apply(geo.inverse(T_world_ee), S_world)


def u3_fixed_eol(gain, T_world_ee_hat, T_world_cam_hat, S_cam_hat, P_ee) -> np.ndarray:
    """``u3 = -k (x_e_hat(^eP) - x_c_hat(^cS_hat))`` [m/s], base axes (eq 21).

    Free-standing camera, end-point open loop: the tool point from the robot's kinematics,
    the stationing point through the camera's calibrated pose. Errors in either (and in the
    reconstruction ``^cS_hat``) move the equilibrium.
    """
    return -gain * (_apply(T_world_ee_hat, P_ee) - _apply(T_world_cam_hat, S_cam_hat))


def u3_hand_eol(gain, T_ee_cam_hat, S_cam_hat, P_ee) -> np.ndarray:
    """``^e u3 = -k (^eP - ^e x_c_hat(^cS_hat))`` [m/s], end-effector axes (eq 23).

    Camera on the end-effector, end-point open loop: ``x_e_hat`` has dropped out, so the
    robot's kinematics do not move the equilibrium; the hand-eye calibration still does.
    """
    return -gain * (_vec(P_ee) - _apply(T_ee_cam_hat, S_cam_hat))


def u3_fixed_ecl(gain, T_world_cam_hat, P_cam_hat, S_cam_hat) -> np.ndarray:
    """``u3 = -k x_c_hat(^cP_hat - ^cS_hat)`` [m/s], base axes (eq 24).

    Free-standing camera, end-point closed loop: the camera sees the tool point too. The
    difference of two points is a vector: only the believed rotation acts on it, so
    ``u3 = 0`` exactly when ``^cP_hat = ^cS_hat``, whatever the calibration.
    """
    return -gain * (T_world_cam_hat[:3, :3] @ (_vec(P_cam_hat) - _vec(S_cam_hat)))


def u3_hand_ecl(gain, T_ee_cam_hat, P_cam_hat, S_cam_hat) -> np.ndarray:
    """``^e u3 = -k ^e x_c_hat(^cP_hat - ^cS_hat)`` [m/s], end-effector axes (eq 25).

    The second line of the paper's (24)-(25): the camera on the end-effector sees the tool
    point; ``^e u3 = 0`` exactly when ``^cP_hat = ^cS_hat``, whatever the hand-eye pose.
    """
    return -gain * (T_ee_cam_hat[:3, :3] @ (_vec(P_cam_hat) - _vec(S_cam_hat)))


# --- point to line (eqs 29-31) -------------------------------------------------------------


def distance_to_line(P, S1, S2) -> float:
    """The distance [m] of ``P`` to the line through ``S1`` and ``S2``."""
    d = _unit(_vec(S2) - _vec(S1), "S2 - S1")
    return float(np.linalg.norm(np.cross(_vec(P) - _vec(S1), d)))


def E_pl(P, S1, S2) -> np.ndarray:
    """``E_pl = (S2 - S1) x ((P - S1) x (S2 - S1))`` [m^3] (eq 29), ``P = x_e(^eP)``.

    It is ``|S2 - S1|^2`` times the perpendicular from the line to ``P``: zero exactly on the
    line, and blind to motion along it (a constraint of degree 2).
    """
    S1 = _vec(S1)
    d = _vec(S2) - S1
    _unit(d, "S2 - S1")
    return np.cross(d, np.cross(_vec(P) - S1, d))


def E_pl_rate(P, S1, S2) -> np.ndarray:
    """``dE_pl/du = (|d|^2 I - d d^T) A(P)`` (3x6), ``d = S2 - S1``, ``u`` a base screw.

    The rate of (29) per unit screw: ``E_pl_dot = E_pl_rate(P) u``. Its rank is 2, the
    degree of the point-to-line constraint.
    """
    d = _vec(S2) - _vec(S1)
    _unit(d, "S2 - S1")
    return (d @ d * np.eye(3) - np.outer(d, d)) @ geo.A_of_point(_vec(P))


def u_pl(gain, P_hat, S1_hat, S2_hat) -> np.ndarray:
    """``u = -k A(P_hat)^+ E_pl(P_hat; S1_hat, S2_hat)``, a base screw (the law after eq 29).

    ``P_hat`` then moves along the perpendicular to the line: ``P_dot = -k E_pl``.
    """
    return -gain * (A_plus(P_hat) @ E_pl(P_hat, S1_hat, S2_hat))


def E_ppl(P1, P2, S1, S2) -> np.ndarray:
    """``E_ppl = [E_pl(P1); E_pl(P2)]`` [m^3] (before eq 30): both tool points on the line,
    a constraint of degree 4."""
    return np.concatenate([E_pl(P1, S1, S2), E_pl(P2, S1, S2)])


def E_ppl_rate(P1, P2, S1, S2) -> np.ndarray:
    """``dE_ppl/du`` (6x6) for a base screw ``u``: :func:`E_pl_rate` of each point, stacked.

    Rank 4 when ``P1 != P2``: its null space is sliding along the line and turning about
    the axis through ``P1`` and ``P2``.
    """
    return np.vstack([E_pl_rate(P1, S1, S2), E_pl_rate(P2, S1, S2)])


def axis_ppl(P1, P2, S1, S2) -> np.ndarray:
    """``k = unit(S2 - S1) x unit(R_e(^eP2 - ^eP1))`` (before eq 30), ``R_e(^eP2 - ^eP1) =
    P2 - P1`` in base axes. Its length is the sine of the angle between the two lines."""
    d = _unit(_vec(S2) - _vec(S1), "S2 - S1")
    p = _unit(_vec(P2) - _vec(P1), "P2 - P1")
    return np.cross(d, p)


def omega_ppl(gain_rotation, P1, P2, S1, S2) -> np.ndarray:
    """``Omega = -k1 k`` [rad/s], base axes (eq 30): turns ``P2 - P1`` toward ``S2 - S1``.

    Zero when the lines are parallel, and also when they are anti-parallel (an unstable
    equilibrium: the angle obeys ``theta_dot = -k1 sin(theta)``).
    """
    return -gain_rotation * axis_ppl(P1, P2, S1, S2)


def translation_ppl(gain, Omega, P1, S1, S2) -> np.ndarray:
    """``T = -k2 E_pl(P1; S1, S2) - Omega x P1`` [m/s], base axes (eq 31).

    The second term cancels the velocity the rotation (about the base origin) gives ``P1``
    (eq 12), so ``P1_dot = Omega x P1 + T = -k2 E_pl(P1)`` whatever ``Omega`` is.
    """
    return -gain * E_pl(P1, S1, S2) - np.cross(_vec(Omega), _vec(P1))


def u_ppl(gain_rotation, gain, P1, P2, S1, S2) -> np.ndarray:
    """The screw ``[T; Omega]`` of eqs (30)-(31), base coordinates: two tool points to the
    line. ``gain_rotation`` k1 [1/s], ``gain`` k2 [1/(m^2 s)]."""
    Omega = omega_ppl(gain_rotation, P1, P2, S1, S2)
    return np.concatenate([translation_ppl(gain, Omega, P1, S1, S2), Omega])


def free_screws_line(P1, S1, S2, P2=None) -> tuple[np.ndarray, np.ndarray]:
    """The two free motions of a point-to-line task, unit base screws ``(slide, spin)``.

    ``slide = [d; 0]``, translation along the line's direction ``d``. ``spin``: a unit turn
    about the axis through ``P1`` along ``d`` (one point), or along ``P2 - P1`` signed like
    ``d`` (two points): ``[-a x P1; a]``. Both lie in the null space of :func:`E_pl_rate`
    at ``P1`` (and of :func:`E_ppl_rate`): they leave the error unchanged.
    """
    d = _unit(_vec(S2) - _vec(S1), "S2 - S1")
    a = d
    if P2 is not None:
        a = _unit(_vec(P2) - _vec(P1), "P2 - P1")
        a = a if a @ d >= 0 else -a
    slide = np.concatenate([d, np.zeros(3)])
    spin = np.concatenate([-np.cross(a, _vec(P1)), a])
    return slide, spin

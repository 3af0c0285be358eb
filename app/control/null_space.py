"""Inverting the image Jacobian: pseudo-inverses, the general solution and the null space
(tutorial Section V-C, eqs 49-53).

``J`` is the (k, m = 6) stacked image Jacobian (48) of :mod:`app.core.features`. Its null space is
the same for both signs (point motion and camera motion), so the vectors (53) serve both.

**A misprint in the tutorial.** The fourth null-space vector of eq (53) is printed as
``[lam s z, 0, -u s z, u v lam, -(u^2 + lam^2) z, u lam^2]`` with ``s = u^2 + v^2 + lam^2``;
``J`` times it is not zero (its units do not even agree). The correct vector, derived from
``T = -Omega x P`` (a rotation about an axis through the point P), is
``[lam s z, 0, -u s z, u v lam, -(u^2 + lam^2) lam, v lam^2]``: the fifth entry has ``lam``
for ``z`` and the sixth ``v`` for ``u``. :func:`printed_fourth_vector` keeps the misprint so
a lesson can show it fails.
"""

from __future__ import annotations

import numpy as np

from app.control.ibvs import pseudo_inverse_solve

__all__ = [
    "condition_number",
    "general_solution",
    "image_acceleration",
    "normalised_motion",
    "null_space_vectors",
    "printed_fourth_vector",
    "pseudo_inverse",
    "singular_values",
]


def null_space_vectors(u: float, v: float, depth: float, focal_m: float) -> np.ndarray:
    """The four vectors (53) (rows of a (4, 6) array) spanning the null space of (47).

    ``u, v`` [m] image-plane coordinates, ``depth`` z [m], ``focal_m`` lambda [m]. Row 4 is
    the corrected vector (see the module docstring). Each row acts on ``[T; Omega]``.
    """
    lam, z = focal_m, depth
    s = u * u + v * v + lam * lam
    return np.array(
        [
            [u, v, lam, 0.0, 0.0, 0.0],  # translation along the projection ray
            [0.0, 0.0, 0.0, u, v, lam],  # rotation about the projection ray
            [u * v * z, -(u * u + lam * lam) * z, lam * v * z, -lam * lam, 0.0, u * lam],
            [lam * s * z, 0.0, -u * s * z, u * v * lam, -(u * u + lam * lam) * lam, v * lam**2],
        ]
    )


def printed_fourth_vector(u: float, v: float, depth: float, focal_m: float) -> np.ndarray:
    """The fourth vector of (53) exactly as the tutorial prints it (misprinted: J n != 0)."""
    lam, z = focal_m, depth
    s = u * u + v * v + lam * lam
    return np.array(
        [lam * s * z, 0.0, -u * s * z, u * v * lam, -(u * u + lam * lam) * z, u * lam**2]
    )


def pseudo_inverse(J: np.ndarray) -> np.ndarray:
    """``J^+`` (m, k): (50) ``(J^T J)^-1 J^T`` if k >= m, (52) ``J^T (J J^T)^-1`` if k < m.

    Built column by column with :func:`app.control.ibvs.pseudo_inverse_solve`; raises its
    ``ServoFault`` if ``J`` is singular (condition number above 1e6).
    """
    k = J.shape[0]
    return np.column_stack([pseudo_inverse_solve(J, e)[0] for e in np.eye(k)])


def general_solution(J: np.ndarray, f_dot: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(49): ``r_dot = J^+ f_dot + (I - J^+ J) b`` with the free vector ``b`` (m,).

    For k >= m the projector ``I - J^+ J`` is zero and (49) is (51), ``J^+ f_dot``.
    """
    J_plus = pseudo_inverse(J)
    return J_plus @ f_dot + (np.eye(J.shape[1]) - J_plus @ J) @ b


def singular_values(J: np.ndarray) -> np.ndarray:
    """The singular values of ``J``, largest first."""
    return np.linalg.svd(J, compute_uv=False)


def condition_number(J: np.ndarray) -> float:
    """``sigma_max / sigma_min`` over the min(k, m) singular values (inf if rank-deficient)."""
    sv = singular_values(J)
    return float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")


def normalised_motion(n: np.ndarray, depth: float) -> np.ndarray:
    """The screw ``n`` scaled so that ``|[T / depth, Omega]| = 1`` (a unit of motion [rad]).

    ``T / depth`` [rad] is the angle the translation sweeps seen from a point ``depth`` away,
    so translations and rotations of the same size move the camera comparably.
    """
    n = np.asarray(n, dtype=float)
    size = np.linalg.norm(np.concatenate([n[:3] / depth, n[3:]]))
    return n / size if size > 0 else n


def image_acceleration(screw: np.ndarray, P_cam: np.ndarray, focal_m: float) -> np.ndarray:
    """``d^2 (u, v) / ds^2`` [m] at ``s = 0`` of the point ``P_cam`` [m] seen by a camera
    moving as ``exp(s screw)`` (screw in the camera frame), for a null-space ``screw``.

    The point moves in the camera as ``P' = -(T + Omega x P)``, ``P'' = -Omega x P'``. In the
    null space ``P' = -alpha P`` lies on the ray, so the image is still to first order, and
    (the projection being constant along rays) its second derivative is ``Dg(alpha Omega x P)``
    with ``Dg = (lam / z) [[1, 0, -u/lam], [0, 1, -v/lam]]``: the drift over a motion ``s``
    is ``s^2 / 2`` times this, zero when ``alpha = 0`` (a rotation about an axis through P)
    or ``Omega = 0`` (a translation along the ray).
    """
    T, Omega = np.asarray(screw[:3], dtype=float), np.asarray(screw[3:], dtype=float)
    P = np.asarray(P_cam, dtype=float)
    P_dot = -(T + np.cross(Omega, P))
    P_ddot = -np.cross(Omega, P_dot)
    x, y, z = P
    Dg = (focal_m / z) * np.array([[1.0, 0.0, -x / z], [0.0, 1.0, -y / z]])
    return Dg @ P_ddot

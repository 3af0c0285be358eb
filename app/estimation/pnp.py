"""Object pose from one camera and points on a known object (tutorial IV-C-1b).

"Unique solutions exist for four coplanar, but not collinear, points. ... Six or more points
always yield unique solutions and allow the camera calibration matrix to be computed. This
can then be decomposed to yield the target's pose. ... iterative optimization techniques
... iteratively refine a nominal pose value using observed data."

* **4 coplanar points** (:func:`pose_from_plane`): the homography ``H ~ K [r1 r2 t]`` of the
  object's plane from the correspondences (a linear, unique solution), then ``[r1 r2 t]``.
  OpenCV's IPPE (:func:`ippe_solutions`) returns the two local minima of the reprojection
  error of a plane's pose: with exact data one of them fits exactly and the other does not,
  but far from the camera (near-affine imaging) their errors approach each other and noise
  can make the wrong one the better fit.
* **6+ points** (:func:`dlt`, :func:`decompose_projection`): the 3x4 camera matrix
  ``M ~ K [R | t]`` by the direct linear transformation (the points must not be coplanar),
  then ``K`` and the pose by an RQ decomposition. It needs no intrinsics: it estimates them.
* **Refinement** (:func:`refine_pose`): Levenberg-Marquardt on the reprojection error, with
  the pose updated on SE(3); its Jacobian is eq (47), the image velocity of points moving with
  a screw, in pixels.

Poses are ``T_cam_obj`` (object points ``P_obj`` (N,3) [m] to the camera frame); image points
are pixels ``px`` (N,2); the intrinsics are those the estimator believes.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.features import jacobian_point_motion

__all__ = [
    "Refinement",
    "decompose_projection",
    "dlt",
    "ippe_solutions",
    "nearest_rotation",
    "pose_from_plane",
    "project_px",
    "refine_pose",
    "reprojection_rms_px",
]


def project_px(T_cam_obj: np.ndarray, P_obj: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Pixels (N,2) of the object points seen from ``T_cam_obj`` through (16)."""
    X = geo.transform_points(T_cam_obj, np.asarray(P_obj, dtype=float).reshape(-1, 3))
    return intrinsics.image_to_px(intrinsics.focal_m * X[:, :2] / X[:, 2:3])


def reprojection_rms_px(T_cam_obj, P_obj, px, intrinsics: Intrinsics) -> float:
    """Root mean square distance [px] between ``px`` (N,2) and the reprojected points."""
    d = project_px(T_cam_obj, P_obj, intrinsics) - np.asarray(px, dtype=float)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def nearest_rotation(M: np.ndarray) -> np.ndarray:
    """The rotation nearest to the 3x3 ``M`` in the Frobenius norm (``U V^T`` of its SVD)."""
    U, _, Vt = np.linalg.svd(M)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt


def _normaliser(x: np.ndarray) -> np.ndarray:
    """Hartley's similarity: centroid to 0, mean distance to sqrt(dim) (conditioning)."""
    mean = x.mean(axis=0)
    scale = np.sqrt(x.shape[1]) / max(np.mean(np.linalg.norm(x - mean, axis=1)), 1e-300)
    N = np.eye(x.shape[1] + 1)
    N[:-1, :-1] *= scale
    N[:-1, -1] = -scale * mean
    return N


def _homogeneous(x: np.ndarray) -> np.ndarray:
    return np.column_stack([x, np.ones(len(x))])


def _null_vector(A: np.ndarray) -> tuple[np.ndarray, float]:
    """The unit vector minimising ``|A h|``, and the ratio of the two smallest singular
    values (near 0: a clear minimum; near 1: no unique solution)."""
    _, s, Vt = np.linalg.svd(A)
    s = np.concatenate([s, np.zeros(A.shape[1] - len(s))])  # fewer rows: exact null vectors
    ratio = s[-1] / s[-2] if s[-2] > 0 else 1.0
    return Vt[-1], float(ratio)


def _no_three_collinear(XY: np.ndarray, tol: float = 1e-9) -> bool:
    """No three of the plane points (N,2) lie on one line (relative to their spread)."""
    d = XY - XY.mean(axis=0)
    scale = max(float(np.abs(d).max()), 1e-300) ** 2
    for i, j, k in combinations(range(len(XY)), 3):
        u, v = XY[j] - XY[i], XY[k] - XY[i]
        if abs(u[0] * v[1] - u[1] * v[0]) <= tol * scale:
            return False
    return True


def pose_from_plane(P_obj: np.ndarray, px: np.ndarray, intrinsics: Intrinsics) -> np.ndarray | None:
    """``T_cam_obj`` from 4+ points on the object's z = 0 plane, no three collinear.

    The homography ``H`` (plane (X, Y, 1) -> pixels) by the normalised DLT; then
    ``K^-1 H = k [r1 r2 t]`` with ``k = 1 / |K^-1 h1|`` and its sign putting the plane in
    front of the camera; ``r3 = r1 x r2`` and the nearest rotation to ``[r1 r2 r3]``.
    None if three of the points lie on one line (the homography is not unique).
    """
    P = np.asarray(P_obj, dtype=float).reshape(-1, 3)
    x = np.asarray(px, dtype=float).reshape(-1, 2)
    if len(P) < 4 or np.abs(P[:, 2]).max() > 1e-12 * max(1.0, np.abs(P).max()):
        raise ValueError("pose_from_plane needs 4 or more points on the object's z = 0 plane")
    Na, Nb = _normaliser(P[:, :2]), _normaliser(x)
    a = _homogeneous(P[:, :2]) @ Na.T
    b = _homogeneous(x) @ Nb.T
    rows = []
    for (X, Y, W), (u, v, w) in zip(a, b, strict=True):
        rows.append([0, 0, 0, -w * X, -w * Y, -w * W, v * X, v * Y, v * W])
        rows.append([w * X, w * Y, w * W, 0, 0, 0, -u * X, -u * Y, -u * W])
    if not _no_three_collinear(P[:, :2]):
        return None
    h, _ = _null_vector(np.array(rows))
    H = np.linalg.inv(Nb) @ h.reshape(3, 3) @ Na
    G = np.linalg.inv(intrinsics.K) @ H
    k = 1.0 / np.linalg.norm(G[:, 0])
    if k * G[2, 2] < 0:  # the plane's origin (X = Y = 0) must be in front
        k = -k
    r1, r2, t = k * G[:, 0], k * G[:, 1], k * G[:, 2]
    R = nearest_rotation(np.column_stack([r1, r2, np.cross(r1, r2)]))
    return geo.make_pose(R, t)


def ippe_solutions(
    P_obj: np.ndarray, px: np.ndarray, intrinsics: Intrinsics
) -> list[tuple[np.ndarray, float]]:
    """The planar pose solutions of ``cv2.solvePnPGeneric(..., SOLVEPNP_IPPE)``.

    Points on the object's z = 0 plane. Returns ``[(T_cam_obj, rms_px), ...]`` (OpenCV
    gives two, best first; none if it fails).
    """
    P = np.asarray(P_obj, dtype=np.float64).reshape(-1, 1, 3)
    x = np.asarray(px, dtype=np.float64).reshape(-1, 1, 2)
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(P, x, intrinsics.K, None, flags=cv2.SOLVEPNP_IPPE)
    except cv2.error:
        return []
    out = []
    for rvec, tvec in zip(rvecs[:n], tvecs[:n], strict=True):
        T = geo.make_pose(cv2.Rodrigues(rvec)[0], tvec.reshape(3))
        out.append((T, reprojection_rms_px(T, P.reshape(-1, 3), px, intrinsics)))
    return sorted(out, key=lambda s: s[1])


def dlt(P_obj: np.ndarray, px: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The camera matrix ``M`` (3x4, pixels) with ``px ~ M (P, 1)`` from 6+ points.

    Normalised direct linear transformation: two rows per point, the null vector by SVD.
    Returns ``(M, ratio)`` (``ratio``: smallest over second-smallest singular value, near 0
    for a unique solution), or None with fewer than 6 points or coplanar ones (then the null
    space has four dimensions).
    """
    P = np.asarray(P_obj, dtype=float).reshape(-1, 3)
    x = np.asarray(px, dtype=float).reshape(-1, 2)
    if len(P) < 6 or np.linalg.matrix_rank(P - P.mean(axis=0), tol=1e-9 * np.abs(P).max()) < 3:
        return None
    Na, Nb = _normaliser(P), _normaliser(x)
    a = _homogeneous(P) @ Na.T
    b = _homogeneous(x) @ Nb.T
    A = np.zeros((2 * len(P), 12))
    A[0::2, 4:8] = -b[:, 2:3] * a
    A[0::2, 8:12] = b[:, 1:2] * a
    A[1::2, 0:4] = b[:, 2:3] * a
    A[1::2, 8:12] = -b[:, 0:1] * a
    m, ratio = _null_vector(A)
    return np.linalg.inv(Nb) @ m.reshape(3, 4) @ Na, ratio


def decompose_projection(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(K, T_cam_obj)`` with ``M ~ K [R | t]``: ``K`` upper triangular with a positive
    diagonal and ``K[2, 2] = 1``, ``R`` a rotation; the scale's sign puts the object in front.

    RQ decomposition of the left 3x3 block (by a QR of its row-reversed transpose).
    """
    M = np.asarray(M, dtype=float)
    if np.linalg.det(M[:, :3]) < 0:  # M and -M are the same camera: det(K R) > 0
        M = -M
    flip = np.eye(3)[::-1]
    Qt, Rt = np.linalg.qr((flip @ M[:, :3]).T)
    K = flip @ Rt.T @ flip
    R = flip @ Qt.T
    signs = np.diag(np.sign(np.diag(K)))
    K, R = K @ signs, signs @ R  # a positive diagonal (signs @ signs = I)
    t = np.linalg.solve(K, M[:, 3])
    scale = K[2, 2]
    return K / scale, geo.make_pose(R, t)


@dataclass(frozen=True)
class Refinement:
    """The result of :func:`refine_pose`."""

    T_cam_obj: np.ndarray
    rms_start_px: float
    rms_px: float
    iterations: int
    converged: bool


def refine_pose(
    T_start: np.ndarray,
    P_obj: np.ndarray,
    px: np.ndarray,
    intrinsics: Intrinsics,
    max_iterations: int = 30,
    tolerance: float = 1e-12,
) -> Refinement:
    """Levenberg-Marquardt on the reprojection error, from ``T_start``.

    The pose moves by ``T <- exp(delta) T`` with ``delta = [dT; dOmega]`` a screw in the
    camera frame: to first order the points move by ``dT + dOmega x X``, so the Jacobian of
    their image is eq (47) (:func:`~app.core.features.jacobian_point_motion`), here in pixels.
    Each step solves ``(J^T J + mu diag(J^T J)) delta = J^T r``; ``mu`` shrinks after a step
    that lowers the error and grows after one that does not. It stops when a step changes
    the squared error by less than ``tolerance`` (relative) or after ``max_iterations``.
    """
    P = np.asarray(P_obj, dtype=float).reshape(-1, 3)
    x = np.asarray(px, dtype=float).reshape(-1, 2)
    scale = 1.0 / np.asarray(intrinsics.pixel_size_m, dtype=float)  # [px/m] along u, v
    lam = intrinsics.focal_m

    def residual(T):
        X = geo.transform_points(T, P)
        if np.any(X[:, 2] <= 0):
            return None, X
        return (x - intrinsics.image_to_px(lam * X[:, :2] / X[:, 2:3])).reshape(-1), X

    T = np.array(T_start, dtype=float)
    r, X = residual(T)
    if r is None:
        rms = float("inf")
        return Refinement(T, rms, rms, 0, False)
    cost = float(r @ r)
    start = cost
    mu = 1e-3
    converged = False
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (reported)
        uv = lam * X[:, :2] / X[:, 2:3]
        J = jacobian_point_motion(uv, X[:, 2], lam) * np.tile(scale, len(P))[:, None]
        JtJ, Jtr = J.T @ J, J.T @ r
        while True:
            delta = np.linalg.solve(JtJ + mu * np.diag(np.diag(JtJ) + 1e-12), Jtr)
            T_new = geo.exp_screw(delta, 1.0) @ T
            r_new, X_new = residual(T_new)
            cost_new = float(r_new @ r_new) if r_new is not None else np.inf
            if cost_new <= cost:
                break
            mu *= 10.0
            if mu > 1e12:
                break
        if cost_new > cost:  # no step lowers the error: at a minimum
            converged = True
            break
        small = cost - cost_new <= tolerance * max(cost, 1e-300)
        T, r, X, cost = T_new, r_new, X_new, cost_new
        mu = max(mu / 10.0, 1e-12)
        if small:
            converged = True
            break
    n = len(P)
    return Refinement(T, np.sqrt(start / n), np.sqrt(cost / n), iterations, converged)

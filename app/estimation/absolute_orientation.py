"""Object pose from points known in two frames: absolute orientation (tutorial IV-C-2b).

"The solution is based on noting that the centroid of a rigid set of points is invariant to
rotation. By exploiting this observation, it is possible to first isolate rotation as the
only unknown ... solved explicitly for rotation ... Given an estimate for rotation, the
computation of translation is a standard linear least squares problem."

Given model points ``P_i`` (object frame) and measured points ``Q_i`` (frame a), find the
rotation ``R`` and translation ``t`` minimising ``sum_i w_i |R P_i + t - Q_i|^2``:

1. centroids ``P0``, ``Q0``; centred points ``p_i = P_i - P0``, ``q_i = Q_i - Q0``;
2. ``H = sum_i w_i p_i q_i^T`` (3x3) and its SVD ``H = U S V^T``;
3. ``R = V D U^T`` with ``D = diag(1, 1, det(V U^T))`` (Arun, Huang and Blostein 1987;
   Horn 1987 with quaternions; the sign correction is Umeyama's 1991);
4. ``t = Q0 - R P0``.

**The reflection case**: ``V U^T`` alone minimises the error over all orthogonal matrices,
and can be a reflection (``det = -1``): for coplanar points (one singular value is 0, and
the mirror image fits as well) or for very noisy data. ``D`` then flips the axis of the
smallest singular value, which gives the best proper rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo

__all__ = ["AbsoluteOrientation", "absolute_orientation"]


@dataclass(frozen=True)
class AbsoluteOrientation:
    """The pose ``T_a_obj`` that best maps the model onto the measured points."""

    T_a_obj: np.ndarray
    rms_m: float  # root mean square of |R P_i + t - Q_i| [m]
    reflection_corrected: bool  # V U^T was a reflection, and D turned it into a rotation
    singular_values: np.ndarray  # of H: two zeros mean the points are collinear


def absolute_orientation(
    P_obj: np.ndarray, Q_a: np.ndarray, weights: np.ndarray | None = None
) -> AbsoluteOrientation | None:
    """The least-squares ``T_a_obj`` with ``Q_a ~ T_a_obj P_obj`` (see the module).

    ``P_obj``, ``Q_a`` (N,3) [m], N >= 3 not collinear; ``weights`` (N,) >= 0 (default 1).
    Rows with NaN in ``Q_a`` are left out. None if fewer than 3 points remain or they are
    collinear (the rotation about their line is free).
    """
    P = np.asarray(P_obj, dtype=float).reshape(-1, 3)
    Q = np.asarray(Q_a, dtype=float).reshape(-1, 3)
    if P.shape != Q.shape:
        raise ValueError(f"absolute_orientation: {P.shape} model points, {Q.shape} measured")
    w = np.ones(len(P)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    keep = np.all(np.isfinite(Q), axis=1) & (w > 0)
    P, Q, w = P[keep], Q[keep], w[keep]
    if len(P) < 3:
        return None
    P0, Q0 = w @ P / w.sum(), w @ Q / w.sum()
    p, q = P - P0, Q - Q0
    H = (w[:, None] * p).T @ q
    U, s, Vt = np.linalg.svd(H)
    if s[1] <= 1e-12 * max(s[0], 1e-300):
        return None
    reflection = np.linalg.det(Vt.T @ U.T) < 0
    D = np.diag([1.0, 1.0, -1.0 if reflection else 1.0])
    R = Vt.T @ D @ U.T
    t = Q0 - R @ P0
    r = P @ R.T + t - Q
    rms = float(np.sqrt(w @ np.sum(r * r, axis=1) / w.sum()))
    return AbsoluteOrientation(geo.make_pose(R, t), rms, bool(reflection), s)

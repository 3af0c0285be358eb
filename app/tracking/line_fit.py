"""A robust line through points: the edge sites of Section VI-A's segment tracker.

The line is ``x cos(theta) + y sin(theta) = rho`` [px, rad]; a point's residual is its signed
distance ``r = x cos(theta) + y sin(theta) - rho`` (orthogonal, so the fit does not depend on
how the line lies in the image). The fit minimises ``sum_i rho_c(r_i / s)`` (an M-estimator)
by iteratively reweighted total least squares (IRLS): each pass solves the weighted total
least squares line (the weighted centroid and the eigenvector of the smallest eigenvalue of
the weighted scatter matrix), then reweighs every point by ``w(r / s)``:

* Tukey's biweight: ``w(u) = (1 - (u / c)^2)^2`` for ``|u| < c``, else 0, ``c = 4.685``
  (95 % efficiency on Gaussian residuals): a point beyond ``c s`` has no say at all;
* Huber: ``w(u) = min(1, c / |u|)``, ``c = 1.345``: far points keep a bounded say;
* least squares: ``w = 1`` (for comparison: one bad point pulls the line).

IRLS converges to the nearest minimum, so it starts from a robust line: the least median of
squares line (LMedS) over every pair of points, which tolerates up to half the points being
outliers. The scale is the MAD of the residuals from that start, ``s = 1.4826 median(|r|)``,
floored at ``min_scale_px`` (points on an exact line would otherwise give s = 0 and reject
everything), and kept through the iterations (``fixed_scale=False``: the MAD re-taken from
each iterate's residuals). Inliers are the points with a non-zero weight (Tukey), for Huber
and least squares every point (they are all used by the fit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.core.choice import Choice

__all__ = [
    "LineFit",
    "LineLoss",
    "least_median_line",
    "line_residuals",
    "robust_line_fit",
    "total_least_squares_line",
]

MAD_TO_SIGMA = 1.4826  # MAD of a Gaussian = 0.6745 sigma


class LineLoss(Choice):
    """The M-estimator of the line fit over the sites."""

    TUKEY = "tukey", "Tukey biweight"
    HUBER = "huber", "Huber"
    LEAST_SQUARES = "least-squares", "least squares (not robust)"


TUNING = {LineLoss.TUKEY: 4.685, LineLoss.HUBER: 1.345, LineLoss.LEAST_SQUARES: math.inf}


def line_residuals(points: np.ndarray, rho: float, theta: float) -> np.ndarray:
    """Signed distances [px] of ``points`` (N,2) from ``x cos(theta) + y sin(theta) = rho``."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return p[:, 0] * math.cos(theta) + p[:, 1] * math.sin(theta) - rho


def total_least_squares_line(
    points: np.ndarray, weights: np.ndarray | None = None, theta_hint: float | None = None
) -> tuple[float, float]:
    """``(rho, theta)`` of the line minimising ``sum w_i r_i^2`` (orthogonal distances): it
    passes through the weighted centroid along the scatter matrix's principal axis, at angle
    ``phi = atan2(2 s_xy, s_xx - s_yy) / 2``, so its normal is at ``phi + 90 deg``. The
    normal's sign is the one within 90 degrees of ``theta_hint`` (else theta in [0, pi)).
    Needs two distinct points of non-zero weight (ValueError otherwise)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    w = np.ones(len(p)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    total = float(w.sum())
    if total <= 0.0 or np.count_nonzero(w > 0) < 2:
        raise ValueError("a line needs two distinct points of non-zero weight")
    mx, my = (w @ p / total).tolist()
    dx, dy = p[:, 0] - mx, p[:, 1] - my
    sxx, syy, sxy = float(w @ (dx * dx)), float(w @ (dy * dy)), float(w @ (dx * dy))
    if sxx + syy <= 1e-24 * max(1.0, mx * mx + my * my):
        raise ValueError("a line needs two distinct points of non-zero weight")
    theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy) + 0.5 * math.pi
    return _oriented(mx * math.cos(theta) + my * math.sin(theta), theta, theta_hint)


def _median(a: np.ndarray) -> np.ndarray:
    """The median along the first axis (np.median's overhead is large on small arrays)."""
    s = np.sort(a, axis=0)
    n = len(s)
    return 0.5 * (s[(n - 1) // 2] + s[n // 2])


def _oriented(rho: float, theta: float, theta_hint: float | None) -> tuple[float, float]:
    """The same line with its normal turned to within 90 deg of the hint (or theta in
    [0, pi) without one)."""
    if theta_hint is None:
        theta = theta % (2 * math.pi)
        if theta >= math.pi:
            rho, theta = -rho, theta - math.pi
        return rho, theta
    if math.cos(theta - theta_hint) < 0.0:
        rho, theta = -rho, theta + math.pi
    return rho, theta_hint + math.remainder(theta - theta_hint, 2 * math.pi)


def least_median_line(points: np.ndarray, theta_hint: float | None = None) -> tuple[float, float]:
    """The line through two of the points with the least median squared residual over all
    points (LMedS; every pair is tried, N (N - 1) / 2 lines)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(p)
    i, j = np.triu_indices(n, 1)
    d = p[j] - p[i]
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length > 1e-9
    if not keep.any():
        raise ValueError("a line needs two distinct points")
    i, j, d, length = i[keep], j[keep], d[keep], length[keep]
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    rho = np.sum(normal * p[i], axis=1)
    residual = p @ normal.T - rho  # (n points, pairs)
    best = int(np.argmin(_median(residual**2)))
    theta = math.atan2(normal[best, 1], normal[best, 0])
    return _oriented(float(rho[best]), theta, theta_hint)


@dataclass(frozen=True)
class LineFit:
    """A robust line: ``rho`` [px], ``theta`` [rad], the final ``weights`` (N,) in [0, 1],
    ``inliers`` (N,) bool (weight > 0), ``residuals`` (N,) [px] from the fitted line, the
    robust ``scale_px`` (MAD, floored), and the IRLS ``iterations`` taken."""

    rho: float
    theta: float
    weights: np.ndarray
    inliers: np.ndarray
    residuals: np.ndarray
    scale_px: float
    iterations: int
    loss: LineLoss

    @property
    def used(self) -> int:
        """How many points the fit used (non-zero weight)."""
        return int(np.count_nonzero(self.inliers))


def _weights(u: np.ndarray, loss: LineLoss, c: float) -> np.ndarray:
    if loss == LineLoss.TUKEY:
        return np.where(np.abs(u) < c, (1.0 - (u / c) ** 2) ** 2, 0.0)
    if loss == LineLoss.HUBER:
        return np.minimum(1.0, c / np.maximum(np.abs(u), 1e-300))
    return np.ones_like(u)


def robust_line_fit(
    points: np.ndarray,
    loss: LineLoss = LineLoss.TUKEY,
    *,
    tuning: float | None = None,
    min_scale_px: float = 0.1,
    max_iterations: int = 50,
    tolerance: float = 1e-10,
    theta_hint: float | None = None,
    fixed_scale: bool = True,
) -> LineFit:
    """The M-estimator line through ``points`` (N >= 2, (N,2) [px]) by IRLS from the LMedS
    line (the module's docstring). ``tuning``: the estimator's c (default: Tukey 4.685,
    Huber 1.345); ``theta_hint``: the normal's sign (see :func:`total_least_squares_line`);
    ``fixed_scale``: the MAD scale of the start kept (else re-taken every iteration)."""
    loss = LineLoss(loss)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        raise ValueError(f"a line fit needs at least 2 points, got {len(p)}")
    c = TUNING[loss] if tuning is None else float(tuning)
    if loss == LineLoss.LEAST_SQUARES:
        rho, theta = total_least_squares_line(p, theta_hint=theta_hint)
        r = line_residuals(p, rho, theta)
        scale = max(MAD_TO_SIGMA * float(_median(np.abs(r))), min_scale_px)
        ones = np.ones(len(p))
        return LineFit(rho, theta, ones, ones > 0, r, scale, 1, loss)
    rho, theta = least_median_line(p, theta_hint) if len(p) > 2 else \
        total_least_squares_line(p, theta_hint=theta_hint)  # fmt: skip
    w = np.ones(len(p))
    r = line_residuals(p, rho, theta)
    scale = max(MAD_TO_SIGMA * float(_median(np.abs(r))), min_scale_px)
    k = 0
    for k in range(1, max_iterations + 1):  # noqa: B007 (k is the count taken)
        r = line_residuals(p, rho, theta)
        if not fixed_scale:
            scale = max(MAD_TO_SIGMA * float(_median(np.abs(r))), min_scale_px)
        w = _weights(r / scale, loss, c)
        if np.count_nonzero(w > 0) < 2:
            break
        new_rho, new_theta = total_least_squares_line(p, w, theta_hint=theta)
        moved = abs(new_rho - rho) + abs(math.remainder(new_theta - theta, 2 * math.pi)) * 100.0
        rho, theta = new_rho, new_theta
        if moved < tolerance:
            break
    r = line_residuals(p, rho, theta)
    w = _weights(r / scale, loss, c)
    if theta_hint is not None:
        rho, theta = _oriented(rho, theta, theta_hint)
    return LineFit(rho, theta, w, w > 0, r, scale, k, loss)

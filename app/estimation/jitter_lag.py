"""How much an estimate jitters and how late it is: the two sides of smoothing (IV-C-1b).

* **Jitter** (:func:`jitter`): the std of the high-frequency part of the estimation error,
  measured by second differences: for white noise of std s, ``e[k+1] - 2 e[k] + e[k-1]`` has
  variance ``6 s^2``, so ``sqrt(mean(d2e^2) / 6)`` is s; a smooth error (a bias, a lag on a
  smooth path) adds only about ``|e''| T^2``. A filter's output is coloured, not white:
  this then measures how much it still moves from one sample to the next.
* **Lag** (:func:`lag`): the delay ``tau`` that best aligns the estimate with the truth,
  ``argmin_tau sum_k |x_est(t_k) - x_true(t_k - tau)|^2``, with the truth a function of time
  (no resampling error): 0 for an unbiased per-frame estimate, positive for a filter that
  follows late. The same as the delay maximising their cross-correlation, for a signal
  whose energy does not change with the shift.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["jitter", "lag"]


def jitter(errors: np.ndarray) -> float:
    """``sqrt(mean(|e[k+1] - 2 e[k] + e[k-1]|^2 / d) / 6)`` over the samples of ``errors``
    (N,d) (or (N,)): the per-component std of their white part. NaN rows break the sums."""
    e = np.asarray(errors, dtype=float)
    e = e.reshape(len(e), -1)
    d2 = e[2:] - 2.0 * e[1:-1] + e[:-2]
    d2 = d2[np.all(np.isfinite(d2), axis=1)]
    if len(d2) == 0:
        return float("nan")
    return float(np.sqrt(np.mean(d2 * d2) / 6.0))


def lag(
    t: np.ndarray,
    estimates: np.ndarray,
    truth_at: Callable[[np.ndarray], np.ndarray],
    max_lag_s: float = 1.0,
    resolution_s: float = 1e-3,
) -> float:
    """The delay [s] in ``[-max_lag_s, max_lag_s]`` that best aligns ``estimates`` (N,d),
    taken at times ``t`` (N,), with ``truth_at(t - tau)`` (N,d) (see the module).

    A coarse grid (20 ``resolution_s``), a fine one of ``resolution_s`` about its best point,
    then the vertex of the parabola through the best fine point and its neighbours. NaN rows
    are left out.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(estimates, dtype=float).reshape(len(t), -1)
    keep = np.all(np.isfinite(x), axis=1)
    t, x = t[keep], x[keep]

    def cost(taus):
        return np.array([np.mean(np.sum((x - truth_at(t - tau)) ** 2, axis=1)) for tau in taus])

    coarse = np.arange(-max_lag_s, max_lag_s + resolution_s, 20 * resolution_s)
    best = coarse[int(np.argmin(cost(coarse)))]
    taus = best + resolution_s * np.arange(-20, 21)
    c = cost(taus)
    i = int(np.argmin(c))
    if 0 < i < len(taus) - 1:
        curvature = c[i - 1] - 2.0 * c[i] + c[i + 1]
        if curvature > 0:
            return float(taus[i] + 0.5 * resolution_s * (c[i - 1] - c[i + 1]) / curvature)
    return float(taus[i])

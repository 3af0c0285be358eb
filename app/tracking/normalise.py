"""Brightness and contrast normalisation of windows (tutorial VI-B, after eq 64).

"It relies on an exact match of the gray values: changes in contrast or brightness can bias
the results ... it is common to normalize the images to have zero mean and consistent
variance. With these modifications, solving (64) is equivalent to maximizing the correlation
between the two windows."

* ``mean``: subtract the (weighted) mean: invariant to a brightness offset ``I' = I + b``.
* ``zncc``: subtract the mean and divide by the standard deviation: invariant to
  ``I' = a I + b`` (``a > 0``). The SSD of two standardised windows is ``2 (1 - ZNCC)``
  (:func:`zncc`), so minimising it maximises the zero-mean normalised cross-correlation.

Weights ``w`` are the ``w(x)`` of eq (61) (None: uniform). Statistics are weighted means
``sum(w x) / sum(w)``.
"""

from __future__ import annotations

import numpy as np

from app.core.choice import Choice

__all__ = [
    "Normalise",
    "Weighting",
    "weights",
    "jacobian",
    "normalised",
    "remove_mean",
    "standardise",
    "weighted_mean",
    "zncc",
]

TINY = 1e-12  # a window whose standard deviation is below this [grey] has no contrast


class Normalise(Choice):
    """How windows are normalised before they are compared."""

    NONE = "none", "none (raw grey values)"
    MEAN = "mean", "mean removed"
    ZNCC = "zncc", "zero mean, unit variance (ZNCC)"


class Weighting(Choice):
    """The weighting function w(x) of eq (61) over the window."""

    UNIFORM = "uniform"
    GAUSSIAN = "gaussian", "Gaussian (sd a quarter of the window)"


def weights(shape: tuple[int, int], kind: Weighting) -> np.ndarray | None:
    """``w(x)`` of eq (61) on a ``shape = (h, w)`` grid: None for uniform (every pixel 1), a
    Gaussian of standard deviation a quarter of the window's size along each axis, peak 1."""
    if kind == Weighting.UNIFORM:
        return None
    if kind != Weighting.GAUSSIAN:
        raise ValueError(f"unknown weighting {kind!r}")
    h, w = shape
    v = (np.arange(h) - (h - 1) / 2.0) / (h / 4.0)
    u = (np.arange(w) - (w - 1) / 2.0) / (w / 4.0)
    return np.exp(-0.5 * (v[:, None] ** 2 + u[None, :] ** 2))


def weighted_mean(x: np.ndarray, w: np.ndarray | None = None) -> float:
    """``sum(w x) / sum(w)`` (the plain mean without weights)."""
    if w is None:
        return float(np.mean(x))
    return float(np.sum(w * x) / np.sum(w))


def remove_mean(x: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """``x - mean(x)``: the brightness offset removed."""
    x = np.asarray(x, dtype=float)
    return x - weighted_mean(x, w)


def standardise(x: np.ndarray, w: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """``(x - mean) / std`` and the std (weighted); a flat window gives zeros and std 0."""
    d = remove_mean(x, w)
    sd = float(np.sqrt(weighted_mean(d * d, w)))
    return (d / sd if sd > TINY else np.zeros_like(d)), sd


def normalised(x: np.ndarray, kind: Normalise, w: np.ndarray | None = None) -> np.ndarray:
    """``x`` as ``kind`` says: unchanged, mean removed, or standardised."""
    if kind == Normalise.NONE:
        return np.asarray(x, dtype=float)
    if kind == Normalise.MEAN:
        return remove_mean(x, w)
    if kind == Normalise.ZNCC:
        return standardise(x, w)[0]
    raise ValueError(f"unknown normalisation {kind!r}")


def zncc(a: np.ndarray, b: np.ndarray, w: np.ndarray | None = None) -> float:
    """Zero-mean normalised cross-correlation of two windows in [-1, 1] (0 if either is flat):
    ``mean(w sa sb)`` of the standardised windows; ``mean(w (sa - sb)^2) = 2 (1 - zncc)``."""
    sa, _ = standardise(a, w)
    sb, _ = standardise(b, w)
    return weighted_mean(sa * sb, w)


def jacobian(
    J: np.ndarray, x: np.ndarray, kind: Normalise, w: np.ndarray | None = None
) -> np.ndarray:
    """The derivative of ``normalised(x(p), kind)`` with respect to the parameters p, given
    ``J = dx/dp`` ``(n, k)`` at ``x`` ``(n,)`` (both flattened over the window).

    ``mean``: ``P J`` (P removes the weighted mean of each column). ``zncc``, with
    ``s = P x / sd``: ``(P J - s (w s)^T P J / sum(w)) / sd``: the part along ``s`` goes,
    since scaling the window changes nothing after normalisation."""
    J = np.asarray(J, dtype=float)
    if kind == Normalise.NONE:
        return J
    ww = np.ones(len(x)) if w is None else np.asarray(w, dtype=float).ravel()
    total = ww.sum()
    PJ = J - (ww @ J) / total
    if kind == Normalise.MEAN:
        return PJ
    s, sd = standardise(np.asarray(x, dtype=float).ravel(), ww)
    if sd <= TINY:
        return np.zeros_like(J)
    return (PJ - np.outer(s, (ww * s) @ PJ) / total) / sd

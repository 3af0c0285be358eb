"""The masks of the edge detector of Section VI-A.

* :func:`row_mask`: ``e``, the 1D Prewitt-like operator "arranged as a single row":
  ``h = (size - 1) / 2`` taps of -1, a 0, ``h`` taps of +1 (``[-1, 0, 1]`` for size 3). The
  window's row response ``W1 = W- * e`` is computed as a correlation (the convolution with
  the mask reversed), so that a dark-to-light step along the window's +u axis responds
  positively.
* :func:`diagonal_shifts` and :func:`aggregate_curves`: the tutorial's three aggregate
  response curves, the sums of ``W1`` along its columns and along the diagonals at
  ``+/- alpha`` (a row ``v`` is read ``v tan(alpha)`` px further along u, by linear
  interpolation between its two nearest columns).
* :func:`bracket_masks`: the same three detectors as the 2D masks they amount to on the
  window (row mask and sum folded together), for display and for the tests.
* :func:`oriented_mask`: a square Prewitt-like 2D mask at any angle, as ViSP's moving edges
  use one per angle. Each pixel's weight is the area of the pixel on the positive side of
  the mask's line minus the area on the negative side (exact, from the pixel coverage of
  :mod:`app.imaging.edge_images`), so it is +1 or -1 away from the line and the signed
  fraction on the pixels the line crosses.

Every mask here is antisymmetric about its centre, ``M(-x) = -M(x)``, and therefore sums to
zero, at every angle: a mask that does not sum to zero responds to the mean grey level, so its
peak moves with the brightness (the issue's warning: a well-known implementation weights a
pixel the line crosses by the sign of its centre times an area that is not always the area on
that side, and its oblique masks neither sum to zero nor are antisymmetric). The oriented
masks are made antisymmetric by construction, ``M = (A - rot180(A)) / 2``, which is exact in
floating point (``a - b = -(b - a)``).
"""

from __future__ import annotations

import math

import numpy as np

from app.imaging.edge_images import pixel_coverage

__all__ = [
    "aggregate_curves",
    "bracket_masks",
    "diagonal_shifts",
    "oriented_mask",
    "row_mask",
    "row_response",
]


def _half(size: int) -> int:
    if int(size) != size or size < 3 or size % 2 == 0:
        raise ValueError(f"a mask size is an odd whole number >= 3, got {size}")
    return (int(size) - 1) // 2


def row_mask(size: int) -> np.ndarray:
    """``e`` of VI-A: ``[-1] * h + [0] + [1] * h``, ``h = (size - 1) / 2`` (size odd >= 3)."""
    h = _half(size)
    return np.concatenate([-np.ones(h), [0.0], np.ones(h)])


def row_response(pixels: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``W1``: each row of the window correlated with ``mask`` ("valid": only where the mask
    fits), shape ``(..., rows, columns - len(mask) + 1)``; column ``q`` is centred on window
    column ``q + h``. Works on a stack of windows (leading axes)."""
    W = np.asarray(pixels, dtype=float)
    m = len(mask)
    n = W.shape[-1] - m + 1
    out = np.zeros((*W.shape[:-1], n))
    for j, e in enumerate(mask):
        if e != 0.0:
            out += e * W[..., j : j + n]
    return out


def diagonal_shifts(rows: int, alpha_rad: float) -> np.ndarray:
    """For each window row ``i``, ``v_i tan(alpha)`` [px]: how far along u the diagonal at
    angle alpha from the columns runs at row ``v_i = i - (rows - 1) / 2``."""
    v = np.arange(rows, dtype=float) - (rows - 1) / 2.0
    return v * math.tan(alpha_rad)


def aggregate_curves(W1: np.ndarray, offsets: np.ndarray, alphas_rad) -> np.ndarray:
    """The aggregate response curves of VI-A: for each angle ``a`` of ``alphas_rad`` and each
    offset ``k`` of ``offsets`` [px, window u], ``S_a(k) = sum_i W1(i, k + v_i tan a)``, read
    by linear interpolation along the row (``a = 0``: the column sums). ``W1`` (..., rows,
    n), its centre column at u = 0 (n odd). Returns (..., len(alphas), len(offsets))."""
    W1 = np.asarray(W1, dtype=float)
    rows, n = W1.shape[-2:]
    centre = (n - 1) / 2.0
    k = np.asarray(offsets, dtype=float)
    out = []
    for a in alphas_rad:
        q = centre + k[None, :] + diagonal_shifts(rows, a)[:, None]  # (rows, K) column
        q0 = np.floor(q).astype(np.intp)
        f = q - q0
        if q0.min() < 0 or q0.max() + 1 > n - 1:
            raise ValueError("aggregate_curves: the diagonals leave the response window")
        r = np.arange(rows)[:, None]
        vals = W1[..., r, q0] * (1.0 - f) + W1[..., r, q0 + 1] * f
        out.append(vals.sum(axis=-2))
    return np.stack(out, axis=-2)


def bracket_masks(rows: int, mask_size: int, alphas_rad, width: int | None = None) -> np.ndarray:
    """The 2D masks the three detectors amount to on a window of ``rows x width`` at offset
    0: ``S_a(0) = sum(M_a * W)``. ``width`` defaults to the narrowest that holds them. Shape
    ``(len(alphas), rows, width)``; each is antisymmetric about the window's centre."""
    h = _half(mask_size)
    if width is None:
        shift = max(abs(diagonal_shifts(rows, a)).max() for a in alphas_rad)
        width = 2 * (h + math.ceil(shift) + 1) + 1
    basis = np.eye(rows * width).reshape(rows * width, rows, width)
    W1 = row_response(basis, row_mask(mask_size))
    curves = aggregate_curves(W1, np.array([0.0]), alphas_rad)  # (rows*width, A, 1)
    return np.moveaxis(curves[..., 0].reshape(rows, width, -1), -1, 0)


def oriented_mask(size: int, theta_rad: float) -> np.ndarray:
    """A ``size x size`` Prewitt-like mask at angle ``theta_rad``: pixel (row i, column j), at
    ``(X, Y) = (j - h, i - h)`` from the centre, weighs the area of its square on the side
    ``X cos(theta) + Y sin(theta) > 0`` minus the area on the other side, in [-1, 1]. At
    theta = 0 it is the 2D Prewitt mask (columns of -1, 0, +1); it is antisymmetric and sums
    to zero at every angle (the module's docstring)."""
    h = _half(size)
    c = np.arange(size, dtype=float) - h
    X, Y = np.meshgrid(c, c)
    A = 2.0 * pixel_coverage(X * math.cos(theta_rad) + Y * math.sin(theta_rad), theta_rad) - 1.0
    return (A - A[::-1, ::-1]) / 2.0

"""Image pyramids for the area-based trackers (tutorial VI-B, after eq 64).

"Reducing the resolution by a factor of two by summing groups of four neighboring pixels
doubles the maximum displacement between two images": :func:`reduce` sums each 2x2 group.
:func:`build` divides level ``l`` by ``4**l`` (the mean of the group), which keeps grey levels
comparable across levels (one residual threshold for all) and changes nothing in the solution
of (64): both sides of it scale by the same factor.

Coordinates (x right, y down, (0, 0) the centre of the top-left pixel): pixel ``j`` of level
``l + 1`` is the group of pixels ``2j, 2j + 1`` of level ``l``, so its centre is at
``2j + 0.5`` there: ``x_{l+1} = (x_l - 0.5) / 2``, and over ``l`` levels
``x_l = (x_0 - (2**l - 1) / 2) / 2**l`` (:func:`to_level`, :func:`from_level`). A
displacement scales by ``2**-l``. An odd last row or column is dropped.

With ``L`` reduced levels above the full resolution (``levels = L + 1`` in all), a tracker that
holds ``r`` pixels at every level holds about ``r (1 + 2 + ... + 2**L) = r (2**(L+1) - 1)`` at
full resolution (:func:`range_factor`): each level corrects what is left by the one above.
"""

from __future__ import annotations

import numpy as np

__all__ = ["build", "crop_build", "from_level", "range_factor", "reduce", "to_level"]


def reduce(image: np.ndarray) -> np.ndarray:
    """The 2x2 sums of ``image`` (VI-B: "summing groups of four neighboring pixels"), float64,
    shape ``(h // 2, w // 2)``."""
    f = np.asarray(image, dtype=np.float64)
    h, w = (f.shape[0] // 2) * 2, (f.shape[1] // 2) * 2
    f = f[:h, :w]
    return f[0::2, 0::2] + f[0::2, 1::2] + f[1::2, 0::2] + f[1::2, 1::2]


def build(image: np.ndarray, levels: int) -> list[np.ndarray]:
    """``levels`` images, full resolution first; level ``l`` is :func:`reduce` applied ``l``
    times, divided by ``4**l`` (the mean of each group of ``4**l`` pixels)."""
    if levels < 1:
        raise ValueError(f"a pyramid has at least 1 level, got {levels}")
    out = [np.asarray(image, dtype=np.float64)]
    for _ in range(levels - 1):
        out.append(reduce(out[-1]) * 0.25)
    return out


def crop_build(image: np.ndarray, levels: int, x0: int, y0: int, x1: int, y1: int):
    """The pyramid of the region ``[x0, x1) x [y0, y1)`` of ``image`` (clipped to it), with the
    corner snapped down to a multiple of ``2**(levels - 1)`` so that every level lines up with
    the whole image's pyramid: ``(levels, (ox, oy))`` where ``(ox, oy)`` is the crop's corner
    at full resolution; at level ``l`` a point ``p`` of the whole image's level is at
    ``p - (ox, oy) / 2**l`` in the crop's."""
    step = 1 << (levels - 1)
    h, w = image.shape
    ox, oy = (max(0, x0) // step) * step, (max(0, y0) // step) * step
    x1, y1 = min(w, x1), min(h, y1)
    return build(image[oy:y1, ox:x1], levels), (ox, oy)


def to_level(point, level: int) -> np.ndarray:
    """A full-resolution point (x, y) [px] in the coordinates of pyramid level ``level``."""
    s = float(1 << level)
    return (np.asarray(point, dtype=float) - (s - 1.0) / 2.0) / s


def from_level(point, level: int) -> np.ndarray:
    """A point of level ``level`` in full-resolution coordinates (inverse of :func:`to_level`)."""
    s = float(1 << level)
    return np.asarray(point, dtype=float) * s + (s - 1.0) / 2.0


def range_factor(levels: int) -> int:
    """How many times the motion one level holds a pyramid of ``levels`` levels holds:
    ``2**levels - 1`` (``= 2**(L+1) - 1`` with ``L = levels - 1`` reduced levels)."""
    return (1 << levels) - 1

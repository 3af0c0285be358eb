"""Discrete SSD and SAD search over a set of displacements (tutorial VI-B, eq 61).

``O(d) = sum_x f(W(x; c, t) - W(x; c + d, t + tau)) w(x)`` (61) with ``f(x) = x^2`` (SSD) or
``|x|`` (SAD), minimised over a finite set D of integer displacements ``d`` (in pixels of the
level searched): ``d_hat = argmin_{d in D} O(d)``. "The advantage of a complete discrete search
is that the true minimum over the search region is guaranteed to be found"; the burden is cut
"by ordering the candidates in D from most to least likely and terminating the search once a
candidate with an acceptably low SSD value is found" (:func:`spiral`, ``accept``), and by
searching at low resolution first (:func:`coarse_to_fine`); "once the discrete minimum is
found, the location can be refined to sub-pixel accuracy by interpolation of the SSD values
about the minimum" (:func:`interpolate_minimum_2d`).

The candidate windows are the template's grid translated by ``d`` from the window centre
``c``; ``c`` may be fractional: every candidate is then sampled bilinearly with the same
weights, from one region of the image (:func:`translated_window`).

Scores are also given normalised (:func:`normalised_score`): SSD as the RMS difference, SAD as
the mean absolute difference, each divided by the template's standard deviation, so one
threshold ``accept`` [1] means the same whatever the window's size and contrast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from app.core.choice import Choice
from app.tracking import pyramid
from app.tracking.normalise import TINY, Normalise, normalised
from app.tracking.window import grid, sample

__all__ = [
    "Measure",
    "SearchResult",
    "coarse_to_fine",
    "interpolate_minimum",
    "interpolate_minimum_2d",
    "normalised_score",
    "score",
    "search",
    "spiral",
    "translated_window",
    "clamped_sample",
]


class Measure(Choice):
    """The scalar function f of eq (61)."""

    SSD = "ssd", "SSD: f(x) = x²"
    SAD = "sad", "SAD: f(x) = |x|"


def translated_window(
    image: np.ndarray, centre, shape: tuple[int, int], clamp: bool = False
) -> np.ndarray | None:
    """``W(x; c) = I(c + x)``, eq (60) with no rotation, bilinear, ``shape = (h, w)``; None if
    a sample falls outside the image, unless ``clamp`` (such samples then take the nearest
    border pixel, as :func:`app.tracking.window.sample` does). The same values as
    :func:`app.tracking.window.acquire`, faster: a pure translation samples every pixel with the
    same bilinear weights. Inside an 8-bit or float32 image, OpenCV's ``getRectSubPix`` (float32
    result, within 1e-3 grey of the float64 bilinear value; 2 us for 32 x 32 where numpy takes
    12), in others four numpy slices (float64, exact)."""
    h, w = shape
    H, W = image.shape
    x_first = float(centre[0]) - (w - 1) / 2.0
    y_first = float(centre[1]) - (h - 1) / 2.0
    if not (x_first >= 0.0 and y_first >= 0.0 and x_first + w - 1 <= W - 1 and
            y_first + h - 1 <= H - 1):  # fmt: skip
        if not clamp or not (math.isfinite(x_first) and math.isfinite(y_first)):
            return None
        u, v = grid(h, w)
        return clamped_sample(image, u + float(centre[0]), v + float(centre[1]))
    if image.dtype == np.uint8:
        return cv2.getRectSubPix(image, (w, h), (float(centre[0]), float(centre[1])),
                                 patchType=cv2.CV_32F)  # fmt: skip
    if image.dtype == np.float32:
        return cv2.getRectSubPix(image, (w, h), (float(centre[0]), float(centre[1])))
    x0, y0 = math.floor(x_first), math.floor(y_first)
    fx, fy = x_first - x0, y_first - y0
    cols, rows = w + (fx > 0.0), h + (fy > 0.0)
    r = image[y0 : y0 + rows, x0 : x0 + cols]
    if r.dtype != np.float64:
        r = r.astype(np.float64)
    if fx > 0.0:
        r = r[:, :-1] + fx * (r[:, 1:] - r[:, :-1])
    if fy > 0.0:
        r = r[:-1] + fy * (r[1:] - r[:-1])
    return r


def clamped_sample(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples at (x, y) [px] (float64), positions outside the image taking the
    nearest border pixel; only the part of the image the positions span is converted."""
    H, W = image.shape
    x0 = min(max(int(math.floor(float(np.min(x)))), 0), W - 1)
    y0 = min(max(int(math.floor(float(np.min(y)))), 0), H - 1)
    x1 = min(max(int(math.floor(float(np.max(x)))) + 2, x0 + 1), W)
    y1 = min(max(int(math.floor(float(np.max(y)))) + 2, y0 + 1), H)
    crop = image[y0:y1, x0:x1]
    # positions beyond the crop's far edge are beyond the image's too: clamping agrees
    return sample(crop, np.asarray(x) - x0, np.asarray(y) - y0)


def score(template: np.ndarray, candidate: np.ndarray, measure: Measure, weight=None) -> np.ndarray:
    """``O(d) = sum_x f(T(x) - C(x)) w(x)``, eq (61), over the last two axes (so a stack of
    candidates ``(..., h, w)`` gives one score each)."""
    diff = template - candidate
    f = diff * diff if measure == Measure.SSD else np.abs(diff)
    if weight is not None:
        f = f * weight
    return f.sum(axis=(-2, -1))


def normalised_score(raw, weight_sum: float, template_sd: float, measure: Measure):
    """A score of (61) on the scale of the template's contrast: SSD as ``sqrt(O / sum w) /
    sd``, SAD as ``O / sum w / sd`` (0: a perfect match; about 1.4 for an unrelated window)."""
    mean = np.asarray(raw, dtype=float) / weight_sum
    sd = max(template_sd, TINY)
    return (np.sqrt(mean) if measure == Measure.SSD else mean) / sd


def spiral(radius: int, prior=(0, 0)) -> np.ndarray:
    """The displacements D = [-radius, radius]^2 (integers, (M, 2) as (dx, dy)), ordered from
    most to least likely: by distance from ``prior`` (the displacement a prediction expects,
    rounded), ties by angle."""
    r = int(radius)
    g = np.arange(-r, r + 1)
    dx, dy = np.meshgrid(g, g)
    d = np.column_stack([dx.ravel(), dy.ravel()])
    p = np.asarray(prior, dtype=float)
    off = d - p
    key = np.lexsort((np.arctan2(off[:, 1], off[:, 0]), np.round(np.hypot(*off.T), 9)))
    return d[key]


def interpolate_minimum(s_minus: float, s_0: float, s_plus: float, measure: Measure) -> float:
    """The sub-pixel offset [-0.5, 0.5] of the minimum from three scores at -1, 0, +1.

    SSD: the vertex of the parabola through them, ``(s- - s+) / (2 (s- - 2 s0 + s+))`` (an SSD
    surface is quadratic near its minimum). SAD: the equiangular fit (two lines of opposite
    slopes), ``(s- - s+) / (2 (max(s-, s+) - s0))`` (an SAD surface is a V near it)."""
    if measure == Measure.SSD:
        den = 2.0 * (s_minus - 2.0 * s_0 + s_plus)
    else:
        den = 2.0 * (max(s_minus, s_plus) - s_0)
    if not den > 0.0:
        return 0.0
    return float(np.clip((s_minus - s_plus) / den, -0.5, 0.5))


def interpolate_minimum_2d(scores: np.ndarray, measure: Measure) -> np.ndarray:
    """The sub-pixel offset (dx, dy) of the minimum from the 3 x 3 scores about it
    (``scores[1 + dy, 1 + dx]``).

    SSD: the minimum of the quadratic ``s0 + g . d + d^T H d / 2`` whose gradient g and
    Hessian H (cross term included) are the central differences of the scores; a fit along x
    and y apart ignores the cross term, which a tilted SSD bowl has (on the tests' texture it
    leaves 0.08 px where this leaves 0.02). SAD, or a Hessian that is not positive definite:
    :func:`interpolate_minimum` along x and along y. Each component within [-0.5, 0.5]."""
    s = np.asarray(scores, dtype=float)
    along = np.array([interpolate_minimum(s[1, 0], s[1, 1], s[1, 2], measure),
                      interpolate_minimum(s[0, 1], s[1, 1], s[2, 1], measure)])  # fmt: skip
    if measure != Measure.SSD:
        return along
    g = 0.5 * np.array([s[1, 2] - s[1, 0], s[2, 1] - s[0, 1]])
    hxy = 0.25 * (s[2, 2] - s[0, 2] - s[2, 0] + s[0, 0])
    H = np.array([[s[1, 2] - 2 * s[1, 1] + s[1, 0], hxy], [hxy, s[2, 1] - 2 * s[1, 1] + s[0, 1]]])
    if not (H[0, 0] > 0 and np.linalg.det(H) > 0):
        return along
    return np.clip(-np.linalg.solve(H, g), -0.5, 0.5)


@dataclass
class SearchResult:
    """The outcome of one search at one level (displacements in that level's pixels)."""

    integer: np.ndarray  # (2,) int: the best candidate d_hat of D
    displacement: np.ndarray  # (2,) float: d_hat refined by interpolation (= integer without)
    score: float  # normalised score (see normalised_score) at d_hat
    evaluated: int  # candidates scored until the search stopped (sub-pixel ones apart)
    candidates: int  # |D|
    on_border: bool  # d_hat lies on the edge of D: the true minimum may be outside it
    stopped_early: bool  # a candidate at or below ``accept`` ended the search
    inside: bool = True  # False: the region searched reached beyond the image (clamped there)


CHUNK = 64  # candidates scored at once (bounded memory; the count is still one at a time)


def search(
    image: np.ndarray,
    template: np.ndarray,
    centre,
    displacements: np.ndarray,
    measure: Measure = Measure.SSD,
    normalise: Normalise = Normalise.NONE,
    weight: np.ndarray | None = None,
    accept: float = 0.0,
    subpixel: bool = True,
) -> SearchResult:
    """Minimise (61) over ``displacements`` (integer (M, 2), tried in the order given: see
    :func:`spiral`) for the window of ``template``'s shape centred at ``centre + d``.

    ``template`` is the reference window as acquired (it is normalised here as the candidates
    are). The search ends at the first candidate whose normalised score is at most ``accept``
    (0: a complete search), and goes downhill from it over the 8 neighbours to a local
    minimum (a lax ``accept`` may stop next to the minimum). ``evaluated`` counts the
    candidates scored, these included. With ``subpixel``, the minimum is refined by
    :func:`interpolate_minimum_2d` from its 8 neighbours (scored if the search had not)."""
    D = np.asarray(displacements, dtype=int).reshape(-1, 2)
    h, w = template.shape
    reach = int(np.abs(D).max()) + 1  # one more for the neighbours of a border minimum
    big = (h + 2 * reach, w + 2 * reach)
    region = translated_window(image, centre, big)
    inside = region is not None
    if not inside:  # near the image's edge: candidates there see its border pixels repeated
        region = translated_window(image, centre, big, clamp=True)
        if region is None:
            nan = np.full(2, np.nan)
            return SearchResult(np.zeros(2, int), nan, math.inf, 0, len(D), False, False, False)
    T = normalised(template, normalise, weight)
    sd = float(np.sqrt(np.mean(normalised(template, Normalise.MEAN, weight) ** 2)))
    if normalise == Normalise.ZNCC:
        sd = 1.0
    wsum = float(h * w if weight is None else np.sum(weight))

    def scores_of(ds: np.ndarray) -> np.ndarray:
        iy = reach + ds[:, 1, None, None] + np.arange(h)[None, :, None]
        ix = reach + ds[:, 0, None, None] + np.arange(w)[None, None, :]
        C = region[iy, ix]
        if normalise == Normalise.MEAN:
            C = C - _mean(C, weight)
        elif normalise == Normalise.ZNCC:
            C = C - _mean(C, weight)
            csd = np.sqrt(_mean(C * C, weight))
            C = C / np.maximum(csd, TINY)
        return normalised_score(score(T, C, measure, weight), wsum, sd, measure)

    chunk = CHUNK if accept <= 0.0 else 4
    seen: dict[tuple[int, int], float] = {}
    evaluated, stopped = len(D), False
    for start in range(0, len(D), chunk):
        part = D[start : start + chunk]
        s = scores_of(part)
        seen.update({(int(a), int(b)): float(v) for (a, b), v in zip(part, s, strict=True)})
        good = np.flatnonzero(s <= accept) if accept > 0.0 else ()
        if len(good):
            evaluated, stopped = start + int(good[0]) + 1, True
            break
    # the best of those evaluated (an early stop takes the acceptable one it stopped at)
    order = [tuple(map(int, d)) for d in D[:evaluated]]
    best = order[-1] if stopped else min(order, key=lambda d: seen[d])
    lo, hi = D.min(axis=0), D.max(axis=0)
    while stopped:  # from an acceptable candidate downhill to a local minimum of O(d)
        around = [(best[0] + a, best[1] + b) for b in (-1, 0, 1) for a in (-1, 0, 1)
                  if lo[0] <= best[0] + a <= hi[0] and lo[1] <= best[1] + b <= hi[1]]  # fmt: skip
        missing = [d for d in around if d not in seen]
        if missing:
            s = scores_of(np.array(missing))
            seen.update({d: float(v) for d, v in zip(missing, s, strict=True)})
        lower = min(around, key=lambda d: seen[d])
        if seen[lower] >= seen[best]:
            break
        best = lower
    evaluated = len(seen)  # every candidate scored (a chunk may score a few past the stop)
    integer = np.array(best, dtype=int)
    on_border = bool(np.any((integer == lo) | (integer == hi))) and len(D) > 1
    refined = integer.astype(float)
    if subpixel:
        around = [(best[0] + a, best[1] + b) for b in (-1, 0, 1) for a in (-1, 0, 1)]
        missing = [d for d in around if d not in seen]
        if missing:
            s = scores_of(np.array(missing))
            seen.update({d: float(v) for d, v in zip(missing, s, strict=True)})
        s3 = np.array([seen[d] for d in around]).reshape(3, 3)
        if measure == Measure.SSD:
            s3 = s3 * s3  # the SSD itself (the normalised score is its root)
        refined += interpolate_minimum_2d(s3, measure)
    return SearchResult(integer, refined, seen[best], evaluated, len(D), on_border, stopped,
                        inside)  # fmt: skip


def _mean(C: np.ndarray, weight) -> np.ndarray:
    if weight is None:
        return C.mean(axis=(-2, -1), keepdims=True)
    return (C * weight).sum(axis=(-2, -1), keepdims=True) / weight.sum()


@dataclass
class CoarseToFine:
    """A search down a pyramid: the result at full resolution and what each level did."""

    result: SearchResult  # at level 0 (displacement in full-resolution pixels)
    levels: tuple[SearchResult, ...]  # top level first
    evaluated: int  # candidates evaluated over all levels

    @property
    def on_border(self) -> bool:
        """The top level's best candidate lies on the edge of its D: beyond the range."""
        return self.levels[0].on_border

    @property
    def searched(self) -> bool:
        """Every level could be searched (False: a centre was not a number)."""
        return all(np.isfinite(r.score) for r in self.levels) and len(self.levels) > 0


def coarse_to_fine(
    images: list[np.ndarray],
    templates: list[np.ndarray],
    centre,
    radius_px: int,
    prior=(0.0, 0.0),
    measure: Measure = Measure.SSD,
    normalise: Normalise = Normalise.NONE,
    weights: list[np.ndarray | None] | None = None,
    accept: float = 0.0,
    subpixel: bool = True,
) -> CoarseToFine:
    """Search (61) at the top level of a pyramid (:mod:`app.tracking.pyramid`) over the
    displacements up to ``radius_px / 2**L`` (rounded up), ordered from ``prior`` (full-
    resolution pixels), then at each finer level over the 3 x 3 displacements about twice the
    level above's (the coarse answer is within half a pixel there, one pixel here).

    ``images[l]``, ``templates[l]``: the image and the template at level l; ``centre`` in
    full-resolution pixels, where the window is expected without motion."""
    top = len(images) - 1
    weights = weights or [None] * len(images)
    radius = max(1, math.ceil(radius_px / (1 << top)))
    seed = np.asarray(prior, dtype=float) / (1 << top)
    D = spiral(radius, np.round(seed))
    done: list[SearchResult] = []
    for level in range(top, -1, -1):
        c = pyramid.to_level(centre, level)
        r = search(images[level], templates[level], c, D, measure, normalise, weights[level],
                   accept, subpixel and level == 0)  # fmt: skip
        done.append(r)
        if not np.isfinite(r.score) or level == 0:
            break
        D = 2 * r.integer + spiral(1)
    last = done[-1]
    evaluated = sum(r.evaluated for r in done)
    return CoarseToFine(last, tuple(done), evaluated)

"""Blobs: dots by thresholding and moments, ellipses by moments or by a fit (tutorial VI-D).

VI-D's first method for a circular opening: "binary thresholding followed by a calculation of
the first and second central moments". A dot is found in a square search window centred on
its prediction (VI-C); the threshold splits the window's darkest and brightest levels, and
the connected region nearest the window's centre is the dot. Its centroid is the first
moments of a *coverage* weight, ``w = clip((bright - I) / (bright - dark), 0, 1)`` over the
region grown by one pixel: an anti-aliased edge pixel half covered by the dot counts half, so
the centroid of a rendered disc is exact to a few hundredths of a pixel where the binary
mask's is not (``weighting = binary`` gives the textbook one, for comparison).

The ellipse of a region from its second central moments: a filled ellipse of semi-axes a, b
has ``mu20' = a^2/4`` along its major axis, so ``a = 2 sqrt(l1)``, ``b = 2 sqrt(l2)`` for the
eigenvalues l1 >= l2 of the normalised central moment matrix. :func:`fit_ellipse` fits a
conic to edge points instead (VI-D's fourth method): Fitzgibbon's direct least squares in
Halir and Flusser's stable form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from app.core import feature_params
from app.core.choice import Choice
from app.core.feature_params import Ellipse, ellipse_from_conic

__all__ = [
    "Blob",
    "DotSettings",
    "DotTracker",
    "DotsResult",
    "Ellipse",
    "Polarity",
    "Weighting",
    "ellipse_from_moments",
    "find_blob",
    "fit_ellipse",
    "moments_centroid",
]


class Polarity(Choice):
    """Which side of the threshold a dot is."""

    DARK = "dark"  # dark dots on a light background (the servo lessons' targets)
    BRIGHT = "bright"


class Weighting(Choice):
    """How the moments weigh the dot's pixels."""

    COVERAGE = "coverage"  # grey level as the fraction of the pixel the dot covers
    BINARY = "binary"  # 1 inside the thresholded region, 0 outside (the textbook moments)


@dataclass(frozen=True)
class DotSettings:
    """What a dot tracker needs (the ``vservo track dots --set`` keys)."""

    window_px: int = 48  # side of the square search window centred on the prediction [px]
    polarity: Polarity = Polarity.DARK
    threshold: float = 0.5  # where between the window's dark and bright levels to cut [0-1]
    min_contrast: float = 20.0  # bright - dark below this [grey levels]: no dot in the window
    min_area_px: float = 6.0  # a region smaller than this is not the dot [px^2]
    weighting: Weighting = Weighting.COVERAGE

    def __post_init__(self) -> None:
        if self.window_px < 5:
            raise ValueError(f"window_px must be at least 5, got {self.window_px}")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"threshold must be between 0 and 1, got {self.threshold}")


@dataclass(frozen=True)
class Blob:
    """A found dot: centroid (x, y) [px], area [px^2] (coverage-weighted or counted), its
    ellipse of inertia, and whether its region touched the search window's border."""

    centre: np.ndarray
    area: float
    ellipse: Ellipse | None
    touches_border: bool


def moments_centroid(weights: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """The zeroth moment, first moments (centroid) and normalised second central moments of
    a weight image: ``(centre (x, y) [px in the array's coordinates], m00, [[mu20, mu11],
    [mu11, mu02]] / m00)``."""
    w = np.asarray(weights, dtype=float)
    m00 = float(w.sum())
    if m00 <= 0.0:
        return np.full(2, np.nan), 0.0, np.full((2, 2), np.nan)
    ys = np.arange(w.shape[0], dtype=float)
    xs = np.arange(w.shape[1], dtype=float)
    col, row = w.sum(axis=0), w.sum(axis=1)
    cx, cy = float(col @ xs) / m00, float(row @ ys) / m00
    dx, dy = xs - cx, ys - cy
    mu20 = float(col @ (dx * dx)) / m00
    mu02 = float(row @ (dy * dy)) / m00
    mu11 = float(dy @ w @ dx) / m00
    return np.array([cx, cy]), m00, np.array([[mu20, mu11], [mu11, mu02]])


def ellipse_from_moments(centre: np.ndarray, second: np.ndarray) -> Ellipse | None:
    """The filled ellipse with these normalised second central moments ``[[mu20, mu11],
    [mu11, mu02]]`` (:func:`app.core.feature_params.ellipse_from_moments`: a = 2 sqrt(l1));
    None if they are not finite (an empty region)."""
    if not np.all(np.isfinite(second)):
        return None
    mu = (second[0, 0], second[0, 1], second[1, 1])
    return feature_params.ellipse_from_moments(np.asarray(centre, float), mu)


def find_blob(window: np.ndarray, settings: DotSettings = DotSettings()) -> Blob | str:
    """The dot in ``window`` (2D, grey) nearest its centre, in the window's pixel coordinates,
    or a sentence saying why there is none: of the dark regions of at least ``min_area_px``,
    the nearest to the centre of those the window's border does not cut (else of all)."""
    w = np.asarray(window, dtype=float)
    if settings.polarity == Polarity.BRIGHT:
        w = -w
    dark, bright = float(w.min()), float(w.max())
    if bright - dark < settings.min_contrast:
        return f"no contrast in its window ({bright - dark:.0f} grey levels)"
    cut = dark + settings.threshold * (bright - dark)
    mask = (w < cut).astype(np.uint8)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        return "nothing below the threshold in its window"
    centre = (np.array(w.shape[::-1], float) - 1.0) / 2.0
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= settings.min_area_px]
    if not big:
        return f"no region of at least {settings.min_area_px:g} px in its window"

    def touches_border(i: int) -> bool:
        x, y, bw, bh = (int(v) for v in stats[i, :4])
        return x == 0 or y == 0 or x + bw == w.shape[1] or y + bh == w.shape[0]

    # The dot is wholly inside its window: a region cut by the border (a covering bar, a
    # neighbour) is taken only when there is no other.
    label = min(big, key=lambda i: (touches_border(i), float(np.sum((centroids[i] - centre) ** 2))))
    region = (labels == label).astype(np.uint8)
    touches = touches_border(label)
    if settings.weighting == Weighting.BINARY:
        weights = region.astype(float)
    else:
        grown = cv2.dilate(region, np.ones((3, 3), np.uint8)).astype(bool)
        weights = np.where(grown, np.clip((bright - w) / (bright - dark), 0.0, 1.0), 0.0)
    c, m00, second = moments_centroid(weights)
    return Blob(c, m00, ellipse_from_moments(c, second), touches)


@dataclass
class DotsResult:
    """One update of a :class:`DotTracker`: centres (N,2) [px] (NaN where lost), areas (N,)
    [px^2] (NaN where lost), the lost dots' indices, the search windows used (N,4) as
    (x, y, w, h), ``reasons`` (each lost dot's sentence, by index) and ``reason`` (them all,
    joined; empty when all were found)."""

    centres: np.ndarray
    areas: np.ndarray
    lost: tuple[int, ...]
    windows: np.ndarray
    reasons: dict[int, str] = field(default_factory=dict)
    ellipses: list[Ellipse | None] = field(default_factory=list)

    @property
    def reason(self) -> str:
        return "; ".join(self.reasons[i] for i in self.lost)

    @property
    def ok(self) -> bool:
        return not self.lost


class DotTracker:
    """Dots tracked by threshold and moments in windows centred on their predictions.

    ``seeds`` (N,2) [px]: approximate centroids in ``image``, refined at once (a seed whose
    window holds no dot is a ``ValueError``). :meth:`update` searches each dot in a window of
    ``settings.window_px`` centred on ``predicted[i]`` (default: its last centre); a dot is
    lost when its window leaves the image, holds no dot, or its region touches the window's
    border (it moved further than the window allows, or something covers it).
    """

    def __init__(self, image: np.ndarray, seeds, settings: DotSettings = DotSettings()):
        self.settings = settings
        seeds = np.asarray(seeds, dtype=float).reshape(-1, 2)
        if not len(seeds):
            raise ValueError("dots: give at least one seed x,y")
        h, w = np.asarray(image).shape[:2]
        for i, (x, y) in enumerate(seeds):
            if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
                raise ValueError(f"dots: seed {i} ({x:g}, {y:g}) is outside the {w}x{h} image")
        self.centres = seeds.copy()
        first = self.update(image)
        if not first.ok:
            raise ValueError(f"dots: in the first image, {first.reason}")

    def update(self, image: np.ndarray, predicted: np.ndarray | None = None) -> DotsResult:
        img = np.asarray(image)
        if img.ndim != 2:
            raise ValueError(f"dots: a grey image (2D) is expected, got shape {img.shape}")
        where = self.centres if predicted is None else np.asarray(predicted, float).reshape(-1, 2)
        n = len(self.centres)
        centres = np.full((n, 2), np.nan)
        areas = np.full(n, np.nan)
        windows = np.zeros((n, 4), int)
        ellipses: list[Ellipse | None] = [None] * n
        reasons: dict[int, str] = {}
        side = self.settings.window_px
        H, W = img.shape
        for i, p in enumerate(where):
            if not np.all(np.isfinite(p)):
                reasons[i] = f"dot {i} has no prediction"
                continue
            x0 = int(round(p[0] - (side - 1) / 2.0))
            y0 = int(round(p[1] - (side - 1) / 2.0))
            windows[i] = (x0, y0, side, side)
            if x0 < 0 or y0 < 0 or x0 + side > W or y0 + side > H:
                reasons[i] = f"dot {i}'s window left the image at ({p[0]:.0f}, {p[1]:.0f})"
                continue
            found = find_blob(img[y0 : y0 + side, x0 : x0 + side], self.settings)
            if isinstance(found, str):
                reasons[i] = f"dot {i}: {found}"
                continue
            if found.touches_border:
                reasons[i] = (
                    f"dot {i} touches the edge of its {side} px window (it moved further "
                    "than the window allows, or something covers it)"
                )
                continue
            offset = np.array([x0, y0], float)
            centres[i] = found.centre + offset
            areas[i] = found.area
            if found.ellipse is not None:
                e = found.ellipse
                ellipses[i] = Ellipse(e.centre + offset, e.a, e.b, e.phi)
        found_ok = np.all(np.isfinite(centres), axis=1)
        self.centres = np.where(found_ok[:, None], centres, self.centres)
        return DotsResult(centres, areas, tuple(sorted(reasons)), windows, reasons, ellipses)


def fit_ellipse(points: np.ndarray) -> Ellipse | None:
    """The ellipse through edge points (n >= 5, (n,2) [px]) by Fitzgibbon's direct least
    squares (the conic ``a x^2 + b xy + c y^2 + d x + e y + f = 0`` with ``4ac - b^2 = 1``),
    in Halir and Flusser's numerically stable form; None if the points fit no ellipse."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) < 5:
        return None
    mean = p.mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((p - mean) ** 2, axis=1)))) or 1.0
    x, y = ((p - mean) / scale).T  # conditioned: centred, unit spread
    D1 = np.column_stack([x * x, x * y, y * y])
    D2 = np.column_stack([x, y, np.ones_like(x)])
    S1, S2, S3 = D1.T @ D1, D1.T @ D2, D2.T @ D2
    try:
        T = -np.linalg.solve(S3, S2.T)
    except np.linalg.LinAlgError:
        return None
    M = S1 + S2 @ T
    M = np.array([M[2] / 2.0, -M[1], M[0] / 2.0])  # C1^-1 M, C1 = [[0,0,2],[0,-1,0],[2,0,0]]
    values, vectors = np.linalg.eig(M)
    vectors = np.real(vectors)
    cond = 4.0 * vectors[0] * vectors[2] - vectors[1] ** 2
    good = np.flatnonzero(cond > 0)
    if not good.size:
        return None
    a, b, c, d, e, f = np.concatenate([vectors[:, good[0]], T @ vectors[:, good[0]]])
    fitted = ellipse_from_conic(np.array([[a, b / 2, d / 2], [b / 2, c, e / 2], [d / 2, e / 2, f]]))
    if fitted is None:
        return None
    # back from the conditioned coordinates: x_px = mean + scale x
    return Ellipse(mean + scale * fitted.centre, scale * fitted.a, scale * fitted.b, fitted.phi)

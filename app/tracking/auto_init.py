"""Where a tracker starts on an arbitrary first frame, when there is no truth and no click.

A lesson that tracks the student's video (``vservo serve --video``) must place its tracker on
the first frame by itself. Each function here looks at one grey frame and returns a start the
tracker of :mod:`app.tracking` takes as it is:

- :func:`edge_segment`: the strongest straight edge near the centre, as the ends
  ``((x1, y1), (x2, y2))`` of an :class:`~app.tracking.edges.EdgeSegmentTracker`;
- :func:`ssd_window`: the most trackable window near the centre (Shi and Tomasi's "good
  features to track": the largest smallest eigenvalue of the structure tensor), as the
  ``(x, y, w, h)`` of an :class:`~app.tracking.ssd.SsdTracker`;
- :func:`dark_blobs`: the ``n`` largest compact dark regions, as the seeds ``(n, 2)`` of a
  :class:`~app.tracking.blobs.DotTracker`;
- :func:`dark_ellipse`: the largest dark, roughly elliptical region, as an
  :class:`~app.core.feature_params.Ellipse` (its ellipse from moments, VI-D's circular opening).

Images are 2D arrays of any numeric dtype on the 0-255 scale (grey levels); pixel
coordinates: x right, y down, (0, 0) the centre of the top-left pixel. "Near the centre" is a
weight on the score, ``exp(-d^2 / (2 s^2))`` with ``d`` the distance from the image centre
and ``s = CENTRE_SPREAD`` times the image's smaller side, so a clearly stronger feature away
from the centre still wins over a faint one at it. A frame with nothing usable raises
``ValueError`` with one line saying what was looked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from app.core.feature_params import Ellipse
from app.tracking.blobs import ellipse_from_moments
from app.tracking.edges import EdgeSegmentTracker, EdgeSettings
from app.tracking.window import sample

__all__ = [
    "CENTRE_SPREAD",
    "Region",
    "dark_blobs",
    "dark_ellipse",
    "dark_regions",
    "edge_contrast",
    "edge_segment",
    "min_eigenvalue_map",
    "ssd_window",
]

CENTRE_SPREAD = 0.3  # s / min(h, w) of the centre weight
SIDE_OFFSET_PX = 3.0  # [px] edge_contrast samples this far on each side of the segment
BASIN_PX = 3.0  # [px] edge_segment: a start this far off the edge must come back to it
EDGE_TRIES = 20  # edge_segment: candidates tried with the tracker, best score first


def _grey(image) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 2:
        raise ValueError(f"auto-init takes a grey image (2D), got shape {img.shape}")
    if not np.issubdtype(img.dtype, np.number) or np.issubdtype(img.dtype, np.complexfloating):
        raise ValueError(f"auto-init takes a numeric image, got {img.dtype}")
    if min(img.shape) < 8:
        raise ValueError(f"auto-init takes an image of at least 8x8 px, got {img.shape}")
    return img.astype(np.float64, copy=False)


def _centre_weight(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``exp(-d^2 / (2 s^2))`` of points (..., 2), d from the image centre (see the module)."""
    h, w = shape
    d = np.asarray(points, float) - [(w - 1) / 2.0, (h - 1) / 2.0]
    s = CENTRE_SPREAD * min(h, w)
    return np.exp(-0.5 * (d**2).sum(axis=-1) / (s * s))


# --- edges ---------------------------------------------------------------------------------
def edge_contrast(image, ends, offset_px: float = SIDE_OFFSET_PX) -> tuple[float, float]:
    """The contrast across a segment: ``(median, agreement)`` of ``I(p + o n) - I(p - o n)``
    over points ``p`` 1 px apart along the segment (n its unit normal, o = ``offset_px``):
    the median step [grey levels] (its sign says which side is brighter) and the fraction of
    points whose step has that sign and at least half its size."""
    img = _grey(image)
    e = np.asarray(ends, float).reshape(2, 2)
    length = float(np.hypot(*(e[1] - e[0])))
    if length < 1.0:
        return 0.0, 0.0
    t = (e[1] - e[0]) / length
    n = np.array([-t[1], t[0]])
    s = np.linspace(0.0, 1.0, int(length) + 1)[:, None]
    p = e[0] + s * (e[1] - e[0])
    a = sample(img, p[:, 0] + offset_px * n[0], p[:, 1] + offset_px * n[1])
    b = sample(img, p[:, 0] - offset_px * n[0], p[:, 1] - offset_px * n[1])
    step = a - b
    median = float(np.median(step))
    if median == 0.0:
        return 0.0, 0.0
    agree = (np.sign(step) == np.sign(median)) & (np.abs(step) >= 0.5 * abs(median))
    return median, float(agree.mean())


def _lock_on(img: np.ndarray, ends: np.ndarray, settings: EdgeSettings | None):
    """The ends of the line an :class:`~app.tracking.edges.EdgeSegmentTracker` with
    ``settings`` fits in ``img`` from ``ends``, if it keeps every site and comes back to the
    same line (within 0.3 px and 1 deg) when started :data:`BASIN_PX` to either side of it and
    from its own fit; else None (a curve, a row of corners, a blurred or doubled edge)."""

    def fit(start: np.ndarray):
        try:
            tracker = EdgeSegmentTracker(img, start, settings)
        except ValueError:  # its windows do not fit inside the frame
            return None
        result = tracker.update(img)
        return result if result.ok and result.sites == tracker.n_sites else None

    first = fit(ends)
    if first is None:
        return None
    e = np.asarray(first.ends, float)
    t = (e[1] - e[0]) / np.hypot(*(e[1] - e[0]))
    n = np.array([-t[1], t[0]])
    for d in (0.0, -BASIN_PX, BASIN_PX):
        again = fit(e + d * n)
        if again is None:
            return None
        f = np.asarray(again.ends, float)
        off = float(np.abs((f - e[0]) @ n).max())
        u = (f[1] - f[0]) / np.hypot(*(f[1] - f[0]))
        turn = math.degrees(math.asin(min(1.0, abs(u[0] * t[1] - u[1] * t[0]))))
        if off > 0.3 or turn > 1.0:
            return None
    return e


def _clip_to_box(p0, p1, lo, hi) -> tuple[float, float] | None:
    """The interval [t0, t1] of t in [0, 1] where p0 + t (p1 - p0) lies in the box [lo, hi]^2
    (per axis), or None if it never does."""
    t0, t1 = 0.0, 1.0
    for axis in (0, 1):
        d = p1[axis] - p0[axis]
        if abs(d) < 1e-12:
            if not lo[axis] <= p0[axis] <= hi[axis]:
                return None
            continue
        a, b = (lo[axis] - p0[axis]) / d, (hi[axis] - p0[axis]) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return (t0, t1) if t1 > t0 else None


def edge_segment(
    image,
    length_px: float = 80.0,
    min_length_px: float = 40.0,
    min_contrast: float = 20.0,
    margin_px: float = 30.0,
    settings: EdgeSettings | None = None,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The strongest straight edge near the image centre, as the ends ``((x1, y1), (x2,
    y2))`` [px] of a segment on it at most ``length_px`` long.

    Candidates are the segments of OpenCV's line segment detector (LSD, von Gioi et al.:
    regions of aligned gradient; Canny + ``HoughLinesP`` misses edges whose pixels step
    between two columns, such as the verticals of a photograph). Each is cut to at most
    ``length_px`` about its point nearest the image centre and kept ``margin_px`` from the
    border (so that an edge tracker's windows fit inside the frame); what remains must be at
    least ``min_length_px`` long, with a median contrast (:func:`edge_contrast`) of at least
    ``min_contrast`` grey levels on which at least 70 % of its points agree. In order of
    ``length x contrast x centre weight``, the first that an
    :class:`~app.tracking.edges.EdgeSegmentTracker` with ``settings`` locks onto in this very
    frame with every one of its sites, and comes back to from starts :data:`BASIN_PX` to
    either side (:func:`_lock_on`: a straight, lone edge at the tracker's own scale, not a
    curve, a row of corners or one of two close parallel edges), wins; its ends are the
    tracker's (on the fitted line). ``ValueError`` (one line) if none is left.
    """
    img = _grey(image)
    h, w = img.shape
    if min_length_px < 2 or length_px < min_length_px:
        raise ValueError(f"edge_segment: need 2 <= min_length_px <= length_px, got "
                         f"{min_length_px:g} and {length_px:g}")  # fmt: skip
    u8 = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    lines, *_ = cv2.createLineSegmentDetector().detect(u8)
    nothing = (
        f"no straight edge of at least {min_length_px:g} px with contrast above "
        f"{min_contrast:g} grey levels%s in this frame"
    )
    if lines is None:
        raise ValueError(nothing % "")
    centre = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    lo = np.array([margin_px, margin_px])
    hi = np.array([w - 1 - margin_px, h - 1 - margin_px])
    scored: list[tuple[float, np.ndarray]] = []
    for x1, y1, x2, y2 in np.asarray(lines, float).reshape(-1, 4):
        p0, p1 = np.array([x1, y1]), np.array([x2, y2])
        inside = _clip_to_box(p0, p1, lo, hi)
        if inside is None:
            continue
        full = float(np.hypot(*(p1 - p0)))
        t_lo, t_hi = inside[0] * full, inside[1] * full  # [px] along the segment
        if t_hi - t_lo < min_length_px:
            continue
        along = (p1 - p0) / full
        t_near = float(np.clip((centre - p0) @ along, t_lo, t_hi))
        cut = min(length_px, t_hi - t_lo)
        start = float(np.clip(t_near - cut / 2.0, t_lo, t_hi - cut))
        ends = np.array([p0 + start * along, p0 + (start + cut) * along])
        contrast, agree = edge_contrast(img, ends)
        if abs(contrast) < min_contrast or agree < 0.7:
            continue
        score = cut * abs(contrast) * float(_centre_weight(ends.mean(axis=0), (h, w)))
        scored.append((score, ends))
    scored.sort(key=lambda c: c[0], reverse=True)
    locked = None
    for _, ends in scored[:EDGE_TRIES]:
        found = _lock_on(img, ends, settings)
        if found is not None:
            locked = found
            break
    if locked is None:
        tried = min(len(scored), EDGE_TRIES)
        raise ValueError(nothing % (f" that the edge tracker locks onto ({tried} tried)"
                                    if tried else ""))  # fmt: skip
    (x1, y1), (x2, y2) = np.asarray(locked, float).tolist()
    return (x1, y1), (x2, y2)


# --- SSD windows ---------------------------------------------------------------------------
def min_eigenvalue_map(image, side: int) -> np.ndarray:
    """Shi and Tomasi's measure of every ``side x side`` window: the smallest eigenvalue of
    the structure tensor ``mean over the window of [[gx^2, gx gy], [gx gy, gy^2]]``
    [(grey levels / px)^2], with (gx, gy) the Sobel gradient divided by 8 (a derivative per
    px). Entry ``[y, x]`` is the window whose top-left pixel is (x, y): shape ``(h - side + 1,
    w - side + 1)``."""
    img = _grey(image)
    side = int(side)
    if not 2 <= side <= min(img.shape):
        raise ValueError(f"ssd_window: side {side} px does not fit a {img.shape[1]}x"
                         f"{img.shape[0]} image")  # fmt: skip
    gx = cv2.Sobel(img, cv2.CV_64F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(img, cv2.CV_64F, 0, 1, ksize=3) / 8.0

    def window_mean(f: np.ndarray) -> np.ndarray:
        s = cv2.integral(f)
        return (s[side:, side:] - s[:-side, side:] - s[side:, :-side] + s[:-side, :-side]) / (
            side * side
        )

    a, b, c = window_mean(gx * gx), window_mean(gx * gy), window_mean(gy * gy)
    return 0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + b * b)


def ssd_window(
    image, side: int = 32, min_eig: float = 10.0, margin_px: int | None = None
) -> tuple[int, int, int, int]:
    """The most trackable ``side x side`` window near the image centre, as ``(x, y, w, h)``
    [px] (top-left corner and size; its centre is ``(x + (w-1)/2, y + (h-1)/2)``).

    The score is Shi and Tomasi's (:func:`min_eigenvalue_map`: texture in both directions, so
    that eq (64)'s normal matrix is well conditioned) times the centre weight; windows closer
    than ``margin_px`` to the border are not considered (room to move: by default a sixth of
    the image's smaller side, at least half a window).
    ``ValueError`` (one line) if no window has a smallest eigenvalue of at least ``min_eig``
    (grey levels / px)^2 (10: an RMS gradient of about 3 grey levels per px across the
    weakest direction, well above the noise of a camera).
    """
    img = _grey(image)
    h, w = img.shape
    side = int(side)
    margin = max(side // 2, min(h, w) // 6) if margin_px is None else int(margin_px)
    eig = min_eigenvalue_map(img, side)
    ys, xs = np.mgrid[0 : eig.shape[0], 0 : eig.shape[1]]
    allowed = (xs >= margin) & (ys >= margin)
    allowed &= (xs + side - 1 <= w - 1 - margin) & (ys + side - 1 <= h - 1 - margin)
    if not allowed.any():
        raise ValueError(f"ssd_window: a {side}x{side} px window {margin} px from the border "
                         f"does not fit a {w}x{h} image")  # fmt: skip
    centres = np.stack([xs + (side - 1) / 2.0, ys + (side - 1) / 2.0], axis=-1)
    score = np.where(allowed & (eig >= min_eig), eig * _centre_weight(centres, (h, w)), -1.0)
    y, x = np.unravel_index(int(np.argmax(score)), score.shape)
    if score[y, x] < 0.0:
        top = float(eig[allowed].max())
        raise ValueError(
            f"no {side}x{side} px window with texture in both directions in this frame "
            f"(smallest structure-tensor eigenvalue at most {top:.3g}, below {min_eig:g} "
            "(grey levels/px)^2)"
        )
    return int(x), int(y), side, side


# --- dark regions --------------------------------------------------------------------------
@dataclass(frozen=True)
class Region:
    """A dark connected region: its centroid (x, y) [px], area [px], second central moments
    ``[[mu20, mu11], [mu11, mu02]] / area`` [px^2], contrast (its surroundings' mean minus
    its own) [grey levels], ``fill`` (intersection over union with its moment ellipse: 1 for a
    filled ellipse, about 0.82 for a square) and ``roundness`` (``b / a * fill``)."""

    centre: np.ndarray
    area: float
    second: np.ndarray
    contrast: float
    fill: float
    roundness: float

    @cached_property
    def ellipse(self) -> Ellipse:
        """The filled ellipse with the region's moments."""
        return ellipse_from_moments(self.centre, self.second)


def _quadratic(second: np.ndarray, centre, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """``q = d^T M^-1 d`` over the box [x0, x1) x [y0, y1), d from ``centre`` and M the second
    moments: ``q = 4`` on the moment ellipse, ``q = 4 s^2`` on that ellipse scaled by s."""
    gy, gx = np.mgrid[y0:y1, x0:x1]
    dx, dy = gx - centre[0], gy - centre[1]
    inv = np.linalg.inv(second)
    return inv[0, 0] * dx * dx + 2.0 * inv[0, 1] * dx * dy + inv[1, 1] * dy * dy


def _describe_region(img: np.ndarray, mask: np.ndarray, x0: int, y0: int, ring_px: int):
    """The :class:`Region` of the True pixels of ``mask`` (a crop of ``img`` whose top-left
    pixel is (x0, y0)), or None if it is too small to have moments. Its contrast is the mean
    grey level of an annulus from ``ring_px`` to ``2 ring_px`` beyond its moment ellipse (along
    the minor axis) minus that of its core (its pixels inside the ellipse at half size), so
    that the blurred rim counts on neither side."""
    ys, xs = np.nonzero(mask)
    area = float(xs.size)
    if area < 3:
        return None
    cx, cy = x0 + xs.mean(), y0 + ys.mean()
    dx, dy = xs + x0 - cx, ys + y0 - cy
    second = np.array([[dx @ dx, dx @ dy], [dx @ dy, dy @ dy]]) / area
    second += np.eye(2) / 12.0  # each pixel is a unit square, not a point
    values = np.linalg.eigvalsh(second)
    a, b = 2.0 * math.sqrt(values[1]), 2.0 * math.sqrt(max(values[0], 1e-12))
    h, w = img.shape
    grow = 1.0 + 2.0 * ring_px / b  # the annulus's outer scale
    r = int(math.ceil(a * grow)) + 1
    bx0, by0 = max(0, min(x0, int(cx) - r)), max(0, min(y0, int(cy) - r))
    bx1 = min(w, max(x0 + mask.shape[1], int(cx) + r + 1))
    by1 = min(h, max(y0 + mask.shape[0], int(cy) + r + 1))
    q = _quadratic(second, (cx, cy), bx0, by0, bx1, by1)
    box = np.zeros(q.shape, bool)
    box[y0 - by0 : y0 - by0 + mask.shape[0], x0 - bx0 : x0 - bx0 + mask.shape[1]] = mask
    in_ellipse = q <= 4.0
    union = np.count_nonzero(in_ellipse | box)
    fill = np.count_nonzero(in_ellipse & box) / union if union else 0.0
    crop = img[by0:by1, bx0:bx1]
    core = crop[(q <= 1.0) & box]
    inner = 4.0 * (1.0 + ring_px / b) ** 2
    annulus = crop[(q >= inner) & (q <= 4.0 * grow * grow) & ~box]
    if core.size == 0 or annulus.size == 0:
        return None
    contrast = float(annulus.mean() - core.mean())
    return Region(np.array([cx, cy]), area, second, contrast, float(fill),
                  float(b / a * fill))  # fmt: skip


def _refine(img: np.ndarray, region: Region, ring_px: int) -> Region:
    """The region again, thresholded at the midpoint between its core's grey level and its
    surroundings' (a blurred disc is then neither shrunk nor grown), twice: the connected part
    that holds its centroid (else the largest; the region as it was if that leaks out)."""
    for _ in range(2):
        el = region.ellipse
        cx, cy = region.centre
        pad = int(math.ceil(el.a)) + 2 * ring_px + 2
        x0, y0 = max(0, int(cx) - pad), max(0, int(cy) - pad)
        x1, y1 = min(img.shape[1], int(cx) + pad + 1), min(img.shape[0], int(cy) + pad + 1)
        crop = img[y0:y1, x0:x1]
        q = _quadratic(region.second, region.centre, x0, y0, x1, y1)
        core = crop[q <= 1.0]
        if core.size == 0:
            return region
        level = float(core.mean()) + 0.5 * region.contrast
        count, labels = cv2.connectedComponents((crop <= level).astype(np.uint8), connectivity=8)
        lx, ly = int(round(cx)) - x0, int(round(cy)) - y0
        label = int(labels[ly, lx]) if 0 <= ly < crop.shape[0] and 0 <= lx < crop.shape[1] else 0
        if label == 0:
            if count <= 1:
                return region
            label = int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
        part = labels == label
        if part[0, :].any() or part[-1, :].any() or part[:, 0].any() or part[:, -1].any():
            return region
        found = _describe_region(img, part, x0, y0, ring_px)
        if found is None:
            return region
        region = found
    return region


SCREEN_MAX = 64  # components per threshold described in full (the largest that pass)


def _sums(img: np.ndarray) -> dict[str, np.ndarray]:
    """What :func:`_candidates` sums per component, for every threshold of one image."""
    h, w = img.shape
    gy, gx = np.divmod(np.arange(h * w, dtype=np.float64), w)
    return {"x": gx, "y": gy, "xx": gx * gx, "yy": gy * gy, "xy": gx * gy, "i": img.ravel(),
            "integral": cv2.integral(img)}  # fmt: skip


def _candidates(img, sums, level_mask, min_area_px, max_area, min_contrast, ring_px):
    """The components of one threshold's mask that may be regions: screened on their area,
    the border, their axis ratio and a rough contrast (the mean of their bounding box grown by
    ``ring_px``, from integral images) before the largest :data:`SCREEN_MAX` are described."""
    h, w = img.shape
    count, labels, stats, _ = cv2.connectedComponentsWithStats(level_mask, connectivity=8)
    if count <= 1:
        return []
    x, y, bw, bh, area = (stats[:, i].astype(np.int64) for i in range(5))
    keep = (area >= min_area_px) & (area <= max_area)
    keep &= (x > 0) & (y > 0) & (x + bw < w) & (y + bh < h)
    keep[0] = False
    if not keep.any():
        return []
    flat = labels.ravel()
    n = np.maximum(area, 1).astype(float)
    m = {k: np.bincount(flat, sums[k], count) / n for k in ("x", "y", "xx", "yy", "xy", "i")}
    mxx = m["xx"] - m["x"] ** 2 + 1 / 12
    myy = m["yy"] - m["y"] ** 2 + 1 / 12
    mxy = m["xy"] - m["x"] * m["y"]
    half, diff = 0.5 * (mxx + myy), np.sqrt(0.25 * (mxx - myy) ** 2 + mxy * mxy)
    ratio = np.sqrt(np.maximum(half - diff, 0.0) / np.maximum(half + diff, 1e-12))
    inside = m["i"]
    s = sums["integral"]
    bx0, by0 = np.maximum(x - ring_px, 0), np.maximum(y - ring_px, 0)
    bx1, by1 = np.minimum(x + bw + ring_px, w), np.minimum(y + bh + ring_px, h)
    box_sum = s[by1, bx1] - s[by0, bx1] - s[by1, bx0] + s[by0, bx0]
    box_n = ((bx1 - bx0) * (by1 - by0)).astype(float)
    around = (box_sum - inside * n) / np.maximum(box_n - n, 1.0)
    keep &= (ratio >= 0.1) & (around - inside >= 0.5 * min_contrast)
    chosen = np.flatnonzero(keep)
    chosen = chosen[np.argsort(-area[chosen], kind="stable")][:SCREEN_MAX]
    found = []
    for i in chosen:
        x0, y0 = max(0, int(x[i]) - 1), max(0, int(y[i]) - 1)
        x1, y1 = min(w, int(x[i] + bw[i]) + 1), min(h, int(y[i] + bh[i]) + 1)
        region = _describe_region(img, labels[y0:y1, x0:x1] == i, x0, y0, ring_px)
        if region is not None and region.contrast >= min_contrast:
            found.append(region)
    return found


def _one_per_place(regions: list[Region]) -> list[Region]:
    """The regions, best first (``contrast x fill``), without one whose centre lies within
    half the minor semi-axis (at least 2 px) of a better one's."""
    kept: list[Region] = []
    for region in sorted(regions, key=lambda r: r.contrast * r.fill, reverse=True):
        if all(np.hypot(*(region.centre - k.centre)) > max(2.0, 0.5 * k.ellipse.b) for k in kept):
            kept.append(region)
    return kept


def dark_regions(
    image,
    min_area_px: float = 12.0,
    max_area_fraction: float = 0.25,
    min_contrast: float = 20.0,
    ring_px: int = 3,
) -> list[Region]:
    """Every dark connected region of the frame that stands out, largest first: the
    components (8-connected) of ``image <= t`` for several thresholds t (Otsu's, and 15 % to
    60 % of the way from the 0.02th to the 99th percentile of the grey levels: a few small
    dots are far fewer than 1 % of a frame's pixels), of area between
    ``min_area_px`` and ``max_area_fraction`` of the image, not touching the border, at least
    ``min_contrast`` grey levels darker than their surroundings (:class:`Region`'s contrast).
    A region found at several thresholds is kept once (the one of largest ``contrast x
    fill``), then thresholded again at the midpoint between its core and its surroundings
    (:func:`_refine`)."""
    img = _grey(image)
    h, w = img.shape
    lo, hi = np.percentile(img, [0.02, 99.0])
    if hi - lo < min_contrast:
        return []
    u8 = np.clip(np.rint((img - lo) * (255.0 / (hi - lo))), 0, 255).astype(np.uint8)
    otsu, _ = cv2.threshold(u8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    levels = sorted({float(otsu)} | {255.0 * f for f in (0.15, 0.3, 0.45, 0.6)})
    max_area = max_area_fraction * h * w
    found: list[Region] = []
    sums = _sums(img)
    for level in levels:
        mask = (u8 <= level).astype(np.uint8)
        found += _candidates(img, sums, mask, min_area_px, max_area, min_contrast, ring_px)
    refined = [_refine(img, region, ring_px) for region in _one_per_place(found)]
    refined = [r for r in refined if r.contrast >= min_contrast and r.area >= min_area_px]
    return sorted(_one_per_place(refined), key=lambda r: r.area, reverse=True)


def dark_blobs(
    image,
    n: int,
    min_area_px: float = 12.0,
    min_roundness: float = 0.5,
    min_contrast: float = 20.0,
    max_area_fraction: float = 0.05,
) -> np.ndarray:
    """The centroids ``(n, 2)`` [px] of the ``n`` largest compact dark regions (largest
    first): of :func:`dark_regions` (at most ``max_area_fraction`` of the image each), those
    of ``roundness`` (axis ratio times ellipse fill, see :class:`Region`) at least
    ``min_roundness``; ``ValueError`` (one line) if there are fewer than ``n``."""
    n = int(n)
    if n < 1:
        raise ValueError(f"dark_blobs: n must be at least 1, got {n}")
    regions = [
        r
        for r in dark_regions(image, min_area_px, max_area_fraction, min_contrast)
        if r.roundness >= min_roundness
    ]
    if len(regions) < n:
        raise ValueError(
            f"found {len(regions)} of {n} compact dark regions (area >= {min_area_px:g} px, "
            f"roundness >= {min_roundness:g}, darker than around them by >= {min_contrast:g} "
            "grey levels) in this frame"
        )
    return np.array([r.centre for r in regions[:n]])


def dark_ellipse(
    image,
    min_area_px: float = 50.0,
    min_fill: float = 0.9,
    min_contrast: float = 20.0,
    max_area_fraction: float = 0.5,
) -> Ellipse:
    """The largest dark, roughly elliptical region of the frame (a circular opening seen in
    perspective, VI-D), as the ellipse of its moments (:func:`~app.tracking.blobs.
    ellipse_from_moments`: centre = centroid, ``a = 2 sqrt(l1)``, ``b = 2 sqrt(l2)`` from the
    eigenvalues of its second central moments): of :func:`dark_regions`, those at least
    ``min_area_px`` whose ``fill`` (intersection over union with that ellipse) is at least
    ``min_fill``; ``ValueError`` (one line) if there is none."""
    regions = [
        r
        for r in dark_regions(image, min_area_px, max_area_fraction, min_contrast)
        if r.fill >= min_fill
    ]
    if not regions:
        raise ValueError(
            f"no dark elliptical region (area >= {min_area_px:g} px, fill of its ellipse >= "
            f"{min_fill:g}, darker than around it by >= {min_contrast:g} grey levels) in this "
            "frame"
        )
    return regions[0].ellipse

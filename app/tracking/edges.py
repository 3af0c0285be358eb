"""Edge segments tracked by oriented acquisition windows (tutorial VI-A, eq 60).

**One window** (:class:`EdgeWindow`). The window ``W(x; c, theta) = I(c + R(theta) x)`` of
eq (60) is acquired with :func:`app.tracking.window.acquire`'s mapping: its columns (window
``u``) run along the normal ``n(theta) = (cos theta, sin theta)``, its rows (window ``v``)
along ``t(theta) = (-sin theta, cos theta)``. So an edge along ``t`` is *vertical* in the
window, as the tutorial has it, and ``theta`` is the angle of the edge's normal: the same
theta as in the line's normal form ``x cos(theta) + y sin(theta) = rho``. The normal points
from the dark side to the bright side (the edge's polarity, fixed on the first image).

1. ``W1 = W- * e``: every row correlated with the Prewitt-like row mask ``e`` of
   :func:`~app.tracking.edge_masks.row_mask` (``mask_size_px`` wide);
2. three aggregate response curves: the sums of ``W1`` down its columns and along the
   diagonals at ``+/- alpha`` (:func:`~app.tracking.edge_masks.aggregate_curves`), at every
   offset ``k = -range_px .. range_px`` along u;
3. each curve's maximum, refined by the parabola through it and its two neighbours (the
   sub-pixel peak ``p`` and its height ``M``);
4. the orientation by quadratic interpolation of the three maxima over the angle:
   ``phi = alpha (M_- - M_+) / (2 (M_- - 2 M_0 + M_+))``, the vertex of the parabola through
   them, is the angle in the window of the edge ``u = p + v tan(phi)`` (at most a bracket,
   ``|phi| <= alpha``; if the three have no maximum between them, the higher bracket's
   angle); the position p at phi is the quadratic through the three peaks' positions. The
   maxima fall off linearly with the angle (the rows' responses are triangles, so their sum
   is a tent, not a parabola): one pass recovers about two thirds of a small tilt (measured:
   a 2 deg tilt leaves 0.7 deg, 5 deg leaves 1.3), and every later pass (the next frame, or
   ``iterations``) the same share of what is left;
5. the tutorial's update. The edge turned by ``phi`` in the window is turned by ``-phi`` in
   the image (``R(theta) (sin phi, cos phi) = t(theta - phi)``), so ``dtheta = -phi``, and
   the distance from the window's centre to the edge, along the new normal, is
   ``do = p cos(phi)``. Then

       theta+ = theta- + dtheta,     c+ = c- + do (cos theta+, sin theta+)

   which is the tutorial's ``u+ = u- - do sin(theta_t+), v+ = v- + do cos(theta_t+)`` with
   its angle ``theta_t = theta - 90 deg`` (the tutorial's theta is the segment's direction,
   ours the normal's). ``c+`` is the foot of the perpendicular from ``c-`` to the edge.

By linearity, steps 1 and 2 are one linear map of the window's pixels, built once per setting
(:meth:`EdgeWindow.curves` runs the literal steps on a real window, and the tests hold the two
equal), so one window costs one bilinear acquisition and one matrix-vector product.

**A segment** (:class:`EdgeSegmentTracker`): ``sites`` windows spaced along it, each located as
above; a robust M-estimator line through the sites' edge points (:mod:`app.tracking.line_fit`:
Tukey by default, so a site caught by a distracting edge or an occluder is rejected), then
every window re-seeded on that line for the next frame. The segment keeps its length; its
centre moves along the normal only (motion along a straight edge cannot be seen in it: the
aperture problem). A frame is lost (``ok=False`` and a reason; the tracker keeps its state) if
fewer than ``min_sites`` windows found the edge (a window left the image, the edge moved beyond
its search range, or its response was
below ``min_contrast``) or the fit kept fewer than ``min_sites`` of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.tracking.edge_masks import aggregate_curves, diagonal_shifts, row_mask, row_response
from app.tracking.line_fit import LineFit, LineLoss, robust_line_fit
from app.tracking.window import grid, rotation

__all__ = [
    "EdgeSegmentTracker",
    "EdgeSettings",
    "EdgeWindow",
    "LineLoss",
    "SegmentResult",
    "SiteResult",
    "WindowFit",
    "window_corners",
]


def _normal(theta: float) -> tuple[float, float]:
    return math.cos(theta), math.sin(theta)


def window_corners(centre, theta_rad: float, shape: tuple[int, int]) -> np.ndarray:
    """The corners (4,2) [px] of a window of ``shape = (rows, columns)`` at ``centre`` and
    angle ``theta_rad`` (eq 60's ``c + R(theta) x``), half a pixel out so that the outline
    encloses the window's pixels; in order (-u,-v), (+u,-v), (+u,+v), (-u,+v)."""
    rows, cols = shape
    x = np.array([[-cols, -rows], [cols, -rows], [cols, rows], [-cols, rows]]) / 2.0
    return np.asarray(centre, dtype=float) + x @ rotation(theta_rad).T


@dataclass(slots=True)
class WindowFit:
    """What one window found (:meth:`EdgeWindow.locate`).

    ``centre`` and ``theta_rad``: the updated window ``c+``, ``theta+`` (c+ lies on the edge);
    ``offset_px`` (do) and ``dtheta_rad`` (dtheta) of the update; ``contrast``: the largest
    curve maximum over ``rows * h`` (the step's height in grey levels for a clean step, h the
    mask's taps per side); ``positions`` [px, window u] and ``peaks`` of the curves at
    ``-alpha, 0, +alpha``; where the window was acquired; its ``pixels`` and ``curves`` (3, K)
    at :attr:`EdgeWindow.offsets`. ``ok=False`` (and a reason) when the window was not
    entirely inside the image (then nothing was measured: NaN)."""

    ok: bool
    reason: str
    centre: np.ndarray
    theta_rad: float
    offset_px: float
    dtheta_rad: float
    contrast: float
    positions: tuple[float, float, float]
    peaks: tuple[float, float, float]
    window_centre: np.ndarray
    window_theta_rad: float
    pixels: np.ndarray | None
    curves: np.ndarray | None


class EdgeWindow:
    """The edge detector of one oriented window (VI-A, eq 60): ``length_px`` rows along the
    edge, a Prewitt-like row mask ``mask_size_px`` wide, offsets ``-range_px .. range_px``
    along the normal, brackets ``+/- alpha_deg``. The window is as wide as those need:
    :attr:`shape` ``(rows, columns)``."""

    def __init__(
        self,
        length_px: int = 20,
        mask_size_px: int = 15,
        range_px: int = 10,
        alpha_deg: float = 15.0,
    ):
        _check_window(length_px, mask_size_px, range_px, alpha_deg)
        self.rows = int(length_px)
        self.mask = row_mask(int(mask_size_px))
        self.h = (int(mask_size_px) - 1) // 2
        self.range_px = int(range_px)
        self.alpha_rad = math.radians(alpha_deg)
        self.alphas_rad = (-self.alpha_rad, 0.0, self.alpha_rad)
        shift = float(np.abs(diagonal_shifts(self.rows, self.alpha_rad)).max())
        # offsets +/-(range + 1) (the parabola's neighbours), the diagonals' shift and the
        # next column (linear interpolation), the mask's half-width
        half = self.range_px + 1 + math.floor(shift + 1e-6) + 1 + self.h  # (rounding: tan 45)
        self.shape = (self.rows, 2 * half + 1)
        self.offsets = np.arange(-(self.range_px + 1), self.range_px + 2, dtype=float)
        self._operator = self._linear_map()  # (3 K, rows * columns)
        u, v = grid(*self.shape)
        self._u, self._v = u.ravel(), v.ravel()
        self._half_u, self._half_v = (self.shape[1] - 1) / 2.0, (self.rows - 1) / 2.0

    def _linear_map(self) -> np.ndarray:
        """Steps 1-2 as one matrix on the window's pixels (row-major): the curve at angle a
        and offset k reads row i's W1 at ``q = c1 + k + v_i tan a`` (c1 its centre column)
        by linear interpolation, and W1 at column q is ``sum_m e_m W(i, q + m)``; so W(i, j)
        weighs ``(1 - f) e_(j - q0) + f e_(j - q0 - 1)`` with ``q0 = floor(q)``, ``f = q - q0``,
        the same floor as :func:`~app.tracking.edge_masks.aggregate_curves` takes."""
        rows, cols = self.shape
        taps = len(self.mask)
        centre1 = (cols - taps) / 2.0  # W1's centre column: (n1 - 1) / 2, n1 = cols - taps + 1
        k = self.offsets
        out = np.zeros((3, len(k), rows, cols))
        r = np.arange(rows)
        for b, a in enumerate(self.alphas_rad):
            q = centre1 + k[None, :] + diagonal_shifts(rows, a)[:, None]  # (rows, K)
            q0 = np.floor(q).astype(np.intp)
            f = q - q0
            for m, e in enumerate(self.mask):
                if e == 0.0:
                    continue
                for kk in range(len(k)):
                    np.add.at(out[b, kk], (r, q0[:, kk] + m), (1.0 - f[:, kk]) * e)
                    np.add.at(out[b, kk], (r, q0[:, kk] + m + 1), f[:, kk] * e)
        return np.ascontiguousarray(out.reshape(3 * len(k), rows * cols))

    # --- the literal steps (for display, and the tests of the linear map) -----------------
    def response(self, pixels: np.ndarray) -> np.ndarray:
        """``W1 = W- * e``: each row correlated with the row mask (valid part)."""
        return row_response(pixels, self.mask)

    def curves(self, pixels: np.ndarray) -> np.ndarray:
        """The three aggregate curves (3, K) (or (..., 3, K)) of a window: column sums and
        diagonal sums at ``-alpha, 0, +alpha`` of :meth:`response`, at :attr:`offsets`."""
        return aggregate_curves(self.response(pixels), self.offsets, self.alphas_rad)

    def fast_curves(self, pixels: np.ndarray) -> np.ndarray:
        """:meth:`curves` as one matrix-vector product (equal to rounding)."""
        return (self._operator @ np.asarray(pixels, dtype=float).ravel()).reshape(3, -1)

    # --- acquisition -------------------------------------------------------------------------
    def fits_inside(self, image_shape, centre, theta_rad: float) -> bool:
        """Whether every sample of the window at ``centre``, ``theta`` lies strictly inside
        the image (x < width - 1, y < height - 1, so that all four bilinear neighbours
        exist)."""
        c, s = math.cos(theta_rad), math.sin(theta_rad)
        eu = abs(c) * self._half_u + abs(s) * self._half_v
        ev = abs(s) * self._half_u + abs(c) * self._half_v
        x, y = float(centre[0]), float(centre[1])
        h, w = image_shape
        return x - eu >= 0.0 and y - ev >= 0.0 and x + eu < w - 1 and y + ev < h - 1

    def acquire(self, image: np.ndarray, centre, theta_rad: float) -> np.ndarray | None:
        """The window's pixels (rows, columns), bilinear in float64, as
        :func:`~app.tracking.window.acquire` samples them (equal to rounding: the same
        samples, the same weights, in place to save time); None if the window is not inside
        the image (:meth:`fits_inside`)."""
        if not self.fits_inside(image.shape, centre, theta_rad):
            return None
        c, s = math.cos(theta_rad), math.sin(theta_rad)
        t = np.multiply(self._v, s)
        x = np.multiply(self._u, c)
        x -= t
        x += float(centre[0])
        y = np.multiply(self._u, s)
        np.multiply(self._v, c, out=t)
        y += t
        y += float(centre[1])
        x0 = x.astype(np.intp)  # x >= 0: truncation is the floor
        i = y.astype(np.intp)
        x -= x0  # the fractions fx, fy
        y -= i
        w = image.shape[1]
        flat = image.ravel()
        i *= w
        i += x0  # the top-left neighbour's index
        p00 = flat.take(i)
        i += 1
        p01 = flat.take(i)
        i += w
        p11 = flat.take(i)
        i -= 1
        p10 = flat.take(i)
        if p00.dtype != np.float64:
            p00, p01, p10, p11 = (p.astype(np.float64) for p in (p00, p01, p10, p11))
        p01 -= p00  # top = p00 + fx (p01 - p00)
        p01 *= x
        p00 += p01
        p11 -= p10  # bottom = p10 + fx (p11 - p10)
        p11 *= x
        p10 += p11
        p10 -= p00  # top + fy (bottom - top)
        p10 *= y
        p00 += p10
        return p00.reshape(self.shape)

    # --- one window's measurement ----------------------------------------------------------
    def locate(self, image: np.ndarray, centre, theta_rad: float) -> WindowFit:
        """Acquire the window at ``centre`` (x, y) [px] and ``theta_rad`` and find the edge
        in it: steps 1-5 of the module's docstring. ``image``: 2D, any numeric type. The edge
        sought rises from dark to bright along +u, the normal ``(cos theta, sin theta)``."""
        pixels = self.acquire(image, centre, theta_rad)
        c = centre if type(centre) is np.ndarray else np.asarray(centre, dtype=float)
        if pixels is None:
            nan = math.nan
            return WindowFit(False, "the window left the image", np.full(2, nan), nan, nan, nan,
                             nan, (nan,) * 3, (nan,) * 3, c, theta_rad, None, None)  # fmt: skip
        curves = (self._operator @ pixels.ravel()).reshape(3, -1)
        return self.interpret(curves, c, theta_rad, pixels)

    def interpret(self, curves: np.ndarray, centre: np.ndarray, theta_rad: float,
                  pixels: np.ndarray | None = None) -> WindowFit:  # fmt: skip
        """Steps 3-5 on the three curves of the window acquired at ``centre``, ``theta``; lost
        (``ok=False``) when the centre curve has no maximum inside the search range (its best
        sample is at the range's end and the curve still rises beyond it): the edge lies beyond
        the range, and the parabola would put it at the range's end."""
        rows = curves.tolist()  # plain Python on ~20 samples: faster than numpy's calls
        middle = rows[1]
        inner = middle[1:-1]
        k = inner.index(max(inner)) + 1  # the best offset inside the range
        if (k == 1 and middle[0] > middle[1]) or (k == len(middle) - 2 and middle[-1] > middle[-2]):
            nan = math.nan
            return WindowFit(False, f"the edge is beyond the +/-{self.range_px} px search range",
                             np.full(2, nan), nan, nan, nan, nan, (nan,) * 3, (nan,) * 3,
                             centre, theta_rad, pixels, curves)  # fmt: skip
        (pm, mm), (p0, m0), (pp, mp) = _peaks(rows, self.range_px + 1)
        # x = phi / alpha: the parabola's vertex (beyond +/-1/2: past a bracket's midpoint),
        # at most a bracket; with no maximum between them, the bracket that is higher
        den = mm - 2.0 * m0 + mp
        x = min(1.0, max(-1.0, 0.5 * (mm - mp) / den)) if den < 0.0 else (1.0 if mp > mm else -1.0)
        phi = x * self.alpha_rad
        p = p0 + 0.5 * x * (pp - pm) + 0.5 * x * x * (pp - 2.0 * p0 + pm)
        theta = theta_rad - phi
        offset = p * math.cos(phi)
        new_centre = np.array([centre[0] + offset * math.cos(theta),
                               centre[1] + offset * math.sin(theta)])  # fmt: skip
        contrast = max(mm, m0, mp) / (self.rows * self.h)
        return WindowFit(True, "", new_centre, theta, offset, -phi, contrast, (pm, p0, pp),
                         (mm, m0, mp), centre, theta_rad, pixels, curves)  # fmt: skip


def _peaks(rows: list[list[float]], zero: int) -> list[tuple[float, float]]:
    """Each curve's sub-pixel peak ``(position [px], value)``, the curve sampled at offsets
    ``index - zero``: its maximum over all but the end samples, refined by the vertex of the
    parabola through it and its two neighbours (at most half a sample away). Plain Python:
    on three curves of ~20 samples it is faster than numpy's calls."""
    out = []
    for row in rows:
        b = max(row)
        k = row.index(b)
        if k == 0 or k == len(row) - 1:
            b = max(row[1:-1])
            k = row.index(b, 1)
        a, c = row[k - 1], row[k + 1]
        den = a - 2.0 * b + c
        if den < 0.0:
            d = 0.5 * (a - c) / den
            d = 0.5 if d > 0.5 else (-0.5 if d < -0.5 else d)
            out.append((k - zero + d, b - 0.25 * (a - c) * d))
        else:
            out.append((float(k - zero), b))
    return out


def _check_window(length_px, mask_size_px, range_px, alpha_deg) -> None:
    if int(length_px) != length_px or length_px < 2:
        raise ValueError(f"window_length_px must be a whole number >= 2, got {length_px}")
    if int(mask_size_px) != mask_size_px or mask_size_px < 3 or mask_size_px % 2 == 0:
        raise ValueError(f"mask_size_px must be an odd whole number >= 3, got {mask_size_px}")
    if int(range_px) != range_px or range_px < 1:
        raise ValueError(f"range_px must be a whole number >= 1, got {range_px}")
    if not 0.0 < alpha_deg <= 45.0:
        raise ValueError(f"alpha_deg must be in (0, 45], got {alpha_deg}")


@dataclass(frozen=True)
class EdgeSettings:
    """An edge segment tracker's settings (the ``vservo track edge --set`` keys)."""

    window_length_px: int = 20  # rows of each window, along the edge [px] (tutorial: 20)
    mask_size_px: int = 15  # width of the Prewitt-like row mask, odd [px] (tutorial: 15)
    range_px: int = 10  # search range along the normal, +/- [px] (tutorial: 10)
    alpha_deg: float = 15.0  # orientation brackets theta +/- alpha [deg] (tutorial: 15)
    sites: int = 0  # windows along the segment; 0: as many as fit end to end (at least 1)
    fit: LineLoss = LineLoss.TUKEY  # the M-estimator of the line through the sites
    min_contrast: float = 10.0  # a window whose edge response is below is lost [grey levels]
    min_sites: int = 3  # fewer sites used by the fit: lost (at most the number of sites)
    iterations: int = 1  # acquisitions per window and frame (1: the tutorial's single pass)

    def __post_init__(self) -> None:
        _check_window(self.window_length_px, self.mask_size_px, self.range_px, self.alpha_deg)
        if self.sites < 0:
            raise ValueError(f"sites must be >= 0 (0: automatic), got {self.sites}")
        if self.min_sites < 1:
            raise ValueError(f"min_sites must be at least 1, got {self.min_sites}")
        if self.iterations < 1:
            raise ValueError(f"iterations must be at least 1, got {self.iterations}")
        if self.min_contrast < 0:
            raise ValueError(f"min_contrast must be >= 0, got {self.min_contrast}")
        object.__setattr__(self, "fit", LineLoss(self.fit))

    def window(self) -> EdgeWindow:
        """The detector these settings describe."""
        return EdgeWindow(self.window_length_px, self.mask_size_px, self.range_px,
                          self.alpha_deg)  # fmt: skip


@dataclass(frozen=True)
class SiteResult:
    """One site of a segment in one frame: the window as acquired (``centre``, ``theta_rad``,
    ``linear`` = R(theta), ``shape``), what it found (``fit``), whether it counted (``found``:
    inside the image and above ``min_contrast``; ``inlier``: kept by the line fit, with its
    ``weight`` and ``residual_px`` from the fitted line) and why not (``reason``)."""

    index: int
    centre: np.ndarray
    theta_rad: float
    shape: tuple[int, int]
    fit: WindowFit
    found: bool
    inlier: bool
    weight: float
    residual_px: float
    reason: str

    @property
    def linear(self) -> np.ndarray:
        return rotation(self.theta_rad)

    @property
    def corners(self) -> np.ndarray:
        return window_corners(self.centre, self.theta_rad, self.shape)


@dataclass(frozen=True)
class SegmentResult:
    """A segment tracker's frame. ``ends`` (2,2) [px] in the order given at the start, the
    line ``x cos(theta) + y sin(theta) = rho`` through them (``theta_rad`` in (-pi, pi], the
    normal pointing to the bright side; ``rho`` [px] may be negative), ``sites`` (sites used
    by the fit); per site: ``windows``, ``site_points`` (N,2) (the edge points c+, NaN where
    none), ``inliers`` (N,), ``residuals_px`` (N,); the fit's robust ``scale_px``. Lost
    (``ok=False``): ``reason`` says why, and ends, rho and theta are NaN."""

    ok: bool
    reason: str
    ends: np.ndarray
    rho: float
    theta_rad: float
    sites: int
    windows: tuple[SiteResult, ...]
    site_points: np.ndarray
    inliers: np.ndarray
    residuals_px: np.ndarray
    scale_px: float

    @property
    def centre(self) -> np.ndarray:
        return self.ends.mean(axis=0)


def _grey(image) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 2:
        raise ValueError(f"the edge tracker takes a grey image (2D), got shape {img.shape}")
    if not np.issubdtype(img.dtype, np.number) or np.issubdtype(img.dtype, np.complexfloating):
        raise ValueError(f"the edge tracker takes a numeric image, got {img.dtype}")
    return np.ascontiguousarray(img)


class EdgeSegmentTracker:
    """An edge segment, tracked by oriented windows along it and a robust line fit (VI-A).

    ``ends = ((x1, y1), (x2, y2))`` [px]: a segment on (or within ``range_px`` of) the edge in
    ``image``, the first frame. The constructor places the windows and takes the edge's
    polarity from that image (the sign of the stronger response); :meth:`update` on the
    first image locks on. ValueError: a bad segment, a window outside the first image."""

    def __init__(self, image, ends, settings: EdgeSettings | None = None):
        self.settings = settings or EdgeSettings()
        img = _grey(image)
        e = np.asarray(ends, dtype=float).reshape(2, 2)
        if not np.all(np.isfinite(e)):
            raise ValueError(f"the segment's ends must be finite numbers, got {e.tolist()}")
        length = float(np.hypot(*(e[1] - e[0])))
        if length < 2.0:
            raise ValueError(f"the segment's ends are {length:.2g} px apart (at least 2 px)")
        self.window = self.settings.window()
        self.length_px = length
        self.centre = e.mean(axis=0)
        tx, ty = (e[1] - e[0]) / length
        self.theta_rad = math.atan2(-tx, ty)  # t(theta) = (-sin, cos) along end 0 -> end 1
        self._order = 1.0  # end 1 - end 0 = order * length * t(theta)
        n = self.settings.sites or max(1, round(length / self.settings.window_length_px))
        self.n_sites = int(n)
        h, w = img.shape
        for i, c in enumerate(self.site_centres()):
            if not self.window.fits_inside(img.shape, c, self.theta_rad):
                rows, cols = self.window.shape
                raise ValueError(
                    f"window {i} at ({c[0]:.1f}, {c[1]:.1f}) does not fit inside the {w}x{h} "
                    f"image (a {rows}x{cols} px window across the edge: keep the segment "
                    f"{(cols + 1) // 2} px from the border)"
                )
        if self._dark_side_ahead(img):
            self.theta_rad = math.remainder(self.theta_rad + math.pi, 2 * math.pi)
            self._order = -1.0

    def _dark_side_ahead(self, img: np.ndarray) -> bool:
        """Whether the image is darker ahead of the normal than behind it along the segment:
        the stronger of the rising and falling responses, summed over the sites."""
        rising = falling = 0.0
        for c in self.site_centres():
            s0 = self.window.fast_curves(self.window.acquire(img, c, self.theta_rad))[1]
            rising += float(s0.max())
            falling += float(-s0.min())
        return falling > rising

    @property
    def direction(self) -> np.ndarray:
        """The unit vector from end 0 to end 1 (along the edge)."""
        return self._order * np.array([-math.sin(self.theta_rad), math.cos(self.theta_rad)])

    @property
    def ends(self) -> np.ndarray:
        """The segment's ends (2,2) [px], in the order given at the start."""
        half = 0.5 * self.length_px * self.direction
        return np.array([self.centre - half, self.centre + half])

    def site_centres(self) -> np.ndarray:
        """The windows' centres (N,2) [px]: N points evenly spaced along the segment, each at
        the middle of its 1/N of it, from end 0 to end 1."""
        p, q = self.ends
        f = (np.arange(self.n_sites) + 0.5) / self.n_sites
        return p + f[:, None] * (q - p)

    def update(self, image) -> SegmentResult:
        """Track the segment into ``image`` (the next frame; the first image to lock on)."""
        img = _grey(image)
        s = self.settings
        sites = []
        for i, c in enumerate(self.site_centres()):
            centre, theta = c, self.theta_rad
            for _ in range(s.iterations):
                fit = self.window.locate(img, centre, theta)
                if not fit.ok:
                    break
                centre, theta = fit.centre, fit.theta_rad
            if not fit.ok:
                reason = f"window {i}: {fit.reason}"
            elif fit.contrast < s.min_contrast:
                reason = (f"window {i}'s edge response {fit.contrast:.1f} is below "
                          f"{s.min_contrast:g} grey levels")  # fmt: skip
            else:
                reason = ""
            sites.append((i, c, self.theta_rad, fit, reason))
        need = min(s.min_sites, self.n_sites)
        found = [site for site in sites if not site[4]]
        if len(found) < need:
            why = "; ".join(site[4] for site in sites if site[4])
            return self._lost(sites, None, f"{len(found)} of {self.n_sites} windows found the "
                              f"edge ({need} needed): {why}")  # fmt: skip
        points = np.array([site[3].centre for site in found])
        if len(found) == 1:
            fit1 = found[0][3]
            theta = fit1.theta_rad
            rho = points[0, 0] * math.cos(theta) + points[0, 1] * math.sin(theta)
            line = LineFit(rho, theta, np.ones(1), np.ones(1, bool), np.zeros(1), 0.0, 0, s.fit)
        else:
            line = robust_line_fit(points, s.fit, theta_hint=self.theta_rad)
        if line.used < need:
            return self._lost(sites, line, f"the {line.loss.label} fit kept {line.used} of "
                              f"{len(found)} sites ({need} needed)")  # fmt: skip
        self.theta_rad = math.remainder(line.theta, 2 * math.pi)
        nx, ny = _normal(self.theta_rad)
        off = self.centre[0] * nx + self.centre[1] * ny - line.rho
        self.centre = self.centre - off * np.array([nx, ny])
        return self._result(sites, line, True, "")

    def _lost(self, sites, line, reason: str) -> SegmentResult:
        return self._result(sites, line, False, reason)

    def _result(self, sites, line: LineFit | None, ok: bool, reason: str) -> SegmentResult:
        n = len(sites)
        points = np.full((n, 2), np.nan)
        inliers = np.zeros(n, bool)
        residuals = np.full(n, np.nan)
        weights = np.zeros(n)
        j = 0
        for i, _, _, fit, why in sites:
            if not why:
                points[i] = fit.centre
                if line is not None:
                    inliers[i] = bool(line.inliers[j])
                    residuals[i] = float(line.residuals[j])
                    weights[i] = float(line.weights[j])
                j += 1
        windows = tuple(
            SiteResult(i, np.asarray(c, dtype=float), theta, self.window.shape, fit, not why,
                       bool(inliers[i]), float(weights[i]), float(residuals[i]),
                       why or ("" if inliers[i] or line is None else "rejected by the fit"))
            for i, c, theta, fit, why in sites
        )  # fmt: skip
        used = int(inliers.sum())
        if ok:
            ends, theta = self.ends, self.theta_rad
            nx, ny = _normal(theta)
            rho = float(self.centre[0] * nx + self.centre[1] * ny)
        else:
            ends, rho, theta = np.full((2, 2), np.nan), math.nan, math.nan
        scale = float(line.scale_px) if line is not None else math.nan
        return SegmentResult(ok, reason, ends, rho, theta, used, windows, points, inliers,
                             residuals, scale)  # fmt: skip

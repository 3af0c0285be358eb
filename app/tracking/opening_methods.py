"""VI-D's four ways to track the image of a circular opening, side by side on the same frames.

1. **threshold + moments** (:class:`Moments`): the dark region's first and second moments
   (:mod:`app.tracking.blobs`): "if the contrast between the interior of the opening and the
   area around it is high";
2. **SSD with brightness and contrast** (:class:`NormalisedSsd`): an affine window (scale and
   aspect ratio, as VI-D asks) fitted by Gauss-Newton to the first image's window after ZNCC
   normalisation (``I' = a I + b`` undone): "if the ambient illumination changes greatly";
3. **SSD on the first image** (:class:`FirstImageSsd`): a translation window matched to the
   window the student *selected* in the first image, without normalisation: it follows the
   patch's correlation, not the opening's centre;
4. **edges + ellipse fit** (:class:`EdgesEllipse`): short oriented edge windows (VI-A) across
   the ellipse's boundary at ``sites`` points, a direct least-squares ellipse through the edge
   points (:func:`~app.tracking.blobs.fit_ellipse`) with the sites farther than ``reject_px``
   from it dropped and the fit repeated, and the windows re-placed "using the geometry of the
   ellipse": "if the contrast and background are changing".

Each method's :meth:`update` gives a :class:`Estimate`: the opening's centre as the method
sees it (x, y) [px], whether it still has it, why not, and what to draw.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.core.choice import Choice
from app.tracking.blobs import DotSettings, DotTracker, Ellipse, fit_ellipse
from app.tracking.edges import EdgeWindow
from app.tracking.ssd import SsdSettings, SsdTracker

__all__ = [
    "EdgesEllipse",
    "Estimate",
    "FirstImageSsd",
    "Method",
    "Moments",
    "NormalisedSsd",
    "make_methods",
]


class Method(Choice):
    """VI-D's four candidate algorithms."""

    MOMENTS = "moments", "1. threshold + moments"
    SSD_NORMALISED = "ssd-normalised", "2. SSD with brightness and contrast"
    SSD_FIRST = "ssd-first-image", "3. SSD on the first image"
    EDGES_ELLIPSE = "edges-ellipse", "4. edges + ellipse fit"


@dataclass
class Estimate:
    """One method's answer on one frame: ``centre`` [px] (NaN when lost), ``ok``, ``reason``;
    ``outline`` (M,2) [px] what it believes the opening's (or its window's) outline is;
    ``sites`` (K,2) and ``inliers`` (K,) the edge points of method 4."""

    centre: np.ndarray
    ok: bool
    reason: str = ""
    outline: np.ndarray | None = None
    sites: np.ndarray | None = None
    inliers: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


def _lost(reason: str) -> Estimate:
    return Estimate(np.full(2, np.nan), False, reason)


def _rect_outline(centre, linear, shape) -> np.ndarray:
    """The corners (5,2) [px] of a window (closed), as acquired: ``c + A x``."""
    h, w = shape
    u, v = (w - 1) / 2.0, (h - 1) / 2.0
    corners = np.array([[-u, -v], [u, -v], [u, v], [-u, v], [-u, -v]])
    return np.asarray(centre) + corners @ np.asarray(linear).T


class Moments:
    """Method 1: the dark region's centroid in a square window on its last position."""

    def __init__(self, image: np.ndarray, start: Ellipse, window_px: int):
        self.settings = DotSettings(window_px=window_px, min_contrast=8.0)
        self.tracker = DotTracker(image, [start.centre], self.settings)

    def update(self, image: np.ndarray, predicted=None) -> Estimate:
        """The dark region in the window centred on ``predicted`` (default: its last centre)."""
        r = self.tracker.update(image, None if predicted is None else [predicted])
        x, y, w, h = r.windows[0]
        box = np.array([[x, y], [x + w - 1, y], [x + w - 1, y + h - 1], [x, y + h - 1], [x, y]])
        if not r.ok:
            est = _lost(r.reason)
            est.outline = box.astype(float)
            return est
        e = r.ellipses[0]
        return Estimate(r.centres[0], True, outline=e.boundary(64) if e else None,
                        extra={"window": box.astype(float)})  # fmt: skip


class _Ssd:
    """Methods 2 and 3: an SSD window and the centre it reports."""

    def __init__(self, image: np.ndarray, rect, settings: SsdSettings):
        self.shape = (int(rect[3]), int(rect[2]))
        self.tracker = SsdTracker(image, rect, settings)

    def update(self, image: np.ndarray) -> Estimate:
        r = self.tracker.update(image)
        outline = (
            _rect_outline(r.centre, r.linear, self.shape) if np.all(np.isfinite(r.centre)) else None
        )
        if not r.ok:
            est = _lost(r.reason)
            est.outline = outline
            return est
        return Estimate(np.asarray(r.centre, float), True, outline=outline,
                        extra={"residual": float(r.residual)})  # fmt: skip


class NormalisedSsd(_Ssd):
    """Method 2: an affine window centred on the opening, ZNCC-normalised (VI-B, VI-D)."""

    def __init__(self, image: np.ndarray, start: Ellipse, half_px: int):
        side = 2 * half_px + 1
        x, y = start.centre - half_px
        settings = SsdSettings(model="affine", normalise="zncc", max_residual=0.6)
        super().__init__(image, (x, y, side, side), settings)


class FirstImageSsd(_Ssd):
    """Method 3: the window the student selected (``offset_px`` off the opening's centre), a
    translation, no normalisation: the centre it reports is its window's."""

    def __init__(self, image: np.ndarray, start: Ellipse, half_px: int, offset_px):
        side = 2 * half_px + 1
        x, y = start.centre + np.asarray(offset_px, float) - half_px
        settings = SsdSettings(model="translation", normalise="none", max_residual=0.6)
        super().__init__(image, (x, y, side, side), settings)


class EdgesEllipse:
    """Method 4: ``sites`` short edge windows across the boundary, an ellipse through their
    edge points, sites beyond ``reject_px`` of it dropped and the fit repeated."""

    def __init__(self, image: np.ndarray, start: Ellipse, sites: int = 16,
                 reject_px: float = 1.5, min_sites: int = 8):  # fmt: skip
        self.window = EdgeWindow(length_px=9, mask_size_px=7, range_px=6, alpha_deg=15.0)
        self.angles = np.linspace(0.0, 2.0 * np.pi, sites, endpoint=False)
        self.reject_px = reject_px
        self.min_sites = min_sites
        self.ellipse = start
        first = self.update(image)
        if not first.ok:
            raise ValueError(f"edges + ellipse: in the first image, {first.reason}")

    def _sites(self) -> tuple[np.ndarray, np.ndarray]:
        """Points on the current ellipse at the sites' angles and the outward normals' angles
        (dark inside, bright outside: the edge windows' normal points outward)."""
        e = self.ellipse
        c, s = np.cos(e.phi), np.sin(e.phi)
        R = np.array([[c, -s], [s, c]])
        local = np.column_stack([e.a * np.cos(self.angles), e.b * np.sin(self.angles)])
        normals = np.column_stack([np.cos(self.angles) / e.a, np.sin(self.angles) / e.b])
        points = e.centre + local @ R.T
        n = normals @ R.T
        return points, np.arctan2(n[:, 1], n[:, 0])

    def update(self, image: np.ndarray) -> Estimate:
        img = np.asarray(image, dtype=float)
        points, thetas = self._sites()
        found, edge_points = [], []
        for p, theta in zip(points, thetas, strict=True):
            fit = self.window.locate(img, p, float(theta))
            if fit.ok and fit.contrast > 5.0:
                found.append(True)
                edge_points.append(fit.centre)
            else:
                found.append(False)
                edge_points.append(np.full(2, np.nan))
        edge_points = np.array(edge_points)
        measured = np.array(found)
        if measured.sum() < self.min_sites:
            return _lost(f"only {int(measured.sum())} of {len(points)} edge windows found the "
                         f"boundary (need {self.min_sites})")  # fmt: skip
        inliers = measured.copy()
        ellipse = None
        for _ in range(3):  # fit, drop the sites far from it, fit again
            ellipse = fit_ellipse(edge_points[inliers])
            if ellipse is None:
                return _lost("the edge points fit no ellipse")
            distance = _distance_to(ellipse, edge_points)
            keep = measured & (distance < self.reject_px)
            if keep.sum() < self.min_sites:
                return _lost(f"only {int(keep.sum())} edge points lie within "
                             f"{self.reject_px:g} px of the ellipse through them")  # fmt: skip
            if np.array_equal(keep, inliers):
                break
            inliers = keep
        self.ellipse = ellipse
        return Estimate(ellipse.centre.copy(), True, outline=ellipse.boundary(64),
                        sites=edge_points, inliers=inliers)  # fmt: skip


def _distance_to(ellipse: Ellipse, points: np.ndarray) -> np.ndarray:
    """An approximate distance [px] of each point to the ellipse (first order: the algebraic
    residual over its gradient's norm; exact on the ellipse, good to a few % near it)."""
    c, s = np.cos(ellipse.phi), np.sin(ellipse.phi)
    d = np.asarray(points, float) - ellipse.centre
    u, v = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    f = (u / ellipse.a) ** 2 + (v / ellipse.b) ** 2 - 1.0
    g = 2.0 * np.hypot(u / ellipse.a**2, v / ellipse.b**2)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.abs(f) / g
    return np.where(np.isfinite(out), out, np.inf)


def make_methods(image: np.ndarray, start: Ellipse, selection_offset_px=(6.0, -5.0)) -> dict:
    """The four methods started on the first ``image`` with the opening at ``start``: a
    dict :class:`Method` -> tracker, or -> the sentence saying why it could not start."""
    half = int(np.ceil(1.35 * start.a))
    makers = {
        Method.MOMENTS: lambda: Moments(image, start, 2 * half + 1),
        Method.SSD_NORMALISED: lambda: NormalisedSsd(image, start, half),
        Method.SSD_FIRST: lambda: FirstImageSsd(image, start, half, selection_offset_px),
        Method.EDGES_ELLIPSE: lambda: EdgesEllipse(image, start),
    }
    out = {}
    for method, make in makers.items():
        try:
            out[method] = make()
        except ValueError as err:
            out[method] = str(err)
    return out

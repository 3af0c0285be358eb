"""Images of the feature target of Section II-D, and the measured features drawn over them.

Rendering is ray casting, not texture mapping: for each pixel, ``S x S`` sample points (``S`` =
``supersample``, on a regular grid inside the pixel) are traced back through ``H^-1`` to the
target plane and tested against the exact shapes (discs and convex polygons of
:class:`~app.core.feature_params.FeatureTarget`). A pixel's colour is white mixed with the ink of
the
shape by the fraction of its samples that hit it, then rounded to 8 bits. So the image has no
texture blur and no polygonal circles: its only errors are the coverage quantisation (steps of
``1 / S^2`` of a pixel) and the 8-bit rounding, bounded by :func:`edge_bound_px`. Pixel
coordinates as in :mod:`app.core.feature_params` (the top-left pixel's centre at (0, 0)); colours
BGR.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.core.camera import Intrinsics
from app.core.feature_params import (
    Features,
    FeatureTarget,
    circle_conic,
    ellipse_from_moments,
    homography,
    project_plane_points,
)
from app.imaging.marks import draw_message

__all__ = ["FeatureRenderer", "draw_overlay", "edge_bound_px"]

MEASURED = (20, 20, 20)  # black: what OpenCV measured
PROJECTED = (255, 255, 255)  # white: the image of the circle's centre (geometry)
SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
CIRCLE_SAMPLES = 64  # points of a disc's outline used to bound its image


def edge_bound_px(supersample: int, target: FeatureTarget | None = None) -> float:
    """How far [px] this rendering can misplace a straight edge within one pixel.

    Each of the ``S x S`` sample cells of a pixel misjudges at most half its area
    (``1 / (2 S^2)``), and an edge crosses at most ``sqrt(2) S`` cells per pixel of its
    length: ``1 / (sqrt(2) S)`` (0.71 px without supersampling, 0.18 px for S = 4). The 8-bit
    rounding of the colours adds ``sqrt(3) / 2 / |W - c|`` (under 0.005 px for these inks).
    """
    target = target or FeatureTarget()
    contrast = min(np.linalg.norm(np.subtract(target.white, c)) for c in target.inks.values())
    return 1.0 / (np.sqrt(2.0) * supersample) + np.sqrt(3.0) / 2.0 / contrast


def _offsets(supersample: int) -> np.ndarray:
    """Sample offsets within a pixel, ``(i + 1/2) / S - 1/2`` for i = 0..S-1 [px]."""
    return (np.arange(supersample) + 0.5) / supersample - 0.5


@dataclass(frozen=True)
class _Shape:
    """A shape on the target plane as inequalities on homogeneous plane points (X, Y, W).

    Inside a convex polygon: ``L (X, Y, W) >= 0`` for each of its edge lines L (rows of
    ``lines``); inside a disc: ``(X, Y, W) Q (X, Y, W)^T <= 0`` with its conic Q. A sample ray
    of pixel x meets the plane at ``(X, Y, W) = H^-1 x``, in front of the camera if W > 0.
    """

    ink: str
    outline: np.ndarray  # (N,2) [m] plane points whose images bound the shape's image
    lines: np.ndarray | None = None  # (M,3)
    conic: np.ndarray | None = None  # (3,3)


def _polygon_shape(ink: str, vertices: np.ndarray) -> _Shape:
    v = np.asarray(vertices, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    sign = 1.0 if area2 > 0 else -1.0
    # Edge from v0 along e: inside where sign * (ex (Y - y0 W) - ey (X - x0 W)) >= 0.
    lines = sign * np.column_stack([-e[:, 1], e[:, 0], e[:, 1] * v[:, 0] - e[:, 0] * v[:, 1]])
    return _Shape(ink, v, lines=lines)


def _disc_shape(ink: str, centre: np.ndarray, radius: float) -> _Shape:
    t = np.linspace(0.0, 2.0 * np.pi, CIRCLE_SAMPLES, endpoint=False)
    outline = centre + radius * np.column_stack([np.cos(t), np.sin(t)])
    return _Shape(ink, outline, conic=circle_conic(centre, radius))


def _inside(shape: _Shape, G: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Which samples (xs, ys) hit the shape; ``G`` maps their homogeneous pixel coordinates to
    plane points. ``xs``, ``ys`` broadcast (a row and a column make a grid); float32 inside.
    """
    xs, ys = xs.astype(np.float32), ys.astype(np.float32)

    def linear(row):  # row . (x, y, 1), scaled to pixels
        a, b, c = (np.float32(v) for v in row / (np.hypot(row[0], row[1]) or 1.0))
        return a * xs + (b * ys + c)

    hit = linear(G[2]) > 0
    if shape.lines is not None:
        for L in shape.lines:
            hit &= linear(L @ G) >= 0
    if shape.conic is not None:
        C = G.T @ shape.conic @ G
        C = (C / np.abs(C).max()).astype(np.float32)
        value = xs * (C[0, 0] * xs + (2 * C[0, 1] * ys + 2 * C[0, 2]))
        hit &= value + (C[1, 1] * ys * ys + 2 * C[1, 2] * ys + C[2, 2]) <= 0
    return hit


def _coverage_box(H_inv: np.ndarray, box, S: int, shape: _Shape) -> np.ndarray:
    """Coverage (h, w) of the pixels of ``box`` (x0, y0, x1, y1): the fraction of their
    ``S x S`` samples whose rays hit the shape. Coordinates are local to the box (precision).
    """
    x0, y0, x1, y1 = box
    G = H_inv @ np.array([[1.0, 0.0, x0], [0.0, 1.0, y0], [0.0, 0.0, 1.0]])
    o = _offsets(S)
    xs = (np.arange(x1 - x0)[:, None] + o).reshape(1, -1)
    ys = (np.arange(y1 - y0)[:, None] + o).reshape(-1, 1)
    hit = _inside(shape, G, xs, ys).astype(np.float32)
    if S == 1:
        return hit
    return cv2.resize(hit, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)  # S x S means


def _coverage_at(H_inv: np.ndarray, xs: np.ndarray, ys: np.ndarray, S: int, shape: _Shape):
    """Coverage (N,) of the pixels (xs, ys) (N,), as :func:`_coverage_box`."""
    o = _offsets(S)
    px = xs[:, None, None] + o[None, None, :]  # (N,1,S): along x
    py = ys[:, None, None] + o[None, :, None]  # (N,S,1): along y
    return _inside(shape, H_inv, px, py).reshape(len(xs), -1).mean(axis=1)


class FeatureRenderer:
    """Renders :class:`~app.core.feature_params.FeatureTarget` seen by a camera (true
    intrinsics)."""

    def __init__(self, target: FeatureTarget, intrinsics: Intrinsics):
        self.target = target
        self.intrinsics = intrinsics
        self._shapes = [_disc_shape(name, c, r) for name, (c, r) in target.discs().items()]
        self._shapes += [_polygon_shape(name, v) for name, v in target.polygons().items()]
        self._plate = _polygon_shape("plate", target.plate())

    def render(
        self,
        T_cam_target: np.ndarray,
        supersample: int = 4,
        noise: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The BGR image (h, w, 3) uint8 of the target at ``T_cam_target``.

        ``noise`` is the std of Gaussian intensity noise [grey levels], drawn from ``rng``.
        """
        H = homography(T_cam_target, self.intrinsics.K)
        return self.render_homography(H, self.intrinsics.resolution_px, supersample, noise, rng)

    def texture(self, size_px: int = 512, supersample: int = 2) -> np.ndarray:
        """The plate seen head-on, RGB (size, size, 3), columns along +X and rows along +Y,
        with a grey outline so that the white plate stands out in a 3D view.
        """
        k = size_px / self.target.plate_side_m  # [px/m]
        c = size_px / 2.0 - 0.5  # the plate's centre in pixels (pixel centres at integers)
        H = np.array([[k, 0.0, c], [0.0, k, c], [0.0, 0.0, 1.0]])
        image = self.render_homography(H, (size_px, size_px), supersample)
        cv2.rectangle(image, (1, 1), (size_px - 2, size_px - 2), (150, 150, 150), 3)
        return np.ascontiguousarray(image[:, :, ::-1])

    def render_homography(
        self,
        H: np.ndarray,
        size_px: tuple[int, int],
        supersample: int = 4,
        noise: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The BGR image (h, w, 3) uint8 of the target plane under ``H`` (plane [m] -> px)."""
        if supersample < 1:
            raise ValueError(f"supersample must be at least 1, got {supersample}")
        w, h = (int(v) for v in size_px)
        wall = np.array(self.target.wall, np.float32)
        white = np.array(self.target.white, np.float32)
        image = np.empty((h, w, 3), np.uint8)
        image[:] = self.target.wall
        try:
            H_inv = np.linalg.inv(H)
        except np.linalg.LinAlgError:
            return self._noisy(image, noise, rng)
        # The plate: one sample per pixel, then S x S samples along its outline.
        plate = _coverage_box(H_inv, (0, 0, w, h), 1, self._plate) > 0
        image[plate] = self.target.white
        if supersample > 1:
            hit = plate.astype(np.uint8)
            kernel = np.ones((3, 3), np.uint8)
            yy, xx = np.nonzero(cv2.dilate(hit, kernel) != cv2.erode(hit, kernel))
            if len(xx):
                cover = _coverage_at(H_inv, xx, yy, supersample, self._plate)[:, None]
                image[yy, xx] = np.round(wall + cover * (white - wall)).astype(np.uint8)
        for shape in self._shapes:
            box = self._box(H, shape.outline, w, h)
            if box is None:
                continue
            x0, y0, x1, y1 = box
            cover = _coverage_box(H_inv, box, supersample, shape)[:, :, None]
            ink = np.array(self.target.inks[shape.ink], np.float32)
            window = image[y0:y1, x0:x1].astype(np.float32)
            image[y0:y1, x0:x1] = np.round(window + cover * (ink - window)).astype(np.uint8)
        return self._noisy(image, noise, rng)

    @staticmethod
    def _noisy(image: np.ndarray, noise: float, rng) -> np.ndarray:
        if not noise > 0:
            return image
        rng = rng or np.random.default_rng()
        noisy = rng.standard_normal(image.shape, dtype=np.float32)
        noisy *= np.float32(noise)
        noisy += image
        np.clip(noisy, 0, 255, out=noisy)
        return np.rint(noisy).astype(np.uint8)

    @staticmethod
    def _box(H, outline, w, h) -> tuple[int, int, int, int] | None:
        """Pixels that may see a shape with this outline (x0, y0, x1, y1), or None."""
        xy, depth = project_plane_points(H, outline)
        if not np.all(depth > 0):  # the shape crosses the camera's plane: its image is unbounded
            return 0, 0, w, h
        lo = np.floor(xy.min(axis=0)) - 2
        hi = np.ceil(xy.max(axis=0)) + 3
        x0, y0 = int(max(lo[0], 0)), int(max(lo[1], 0))
        x1, y1 = int(min(hi[0], w)), int(min(hi[1], h))
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1


# --- overlays ---------------------------------------------------------------------------------


def _pt(p) -> tuple[int, int]:
    return int(round(p[0] * SUB)), int(round(p[1] * SUB))


def _finite(*values) -> bool:
    return all(v is not None and np.all(np.isfinite(v)) and np.all(np.abs(v) < 1e5) for v in values)


def _cross(image, p, color, size=6.0, diagonal=False, thickness=1) -> None:
    d = np.array([[1, 1], [1, -1]]) if diagonal else np.array([[1, 0], [0, 1]])
    for v in d * size:
        cv2.line(image, _pt(p - v), _pt(p + v), color, thickness, cv2.LINE_AA, SHIFT)


def _label(image, text, p, offset=(8, -8)) -> None:
    x, y = int(p[0] + offset[0]), int(p[1] + offset[1])
    cv2.putText(image, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, MEASURED, 1, cv2.LINE_AA)


def _clip_line(line, w: int, h: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of an image line inside the image (two points), or None."""
    n = line.normal
    d = np.array([-n[1], n[0]])
    p0 = n * line.rho
    ok, a, b = cv2.clipLine((0, 0, w, h), _int(p0 - 4000 * d), _int(p0 + 4000 * d))
    return (np.array(a, float), np.array(b, float)) if ok else None


def _int(p) -> tuple[int, int]:
    return int(round(p[0])), int(round(p[1]))


def draw_overlay(
    image_bgr: np.ndarray, measured: Features, analytic: Features, message: str = ""
) -> np.ndarray:
    """A copy of the image with the measured features drawn over it (black): the segment
    P1-P2, the polygon's centroid with the axes of its equivalent ellipse, the fitted ellipse
    and its centre, the line; and the image of the circle's centre from geometry (white x).
    An inset magnifies the ellipse's centre (:data:`INSET_ZOOM` times) to show the two apart.
    """
    out = image_bgr.copy()
    h, w = out.shape[:2]
    m = measured
    if _finite(m.p1, m.p2):
        cv2.line(out, _pt(m.p1), _pt(m.p2), MEASURED, 1, cv2.LINE_AA, SHIFT)
    for name in ("p1", "p2"):
        p = getattr(m, name)
        if _finite(p):
            cv2.circle(out, _pt(p), 3 * SUB, MEASURED, 1, cv2.LINE_AA, SHIFT)
            _label(out, name.upper(), p)
    if _finite(m.centroid, m.moments):
        e = ellipse_from_moments(m.centroid, m.moments)
        for length, angle in ((e.a, e.phi), (e.b, e.phi + np.pi / 2)):
            v = length * np.array([np.cos(angle), np.sin(angle)])
            cv2.line(out, _pt(e.centre - v), _pt(e.centre + v), MEASURED, 1, cv2.LINE_AA, SHIFT)
        _label(out, "A", m.centroid, (6, 16))
    if m.line is not None and (seg := _clip_line(m.line, w, h)) is not None:
        cv2.line(out, _pt(seg[0]), _pt(seg[1]), MEASURED, 1, cv2.LINE_AA, SHIFT)
        if _finite(analytic.line_ends):
            _label(out, "line", analytic.line_ends[1], (6, 14))
    ellipse = m.ellipse if m.ellipse is not None and _finite(m.ellipse.centre) else None
    if ellipse is not None:
        box = ((float(ellipse.centre[0]), float(ellipse.centre[1])),
               (2 * ellipse.a, 2 * ellipse.b), float(np.degrees(ellipse.phi)))  # fmt: skip
        cv2.ellipse(out, box, MEASURED, 1, cv2.LINE_AA)
        _label(out, "ellipse", ellipse.centre, (8, 18))
    marks = []  # (point, colour, diagonal): the ellipse's centre and the image of the centre
    if ellipse is not None:
        marks.append((ellipse.centre, MEASURED, False))
    if _finite(analytic.circle_centre_image):
        marks.append((analytic.circle_centre_image, PROJECTED, True))
    for p, colour, diagonal in marks:
        _cross(out, p, colour, 4.0, diagonal, thickness=2 if diagonal else 1)
    if ellipse is not None:
        _inset(out, image_bgr, ellipse.centre, marks)
    if message:
        draw_message(out, message)
    return out


INSET_ZOOM = 6  # magnification of the inset
INSET_HALF_PX = 10  # the inset shows (2 INSET_HALF_PX + 1)^2 image pixels


def _inset(out, image_bgr, centre, marks) -> None:
    """Paste a magnified view of the raw image around ``centre`` in the farthest corner."""
    h, w = out.shape[:2]
    r, z = INSET_HALF_PX, INSET_ZOOM
    cx, cy = int(round(centre[0])), int(round(centre[1]))
    if not (r <= cx < w - r and r <= cy < h - r):
        return
    crop = image_bgr[cy - r : cy + r + 1, cx - r : cx + r + 1]
    big = cv2.resize(crop, None, fx=z, fy=z, interpolation=cv2.INTER_NEAREST)
    for p, colour, diagonal in marks:  # pixel x becomes pixels z x .. z x + z - 1
        q = (np.asarray(p) - (cx - r, cy - r)) * z + (z - 1) / 2.0
        _cross(big, q, colour, 2.5 * z, diagonal, thickness=2)
    cv2.putText(big, f"x{z}", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, MEASURED, 1, cv2.LINE_AA)
    cv2.rectangle(big, (0, 0), (big.shape[1] - 1, big.shape[0] - 1), MEASURED, 1)
    side = big.shape[0]
    corners = [(4, 4), (w - side - 4, 4), (4, h - side - 4), (w - side - 4, h - side - 4)]
    x0, y0 = max(corners, key=lambda c: np.hypot(c[0] + side / 2 - cx, c[1] + side / 2 - cy))
    out[y0 : y0 + side, x0 : x0 + side] = big

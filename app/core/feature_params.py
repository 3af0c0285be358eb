"""Image feature parameters of a planar target (tutorial Section II-D, eq 19).

A feature parameter is any real number computed from image features; stacked, they make the
feature vector ``f`` and the map ``F: T -> F`` (19) from the target's pose to ``f``. Here the
same parameters are computed two ways, so that they can be compared:

* **from geometry** (:func:`project_features`): the exact perspective image of the known
  shapes on the target plane, through the plane's homography ``H = K [r1 r2 t]`` (16);
* **from an image** (:func:`measure_features`): OpenCV on a rendered image (``cv2.moments``,
  ``cv2.connectedComponentsWithStats``, ``cv2.fitEllipse`` on sub-pixel edge points,
  ``cv2.Canny`` + ``cv2.HoughLines``).

Conventions, stated once here:

* **Coordinates.** Every function works in the 2D coordinates that ``H`` maps to: pixels for
  ``H = K [r1 r2 t]`` (x right, y down, the centre of the top-left pixel at (0, 0), as
  OpenCV), image-plane metres ``(u, v)`` for ``H = diag(lambda, lambda, 1) [r1 r2 t]``
  (origin at the principal point, as eq 16). :func:`homography` makes either. Measurements
  are in pixels.
* **Angles** [rad] are measured from +x toward +y (clockwise on the screen, since y points
  down). Directed angles (the line from P1 to P2) lie in (-pi, pi]; undirected ones (an
  ellipse's major axis, a line's normal) in [0, pi).
* **Lines** are in normal form ``x cos(theta) + y sin(theta) = rho``, ``theta`` in [0, pi),
  ``rho`` signed, measured from the origin of the coordinates (OpenCV's ``HoughLines``).
* **Ellipses**: centre, semi-axes ``a >= b``, orientation ``phi`` of the major axis.
* **Moments** of a region: area ``m00``, centroid, and the central second moments normalised
  by the area, ``mu20 = m20 / m00 - xc^2`` etc. [px^2] (the region's covariance).

The target plane is the z = 0 plane of the target frame, X to the right and Y down (as the
texture of :mod:`app.imaging.render_features`), in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = [
    "FEATURE_NAMES",
    "Ellipse",
    "FeatureTarget",
    "Features",
    "Line",
    "angle_difference",
    "central_moments",
    "circle_conic",
    "conic_image",
    "discrepancies",
    "ellipse_from_conic",
    "ellipse_from_fit",
    "ellipse_from_moments",
    "find_shapes",
    "homography",
    "measure_features",
    "method_biases",
    "polygon_moments",
    "project_features",
    "project_plane_points",
    "tolerances",
]

# Names of the entries of the feature vector f, in order (see Features.vector).
FEATURE_NAMES = (
    "x1", "y1", "x2", "y2", "d12", "alpha12", "area", "xc", "yc", "mu20", "mu11", "mu02",
    "xe", "ye", "a", "b", "phi", "rho", "theta",
)  # fmt: skip

MIN_DEPTH = 1e-6  # [m] a plane point with a smaller depth is behind the camera


# --- the target ------------------------------------------------------------------------


@dataclass(frozen=True)
class FeatureTarget:
    """The shapes on the target plane [m] and the inks they are printed in (BGR, 0-255).

    A white square plate carries a convex polygon, two dots (the marked points P1, P2), a
    circle and a bar whose centre line is "the line". The shapes do not touch: an image
    pixel mixes white with at most one ink, which is what :func:`find_shapes` relies on.
    """

    plate_side_m: float = 0.30
    polygon_m: tuple[tuple[float, float], ...] = (
        (-0.125, 0.030), (-0.035, 0.020), (-0.015, 0.085), (-0.060, 0.125), (-0.120, 0.105),
    )  # fmt: skip
    p1_m: tuple[float, float] = (-0.110, -0.105)
    p2_m: tuple[float, float] = (-0.030, -0.060)
    dot_radius_m: float = 0.006
    circle_centre_m: tuple[float, float] = (0.065, -0.065)
    circle_radius_m: float = 0.045
    line_start_m: tuple[float, float] = (0.020, 0.035)
    line_end_m: tuple[float, float] = (0.125, 0.115)
    line_width_m: float = 0.007
    white: tuple[int, int, int] = (255, 255, 255)
    wall: tuple[int, int, int] = (70, 64, 58)  # behind the plate
    inks: dict[str, tuple[int, int, int]] = field(
        default_factory=lambda: {
            "polygon": (225, 150, 70),  # blue
            "p1": (170, 40, 170),  # purple
            "p2": (30, 140, 245),  # orange
            "circle": (80, 80, 225),  # red
            "line": (80, 170, 60),  # green
        }
    )

    def polygon(self) -> np.ndarray:
        """The polygon's vertices (M,2) [m]."""
        return np.array(self.polygon_m, dtype=float)

    def bar(self) -> np.ndarray:
        """The 4 corners (4,2) [m] of the bar around the line segment, in order."""
        a, b = np.array(self.line_start_m), np.array(self.line_end_m)
        d = (b - a) / np.linalg.norm(b - a)
        n = np.array([-d[1], d[0]]) * self.line_width_m / 2.0
        return np.array([a - n, b - n, b + n, a + n])

    def plate(self) -> np.ndarray:
        """The 4 corners (4,2) [m] of the plate."""
        h = self.plate_side_m / 2.0
        return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])

    def discs(self) -> dict[str, tuple[np.ndarray, float]]:
        """The round shapes: name -> (centre (2,) [m], radius [m])."""
        return {
            "p1": (np.array(self.p1_m), self.dot_radius_m),
            "p2": (np.array(self.p2_m), self.dot_radius_m),
            "circle": (np.array(self.circle_centre_m), self.circle_radius_m),
        }

    def polygons(self) -> dict[str, np.ndarray]:
        """The straight-edged shapes: name -> convex vertices (M,2) [m]."""
        return {"polygon": self.polygon(), "line": self.bar()}


# --- geometry of the plane's image -------------------------------------------------------


def homography(T_cam_target: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``H = K [r1 r2 t]``: target-plane points (X, Y, 1) [m] to image points, eq (16).

    ``K`` is the pixel camera matrix (pixels out) or ``diag(lambda, lambda, 1)`` (image-plane
    metres out). The third row of ``[r1 r2 t]`` is the depth of the plane point.
    """
    T = np.asarray(T_cam_target, dtype=float)
    return np.asarray(K, dtype=float) @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]])


def project_plane_points(H: np.ndarray, XY: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image points (N,2) of plane points ``XY`` (N,2), and their homogeneous ``w`` (N,).

    With ``H`` from :func:`homography` and ``K[2] = (0, 0, 1)``, ``w`` is the depth [m].
    """
    XY = np.asarray(XY, dtype=float).reshape(-1, 2)
    h = XY @ H[:, :2].T + H[:, 2]
    w = h[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return h[:, :2] / w[:, None], w


def polygon_moments(vertices: np.ndarray) -> np.ndarray:
    """Raw moments ``[m00, m10, m01, m20, m11, m02]`` of a simple polygon (Green's theorem).

    Vertices (M,2) in either order; the result is that of the filled region (``m00 > 0``).
    """
    x, y = np.asarray(vertices, dtype=float).T
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    c = x * y1 - x1 * y
    m = np.array(
        [
            c.sum() / 2.0,
            ((x + x1) * c).sum() / 6.0,
            ((y + y1) * c).sum() / 6.0,
            ((x * x + x * x1 + x1 * x1) * c).sum() / 12.0,
            ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * c).sum() / 24.0,
            ((y * y + y * y1 + y1 * y1) * c).sum() / 12.0,
        ]
    )
    return m if m[0] >= 0 else -m


def central_moments(raw: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """``(area, centroid (2,), [mu20, mu11, mu02] / area)`` from raw moments (see module)."""
    m00, m10, m01, m20, m11, m02 = (float(v) for v in raw)
    xc, yc = m10 / m00, m01 / m00
    mu = np.array([m20 / m00 - xc * xc, m11 / m00 - xc * yc, m02 / m00 - yc * yc])
    return m00, np.array([xc, yc]), mu


def circle_conic(centre: np.ndarray, radius: float) -> np.ndarray:
    """The 3x3 conic ``Q`` of a circle in its plane: ``(X, Y, 1) Q (X, Y, 1)^T = 0``."""
    cx, cy = (float(v) for v in centre)
    return np.array(
        [[1.0, 0.0, -cx], [0.0, 1.0, -cy], [-cx, -cy, cx * cx + cy * cy - radius * radius]]
    )


def conic_image(H: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The image ``C = H^-T Q H^-1`` of the plane conic ``Q`` under the homography ``H``."""
    H_inv = np.linalg.inv(H)
    C = H_inv.T @ Q @ H_inv
    return (C + C.T) / 2.0


@dataclass(frozen=True)
class Ellipse:
    """Centre (2,), semi-axes ``a >= b``, major-axis orientation ``phi`` [rad] in [0, pi)."""

    centre: np.ndarray
    a: float
    b: float
    phi: float

    def boundary(self, n: int = 180) -> np.ndarray:
        """``n`` points (n,2) on the ellipse."""
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        c, s = np.cos(self.phi), np.sin(self.phi)
        x, y = self.a * np.cos(t), self.b * np.sin(t)
        return self.centre + np.column_stack([c * x - s * y, s * x + c * y])

    def conic(self) -> np.ndarray:
        """The 3x3 conic of this ellipse (scaled so that its value is -1 at the centre)."""
        c, s = np.cos(self.phi), np.sin(self.phi)
        R = np.array([[c, -s], [s, c]])
        M = R @ np.diag([1.0 / self.a**2, 1.0 / self.b**2]) @ R.T
        g = -M @ self.centre
        out = np.empty((3, 3))
        out[:2, :2], out[:2, 2], out[2, :2] = M, g, g
        out[2, 2] = self.centre @ M @ self.centre - 1.0
        return out


def ellipse_from_conic(C: np.ndarray) -> Ellipse | None:
    """The ellipse of the conic ``C`` (3x3 symmetric); None for a hyperbola, parabola, point.

    Centre ``x0 = -M^-1 g`` with ``M = C[:2,:2]``, ``g = C[:2,2]``; then
    ``(x - x0)^T M (x - x0) = -f(x0)`` with ``f(x0) = C[2,2] + g . x0``, and the axes follow
    from the eigenvalues of ``M`` (the smaller one gives the major axis).
    """
    C = np.asarray(C, dtype=float)
    M, g = C[:2, :2], C[:2, 2]
    if np.linalg.det(M) <= 0.0 or not np.all(np.isfinite(C)):
        return None
    if M[0, 0] < 0:
        C, M, g = -C, -M, -g
    x0 = -np.linalg.solve(M, g)
    k = -(C[2, 2] + g @ x0)
    if not k > 0:
        return None
    eigvals, eigvecs = np.linalg.eigh(M)
    a, b = np.sqrt(k / eigvals[0]), np.sqrt(k / eigvals[1])
    major = eigvecs[:, 0]
    return Ellipse(x0, float(a), float(b), float(np.arctan2(major[1], major[0]) % np.pi))


def ellipse_from_moments(centroid: np.ndarray, mu: np.ndarray) -> Ellipse:
    """The ellipse with the same centroid and second moments: for a filled ellipse, itself.

    A uniform ellipse of semi-axes a, b has covariance eigenvalues ``a^2 / 4`` and ``b^2 / 4``.
    """
    cov = np.array([[mu[0], mu[1]], [mu[1], mu[2]]])
    eigvals, eigvecs = np.linalg.eigh(cov)
    eigvals = np.maximum(eigvals, 0.0)
    major = eigvecs[:, 1]
    return Ellipse(
        np.asarray(centroid, dtype=float),
        float(2.0 * np.sqrt(eigvals[1])),
        float(2.0 * np.sqrt(eigvals[0])),
        float(np.arctan2(major[1], major[0]) % np.pi),
    )


def ellipse_from_fit(box) -> Ellipse:
    """An :class:`Ellipse` from ``cv2.fitEllipse``'s ``((cx, cy), (w, h), angle_deg)``.

    OpenCV gives full axis lengths, the first (``w``) along ``angle_deg``, and either may be
    the longer one (measured: for the same ellipse it returns ``(minor, major)`` and the angle
    of the minor axis): the semi-axes are sorted here and ``phi`` is the major axis's angle.
    """
    (cx, cy), (w, h), angle_deg = box
    phi = np.radians(angle_deg) if w >= h else np.radians(angle_deg) + np.pi / 2.0
    return Ellipse(np.array([cx, cy], float), max(w, h) / 2.0, min(w, h) / 2.0, phi % np.pi)


@dataclass(frozen=True)
class Line:
    """The line ``x cos(theta) + y sin(theta) = rho``, ``theta`` [rad] in [0, pi)."""

    rho: float
    theta: float

    @classmethod
    def from_homogeneous(cls, l: np.ndarray) -> Line | None:  # noqa: E741
        """From ``(a, b, c)`` with ``a x + b y + c = 0``; None if it is the line at infinity."""
        a, b, c = (float(v) for v in l)
        n = np.hypot(a, b)
        if not n > 0:
            return None
        a, b, c = a / n, b / n, c / n
        if b < 0 or (b == 0 and a < 0):
            a, b, c = -a, -b, -c
        return cls(-c, float(np.arctan2(b, a) % np.pi))

    @classmethod
    def through(cls, p: np.ndarray, q: np.ndarray) -> Line | None:
        """The line through two points (2,)."""
        return cls.from_homogeneous(np.cross([p[0], p[1], 1.0], [q[0], q[1], 1.0]))

    @classmethod
    def along(cls, point: np.ndarray, direction: np.ndarray) -> Line | None:
        """The line through ``point`` along ``direction`` (2,)."""
        return cls.through(point, np.asarray(point) + np.asarray(direction))

    @property
    def normal(self) -> np.ndarray:
        return np.array([np.cos(self.theta), np.sin(self.theta)])

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distances of points (N,2) to the line."""
        return np.abs(np.asarray(points, dtype=float).reshape(-1, 2) @ self.normal - self.rho)


def angle_difference(a: float, b: float, period: float = 2.0 * np.pi) -> float:
    """``a - b`` wrapped to [-period/2, period/2) (use ``period = pi`` for undirected angles)."""
    return float((a - b + period / 2.0) % period - period / 2.0)


# --- the feature parameters ---------------------------------------------------------------


@dataclass
class Features:
    """The feature parameters of the target in one image (any of them None if not available).

    ``notes`` says why a parameter is missing. From geometry, ``circle_centre_image`` is the
    image of the circle's centre (not the ellipse's centre) and ``line_ends`` the images of the
    segment's ends; from an image, ``line_hough`` is the centre line found by ``HoughLines``.
    """

    p1: np.ndarray | None = None
    p2: np.ndarray | None = None
    area: float | None = None
    centroid: np.ndarray | None = None
    moments: np.ndarray | None = None  # [mu20, mu11, mu02] normalised by the area
    perimeter: float | None = None  # of the polygon (geometry only)
    ellipse: Ellipse | None = None
    line: Line | None = None
    circle_centre_image: np.ndarray | None = None
    line_ends: np.ndarray | None = None  # (2,2)
    line_hough: Line | None = None
    notes: dict[str, str] = field(default_factory=dict)

    @property
    def distance(self) -> float | None:
        """``d12 = |P2 - P1|``."""
        if self.p1 is None or self.p2 is None:
            return None
        return float(np.linalg.norm(self.p2 - self.p1))

    @property
    def orientation(self) -> float | None:
        """``alpha12`` [rad], the direction of P1 -> P2, in (-pi, pi]."""
        if self.p1 is None or self.p2 is None:
            return None
        d = self.p2 - self.p1
        return float(np.arctan2(d[1], d[0]))

    def vector(self) -> np.ndarray:
        """The feature vector f (19 entries, :data:`FEATURE_NAMES`); NaN where missing."""
        nan2 = (np.nan, np.nan)
        e = self.ellipse
        parts = [
            self.p1 if self.p1 is not None else nan2,
            self.p2 if self.p2 is not None else nan2,
            (np.nan if self.distance is None else self.distance,),
            (np.nan if self.orientation is None else self.orientation,),
            (np.nan if self.area is None else self.area,),
            self.centroid if self.centroid is not None else nan2,
            self.moments if self.moments is not None else (np.nan,) * 3,
            (*e.centre, e.a, e.b, e.phi) if e is not None else (np.nan,) * 5,
            (self.line.rho, self.line.theta) if self.line is not None else nan2,
        ]
        return np.concatenate([np.asarray(p, dtype=float).reshape(-1) for p in parts])


def _singular(H: np.ndarray) -> bool:
    """The plane passes through the centre of projection (its image is a line)."""
    return not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-12 * np.abs(H).max() ** 3


def project_features(target: FeatureTarget, H: np.ndarray) -> Features:
    """The feature parameters of the exact perspective image of ``target`` under ``H``.

    This is the map F of eq (19) once ``H`` is made from the pose (:func:`homography`). Points
    are the images of the dots' centres; area, centroid and moments those of the projected
    polygon (a homography maps a polygon in front of the camera to a polygon); the ellipse is
    the image conic of the circle; the line the image of the bar's centre line.
    """
    out = Features()
    if _singular(H):
        out.notes["all"] = "the target plane passes through the centre of projection"
        return out
    discs = target.discs()
    for name in ("p1", "p2"):
        centre, _ = discs[name]
        xy, w = project_plane_points(H, centre[None])
        if w[0] > MIN_DEPTH:
            setattr(out, name, xy[0])
        else:
            out.notes[name] = "behind the camera"
    xy, w = project_plane_points(H, target.polygon())
    if np.all(w > MIN_DEPTH):
        out.area, out.centroid, out.moments = central_moments(polygon_moments(xy))
        out.perimeter = float(np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1).sum())
    else:
        out.notes["polygon"] = "partly behind the camera"
    centre, radius = discs["circle"]
    _, w_centre = project_plane_points(H, centre[None])
    if w_centre[0] - radius * np.hypot(H[2, 0], H[2, 1]) > MIN_DEPTH:  # whole circle in front
        out.ellipse = ellipse_from_conic(conic_image(H, circle_conic(centre, radius)))
        out.circle_centre_image = project_plane_points(H, centre[None])[0][0]
    if out.ellipse is None:
        out.notes["circle"] = "crosses the plane of the camera: its image is not an ellipse"
    ends, w = project_plane_points(H, np.array([target.line_start_m, target.line_end_m]))
    if np.all(w > MIN_DEPTH):
        out.line = Line.through(ends[0], ends[1])
        out.line_ends = ends
    else:
        out.notes["line"] = "behind the camera"
    return out


# --- measurement in an image ----------------------------------------------------------------

CORE_CONTRAST = 40  # [grey levels] a pixel this much darker than white in some channel: ink
MIN_AREA_PX = 3  # smaller blobs are noise
FRINGE_PX = 2  # the anti-aliased fringe kept around a shape's core [px]
MAX_INK_DISTANCE = 60.0  # [grey levels] a blob whose colour is farther from every ink: unknown
HOUGH_RHO_PX = 1.0  # [px] the rho bin of HoughLines
HOUGH_THETA_RAD = np.pi / 360.0  # [rad] its theta bin (0.5 deg)


@dataclass
class _Region:
    """One shape found in the image: its ink coverage in a window around it."""

    weight: np.ndarray  # (h,w) coverage in [0, 1]; 0 outside the shape and its fringe
    origin: np.ndarray  # (2,) pixel coordinates of the window's top-left pixel
    moments: dict  # cv2.moments of ``weight``


def find_shapes(image_bgr: np.ndarray, target: FeatureTarget) -> dict[str, _Region | str]:
    """Each ink's shape in the image, as a :class:`_Region`, or the reason it is not there.

    Blobs are the connected components (``cv2.connectedComponentsWithStats``) of pixels darker
    than white by ``CORE_CONTRAST`` in some channel; a blob's ink is the one nearest to the
    mean colour of its darkest pixels (the wall behind the plate counts as one more ink), and
    each ink keeps its largest blob. A pixel that mixes white ``W`` with ink ``c`` by
    coverage ``alpha`` has the colour ``W + alpha (c - W)``, so around the blob (grown by its
    anti-aliased fringe) ``alpha = (W - pixel) . (W - c) / |W - c|^2``.
    """
    white = np.array(target.white, np.float32)
    light = np.clip(white - CORE_CONTRAST, 0, 255)
    core = cv2.bitwise_not(cv2.inRange(image_bgr, light, white))  # some channel is dark
    n, labels, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=8)
    names = [*target.inks, "wall"]
    inks = np.array([*target.inks.values(), target.wall], np.float32)
    best: dict[str, int] = {}
    for k in range(1, n):
        x, y, w, h, area = (int(v) for v in stats[k])
        if area < MIN_AREA_PX:
            continue
        window = (slice(y, y + h), slice(x, x + w))
        pixels = image_bgr[window][labels[window] == k][:: 1 + area // 4000].astype(np.float32)
        depth = (white - pixels).max(axis=1)
        colour = pixels[depth >= 0.75 * depth.max()].mean(axis=0)
        distance = np.linalg.norm(inks - colour, axis=1)
        ink = int(np.argmin(distance))
        if distance[ink] > MAX_INK_DISTANCE or names[ink] == "wall":
            continue
        name = names[ink]
        if name not in best or area > stats[best[name], cv2.CC_STAT_AREA]:
            best[name] = k
    H, W = core.shape[:2]
    out: dict[str, _Region | str] = {}
    for name, ink in target.inks.items():
        if name not in best:
            out[name] = "not in the image"
            continue
        k = best[name]
        x, y, w, h = (int(v) for v in stats[k, :4])
        if x == 0 or y == 0 or x + w == W or y + h == H:
            out[name] = "cut by the image border"
            continue
        m = FRINGE_PX
        x0, y0, x1, y1 = max(x - m, 0), max(y - m, 0), min(x + w + m, W), min(y + h + m, H)
        lab = labels[y0:y1, x0:x1]
        grown = cv2.dilate((lab == k).astype(np.uint8), np.ones((3, 3), np.uint8), iterations=m)
        keep = (grown > 0) & ((lab == 0) | (lab == k))  # not another blob's pixels
        d = white - np.array(ink, np.float32)
        q = white - image_bgr[y0:y1, x0:x1].astype(np.float32)  # darkness
        alpha = np.clip(q @ (d / (d @ d)), 0.0, 1.0)
        weight = np.where(keep, alpha, 0.0).astype(np.float32)
        out[name] = _Region(weight, np.array([x0, y0], float), cv2.moments(weight))
    return out


def _region_moments(region: _Region) -> tuple[float, np.ndarray, np.ndarray]:
    m = region.moments
    m00 = m["m00"]
    centroid = np.array([m["m10"], m["m01"]]) / m00 + region.origin
    mu = np.array([m["mu20"], m["mu11"], m["mu02"]]) / m00
    return float(m00), centroid, mu


def _edge_points(weight: np.ndarray) -> np.ndarray:
    """Sub-pixel points (N,2) where the coverage crosses 1/2 along rows and columns."""
    out = []
    for axis in (1, 0):
        a = weight[:, :-1] if axis == 1 else weight[:-1, :]
        b = weight[:, 1:] if axis == 1 else weight[1:, :]
        i, j = np.nonzero((a - 0.5) * (b - 0.5) < 0)
        t = (0.5 - a[i, j]) / (b[i, j] - a[i, j])
        out.append(np.column_stack([j + t, i]) if axis == 1 else np.column_stack([j, i + t]))
    return np.concatenate(out)


def _hough_centre_line(region: _Region, length_px: float) -> tuple[Line | None, str]:
    """The bar's centre line as the mean of its two long edges found by ``HoughLines``.

    Canny edges of the bar's coverage, then ``HoughLines`` (1 px, 0.5 deg bins): the strongest
    line is one long edge, the strongest nearly parallel line at least 2 px away the other;
    ``(rho, theta)`` is their mean, taken across the wrap ``(rho, theta) = (-rho, theta - pi)``.
    """
    edges = cv2.Canny(np.round(region.weight * 255).astype(np.uint8), 60, 160, L2gradient=True)
    votes = max(8, int(0.4 * length_px))
    found = cv2.HoughLines(edges, HOUGH_RHO_PX, HOUGH_THETA_RAD, votes)
    if found is None:
        return None, "no line found"
    lines = found[:, 0, :]
    rho1, th1 = (float(v) for v in lines[0])
    for rho2, th2 in lines[1:]:
        rho2, th2 = float(rho2), float(th2)
        if abs(angle_difference(th2, th1, np.pi)) > np.radians(3.0):
            continue
        if abs(th2 - th1) > np.pi / 2:  # the same direction, across the wrap of theta
            rho2, th2 = -rho2, th2 - np.pi if th2 > th1 else th2 + np.pi
        if abs(rho2 - rho1) < 2.0:
            continue
        theta, rho = (th1 + th2) / 2.0, (rho1 + rho2) / 2.0
        normal = np.array([np.cos(theta), np.sin(theta)])
        rho += normal @ region.origin  # from the window's corner to the image's origin
        return Line.from_homogeneous([*normal, -rho]), ""
    return None, "only one edge of the bar found"


def measure_features(image_bgr: np.ndarray, target: FeatureTarget) -> Features:
    """The feature parameters measured in an image of ``target`` (pixels), with OpenCV.

    Each shape is found by its ink (:func:`find_shapes`), with its coverage. Points and the
    polygon's area, centroid and moments are coverage-weighted ``cv2.moments``; the ellipse
    is ``cv2.fitEllipse`` on sub-pixel edge points of the circle; the line is the bar's
    principal axis (centroid and second moments) and, separately, the mean of its two long
    edges by ``cv2.HoughLines``. A shape cut by the image border is not measured (``notes``
    says so).
    """
    out = Features()
    shapes = find_shapes(image_bgr, target)

    def region(name: str) -> _Region | None:
        found = shapes[name]
        if isinstance(found, str):
            out.notes[name] = found
            return None
        return found

    for name in ("p1", "p2"):
        if (r := region(name)) is not None:
            setattr(out, name, _region_moments(r)[1])
    if (r := region("polygon")) is not None:
        out.area, out.centroid, out.moments = _region_moments(r)
    if (r := region("circle")) is not None:
        points = _edge_points(r.weight)
        if len(points) < 5:
            out.notes["circle"] = "too small to fit an ellipse"
        else:
            out.ellipse = ellipse_from_fit(cv2.fitEllipse((points + r.origin).astype(np.float32)))
    if (r := region("line")) is not None:
        _, centroid, mu = _region_moments(r)
        axis = ellipse_from_moments(centroid, mu)
        out.line = Line.along(centroid, (np.cos(axis.phi), np.sin(axis.phi)))
        length_px = np.sqrt(3.0) * axis.a  # a thin bar of length L has a = L / sqrt(3)
        out.line_hough, why = _hough_centre_line(r, length_px)
        if out.line_hough is None:
            out.notes["line_hough"] = why
    return out


# --- comparison -------------------------------------------------------------------------------


def discrepancies(analytic: Features, measured: Features) -> dict[str, float]:
    """How far each measured parameter is from the analytic one, as a displacement [px].

    Each difference is turned into how far it moves the feature's outline, so that all
    share one unit and one tolerance:

    * ``p1``, ``p2``, ``centroid``, ``ellipse_centre``: distance between the two points;
    * ``distance``: ``|d_m - d_a|``; ``orientation``: ``|alpha_m - alpha_a| d / 2`` (how far
      turning the segment about its middle moves its ends);
    * ``area``: ``|A_m - A_a| / perimeter`` (the mean shift of the polygon's outline);
    * ``moments``: the largest change of the semi-axes of the polygon's equivalent ellipse
      (:func:`ellipse_from_moments`), or of its orientation times ``a - b``;
    * ``ellipse_axes``: largest of ``|a_m - a_a|``, ``|b_m - b_a|``; ``ellipse_orientation``:
      ``|phi_m - phi_a| (a - b)``, how far turning the ellipse moves its outline at most;
    * ``line``, ``line_hough``: the larger distance of the segment's two projected ends from
      the measured line.

    Parameters missing on either side are left out.
    """
    a, m = analytic, measured
    out: dict[str, float] = {}
    for name in ("p1", "p2", "centroid"):
        pa, pm = getattr(a, name), getattr(m, name)
        if pa is not None and pm is not None:
            out[name] = float(np.linalg.norm(pm - pa))
    if a.distance is not None and m.distance is not None:
        out["distance"] = abs(m.distance - a.distance)
        out["orientation"] = abs(angle_difference(m.orientation, a.orientation)) * a.distance / 2
    if a.area is not None and m.area is not None:
        out["area"] = abs(m.area - a.area) / a.perimeter
        ea = ellipse_from_moments(a.centroid, a.moments)
        em = ellipse_from_moments(m.centroid, m.moments)
        out["moments"] = max(
            abs(em.a - ea.a),
            abs(em.b - ea.b),
            abs(angle_difference(em.phi, ea.phi, np.pi)) * (ea.a - ea.b),
        )
    if a.ellipse is not None and m.ellipse is not None:
        ea, em = a.ellipse, m.ellipse
        out["ellipse_centre"] = float(np.linalg.norm(em.centre - ea.centre))
        out["ellipse_axes"] = max(abs(em.a - ea.a), abs(em.b - ea.b))
        out["ellipse_orientation"] = abs(angle_difference(em.phi, ea.phi, np.pi)) * (ea.a - ea.b)
    for name in ("line", "line_hough"):
        line = getattr(m, name)
        if a.line_ends is not None and line is not None:
            out[name] = float(line.distance(a.line_ends).max())
    return out


def method_biases(target: FeatureTarget, H: np.ndarray) -> dict[str, float]:
    """How far the measuring method's own quantity lies from the projected feature [px].

    Computed from geometry alone: a dot's blob centroid is the centre of the dot's image
    ellipse, not the image of the dot's centre (``p1``, ``p2``: their distance); the bar's
    principal axis is that of its projected quadrilateral, not the image of its centre line
    (``line``: the larger distance of the segment's projected ends from that axis). Both
    vanish when the target faces the camera and grow with tilt and with the shape's size.
    """
    if _singular(H):
        return {"p1": np.nan, "p2": np.nan, "line": np.nan}
    out = {}
    for name in ("p1", "p2"):
        centre, radius = target.discs()[name]
        xy, w = project_plane_points(H, centre[None])
        e = ellipse_from_conic(conic_image(H, circle_conic(centre, radius)))
        out[name] = float(np.linalg.norm(e.centre - xy[0])) if e is not None else np.nan
    xy, w = project_plane_points(H, target.bar())
    ends, _ = project_plane_points(H, np.array([target.line_start_m, target.line_end_m]))
    if np.all(w > MIN_DEPTH):
        _, centroid, mu = central_moments(polygon_moments(xy))
        axis = ellipse_from_moments(centroid, mu)
        line = Line.along(centroid, (np.cos(axis.phi), np.sin(axis.phi)))
        out["line"] = float(line.distance(ends).max())
    else:
        out["line"] = np.nan
    return out


def tolerances(analytic: Features, biases: dict[str, float], edge_px: float) -> dict[str, float]:
    """The bound [px] on each of :func:`discrepancies`, for a renderer that places an edge
    within ``edge_px`` of the truth and the method biases ``biases`` (:func:`method_biases`).

    Each displacement is at most ``edge_px`` plus the bias of what it is made of; a distance
    adds the errors of its two ends. Hough's centre line adds half a bin: ``rho`` by
    ``HOUGH_RHO_PX / 2`` and ``theta`` by ``HOUGH_THETA_RAD / 2`` over the half length of
    the segment, and the half pixel of Canny's whole-pixel edges.
    """
    e = edge_px
    b1, b2, bl = (float(np.nan_to_num(biases.get(k, 0.0))) for k in ("p1", "p2", "line"))
    out = dict.fromkeys(
        ("centroid", "area", "moments", "ellipse_centre", "ellipse_axes", "ellipse_orientation"),
        e,
    )
    out.update(p1=e + b1, p2=e + b2, distance=2 * e + b1 + b2, orientation=e + (b1 + b2) / 2)
    out["line"] = e + bl
    if analytic.line_ends is not None:
        half = float(np.linalg.norm(analytic.line_ends[1] - analytic.line_ends[0])) / 2.0
        out["line_hough"] = out["line"] + HOUGH_RHO_PX / 2 + half * HOUGH_THETA_RAD / 2 + 0.5
    return out

"""Cameras: intrinsics, projection models, pixels (tutorial Section II-C, Fig. 1).

The camera frame has z along the optical axis, x to the right and y down (OpenCV's and viser's
convention). Image-plane coordinates ``(u, v)`` are in metres on the image plane, at focal
length ``lambda`` in front of the centre of projection, as in eq (16); pixels appear only at
the edges (rendering, measurement, display)::

    px = u / pixel_width + cx        py = v / pixel_height + cy

A *true* camera makes the images; an *estimated* camera is what the controller believes.
Calibration errors are the difference between the two (:meth:`Intrinsics.with_errors`).

Projection models are peers behind one interface, :class:`ProjectionModel`: perspective (16),
scaled orthographic (17) and affine (18). The two linear models approximate (16): the scaled
orthographic one with the scale ``s = lambda / z_ref`` of a reference depth (this course takes
the depth of the object's centroid), the affine one either as the first-order Taylor expansion
of (16) at a point (:func:`perspective_linearization`) or fitted to point correspondences by
linear least squares (:func:`fit_affine`, the tutorial's "linear regression").
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import ClassVar, Protocol

import numpy as np

__all__ = [
    "AffineFit",
    "AffineProjection",
    "Camera",
    "Intrinsics",
    "PERSPECTIVE",
    "PerspectiveProjection",
    "Projection",
    "ProjectionModel",
    "ScaledOrthographicProjection",
    "fit_affine",
    "perspective_linearization",
]

MIN_DEPTH_M = 1e-6  # a point closer to the image plane's parallel through the centre is "behind"


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics: focal length, pixel size, principal point and resolution."""

    focal_m: float = 0.008  # lambda [m]
    pixel_size_m: tuple[float, float] = (10e-6, 10e-6)  # (width, height) of a pixel [m]
    principal_point_px: tuple[float, float] = (320.0, 240.0)  # (cx, cy) [px]
    resolution_px: tuple[int, int] = (640, 480)  # (width, height) [px]

    def __post_init__(self) -> None:
        if not self.focal_m > 0:
            raise ValueError(f"focal length must be positive, got {self.focal_m} m")
        if not min(self.pixel_size_m) > 0:
            raise ValueError(f"pixel size must be positive, got {self.pixel_size_m} m")

    @property
    def focal_px(self) -> tuple[float, float]:
        """Focal length in pixels along x and y (``lambda / pixel size``)."""
        return (self.focal_m / self.pixel_size_m[0], self.focal_m / self.pixel_size_m[1])

    @property
    def K(self) -> np.ndarray:
        """The 3x3 pixel calibration matrix (OpenCV's camera matrix)."""
        fx, fy = self.focal_px
        cx, cy = self.principal_point_px
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    @property
    def fov_y_rad(self) -> float:
        """Vertical field of view [rad] (what viser's frustum takes)."""
        return 2.0 * float(np.arctan(self.resolution_px[1] / 2.0 / self.focal_px[1]))

    @property
    def aspect(self) -> float:
        """Width over height."""
        return self.resolution_px[0] / self.resolution_px[1]

    @cached_property
    def _px_per_m(self) -> np.ndarray:
        return 1.0 / np.asarray(self.pixel_size_m, dtype=float)

    @cached_property
    def _m_per_px(self) -> np.ndarray:
        return np.asarray(self.pixel_size_m, dtype=float)

    @cached_property
    def _centre_px(self) -> np.ndarray:
        return np.asarray(self.principal_point_px, dtype=float)

    @cached_property
    def _size_px(self) -> np.ndarray:
        return np.asarray(self.resolution_px, dtype=float)

    def image_to_px(self, uv: np.ndarray) -> np.ndarray:
        """Image-plane coordinates (..., 2) [m] to pixels (..., 2)."""
        return uv * self._px_per_m + self._centre_px

    def px_to_image(self, px: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) to image-plane coordinates (..., 2) [m]."""
        return (px - self._centre_px) * self._m_per_px

    def in_image(self, px: np.ndarray) -> np.ndarray:
        """Boolean mask (...,): the pixel lies inside the sensor ``[0, w) x [0, h)``."""
        return np.all((px >= 0.0) & (px < self._size_px), axis=-1)

    def with_errors(
        self, focal_error: float = 0.0, principal_point_error_px: float = 0.0
    ) -> Intrinsics:
        """An estimate of these intrinsics with calibration errors.

        ``focal_error`` [fraction]: the believed focal length is ``(1 + focal_error) lambda``.
        ``principal_point_error_px`` [px]: the believed principal point is shifted by this
        amount along both image axes.
        """
        if not focal_error > -1.0:
            raise ValueError(f"focal_error must be > -1, got {focal_error}")
        cx, cy = self.principal_point_px
        e = principal_point_error_px
        return replace(
            self, focal_m=self.focal_m * (1.0 + focal_error), principal_point_px=(cx + e, cy + e)
        )

    def as_dict(self) -> dict:
        return {
            "focal_m": self.focal_m,
            "pixel_size_m": list(self.pixel_size_m),
            "principal_point_px": list(self.principal_point_px),
            "resolution_px": list(self.resolution_px),
        }


@dataclass(frozen=True)
class Projection:
    """Projected points: image-plane coordinates, pixels, depths and what went wrong.

    Points behind the camera (``depth <= MIN_DEPTH_M``) get NaN coordinates: they are reported
    in ``behind``, never silently projected.
    """

    uv: np.ndarray  # (N, 2) image-plane coordinates [m]
    px: np.ndarray  # (N, 2) pixels
    depth: np.ndarray  # (N,) z in the camera frame [m]
    behind: np.ndarray  # (N,) bool: point behind (or on) the centre of projection
    outside: np.ndarray  # (N,) bool: in front, but off the sensor

    @property
    def ok(self) -> bool:
        return not (self.behind.any() or self.outside.any())


class ProjectionModel(Protocol):
    """Maps points in the camera frame (N,3) [m] to image-plane coordinates (N,2) [m]."""

    name: str

    def project_uv(self, P_cam: np.ndarray, focal_m: float) -> np.ndarray: ...


class PerspectiveProjection:
    """Perspective projection, eq (16): ``(u, v) = lambda / z (x, y)``."""

    name = "perspective"

    def project_uv(self, P_cam: np.ndarray, focal_m: float) -> np.ndarray:
        return focal_m * P_cam[:, :2] / P_cam[:, 2:3]


PERSPECTIVE = PerspectiveProjection()


@dataclass(frozen=True)
class ScaledOrthographicProjection:
    """Scaled orthographic projection, eq (17): ``(u, v) = s (x, y)`` with ``s = lambda / z_ref``.

    The tutorial's "fixed scale factor" ``s`` is the perspective scale at one reference depth
    ``z_ref`` [m]: every point is first moved along the optical axis onto the plane
    ``z = z_ref``, then projected by (16). Points at ``z = z_ref`` project exactly as in
    perspective. This course takes ``z_ref`` = the depth of the object's centroid, the mean
    ``z`` of its points (:meth:`about_centroid`).
    """

    reference_depth_m: float  # z_ref [m]
    name: ClassVar[str] = "scaled-orthographic"

    def __post_init__(self) -> None:
        z = self.reference_depth_m
        if not (np.isfinite(z) and z > MIN_DEPTH_M):
            raise ValueError(f"the reference depth must be a positive distance, got {z} m")

    @classmethod
    def about_centroid(cls, P_cam: np.ndarray) -> ScaledOrthographicProjection:
        """The model whose reference depth is that of the centroid of ``P_cam`` (N,3) [m]."""
        P_cam = np.asarray(P_cam, dtype=float).reshape(-1, 3)
        return cls(float(P_cam[:, 2].mean()))

    def scale(self, focal_m: float) -> float:
        """``s = lambda / z_ref`` [image-plane m per m]."""
        return focal_m / self.reference_depth_m

    def project_uv(self, P_cam: np.ndarray, focal_m: float) -> np.ndarray:
        return self.scale(focal_m) * P_cam[:, :2]

    def as_affine(self, focal_m: float) -> AffineProjection:
        """The same map as (18): ``A = s [I_2 | 0]``, ``c = 0`` (a special case of affine)."""
        s = self.scale(focal_m)
        return AffineProjection(np.array([[s, 0.0, 0.0], [0.0, s, 0.0]]), np.zeros(2))


@dataclass(frozen=True, eq=False)
class AffineProjection:
    """Affine projection, eq (18): ``(u, v) = A P + c``.

    ``A`` (2x3) [image-plane m per m] and ``c`` (2,) [m] carry the whole camera, focal length
    included: the ``focal_m`` that :meth:`project_uv` receives is not used.
    """

    A: np.ndarray
    c: np.ndarray
    name: ClassVar[str] = "affine"

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=float)
        c = np.array(self.c, dtype=float).reshape(-1)
        if A.shape != (2, 3) or c.shape != (2,):
            raise ValueError(f"an affine camera has A 2x3 and c 2x1, got {A.shape} and {c.shape}")
        if not (np.isfinite(A).all() and np.isfinite(c).all()):
            raise ValueError("an affine camera needs finite A and c")
        A.flags.writeable = False
        c.flags.writeable = False
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "c", c)

    def project_uv(self, P_cam: np.ndarray, focal_m: float = 0.0) -> np.ndarray:
        return P_cam @ self.A.T + self.c


def perspective_linearization(P0_cam, focal_m: float) -> AffineProjection:
    """The first-order Taylor expansion of perspective (16) at ``P0 = (x0, y0, z0)``, as (18).

    ``A = d pi / d P = lambda / z0 [[1, 0, -x0 / z0], [0, 1, -y0 / z0]]`` and
    ``c = pi(P0) - A P0 = pi(P0)`` (``A P0 = 0``: (16) is constant along the ray through P0).
    It is the only affine map whose error vanishes faster than ``|P - P0|`` near ``P0``.
    """
    x0, y0, z0 = (float(v) for v in np.asarray(P0_cam, dtype=float).reshape(3))
    if not z0 > MIN_DEPTH_M:
        raise ValueError(f"perspective has no expansion at a point behind the camera (z = {z0} m)")
    k = focal_m / z0
    A = k * np.array([[1.0, 0.0, -x0 / z0], [0.0, 1.0, -y0 / z0]])
    uv0 = k * np.array([x0, y0])
    return AffineProjection(A, uv0 - A @ np.array([x0, y0, z0]))


@dataclass(frozen=True, eq=False)
class AffineFit:
    """An affine camera (18) fitted to correspondences, and how well it fits them."""

    model: AffineProjection
    residuals_m: np.ndarray  # (N,2) measured uv - A P - c [m]
    rank: int  # rank of the design matrix [P 1]: 4 means A and c are unique

    @property
    def unique(self) -> bool:
        """Four or more points not on one plane: the fit has a single solution."""
        return self.rank == 4

    @property
    def rms_m(self) -> float:
        """Root mean square of the residual distances [m]."""
        return float(np.sqrt(np.mean(np.sum(self.residuals_m**2, axis=1))))

    @property
    def max_m(self) -> float:
        """Largest residual distance [m]."""
        return float(np.sqrt(np.sum(self.residuals_m**2, axis=1)).max())


def fit_affine(P_cam, uv, weights=None) -> AffineFit:
    """Fit eq (18) to correspondences by linear least squares (Section II-C's regression).

    ``P_cam`` (N,3) [m] are points in the camera frame and ``uv`` (N,2) [m] their measured
    image-plane coordinates; ``A`` and ``c`` minimise ``sum_i w_i |A P_i + c - uv_i|^2``
    (``weights`` w_i >= 0, default 1). The problem is solved on coordinates centred on the
    (weighted) centroid and scaled to unit spread, so a small cloud far from the camera stays
    well conditioned. Points on one plane (rank 3) or fewer leave A partly free: the
    minimum-norm solution is returned, exact on their span, and ``rank`` says so.
    """
    P = np.asarray(P_cam, dtype=float)
    q = np.asarray(uv, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or q.shape != (len(P), 2) or len(P) == 0:
        raise ValueError(
            f"fit_affine needs N 3D points (N,3) and their N image points (N,2), "
            f"got {P.shape} and {q.shape}"
        )
    if not (np.isfinite(P).all() and np.isfinite(q).all()):
        raise ValueError("fit_affine: the correspondences must be finite numbers")
    w = np.ones(len(P)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (len(P),) or not np.isfinite(w).all() or (w < 0).any() or not w.sum() > 0:
        raise ValueError("fit_affine: weights must be N finite numbers >= 0, not all zero")
    P_mean = w @ P / w.sum()
    q_mean = w @ q / w.sum()
    X = P - P_mean
    spread = float(np.sqrt(w @ np.sum(X**2, axis=1) / w.sum())) or 1.0  # [m]
    root = np.sqrt(w)[:, None]
    Xs = root * X / spread
    solution, _, rank, _ = np.linalg.lstsq(Xs, root * (q - q_mean), rcond=None)
    A = solution.T / spread
    c = q_mean - A @ P_mean
    model = AffineProjection(A, c)
    return AffineFit(model, q - model.project_uv(P), int(rank) + 1)


@dataclass(frozen=True)
class Camera:
    """A camera: intrinsics and a projection model."""

    intrinsics: Intrinsics = Intrinsics()
    model: ProjectionModel = PERSPECTIVE

    def project(self, P_cam: np.ndarray) -> Projection:
        """Project points (N,3) given in this camera's frame; see :class:`Projection`."""
        P_cam = np.asarray(P_cam, dtype=float).reshape(-1, 3)
        depth = P_cam[:, 2].copy()
        behind = ~(depth > MIN_DEPTH_M)
        if behind.any():
            P_cam = np.where(behind[:, None], np.nan, P_cam)
        uv = self.model.project_uv(P_cam, self.intrinsics.focal_m)
        px = self.intrinsics.image_to_px(uv)
        outside = ~behind & ~self.intrinsics.in_image(px)
        return Projection(uv=uv, px=px, depth=depth, behind=behind, outside=outside)

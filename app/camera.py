"""Cameras: intrinsics, projection models, pixels (tutorial Section II-C, Fig. 1).

The camera frame has z along the optical axis, x to the right and y down (OpenCV's and viser's
convention). Image-plane coordinates ``(u, v)`` are in metres on the image plane, at focal
length ``lambda`` in front of the centre of projection, as in eq (16); pixels appear only at
the edges (rendering, measurement, display)::

    px = u / pixel_width + cx        py = v / pixel_height + cy

A *true* camera makes the images; an *estimated* camera is what the controller believes.
Calibration errors are the difference between the two (:meth:`Intrinsics.with_errors`).

Projection models are peers behind one interface, :class:`ProjectionModel`: today
perspective (16); scaled orthographic (17) and affine (18) slot in beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import Protocol

import numpy as np

__all__ = [
    "Camera",
    "Intrinsics",
    "PERSPECTIVE",
    "PerspectiveProjection",
    "Projection",
    "ProjectionModel",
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

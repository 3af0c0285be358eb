"""Synthetic camera images with OpenCV: the textured target and the feature overlays.

The target is a square plane (the target frame's z = 0 plane) carrying a light texture and
four black dots at the feature points. Its image is one ``warpPerspective`` of the texture by
the plane's homography ``K [r1 r2 t] S`` (``S`` maps texture pixels to metres on the plane).
Overlays, in pixels: desired features (rings), current features (dots), their trails, and the
error vectors between them. Colours are BGR (OpenCV's order).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.core.camera import Intrinsics
from app.imaging.marks import draw_message

__all__ = ["Overlay", "TargetRenderer"]

BACKGROUND = (70, 64, 58)  # the wall behind the target
CURRENT = (40, 170, 255)  # orange: what the camera sees now
DESIRED = (90, 220, 90)  # green: the taught image
TRAIL = (40, 120, 200)
ERROR = (60, 60, 230)  # red: error vectors f_d - f
WARNING = (0, 0, 255)
WINDOW = (230, 200, 60)  # light blue: a tracker's search windows
SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
OUTSIDE_INSET = 6.0  # [px] how far inside the border an outside-feature arrow ends


@dataclass
class Overlay:
    """What to draw over the camera image (all in pixels; any field may be None)."""

    features_px: np.ndarray | None = None  # (N,2) current (measured) features
    desired_px: np.ndarray | None = None  # (N,2) desired features
    trails_px: np.ndarray | None = None  # (M,N,2) past features, oldest first
    message: str = ""  # a warning written across the top (e.g. a stop reason)
    windows_px: np.ndarray | None = None  # (N,4) a tracker's search windows, x, y, w, h


class TargetRenderer:
    """Renders the planar target seen by a camera with the given (true) intrinsics."""

    def __init__(
        self,
        intrinsics: Intrinsics,
        points_target: np.ndarray,
        plane_side_m: float | None = None,
        texture_px: int = 512,
    ):
        self.intrinsics = intrinsics
        self._wall: np.ndarray | None = None  # the empty image, see _background
        self.points_target = np.asarray(points_target, dtype=float).reshape(-1, 3)
        extent = float(np.abs(self.points_target[:, :2]).max())
        self.plane_side_m = plane_side_m or 3.0 * extent  # the plane extends past the dots
        self.texture = self._make_texture(texture_px)
        half = self.plane_side_m / 2.0
        m_per_px = self.plane_side_m / texture_px
        # Texture pixel (a, b, 1) -> plane point (X, Y, 1) [m], X to the right, Y down.
        self.S = np.array([[m_per_px, 0.0, -half], [0.0, m_per_px, -half], [0.0, 0.0, 1.0]])
        self.corners_target = np.array(
            [[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]]
        )

    def _make_texture(self, n: int) -> np.ndarray:
        tex = np.full((n, n, 3), 235, np.uint8)
        cells = 8
        for i in range(cells):
            for j in range(cells):
                if (i + j) % 2:
                    a, b = i * n // cells, j * n // cells
                    tex[b : b + n // cells, a : a + n // cells] = 215
        cv2.rectangle(tex, (2, 2), (n - 3, n - 3), (120, 120, 120), 3)
        px_per_m = n / self.plane_side_m
        radius = max(3, int(round(0.06 * np.ptp(self.points_target[:, 0]) * px_per_m)))
        for X, Y, _ in self.points_target:
            # Sub-pixel centre (OpenCV's pixel centres are integers, as S assumes).
            centre = (
                int(round((X + self.plane_side_m / 2) * px_per_m * SUB)),
                int(round((Y + self.plane_side_m / 2) * px_per_m * SUB)),
            )
            cv2.circle(tex, centre, radius * SUB, (20, 20, 20), -1, cv2.LINE_AA, SHIFT)
        return tex

    def _background(self, w: int, h: int) -> np.ndarray:
        """The empty image (the wall), made once per size: copying it costs 0.1 ms where
        filling a new image with a colour costs 3 ms."""
        wall = self._wall
        if wall is None or wall.shape[:2] != (h, w):
            wall = self._wall = np.empty((h, w, 3), np.uint8)
            wall[:] = BACKGROUND
        return wall

    def render(
        self,
        T_cam_target: np.ndarray,
        overlay: Overlay | None = None,
        sensor_noise: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The BGR image (h, w, 3) uint8 of the target at ``T_cam_target``, with overlays.

        ``sensor_noise`` is the std of Gaussian intensity noise [grey levels].
        """
        w, h = self.intrinsics.resolution_px
        image = self._background(w, h).copy()
        corners_cam = self.corners_target @ T_cam_target[:3, :3].T + T_cam_target[:3, 3]
        visible = bool(np.all(corners_cam[:, 2] > 1e-3))
        if visible:
            R, t = T_cam_target[:3, :3], T_cam_target[:3, 3]
            H = self.intrinsics.K @ np.column_stack([R[:, 0], R[:, 1], t]) @ self.S
            cv2.warpPerspective(
                self.texture,
                H,
                (w, h),
                dst=image,
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_TRANSPARENT,
            )
        if sensor_noise > 0:
            rng = rng or np.random.default_rng()
            noisy = image.astype(np.int16) + rng.normal(0, sensor_noise, image.shape).astype(
                np.int16
            )
            image = np.clip(noisy, 0, 255).astype(np.uint8)
        message = overlay.message if overlay else ""
        if not visible and not message:
            message = "target (partly) behind the camera"
        if overlay:
            self._draw(image, overlay)
        if message:
            draw_message(image, message)
        return image

    @staticmethod
    def draw_overlay(image: np.ndarray, overlay: Overlay) -> None:
        """``overlay``'s marks and message on ``image`` (BGR, in place)."""
        TargetRenderer._draw(image, overlay)
        if overlay.message:
            draw_message(image, overlay.message)

    @staticmethod
    def _draw(image: np.ndarray, overlay: Overlay) -> None:
        def pt(p) -> tuple[int, int] | None:
            if not np.all(np.isfinite(p)) or np.any(np.abs(p) > 1e5):
                return None
            return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))

        if overlay.windows_px is not None:
            for x, y, w, h in np.asarray(overlay.windows_px, dtype=int).reshape(-1, 4):
                cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), WINDOW, 1, cv2.LINE_AA)
        if overlay.trails_px is not None and len(overlay.trails_px) > 1:
            trails = np.asarray(overlay.trails_px, dtype=float)
            for i in range(trails.shape[1]):
                path = trails[:, i]
                path = path[np.all(np.isfinite(path), axis=1)]
                if len(path) > 1:
                    poly = np.round(path * SUB).astype(np.int32).reshape(-1, 1, 2)
                    cv2.polylines(image, [poly], False, TRAIL, 1, cv2.LINE_AA, SHIFT)
        if overlay.desired_px is not None:
            for p in overlay.desired_px:
                if (c := pt(p)) is not None:
                    cv2.circle(image, c, 9 * SUB, DESIRED, 2, cv2.LINE_AA, SHIFT)
        if overlay.features_px is not None:
            for i, p in enumerate(overlay.features_px):
                c = pt(p)
                if c is None:
                    continue
                if overlay.desired_px is not None and (d := pt(overlay.desired_px[i])) is not None:
                    cv2.line(image, c, d, ERROR, 1, cv2.LINE_AA, SHIFT)
                cv2.circle(image, c, 5 * SUB, CURRENT, -1, cv2.LINE_AA, SHIFT)
            TargetRenderer._mark_outside(image, overlay.features_px)

    @staticmethod
    def _mark_outside(image: np.ndarray, features_px: np.ndarray) -> None:
        """A red arrow at the border pointing to each (finite) feature outside the image."""
        h, w = image.shape[:2]
        centre = np.array([w / 2.0, h / 2.0])
        for p in np.asarray(features_px, dtype=float).reshape(-1, 2):
            if not np.all(np.isfinite(p)) or (0 <= p[0] < w and 0 <= p[1] < h):
                continue
            direction = p - centre
            # Where the ray from the centre toward p leaves the image, OUTSIDE_INSET px inside.
            half = centre - OUTSIDE_INSET
            scale = float(np.min(np.abs(half / np.where(direction == 0, 1e-12, direction))))
            tip = centre + direction * scale
            tail = tip - direction / np.linalg.norm(direction) * 28.0
            cv2.arrowedLine(
                image,
                (int(tail[0] * SUB), int(tail[1] * SUB)),
                (int(tip[0] * SUB), int(tip[1] * SUB)),
                WARNING,
                3,
                cv2.LINE_AA,
                SHIFT,
                0.4,
            )

"""What the workcell's calibrations look like on the hand camera's images (tutorial II-E).

The corners measured at a view or station (with their noise) against where a calibration
predicts them: by the calibrated intrinsics and lens of (16) through the board's estimated
pose in that view (``cv2.projectPoints``), or by the calibrated chain
``0_x_e e_x_c c_x_t`` (eqs 7-8) through the true pinhole. And the coverage image: every
view's corners on one sensor with their reprojection residuals, magnified. Images are BGR
while drawn (OpenCV), RGB when returned.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.calibration.workcell import Calibrations
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.imaging import annotate, palette
from app.imaging.marks import draw_marks

__all__ = [
    "coverage_image",
    "draw_corners",
    "predicted_station_corners",
    "predicted_view_corners",
    "reprojected_corners",
]

RESIDUAL_GAIN = 50.0  # the coverage image draws each reprojection residual this much longer


def reprojected_corners(
    points_board: np.ndarray, T_cam_board: np.ndarray, K: np.ndarray, distortion: np.ndarray
) -> np.ndarray:
    """The board's points (N,3) [m] as a calibrated camera (K [px], OpenCV's distortion
    coefficients) images them at ``T_cam_board``: (N,2) [px]."""
    rvec = cv2.Rodrigues(T_cam_board[:3, :3])[0]
    return cv2.projectPoints(points_board, rvec, T_cam_board[:3, 3], K, distortion)[0].reshape(
        -1, 2
    )


def predicted_view_corners(cal: Calibrations, i: int, points_board: np.ndarray):
    """Where the intrinsic calibration puts the corners of its view ``i`` [px] (None if it
    failed)."""
    intrinsic = cal.intrinsic
    if not intrinsic.ok:
        return None
    return reprojected_corners(
        points_board, intrinsic.T_cam_board[i], intrinsic.K, intrinsic.distortion
    )


def predicted_station_corners(
    cal: Calibrations, i: int, points_board: np.ndarray, intrinsics: Intrinsics
):
    """Where the calibrated chain ``0_x_e e_x_c`` and the board's estimated pose put the
    corners at station ``i``, seen through (16) with ``intrinsics`` [px] (None if the hand-eye
    calibration failed)."""
    if not (cal.hand_eye.ok and cal.T_world_board_est is not None):
        return None
    T_world_cam = cal.stations[i].T_world_ee @ cal.hand_eye.T_ee_cam
    T_cam_board = geo.inverse(T_world_cam) @ cal.T_world_board_est
    return Camera(intrinsics).project(geo.transform_points(T_cam_board, points_board)).px


def draw_corners(image_bgr: np.ndarray, measured, predicted, label: str) -> None:
    """The measured corners (green dots), the predicted ones (red rings, if any) and a label
    naming the view, in place."""
    draw_marks(image_bgr, measured, palette.bgr(palette.MEASURED_CORNER), "dot", 2.5)
    if predicted is not None:
        draw_marks(image_bgr, predicted, palette.bgr(palette.PREDICTED_CORNER), "ring", 4)
    text = label + ": measured (green), predicted (red)"
    annotate.draw_text(image_bgr, text, (10, 22), palette.bgr(palette.INK), 0.55, 2)


def coverage_image(
    cal: Calibrations, intrinsics: Intrinsics, points_board: np.ndarray
) -> np.ndarray:
    """All views' corners on one sensor (where the calibration has data) and their
    reprojection residuals x :data:`RESIDUAL_GAIN` (RGB)."""
    w, h = intrinsics.resolution_px
    image = annotate.blank_image((w, h), palette.bgr(palette.BLANK_SENSOR))
    views = palette.CALIBRATION_VIEWS
    for k, corners in enumerate(cal.intrinsic_corners):
        draw_marks(image, corners, palette.bgr(views[k % len(views)]), "dot", 1.8)
    if cal.intrinsic.ok:
        for i, corners in enumerate(cal.intrinsic_corners):
            p = predicted_view_corners(cal, i, points_board)
            tips = p + RESIDUAL_GAIN * (corners - p)
            annotate.draw_segments(image, p, tips, palette.bgr(palette.RESIDUAL), subpixel=False)
    text = f"corners of {len(cal.intrinsic_corners)} views; red: residuals x50"
    annotate.draw_text(image, text, (10, h - 12), palette.bgr(palette.CAPTION_DARK), 0.5, 1)
    return image[:, :, ::-1].copy()

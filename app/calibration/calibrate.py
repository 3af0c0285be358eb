"""Calibration (tutorial II-E): what the controller believes about its camera, and how it learns it.

Two halves:

* **Errors as parameters** (:func:`hand_eye_estimate`): the believed pose is the truth composed
  with a stated error; directions are fixed so that a run is a pure function of its parameters.
* **Calibration from images**: the chessboard's corners are found in rendered images
  (:func:`detect_corners`); the *intrinsic* parameters come from several views of the board by
  ``cv2.calibrateCamera`` (:func:`calibrate_intrinsics`), the *hand/eye* pose ``e_x_c`` from
  arm motions by ``cv2.calibrateHandEye`` (:func:`calibrate_hand_eye`), with the board's pose
  in each image from ``cv2.solvePnP`` (:func:`board_pose`) and the hand's from the robot's
  kinematics.

Noise model: the corners found in an image are perturbed by independent Gaussian noise of
``noise_px`` per pixel coordinate (:func:`noisy_corners`); the images themselves are clean.
The results are plain data (:class:`IntrinsicCalibration`, :class:`HandEyeCalibration`) with
their errors against the truth, ready to be used as "the estimated camera" of a run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.errors import pose_error
from app.imaging.chessboard import Chessboard

__all__ = [
    "DISTORTION_MODELS",
    "HAND_EYE_METHODS",
    "HandEyeCalibration",
    "IntrinsicCalibration",
    "board_pose",
    "calibrate_hand_eye",
    "calibrate_intrinsics",
    "detect_corners",
    "noisy_corners",
]

# --- corners -------------------------------------------------------------------------------


def detect_corners(image_gray: np.ndarray, board: Chessboard) -> np.ndarray | None:
    """The board's inner corners (N,2) [px] in board order, or None if the board is not found.

    ``findChessboardCorners``, then ``cornerSubPix`` with a window of about a third of the
    corner spacing. OpenCV may start its numbering at another corner of the board; the order
    is put right from the image alone: the sheet seen from the front is right-handed
    (board x then y turn clockwise in the image, whose y is down), and the square between
    corners 0, 1, cols and cols + 1 is dark, its neighbour along x light (see
    :class:`~app.imaging.chessboard.Chessboard`).
    """
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(image_gray, board.pattern_size, flags=flags)
    if not found or corners is None or len(corners) != board.n_corners:
        return None
    c = corners.reshape(board.rows, board.cols, 2)
    spacing = float(np.min(np.linalg.norm(np.diff(c, axis=1), axis=2)))  # [px]
    half = int(np.clip(round(spacing / 3.0), 2, 7))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 60, 1e-4)
    refined = cv2.cornerSubPix(image_gray, corners, (half, half), (-1, -1), criteria)
    c = refined.reshape(board.rows, board.cols, 2).astype(float)
    ex, ey = c[0, 1] - c[0, 0], c[1, 0] - c[0, 0]
    if ex[0] * ey[1] - ex[1] * ey[0] < 0:  # mirrored numbering: reverse each row
        c = c[:, ::-1]
    if _grey_at(image_gray, c[:2, :2]) > _grey_at(image_gray, c[:2, 1:3]):
        c = c[::-1, ::-1]  # square (1, 1) is light: the numbering starts at the opposite corner
    return c.reshape(-1, 2)


def _grey_at(image_gray: np.ndarray, quad: np.ndarray) -> float:
    """The grey level at the centre of the square whose corners are ``quad`` (2,2,2) [px]."""
    x, y = np.round(quad.reshape(4, 2).mean(axis=0)).astype(int)
    h, w = image_gray.shape[:2]
    return float(image_gray[min(max(y, 0), h - 1), min(max(x, 0), w - 1)])


def noisy_corners(corners_px: np.ndarray, noise_px: float, rng: np.random.Generator) -> np.ndarray:
    """``corners_px`` plus independent Gaussian noise of std ``noise_px`` per coordinate."""
    corners_px = np.asarray(corners_px, dtype=float)
    if noise_px <= 0:
        return corners_px.copy()
    return corners_px + rng.normal(0.0, noise_px, corners_px.shape)


def board_pose(
    corners_px: np.ndarray,
    board: Chessboard,
    K: np.ndarray,
    distortion: np.ndarray | None = None,
) -> np.ndarray | None:
    """``T_cam_board`` from one image's corners (``cv2.solvePnP``, IPPE for a plane); or None."""
    ok, rvec, tvec = cv2.solvePnP(
        board.points_board,
        np.asarray(corners_px, dtype=float).reshape(-1, 1, 2),
        np.asarray(K, dtype=float),
        None if distortion is None else np.asarray(distortion, dtype=float),
        flags=cv2.SOLVEPNP_IPPE,
    )
    if not ok or not np.all(np.isfinite(tvec)):
        return None
    return geo.make_pose(cv2.Rodrigues(rvec)[0], tvec.reshape(3))


# --- intrinsic calibration -----------------------------------------------------------------

# Which lens distortion coefficients (OpenCV's k1, k2, p1, p2, k3) calibrateCamera estimates.
DISTORTION_MODELS = {
    "none": cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
    "k1,k2": cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
    "k1,k2,p1,p2,k3": 0,
}
_NAN4 = np.full(4, np.nan)


@dataclass(frozen=True, eq=False)
class IntrinsicCalibration:
    """The result of an intrinsic calibration, and its errors against the true camera.

    ``K`` is OpenCV's camera matrix (fx, fy, cx, cy in pixels), ``distortion`` the lens
    coefficients ``(k1, k2, p1, p2, k3)`` (the true camera of this course has none: it is the
    pinhole of eq 16). ``std_*`` are OpenCV's standard deviations of the estimates, from the
    spread of the residuals. When ``ok`` is False the numbers are NaN and ``message`` says why.
    """

    ok: bool
    message: str
    model: str  # a key of DISTORTION_MODELS
    n_views: int
    K: np.ndarray  # 3x3 [px]
    distortion: np.ndarray  # (5,) k1, k2, p1, p2, k3
    std_camera_px: np.ndarray  # (4,) standard deviations of fx, fy, cx, cy [px]
    std_distortion: np.ndarray  # (5,)
    rms_px: float  # RMS reprojection error over all corners [px]
    per_view_rms_px: np.ndarray  # (n_views,) [px]
    T_cam_board: tuple[np.ndarray, ...]  # the board's pose in each view, as estimated
    pixel_size_m: tuple[float, float]  # the sensor's nominal pixel size [m]
    resolution_px: tuple[int, int]
    truth: Intrinsics | None = None

    @property
    def focal_px(self) -> np.ndarray:
        """(fx, fy) [px]."""
        return np.array([self.K[0, 0], self.K[1, 1]])

    @property
    def principal_point_px(self) -> np.ndarray:
        """(cx, cy) [px]."""
        return np.array([self.K[0, 2], self.K[1, 2]])

    @property
    def intrinsics(self) -> Intrinsics | None:
        """The estimate as the course's pinhole :class:`~app.core.camera.Intrinsics` (no
        distortion).

        Only ``lambda / pixel size`` is observable: the nominal pixel width is kept, so
        ``focal_m = fx * width`` and the pixel height is ``focal_m / fy``. None if not ok.
        """
        if not self.ok:
            return None
        fx, fy = self.focal_px
        focal_m = float(fx * self.pixel_size_m[0])
        cx, cy = self.principal_point_px
        return Intrinsics(
            focal_m=focal_m,
            pixel_size_m=(self.pixel_size_m[0], focal_m / float(fy)),
            principal_point_px=(float(cx), float(cy)),
            resolution_px=self.resolution_px,
        )

    @property
    def focal_error_px(self) -> np.ndarray:
        """Estimated minus true (fx, fy) [px]; NaN without a truth."""
        if self.truth is None:
            return np.full(2, np.nan)
        return self.focal_px - np.array(self.truth.focal_px)

    @property
    def focal_error(self) -> np.ndarray:
        """Relative error of (fx, fy) [fraction]."""
        if self.truth is None:
            return np.full(2, np.nan)
        return self.focal_error_px / np.array(self.truth.focal_px)

    @property
    def principal_point_error_px(self) -> np.ndarray:
        """Estimated minus true (cx, cy) [px]."""
        if self.truth is None:
            return np.full(2, np.nan)
        return self.principal_point_px - np.array(self.truth.principal_point_px)


def _failed_intrinsics(message, model, n, pixel_size, resolution, truth) -> IntrinsicCalibration:
    return IntrinsicCalibration(
        False, message, model, n, np.full((3, 3), np.nan), np.full(5, np.nan), _NAN4,
        np.full(5, np.nan), float("nan"), np.full(n, np.nan), (), pixel_size, resolution, truth,
    )  # fmt: skip


def calibrate_intrinsics(
    corners_px: Sequence[np.ndarray],
    board: Chessboard,
    resolution_px: tuple[int, int],
    model: str = "k1,k2",
    pixel_size_m: tuple[float, float] = (10e-6, 10e-6),
    truth: Intrinsics | None = None,
) -> IntrinsicCalibration:
    """Intrinsic parameters from views of ``board`` (``cv2.calibrateCameraExtended``).

    ``corners_px``: the corners (N,2) found in each view. The estimate minimises the
    reprojection error of all corners through the pinhole projection (16) plus the lens
    distortion ``model`` (a key of :data:`DISTORTION_MODELS`), over K, the distortion and
    the board's pose in every view (Zhang's method; initial values from the views'
    homographies). ``truth`` is only used for the errors. A calibration that cannot be made
    (fewer than 2 views, a degenerate set) is returned with ``ok=False``, never raised.
    """
    if model not in DISTORTION_MODELS:
        raise ValueError(f"distortion model {model!r}: expected one of {list(DISTORTION_MODELS)}")
    views = [np.asarray(c, dtype=float).reshape(-1, 1, 2) for c in corners_px]
    n = len(views)
    pixel_size = tuple(float(s) for s in pixel_size_m)
    resolution = tuple(int(r) for r in resolution_px)
    if n < 2:
        return _failed_intrinsics(
            f"{n} view(s): a calibration needs at least 2 views of the board "
            "(3 or more, tilted differently, to be reliable)",
            model, n, pixel_size, resolution, truth,
        )  # fmt: skip
    objects = [board.points_board] * n
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    try:
        rms, K, dist, rvecs, tvecs, std_in, _, per_view = cv2.calibrateCameraExtended(
            objects, views, resolution, None, np.zeros(5), flags=DISTORTION_MODELS[model],
            criteria=criteria,
        )  # fmt: skip
    except cv2.error as err:
        reason = str(err).strip().splitlines()[-1][:160]
        return _failed_intrinsics(
            f"calibrateCamera failed ({reason})", model, n, pixel_size, resolution, truth
        )
    if not (np.all(np.isfinite(K)) and K[0, 0] > 0 and K[1, 1] > 0):
        return _failed_intrinsics(
            "calibrateCamera returned no usable camera matrix (degenerate views)",
            model, n, pixel_size, resolution, truth,
        )  # fmt: skip
    std = np.asarray(std_in, dtype=float).reshape(-1)
    poses = tuple(
        geo.make_pose(cv2.Rodrigues(r)[0], np.asarray(t, dtype=float).reshape(3))
        for r, t in zip(rvecs, tvecs, strict=True)
    )
    return IntrinsicCalibration(
        True, f"{n} views, RMS reprojection error {rms:.3f} px", model, n, np.asarray(K, float),
        np.asarray(dist, float).reshape(-1)[:5], std[:4], std[4:9], float(rms),
        np.asarray(per_view, float).reshape(-1), poses, pixel_size, resolution, truth,
    )  # fmt: skip


# --- hand-eye calibration ------------------------------------------------------------------

HAND_EYE_METHODS = {
    "Tsai": cv2.CALIB_HAND_EYE_TSAI,
    "Park": cv2.CALIB_HAND_EYE_PARK,
    "Horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "Andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "Daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


@dataclass(frozen=True, eq=False)
class HandEyeCalibration:
    """The result of a hand/eye calibration (``e_x_c``), and its error against the truth.

    ``axes_spread_deg``: the largest angle between the rotation axes of the arm's motions
    (0 means all about parallel axes: then ``e_x_c`` is not determined).
    """

    ok: bool
    message: str
    method: str  # a key of HAND_EYE_METHODS
    n_stations: int  # arm poses; n_stations - 1 motions
    T_ee_cam: np.ndarray  # 4x4, the estimate (NaN if not ok)
    axes_spread_deg: float
    truth: np.ndarray | None = None
    T_cam_board: tuple[np.ndarray, ...] = field(default=())  # the measured board poses

    @property
    def errors(self) -> tuple[float, float]:
        """(translation [mm], rotation [deg]) errors of ``T_ee_cam``; NaN without a truth."""
        if self.truth is None or not self.ok:
            return (float("nan"), float("nan"))
        return pose_error(self.truth, self.T_ee_cam)


def _axes_spread_deg(T_base_ee: Sequence[np.ndarray]) -> float:
    """The largest angle [deg, 0-90] between the rotation axes of the motions from station 0."""
    axes = []
    for T in T_base_ee[1:]:
        w = geo.rotation_to_angle_axis(T_base_ee[0][:3, :3].T @ T[:3, :3])
        if np.linalg.norm(w) > 1e-9:
            axes.append(w / np.linalg.norm(w))
    spread = 0.0
    for i, a in enumerate(axes):
        for b in axes[i + 1 :]:
            spread = max(spread, float(np.degrees(np.arccos(min(1.0, abs(float(a @ b)))))))
    return spread


def calibrate_hand_eye(
    T_base_ee: Sequence[np.ndarray],
    T_cam_board: Sequence[np.ndarray],
    method: str = "Tsai",
    truth: np.ndarray | None = None,
) -> HandEyeCalibration:
    """``T_ee_cam`` from arm stations (``cv2.calibrateHandEye``): the hand/eye problem (II-E).

    At every station i the board is still: ``T_base_ee_i X T_cam_board_i = T_base_board``
    with ``X = T_ee_cam``. Two stations give ``A X = X B`` with the hand's motion
    ``A = T_base_ee_j^-1 T_base_ee_i`` (from the kinematics) and the camera's
    ``B = T_cam_board_j T_cam_board_i^-1`` (from the images). At least 3 stations (2 motions
    about non-parallel axes) are needed; otherwise ``ok`` is False, or the result is as poor
    as ``axes_spread_deg`` says. ``truth`` is only used for the errors.
    """
    if method not in HAND_EYE_METHODS:
        raise ValueError(f"hand-eye method {method!r}: expected one of {list(HAND_EYE_METHODS)}")
    n = len(T_base_ee)
    if len(T_cam_board) != n:
        raise ValueError(f"{n} hand poses but {len(T_cam_board)} board poses")
    nan = np.full((4, 4), np.nan)
    spread = _axes_spread_deg(T_base_ee) if n > 1 else 0.0
    if n < 3:
        message = f"{n} station(s): hand/eye calibration needs at least 3 (2 motions)"
        return HandEyeCalibration(False, message, method, n, nan, spread, truth, tuple(T_cam_board))
    try:
        R, t = cv2.calibrateHandEye(
            [T[:3, :3] for T in T_base_ee], [T[:3, 3] for T in T_base_ee],
            [T[:3, :3] for T in T_cam_board], [T[:3, 3] for T in T_cam_board],
            method=HAND_EYE_METHODS[method],
        )  # fmt: skip
    except cv2.error as err:
        reason = str(err).strip().splitlines()[-1][:160]
        message = f"calibrateHandEye failed ({reason})"
        return HandEyeCalibration(False, message, method, n, nan, spread, truth, tuple(T_cam_board))
    T = geo.make_pose(np.asarray(R, float), np.asarray(t, float).reshape(3))
    if not np.all(np.isfinite(T)) or abs(np.linalg.det(T[:3, :3]) - 1.0) > 1e-6:
        message = "calibrateHandEye returned no valid pose (degenerate motions)"
        return HandEyeCalibration(False, message, method, n, nan, spread, truth, tuple(T_cam_board))
    message = f"{n} stations ({n - 1} motions), axes spread {spread:.0f} deg"
    return HandEyeCalibration(True, message, method, n, T, spread, truth, tuple(T_cam_board))

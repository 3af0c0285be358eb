"""Synthetic images of a chessboard calibration grid (OpenCV), for camera calibration (II-E).

The board lies in the z = 0 plane of its own frame, origin at its centre, x along its columns
and y along its rows (down the sheet): a camera that sees the board upright has the board's axes
parallel to its own. Its inner corners are the calibration points, numbered as OpenCV's
``findChessboardCorners`` numbers them: row by row, x fastest.

An image is one ``warpPerspective`` of the board's texture (a blank sheet when seen from
behind) by the plane's homography ``K [r1 r2 t] S`` (``S``: texture pixels to metres on the
plane), drawn at ``supersample`` times the resolution and averaged down (no aliasing on the
square edges), then blurred by a Gaussian of ``blur_px`` (the lens' point-spread function):
the corners found in such images lie within 0.1 px of the true projections, 0.03 px RMS
(tests/test_calibration.py measures it).
Pixel coordinates are OpenCV's: the centre of pixel (i, j) is at (i, j). Images are grey
(uint8) unless said otherwise; colours are BGR.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from app.core.camera import Intrinsics

__all__ = ["Chessboard", "GridRenderer"]

WALL = 80  # grey level behind the board
DARK, LIGHT = 25, 235  # grey levels of the squares
MAT = 160  # grey level around the sheet in 3D views (the texture there is square)


@dataclass(frozen=True)
class Chessboard:
    """A printed chessboard: ``cols`` x ``rows`` inner corners, squares of ``square_m``.

    With ``cols`` odd and ``rows`` even (9 x 6) a half turn maps dark squares onto light ones,
    so the corner order can be read from the image
    (:func:`app.calibration.calibrate.detect_corners`).
    The sheet has a light border of ``margin_squares`` squares (the detector needs it).
    """

    cols: int = 9
    rows: int = 6
    square_m: float = 0.025  # [m]
    margin_squares: int = 1

    def __post_init__(self) -> None:
        if self.cols < 3 or self.rows < 3:
            raise ValueError(f"a chessboard needs at least 3 x 3 inner corners, got {self}")
        if not self.square_m > 0:
            raise ValueError(f"the squares must have a positive size, got {self.square_m} m")

    @property
    def pattern_size(self) -> tuple[int, int]:
        """(cols, rows): what ``findChessboardCorners`` takes."""
        return (self.cols, self.rows)

    @property
    def n_corners(self) -> int:
        return self.cols * self.rows

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the sheet, border included [m]."""
        border = 2 * self.margin_squares
        return (
            (self.cols + 1 + border) * self.square_m,
            (self.rows + 1 + border) * self.square_m,
        )

    @cached_property
    def points_board(self) -> np.ndarray:
        """The inner corners (cols * rows, 3) in the board frame [m], OpenCV's order."""
        i, j = np.meshgrid(np.arange(self.cols), np.arange(self.rows))
        x = (i.ravel() - (self.cols - 1) / 2.0) * self.square_m
        y = (j.ravel() - (self.rows - 1) / 2.0) * self.square_m
        return np.column_stack([x, y, np.zeros(self.n_corners)])

    @property
    def outline_board(self) -> np.ndarray:
        """The sheet's four corners (4,3) [m], in the board frame."""
        w, h = self.size_m
        return np.array(
            [[-w / 2, -h / 2, 0.0], [w / 2, -h / 2, 0.0], [w / 2, h / 2, 0.0], [-w / 2, h / 2, 0.0]]
        )

    def is_dark(self, a: int, b: int) -> bool:
        """Whether square (a, b) is dark; squares count from 0 at the board's (-x, -y) corner.

        Square (a, b) lies between inner-corner columns a - 1 and a, rows b - 1 and b.
        """
        return (a + b) % 2 == 0

    def texture(self, texels_per_square: int) -> np.ndarray:
        """The sheet as a grey image (rows along the board's y), ``texels_per_square`` a side."""
        p = int(texels_per_square)
        m = self.margin_squares
        w, h = (self.cols + 1 + 2 * m) * p, (self.rows + 1 + 2 * m) * p
        tex = np.full((h, w), LIGHT, np.uint8)
        for a in range(self.cols + 1):
            for b in range(self.rows + 1):
                if self.is_dark(a, b):
                    x0, y0 = (a + m) * p, (b + m) * p
                    tex[y0 : y0 + p, x0 : x0 + p] = DARK
        return tex


class GridRenderer:
    """Renders ``board`` as seen by a pinhole camera with the (true) ``intrinsics``."""

    def __init__(
        self,
        intrinsics: Intrinsics,
        board: Chessboard = Chessboard(),
        texels_per_square: int = 32,
        supersample: int = 2,
        blur_px: float = 0.6,  # [px] std of the Gaussian point-spread function
    ):
        self.intrinsics = intrinsics
        self.board = board
        self.supersample = int(supersample)
        self.blur_px = float(blur_px)
        self.texture = board.texture(texels_per_square)
        self._back = np.full_like(self.texture, LIGHT)  # the sheet seen from behind: blank
        w, h = board.size_m
        m = board.square_m / texels_per_square  # [m] per texel
        # Texel (a, b) -> plane point (X, Y, 1) [m]: texel a covers [a - 1/2, a + 1/2], so the
        # sheet's edge (texel coordinate -1/2) falls at X = -w / 2.
        self.S = np.array([[m, 0.0, m / 2 - w / 2], [0.0, m, m / 2 - h / 2], [0.0, 0.0, 1.0]])

    def homography(self, T_cam_board: np.ndarray) -> np.ndarray:
        """The 3x3 map from texels to image pixels: ``K [r1 r2 t] S``."""
        R, t = T_cam_board[:3, :3], T_cam_board[:3, 3]
        return self.intrinsics.K @ np.column_stack([R[:, 0], R[:, 1], t]) @ self.S

    def visible(self, T_cam_board: np.ndarray) -> bool:
        """The whole sheet is in front of the camera (else nothing is drawn)."""
        corners = self.board.outline_board @ T_cam_board[:3, :3].T + T_cam_board[:3, 3]
        return bool(np.all(corners[:, 2] > 1e-3))

    @staticmethod
    def front_side(T_cam_board: np.ndarray) -> bool:
        """The camera is on the printed side of the sheet (the board's -z side)."""
        return bool(T_cam_board[:3, 2] @ T_cam_board[:3, 3] > 0)

    def render(
        self,
        T_cam_board: np.ndarray,
        sensor_noise: float = 0.0,  # [grey levels] std of Gaussian intensity noise
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The grey image (h, w) uint8 of the board at ``T_cam_board``."""
        w, h = self.intrinsics.resolution_px
        s = self.supersample
        if not self.visible(T_cam_board):
            image = np.full((h, w), WALL, np.uint8)
        else:
            # Supersampled pixel centre x_s sees image coordinate (x_s - (s - 1) / 2) / s.
            A = np.array([[s, 0.0, (s - 1) / 2.0], [0.0, s, (s - 1) / 2.0], [0.0, 0.0, 1.0]])
            texture = self.texture if self.front_side(T_cam_board) else self._back
            big = cv2.warpPerspective(
                texture,
                A @ self.homography(T_cam_board),
                (w * s, h * s),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=WALL,
            )
            image = cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA) if s > 1 else big
            if self.blur_px > 0:
                image = cv2.GaussianBlur(image, (0, 0), self.blur_px)
        if sensor_noise > 0:
            rng = rng or np.random.default_rng()
            noisy = image + rng.normal(0.0, sensor_noise, image.shape)
            image = np.clip(np.round(noisy), 0, 255).astype(np.uint8)
        return image

    def texture_rgb_square(self, side_px: int = 256) -> tuple[np.ndarray, float]:
        """The sheet centred on a square RGB image, and that square's side [m] (for 3D views)."""
        w, h = self.board.size_m
        side_m = max(w, h)
        scale = side_px / side_m
        tw, th = int(round(w * scale)), int(round(h * scale))
        sheet = cv2.resize(self.texture, (tw, th), interpolation=cv2.INTER_AREA)
        out = np.full((side_px, side_px), MAT, np.uint8)
        x0, y0 = (side_px - tw) // 2, (side_px - th) // 2
        out[y0 : y0 + th, x0 : x0 + tw] = sheet
        return np.ascontiguousarray(np.repeat(out[:, :, None], 3, axis=2)), side_m

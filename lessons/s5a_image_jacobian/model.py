"""The numbers of lesson 5a: the points, their Jacobians (47) and the stack (48), per setting.

The sign convention (app/core/features.py): (47) is a point moving with screw (T, Omega) before
a fixed camera; a camera moving with screw v among static points sees them move with -v.
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.features import jacobian_camera_motion, jacobian_point_motion
from app.course.lesson import Choice
from app.course.scene_loop import SceneLoop

ID = "5a-image-jacobian"

INTRINSICS = Intrinsics()  # lambda = 8 mm, 10 um pixels: 800 px focal length, 640 x 480
GRID = (12, 9)  # arrows across x 'down' the image of one field
DISPLAY_S = 0.05  # an arrow is the image displacement in 0.05 s of a unit motion [s]
# Where the extra points of the stack (48) sit, relative to the main point: [du, dv] [px], dz [m].
EXTRA_OFFSETS = np.array(
    [
        [-200.0, -120.0, 0.1],
        [180.0, -100.0, -0.05],
        [20.0, 150.0, 0.2],
        [-150.0, 100.0, -0.1],
        [200.0, 140.0, 0.15],
    ]
)
# T_world_cam: the camera 0.5 m above the floor, looking along world +x (z_cam -> +x_world,
# x_cam -> -y_world, y_cam -> -z_world).
T_WORLD_CAM = geo.make_pose(
    np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.0, 0.0, 0.5]
)


class Motion(Choice):
    """Who moves: the point before a fixed camera (47), or the camera among static points."""

    POINT = "point (47)"
    CAMERA = "camera"


class Column(Choice):
    """Which column of the Jacobian is drawn as a field (all six: a 2 x 3 mosaic); the others
    are :data:`app.core.jacobian_fields.COLUMN_NAMES`, in the screw's order."""

    ALL = "all six"
    TX = "Tx"
    TY = "Ty"
    TZ = "Tz"
    WX = "wx"
    WY = "wy"
    WZ = "wz"


def points_cam(params) -> np.ndarray:
    """The ``n_points`` points (n,3) [m] in the camera frame; the first is seen at pixel
    (u_px, v_px) with depth z_m, the others at fixed pixel and depth offsets from it."""
    main = np.array([params["u_px"], params["v_px"], params["z_m"]])
    pxz = np.vstack([main, main + EXTRA_OFFSETS[: params["n_points"] - 1]])
    uv = INTRINSICS.px_to_image(pxz[:, :2])
    return np.c_[uv * pxz[:, 2:3] / INTRINSICS.focal_m, pxz[:, 2]]


def sign(params) -> float:
    """+1 for a moving point (47), -1 for a moving camera."""
    return 1.0 if params["motion"] == Motion.POINT else -1.0


class Analysis:
    """The Jacobians of one setting of the parameters."""

    def __init__(self, params):
        self.params = dict(params)

    @cached_property
    def points(self) -> np.ndarray:
        return points_cam(self.params)

    @cached_property
    def uv(self) -> np.ndarray:
        """Image-plane points (n,2) [m] by (16)."""
        P = self.points
        return INTRINSICS.focal_m * P[:, :2] / P[:, 2:3]

    @cached_property
    def J(self) -> np.ndarray:
        """The main point's 2x6 Jacobian (47) (negated for a moving camera)."""
        return self.stacked[:2]

    @cached_property
    def stacked(self) -> np.ndarray:
        """The stacked (2n x 6) Jacobian (48)."""
        jac = jacobian_point_motion if sign(self.params) > 0 else jacobian_camera_motion
        return jac(self.uv, self.points[:, 2], INTRINSICS.focal_m)

    @cached_property
    def singular_values(self) -> np.ndarray:
        return np.linalg.svd(self.stacked, compute_uv=False)

    @cached_property
    def rank(self) -> int:
        return int(np.linalg.matrix_rank(self.stacked))

    @cached_property
    def in_image(self) -> np.ndarray:
        return INTRINSICS.in_image(INTRINSICS.image_to_px(self.uv))

    def metrics(self) -> dict:
        J = self.J
        return {
            "u_mm": 1e3 * float(self.uv[0, 0]),
            "v_mm": 1e3 * float(self.uv[0, 1]),
            "z_m": float(self.points[0, 2]),
            "lambda_over_z": float(J[0, 0]),
            "J_rows": float(self.stacked.shape[0]),
            "rank": float(self.rank),
            "sigma_min": float(self.singular_values[-1]),
            "sign": sign(self.params),
        }


@lru_cache(maxsize=8)
def _analysis(setting: tuple) -> Analysis:
    return Analysis(dict(setting))


def analysis(loop: SceneLoop) -> Analysis:
    """The analysis of the loop's current parameters (one per setting, cached)."""
    return _analysis(tuple(sorted(loop.params.items())))


def measure(loop: SceneLoop) -> dict:
    """The numbers of the current setting (the record's row, the headless metrics)."""
    return analysis(loop).metrics()

"""The geometry of lesson 2c: the box, the calibration cube, and the three camera models
compared on them (perspective (16), scaled orthography (17), the affine camera (18) fitted by
regression, and the Taylor expansion of (16) it tends to).

Everything is in the camera frame (x right, y down, z forward) and on the image plane in
metres; errors are converted to pixels for the student.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from app.core import geometry as geo
from app.core.camera import (
    AffineFit,
    AffineProjection,
    Camera,
    Intrinsics,
    ScaledOrthographicProjection,
    fit_affine,
    perspective_linearization,
)
from app.course.lesson import Choice
from app.course.scene_loop import SceneLoop

BOX_SIZE_M = (0.2, 0.15)  # width (camera x) and height (camera y) of the box [m]
DEPTH_MAX_M = 1.0  # the largest box depth the student can set [m]
NEAR_M = 0.05  # every box corner and calibration point must be this far in front [m]
PATCH_STEPS = (-0.5, 0.0, 0.5)  # the calibration cube: 3 x 3 x 3 points, side patch_m
SWEEP_SAMPLES = 41  # samples of the plots
INTRINSICS = Intrinsics()  # lambda = 8 mm, 10 um pixels: 800 px focal length, 640 x 480

# T_world_cam: the camera 0.6 m above the floor, looking along world +x (z_cam -> +x_world,
# x_cam -> -y_world, y_cam -> -z_world).
T_WORLD_CAM = geo.make_pose(
    np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [-0.2, 0.0, 0.6]
)


# The 12 edges of the box; corners 0-3 are the front face, 4-7 the back face.
EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4)) + tuple(
    (i, i + 4) for i in range(4)
)


class DataCamera(Choice):
    """The camera that images the calibration points of the regression."""

    PERSPECTIVE = "perspective"  # the real camera (16)
    ORTHOGRAPHIC = "orthographic"  # an ideal scaled-orthographic one (17): exactly affine data


# --- the geometry ------------------------------------------------------------------------


def box_corners(params) -> np.ndarray:
    """The 8 corners (8,3) [m] of the box in the camera frame; 0-3 front face, 4-7 back."""
    w, h = BOX_SIZE_M
    d = params["depth_m"]
    centre = np.array([params["offset_x_m"], params["offset_y_m"], params["distance_m"]])
    face = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
    front = np.c_[face, np.full(4, -d / 2.0)]
    back = np.c_[face, np.full(4, d / 2.0)]
    return centre + np.vstack([front, back])


def fit_point(params) -> np.ndarray:
    """The fit point P0 (3,) [m] on the box's depth axis, ``fit_at`` half-depths from the centre."""
    return np.array(
        [
            params["offset_x_m"],
            params["offset_y_m"],
            params["distance_m"] + params["fit_at"] * params["depth_m"] / 2.0,
        ]
    )


def calibration_points(params) -> np.ndarray:
    """The 27 points (27,3) [m] of the calibration cube of side ``patch_m`` around P0."""
    grid = np.array([(a, b, c) for a in PATCH_STEPS for b in PATCH_STEPS for c in PATCH_STEPS])
    return fit_point(params) + params["patch_m"] * grid


def _error_px(uv_model: np.ndarray, uv_true: np.ndarray) -> np.ndarray:
    """Distances (N,) [px] between two sets of image-plane points (N,2) [m]."""
    d = (uv_model - uv_true) / np.asarray(INTRINSICS.pixel_size_m)
    return np.sqrt(np.sum(d * d, axis=1))


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


@dataclass
class Analysis:
    """The three models for one setting of the parameters, and their errors."""

    params: dict

    @cached_property
    def corners(self) -> np.ndarray:
        return box_corners(self.params)

    @cached_property
    def patch(self) -> np.ndarray:
        return calibration_points(self.params)

    @cached_property
    def P0(self) -> np.ndarray:
        return fit_point(self.params)

    @cached_property
    def nearest_m(self) -> float:
        """The smallest depth of a corner or calibration point [m]."""
        return float(min(self.corners[:, 2].min(), self.patch[:, 2].min()))

    @property
    def ok(self) -> bool:
        return self.nearest_m >= NEAR_M

    @property
    def problem(self) -> str:
        """Why the models cannot be compared ("" if they can)."""
        if self.ok:
            return ""
        return (
            f"the box or the calibration cube comes within {100 * NEAR_M:.0f} cm of the camera "
            f"(nearest point at z = {self.nearest_m:.2f} m): increase distance_m or reduce "
            "depth_m / patch_m"
        )

    @cached_property
    def ortho(self) -> ScaledOrthographicProjection:
        """Eq (17) with the reference depth of the box's centroid."""
        return ScaledOrthographicProjection.about_centroid(self.corners)

    @property
    def data_model(self) -> ScaledOrthographicProjection | None:
        """The camera that images the calibration points (None: perspective)."""
        return self.ortho if self.params["data"] == DataCamera.ORTHOGRAPHIC else None

    @cached_property
    def fit(self) -> AffineFit:
        """Eq (18) fitted to the calibration cube's correspondences (perspective or ortho)."""
        return fit_affine(self.patch, project_uv(self.patch, self.data_model))

    @cached_property
    def taylor(self) -> AffineProjection:
        return perspective_linearization(self.P0, INTRINSICS.focal_m)

    def uv(self, model, points: np.ndarray | None = None) -> np.ndarray:
        """Image-plane points (N,2) [m] of the box corners (or ``points``) by ``model``."""
        return project_uv(self.corners if points is None else points, model)

    def errors_px(self, model, points: np.ndarray | None = None) -> np.ndarray:
        """Per point distance [px] between ``model`` and perspective (16)."""
        return _error_px(self.uv(model, points), self.uv(None, points))

    def metrics(self) -> dict:
        """The numbers of this setting (NaN where the models cannot be compared)."""
        return dict(self._metrics)

    @cached_property
    def _metrics(self) -> dict:
        d, z_bar = self.params["depth_m"], self.params["distance_m"]
        out = {"depth_ratio": d / z_bar, "nearest_m": self.nearest_m}
        names = (
            "ortho_rms_px",
            "ortho_max_px",
            "affine_rms_px",
            "affine_max_px",
            "affine_front_rms_px",
            "affine_back_rms_px",
            "affine_at_fit_px",
            "taylor_rms_px",
            "taylor_max_px",
            "fit_residual_px",
            "fit_vs_taylor",
        )
        if not self.ok:
            return {**out, **dict.fromkeys(names, float("nan")), "fit_rank": 0}
        ortho = self.errors_px(self.ortho)
        affine = self.errors_px(self.fit.model)
        taylor = self.errors_px(self.taylor)
        A_taylor = self.taylor.A
        residual = self.fit.residuals_m / np.asarray(INTRINSICS.pixel_size_m)
        values = (
            _rms(ortho),
            float(ortho.max()),
            _rms(affine),
            float(affine.max()),
            _rms(affine[:4]),
            _rms(affine[4:]),
            float(self.errors_px(self.fit.model, self.P0[None])[0]),
            _rms(taylor),
            float(taylor.max()),
            float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))),
            float(np.linalg.norm(self.fit.model.A - A_taylor) / np.linalg.norm(A_taylor)),
        )
        return {**out, **dict(zip(names, values, strict=True)), "fit_rank": self.fit.rank}


def project_uv(points: np.ndarray, model=None) -> np.ndarray:
    """Image-plane points (N,2) [m] of ``points`` (N,3) by ``model`` (None: perspective)."""
    camera = Camera(INTRINSICS) if model is None else Camera(INTRINSICS, model)
    return camera.project(points).uv


def depth_sweep(params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RMS errors [px] of (17) and of the fitted (18) as the box depth goes from 0 to its
    maximum at the current distance: (depth / distance, ortho, affine), valid settings only."""
    ratio, ortho, affine = [], [], []
    for d in np.linspace(0.0, DEPTH_MAX_M, SWEEP_SAMPLES):
        a = Analysis({**params, "depth_m": float(d)})
        if a.ok:
            ratio.append(d / params["distance_m"])
            ortho.append(_rms(a.errors_px(a.ortho)))
            affine.append(_rms(a.errors_px(a.fit.model)))
    return np.array(ratio), np.array(ortho), np.array(affine)


def axis_sweep(analysis: Analysis) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Errors [px] of each model at points on the box's depth axis, against their signed
    distance z - z0 [m] from the fit point (within the box's depth, at least +-5 cm)."""
    p = analysis.params
    half = max(p["depth_m"] / 2.0, 0.05)
    centre_z = p["distance_m"]
    z = np.linspace(centre_z - half, centre_z + half, SWEEP_SAMPLES)
    z = z[z >= NEAR_M]
    points = np.c_[np.full_like(z, p["offset_x_m"]), np.full_like(z, p["offset_y_m"]), z]
    series = {
        "scaled orthographic (17)": analysis.errors_px(analysis.ortho, points),
        "affine fit (18)": analysis.errors_px(analysis.fit.model, points),
        "Taylor at P0": analysis.errors_px(analysis.taylor, points),
    }
    return z - analysis.P0[2], series


def analysis(loop: SceneLoop) -> Analysis:
    """The analysis of the loop's current parameters (computed once per setting)."""
    key = tuple(sorted(loop.params.items()))
    if loop.state.get("key") != key:
        loop.state["key"] = key
        loop.state["analysis"] = Analysis(dict(loop.params))
        loop.state.pop("view", None)
    return loop.state["analysis"]


def setting_metrics(loop: SceneLoop) -> dict:
    """The numbers of the loop's current setting (the record's row, the headless metrics)."""
    return analysis(loop).metrics()

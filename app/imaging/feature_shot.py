"""One camera image of the feature target of Section II-D, measured and compared with F(pose).

:func:`take` renders the target at a pose (:class:`~app.imaging.render_features.FeatureRenderer`),
measures its feature parameters with OpenCV (:func:`app.core.feature_params.measure_features`)
and computes them from geometry, the map ``F: T -> F`` of eq (19) through the plane's
homography ``H = K [r1 r2 t]`` (16) (:func:`app.core.feature_params.project_features`). The
two are compared against a tolerance: the most the rendering's anti-aliasing can misplace an
edge (:func:`~app.imaging.render_features.edge_bound_px`) plus each measuring method's own bias
(:func:`app.core.feature_params.method_biases`). Pixels throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core import feature_params as fp
from app.core.camera import Intrinsics
from app.imaging.render_features import FeatureRenderer, edge_bound_px

__all__ = ["Shot", "take"]


@dataclass
class Shot:
    """One camera image of the target and everything measured and computed on it."""

    T_cam_target: np.ndarray
    image_bgr: np.ndarray  # the rendered image (no overlay)
    analytic: fp.Features  # F(pose): the projection of the known shapes
    measured: fp.Features  # OpenCV on the image
    difference: dict[str, float]  # [px] fp.discrepancies
    tolerance: dict[str, float]  # [px] fp.tolerances
    bias: dict[str, float]  # [px] fp.method_biases
    edge_px: float  # the rendering's edge bound [px]
    supersample: int  # S: S x S sample rays per pixel

    def worst_ratio(self) -> float:
        """The largest difference / tolerance (0 if nothing could be compared)."""
        return max((self.difference[k] / self.tolerance[k] for k in self.difference), default=0.0)


def take(
    T_cam_target: np.ndarray,
    target: fp.FeatureTarget,
    intrinsics: Intrinsics,
    supersample: int = 4,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
    renderer: FeatureRenderer | None = None,
) -> Shot:
    """Render ``target`` at ``T_cam_target`` (S x S samples a pixel, Gaussian ``noise`` [grey
    levels] from ``rng``), measure it, and compare with F(pose)."""
    renderer = renderer or FeatureRenderer(target, intrinsics)
    H = fp.homography(T_cam_target, intrinsics.K)
    image = renderer.render(T_cam_target, supersample, noise, rng)
    analytic = fp.project_features(target, H)
    measured = fp.measure_features(image, target)
    bias = fp.method_biases(target, H)
    edge = edge_bound_px(supersample, target)
    return Shot(
        T_cam_target, image, analytic, measured, fp.discrepancies(analytic, measured),
        fp.tolerances(analytic, bias, edge), bias, edge, supersample,
    )  # fmt: skip

"""Image trails as data (:class:`~app.course.view.ImageTrail`), and another run's trails drawn
under an image's marks: what a view gives an :class:`~app.course.view.ImagePanel` so that the
UI can show the previous run's trails in the next run's image."""

from __future__ import annotations

import numpy as np

from app.course.view import ImageTrail
from app.imaging.palette import bgr

__all__ = ["feature_trails", "under_marks"]


def feature_trails(trails_px: np.ndarray | None, color) -> tuple[ImageTrail, ...]:
    """One trail per feature of ``trails_px`` (M,N,2) [px] (M samples of N features, oldest
    first), all in ``color`` (RGB); none for fewer than two samples."""
    if trails_px is None or len(trails_px) < 2:
        return ()
    trails = np.asarray(trails_px, dtype=float)
    return tuple(ImageTrail(trails[:, i].copy(), tuple(color)) for i in range(trails.shape[1]))


def under_marks(trails: tuple[ImageTrail, ...]) -> list[tuple[np.ndarray, tuple[int, int, int]]]:
    """``trails`` as :meth:`~app.imaging.target_layers.LayeredTargetRenderer.with_marks` and
    :func:`~app.imaging.annotate.draw_path` take them: (points, BGR colour)."""
    return [(trail.points_px, bgr(trail.color)) for trail in trails]

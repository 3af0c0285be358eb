"""One camera image for two eye-in-hand runs side by side (tutorial V-F: IBVS against PBVS).

The first run's camera view is rendered as lesson 5d draws it (:class:`TargetRenderer`: the
target, its dots, the goal rings and the whole trails); the second run's dots and trails are
drawn over it in the colour of what a controller believes (violet). Returned as RGB;
:meth:`PairImage.panel` also gives both runs' trails as data and draws the image again with a
previous pair's trails under its marks.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from app.course.view import ImagePanel, ImageTrail
from app.course.views.trails import feature_trails, under_marks
from app.imaging import palette
from app.imaging.annotate import draw_path
from app.imaging.render import SHIFT, SUB, TRAIL, Overlay
from app.imaging.target_layers import LayeredTargetRenderer, TargetLayer

__all__ = ["PairImage"]


@dataclass(frozen=True)
class _PairMarks:
    """What the image shows of both runs at one instant (the first run's as an overlay)."""

    layer: TargetLayer
    overlay: Overlay
    second_trails_px: np.ndarray  # (M,N,2) the second run's feature paths
    second_dots_px: np.ndarray  # (N,2) where the second run's features are now


class PairImage:
    """One camera image for both runs of a pair (``pair.loops``: the IBVS loop, then the PBVS
    one): the IBVS camera's view with its dots and whole trails (as lesson 5d draws them),
    the PBVS run's dots and trails over it in violet."""

    second_bgr = palette.bgr(palette.ESTIMATE)

    def __init__(self, scene):
        self.renderer = LayeredTargetRenderer(scene.camera.intrinsics, scene.points_target)

    def __call__(self, pair) -> np.ndarray:
        return self._draw(self._marks(pair), ())

    def panel(self, pair, name: str = "camera image", caption: str = "") -> ImagePanel:
        """The image as a panel, with both runs' trails (the IBVS run's in the trail colour,
        the PBVS run's in violet) and the means to draw it with a previous pair's trails."""
        marks = self._marks(pair)
        trails = feature_trails(marks.overlay.trails_px, TRAIL[::-1]) + feature_trails(
            marks.second_trails_px, palette.ESTIMATE
        )
        return ImagePanel(
            name,
            self._draw(marks, ()),
            caption,
            trails=trails,
            ghosted=functools.partial(self._draw, marks),
        )

    def _marks(self, pair) -> _PairMarks:
        ibvs, pbvs = pair.loops
        rec = ibvs.recorder
        desired = ibvs.controller.desired_px
        failed = ibvs.stopped and not ibvs.converged
        if len(rec) and not failed:
            T_cam_target = rec.rows["T_cam_target"][-1]
            features = np.asarray(rec.rows["features_px"][-1]).reshape(-1, 2)
        else:
            obs = ibvs.scene.observe()
            T_cam_target, features = obs.T_cam_target, obs.projection.px
        trails = rec.latest("features_px").reshape(-1, len(desired), 2)
        overlay = Overlay(features, desired, trails, ibvs.stop_reason if failed else "")
        n = len(pbvs.desired_px)
        return _PairMarks(
            self.renderer.target_layer(T_cam_target),
            overlay,
            pbvs.recorder.latest("features_px").reshape(-1, n, 2),
            np.array(pbvs.scene.observe().target.px, dtype=float).reshape(-1, 2),
        )

    def _draw(self, marks: _PairMarks, under: tuple[ImageTrail, ...]) -> np.ndarray:
        """The RGB image of ``marks``, with ``under`` (a previous pair's trails) under it."""
        image = self.renderer.with_marks(marks.layer, marks.overlay, under_marks(under))
        self._draw_second(image, marks)
        return np.ascontiguousarray(image[:, :, ::-1])

    def _draw_second(self, image_bgr: np.ndarray, marks: _PairMarks) -> None:
        """The second run's feature trails and dots, in place (BGR)."""
        for i in range(marks.second_trails_px.shape[1]):
            draw_path(image_bgr, marks.second_trails_px[:, i], self.second_bgr, 2)
        for p in marks.second_dots_px:
            if np.all(np.isfinite(p)) and np.all(np.abs(p) < 1e5):
                c = (int(round(p[0] * SUB)), int(round(p[1] * SUB)))
                cv2.circle(image_bgr, c, 4 * SUB, self.second_bgr, -1, cv2.LINE_AA, SHIFT)

"""One camera image for two eye-in-hand runs side by side (tutorial V-F: IBVS against PBVS).

The first run's camera view is rendered as lesson 5d draws it (:class:`TargetRenderer`: the
target, its dots, the goal rings and the whole trails); the second run's dots and trails are
drawn over it in the colour of what a controller believes (violet). Returned as RGB.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.imaging import palette
from app.imaging.render import SHIFT, SUB, Overlay, TargetRenderer

__all__ = ["PairImage"]


class PairImage:
    """One camera image for both runs of a pair (``pair.loops``: the IBVS loop, then the PBVS
    one): the IBVS camera's view with its dots and whole trails (as lesson 5d draws them),
    the PBVS run's dots and trails over it in violet."""

    second_bgr = palette.bgr(palette.ESTIMATE)

    def __init__(self, scene):
        self.renderer = TargetRenderer(scene.camera.intrinsics, scene.points_target)

    def __call__(self, pair) -> np.ndarray:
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
        image = self.renderer.render(T_cam_target, overlay)
        self._draw_second(image, pbvs)
        return np.ascontiguousarray(image[:, :, ::-1])

    def _draw_second(self, image_bgr: np.ndarray, loop) -> None:
        """The second run's feature trails and dots, in place (BGR)."""
        n = len(loop.desired_px)
        trails = loop.recorder.latest("features_px").reshape(-1, n, 2)
        for i in range(n):
            path = trails[:, i]
            path = path[np.all(np.isfinite(path), axis=1) & np.all(np.abs(path) < 1e5, axis=1)]
            if len(path) > 1:
                poly = np.round(path * SUB).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(image_bgr, [poly], False, self.second_bgr, 2, cv2.LINE_AA, SHIFT)
        for p in loop.scene.observe().target.px:
            if np.all(np.isfinite(p)) and np.all(np.abs(p) < 1e5):
                c = (int(round(p[0] * SUB)), int(round(p[1] * SUB)))
                cv2.circle(image_bgr, c, 4 * SUB, self.second_bgr, -1, cv2.LINE_AA, SHIFT)

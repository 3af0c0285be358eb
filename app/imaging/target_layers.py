"""The target's camera image in two layers: the warped target, then the marks on a copy of it.

:class:`~app.imaging.render.TargetRenderer` draws both at once; here the target layer is kept,
so the same image can be drawn again with other paths under its marks (a previous run's
trails, see :class:`app.course.view.ImagePanel`) for the cost of the marks alone: the warp is
most of an image's cost (about 3 of 4 ms for 640x480). The paths under the marks do not change
from one image to the next (a ghost's trails stay as they were): their anti-aliased coverage
is drawn once and then laid on each image (tens of microseconds instead of a millisecond).
Colours are BGR.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.imaging.annotate import draw_path
from app.imaging.marks import draw_message
from app.imaging.render import Overlay, TargetRenderer

__all__ = ["UNDER_DASH_PX", "LayeredTargetRenderer", "TargetLayer"]

UNDER_DASH_PX = 7.0  # [px] dashes of the paths drawn under the marks (a ghost's trails)


@dataclass(frozen=True)
class TargetLayer:
    """The target seen from ``T_cam_target``, without marks (BGR); ``image_bgr`` is None when
    the target is (partly) behind the camera, an image :meth:`TargetRenderer.render` words."""

    T_cam_target: np.ndarray
    image_bgr: np.ndarray | None


@dataclass(frozen=True)
class _Coverage:
    """Where a path covers an image (flat pixel indices), by how much (0-1), in what colour."""

    pixels: np.ndarray
    alpha: np.ndarray  # (P, 1)
    color: np.ndarray  # (3,) BGR


def _coverage(path_px: np.ndarray, color, shape: tuple[int, ...]) -> _Coverage:
    canvas = np.zeros(shape[:2], np.uint8)
    draw_path(canvas, path_px, 255, 1, UNDER_DASH_PX)
    pixels = np.flatnonzero(canvas)
    alpha = canvas.reshape(-1)[pixels].astype(float)[:, None] / 255.0
    return _Coverage(pixels, alpha, np.asarray(color, dtype=float))


class LayeredTargetRenderer(TargetRenderer):
    """A :class:`TargetRenderer` that also draws in layers (:meth:`target_layer`, then
    :meth:`with_marks`): with nothing under the marks, the image is exactly ``render``'s."""

    _under_key: tuple | None = None  # what the kept coverages were drawn from
    _under: tuple = ()  # (the paths, their coverages): the paths kept so their ids stay theirs

    def target_layer(self, T_cam_target: np.ndarray) -> TargetLayer:
        corners_cam = self.corners_target @ T_cam_target[:3, :3].T + T_cam_target[:3, 3]
        visible = bool(np.all(corners_cam[:, 2] > 1e-3))  # as render() decides
        return TargetLayer(T_cam_target, self.render(T_cam_target) if visible else None)

    def with_marks(
        self,
        layer: TargetLayer,
        overlay: Overlay,
        under: Sequence[tuple[np.ndarray, tuple[int, int, int]]] = (),
    ) -> np.ndarray:
        """The BGR image: a copy of the layer, the paths ``under`` ((M,2) [px] and a BGR
        colour each, dashed, 1 px), then ``overlay``'s marks and message. A target behind the
        camera: ``render``'s image, without ``under``."""
        if layer.image_bgr is None:
            return self.render(layer.T_cam_target, overlay)
        image = layer.image_bgr.copy()
        if under:
            self._lay_under(image, under)
        self._draw(image, overlay)
        if overlay.message:
            draw_message(image, overlay.message)
        return image

    def _lay_under(self, image: np.ndarray, under) -> None:
        """The dashed paths ``under`` laid on ``image`` (their coverage drawn once per paths)."""
        key = (image.shape, tuple((id(path), tuple(color)) for path, color in under))
        if key != self._under_key:
            coverages = tuple(_coverage(path, color, image.shape) for path, color in under)
            self._under_key, self._under = key, (tuple(p for p, _ in under), coverages)
        flat = image.reshape(-1, 3)
        for c in self._under[1]:
            mixed = flat[c.pixels] * (1.0 - c.alpha) + c.color * c.alpha
            flat[c.pixels] = np.round(mixed).astype(np.uint8)

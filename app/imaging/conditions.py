"""What happens to a camera image between the scene and the tracker: light, blur, an occluder,
sensor noise (the conditions of tutorial VI-D under which a tracker is chosen).

Applied in this order to a grey image: the light ``I' = contrast * I + brightness`` (the
affine change of VI-B that normalisation undoes), a Gaussian blur of ``blur_px`` (a lens out
of focus, motion during the integration time), a vertical bar of the wall's grey level covering
the image from ``occluder_x_px - w/2`` to ``occluder_x_px + w/2`` (``w = occluder_width_px``,
0: none; something passing between the camera and the target), Gaussian noise of
``sensor_noise`` grey levels; then clipped to 0-255 and rounded, as a camera's 8 bits.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["ImageConditions", "apply_conditions", "to_grey"]

OCCLUDER_GREY = 90.0  # the bar's grey level, darker than the target's light texture


@dataclass(frozen=True)
class ImageConditions:
    """The image's conditions; the default leaves an image as rendered."""

    contrast: float = 1.0  # a in I' = a I + b
    brightness: float = 0.0  # b [grey levels]
    blur_px: float = 0.0  # std of the Gaussian blur [px]
    sensor_noise: float = 0.0  # std of the Gaussian noise [grey levels]
    occluder_width_px: float = 0.0  # width of the occluding bar [px] (0: none)
    occluder_x_px: float = 320.0  # centre of the bar [px]

    @property
    def identity(self) -> bool:
        """Whether the image is left as rendered."""
        return (
            self.contrast == 1.0
            and self.brightness == 0.0
            and self.blur_px == 0.0
            and self.sensor_noise == 0.0
            and self.occluder_width_px <= 0.0
        )


def to_grey(image_bgr: np.ndarray) -> np.ndarray:
    """The grey image (h, w) uint8 of a BGR one (OpenCV's luma weights)."""
    return cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)


def apply_conditions(
    grey: np.ndarray, conditions: ImageConditions, rng: np.random.Generator | None = None
) -> np.ndarray:
    """The grey image (h, w) uint8 the camera delivers under ``conditions`` (module doc);
    ``rng`` draws the sensor noise (required when there is any)."""
    c = conditions
    if c.identity:
        return np.asarray(grey, dtype=np.uint8)
    image = np.asarray(grey, dtype=np.float32) * np.float32(c.contrast) + np.float32(c.brightness)
    if c.blur_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), c.blur_px)
    if c.occluder_width_px > 0:
        w = image.shape[1]
        left = int(round(c.occluder_x_px - c.occluder_width_px / 2.0))
        right = int(round(c.occluder_x_px + c.occluder_width_px / 2.0))
        image[:, max(left, 0) : min(max(right, 0), w)] = OCCLUDER_GREY
    if c.sensor_noise > 0:
        if rng is None:
            raise ValueError("apply_conditions: sensor noise needs a random generator")
        image += rng.normal(0.0, c.sensor_noise, image.shape).astype(np.float32)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)

"""What a loop that tracks its features in the camera image shows of it
(:class:`~app.sim.stages.tracked.TrackedDots`): the image the tracker worked on, its windows."""

from __future__ import annotations

import cv2
import numpy as np

from app.sim.stages.tracked import TrackedDots

__all__ = ["tracked_image"]


def tracked_image(loop) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """What a loop that tracks its features in the image saw at its last sample: the image
    (BGR), the search windows (N,4) and the dots the law was given (N,2: found, or predicted by
    the observer; NaN where lost); None for a loop that does not track, or before its first
    sample."""
    stage = getattr(loop, "extract", None)
    if not isinstance(stage, TrackedDots) or stage.image is None or stage.result is None:
        return None
    grey = stage.image
    found = stage.result.centres if stage.features is None else stage.features
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR), stage.result.windows, found

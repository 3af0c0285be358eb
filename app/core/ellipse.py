"""An ellipse in the image, the shape a circle projects to (tutorial II-D, VI-D)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Ellipse"]


@dataclass(frozen=True)
class Ellipse:
    """An ellipse in the image: centre (x, y) [px], semi-axes a >= b [px], angle [rad] of
    the major axis from the x axis, in (-pi/2, pi/2] (y down: clockwise on screen)."""

    centre: np.ndarray
    a: float
    b: float
    angle: float

    def points(self, n: int = 64) -> np.ndarray:
        """``n`` points (n, 2) [px] around the ellipse."""
        s = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        c, si = np.cos(self.angle), np.sin(self.angle)
        x, y = self.a * np.cos(s), self.b * np.sin(s)
        return np.column_stack([self.centre[0] + c * x - si * y, self.centre[1] + si * x + c * y])

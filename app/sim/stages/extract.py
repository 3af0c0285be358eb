"""Stage 2, extract: the measured features from what the camera saw."""

from __future__ import annotations

import numpy as np

from app.sim.pipeline import LoopSettings, Seen

__all__ = ["ProjectionWithNoise"]


class ProjectionWithNoise:
    """The true pixels plus Gaussian noise of ``settings.noise_px`` on each coordinate,
    drawn from the run's seeded generator, point set after point set (none drawn when the
    noise is 0: a noise-free run does not depend on the seed)."""

    def extract(
        self, seen: Seen, rng: np.random.Generator, settings: LoopSettings
    ) -> dict[str, np.ndarray]:
        out = {}
        for name, proj in seen.projections.items():
            px = proj.px
            if settings.noise_px > 0:
                px = px + rng.normal(0.0, settings.noise_px, px.shape)
            out[name] = px
        return out

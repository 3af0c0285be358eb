"""IBVS tracking a feature-space trajectory (Feddema and Jang; tutorial V-F): law (55),
``u = K J^+ (f_d(t) - f)``, with a reference that moves from the first image to the goal image
on straight lines instead of the goal image from the start.

``f_d(t) = f_0 + s(t) (f* - f_0)``, ``s = min(t / duration_s, 1)``: the image paths stay
straight, the first command is no longer the whole error at once, and the run may converge
only once ``f_d`` has arrived.
"""

from __future__ import annotations

import numpy as np

from app.control.ibvs import ResolvedRateIbvs

__all__ = ["InterpolatedReference"]


class InterpolatedReference(ResolvedRateIbvs):
    """Law (55) tracking a feature-space trajectory (Feddema and Jang): the reference
    ``f_d(t) = f_0 + s(t) (f* - f_0)``, ``s = min(t / duration_s, 1)``, from the first image
    ``f_0`` to the goal image ``f*`` on straight lines, instead of ``f*`` from the start. The
    run may converge only once ``f_d`` has arrived (the loop's ``stop_on_convergence``).

    ``loop``: the servo loop whose law this replaces (its ``controller``, the scene's first
    observation, its time ``t`` and ``settings``).
    """

    def __init__(self, loop, duration_s: float):
        c = loop.controller
        super().__init__(c.desired_px, c.goal_depth, c.intrinsics, c.settings)
        self.loop = loop
        self.duration_s = duration_s
        self.goal_px = c.desired_px.copy()
        self.start_px = loop.scene.observe().projection.px.copy()

    def reference_px(self, t: float) -> np.ndarray:
        """f_d(t) [px] (N,2)."""
        s = min(t / self.duration_s, 1.0)
        return self.start_px + s * (self.goal_px - self.start_px)

    def command(self, features_px: np.ndarray, true_depth: np.ndarray) -> np.ndarray:
        t = self.loop.t
        self.desired_px = self.reference_px(t)
        self.set_intrinsics(self.intrinsics)  # f_d in image-plane metres, J at f_d
        self.loop.settings.stop_on_convergence = t >= self.duration_s
        return super().command(features_px, true_depth)

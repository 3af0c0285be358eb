"""Live uPlot plots of a run: feature error norm, camera velocity, point depths.

The error is on a log scale: the ideal law gives e(t) = e(0) exp(-K t), a straight line of
slope -K there.
"""

from __future__ import annotations

import numpy as np

from app.runner import Snapshot

__all__ = ["LivePlots"]

VELOCITY_SERIES = (
    ("Tx [m/s]", "#d62728"),
    ("Ty [m/s]", "#2ca02c"),
    ("Tz [m/s]", "#1f77b4"),
    ("Ωx [rad/s]", "#ff9896"),
    ("Ωy [rad/s]", "#98df8a"),
    ("Ωz [rad/s]", "#aec7e8"),
)
DEPTH_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
TIME = {"label": "t [s]"}


def _series(label: str, color: str) -> dict:
    return {"label": label, "stroke": color, "width": 2}


class LivePlots:
    """Three uPlot charts in ``gui``; :meth:`update` sends a snapshot's history."""

    def __init__(self, gui, n_points: int):
        empty = np.zeros(0)
        self.n_points = n_points
        self.error = gui.add_uplot(
            (empty, empty),
            (TIME, _series("‖f_d − f‖ [px]", "#d62728")),
            title="feature error (log scale)",
            scales={"x": {"time": False}, "y": {"distr": 3}},
            aspect=2.0,
        )
        self.velocity = gui.add_uplot(
            (empty,) * 7,
            (TIME, *(_series(label, color) for label, color in VELOCITY_SERIES)),
            title="camera velocity screw u = [T; Ω]",
            scales={"x": {"time": False}},
            aspect=1.6,
        )
        self.depth = gui.add_uplot(
            (empty,) * (n_points + 1),
            (
                TIME,
                *(
                    _series(f"z{i + 1} [m]", DEPTH_COLORS[i % len(DEPTH_COLORS)])
                    for i in range(n_points)
                ),
            ),
            title="depth of each point",
            scales={"x": {"time": False}},
            aspect=2.0,
        )
        self.handles = (self.error, self.velocity, self.depth)

    def update(self, snap: Snapshot) -> None:
        h = snap.history
        t = h["t"]
        error = np.where(h["error_norm"] > 0, h["error_norm"], np.nan)
        self.error.data = (t, error)
        self.velocity.data = (t, *h["velocity_cam"].T)
        depth = h["depth"]
        if depth.shape[1] == self.n_points:
            self.depth.data = (t, *depth.T)

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()

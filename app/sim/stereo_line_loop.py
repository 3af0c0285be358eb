"""Two fixed cameras servo tool points to lines (tutorial V-E-2, eqs 57-59): the pipeline
composed of the stereo stages (:mod:`app.sim.stages.stereo`).

An arm holds a rigid tool with points ``P_ee`` (in the hand frame); stationing points ``S``
fixed in the world define the lines (a :class:`~app.control.stereo.LineTask` puts tool point
``point`` on the line through ``S[line[0]]`` and ``S[line[1]]``).

1. **sense**: both cameras' true projections of the tool points and the stationing points;
2. **extract**: measured pixels = true pixels + Gaussian noise (seeded);
3. **estimate**: what the *believed* cameras make of them (:class:`Sight`);
4. **law**: the triple products (57) stacked as (58) with their Jacobian (59) give
   ``u = -K J^+ e``, a screw about the triangulated tip (the first tool point), base axes;
5. **act**: the screw passes the latency line and the arm resolves it about its tip.

The errors vanish exactly when the points are on their lines, whatever the cameras'
calibration. Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in
the images.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from app.control.pbvs_point import distance_to_line
from app.control.stereo import LineTask
from app.sim.pipeline import LoopSettings
from app.sim.stages.stereo import PointToLineLaw, RigProjections, Sight, StereoCell, StereoServo
from app.world.stereo_rig import StereoRig

__all__ = ["RIGID_TASK", "Sight", "StereoLineServo", "to_line_m"]

# Each tool point's line in the record: P1 and P2 to L (S1 S2), P3 to M (S3 S4).
RIGID_TASK = (LineTask(0, (0, 1)), LineTask(1, (0, 1)), LineTask(2, (2, 3)))


def to_line_m(S: np.ndarray, P: np.ndarray, i: int) -> float:
    """Tool point i's 3D distance [m] from its line: L (S1 S2) for P1 and P2, M (S3 S4) for P3."""
    a, b = RIGID_TASK[i].line
    return distance_to_line(P[i], S[a], S[b])


class StereoLineServo(StereoServo):
    """The point-to-line stereo servo (see the module doc).

    ``cell``: the arm, the tool's points (3,3) [m] in its hand and the stationing points
    (4,3) [m]; ``believed``: the rig the controller believes; ``tasks`` stacked in (58) and
    ``gain`` K [1/s] (both may change between samples). The run has converged when every
    image point of the task is within ``tolerance_px`` of its image line. The record holds,
    per sample, ``rows`` and ``sigma_ratio`` of J and, after its move, ``image_px``,
    ``P{i}_to_line_mm``, ``P1_world`` [m] and ``limited``.
    """

    def __init__(
        self,
        cell: StereoCell,
        believed: StereoRig,
        tasks: Sequence[LineTask],
        gain: float,
        tolerance_px: float,
        settings: LoopSettings,
        run_steps: int,
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[StereoLineServo], Any] | None = None,
    ):
        law = PointToLineLaw(tasks, gain, tolerance_px, RIGID_TASK)
        sense = RigProjections(
            [f"P{i + 1}" for i in range(len(cell.tool_ee))],
            [f"S{i + 1}" for i in range(len(cell.fixed_world))],
        )
        metric_columns = [name for name in law.columns if name != "P1_world"]
        super().__init__(cell, sense, believed, law, law.columns, metric_columns, settings,
                         run_steps, seed, meta, draw)  # fmt: skip

    @property
    def arm(self):
        return self.world.device

    @property
    def S(self) -> np.ndarray:
        """The stationing points (4,3) [m]."""
        return self.world.fixed_world

    @property
    def tasks(self) -> tuple[LineTask, ...]:
        """The tasks stacked in (58) (assigning them changes the law at the next sample)."""
        return self.law.tasks

    @tasks.setter
    def tasks(self, tasks: Sequence[LineTask]) -> None:
        self.law.tasks = tuple(tasks)

    def tool_world(self) -> np.ndarray:
        """The tool's points (3,3) [m] in the world, now."""
        return self.world.tool_world()

    def trail(self, samples: int) -> np.ndarray:
        """P1's positions (M,3) [m] after the last ``samples`` samples."""
        return np.asarray(self.recorder.rows["P1_world"][-samples:], dtype=float).reshape(-1, 3)

"""Stage 3, estimate: what the controller believes beyond the features (tutorial IV-C)."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.fault import ServoFault
from app.estimation.square_pose import estimate_square_pose
from app.sim.pipeline import NoEstimate, Seen

__all__ = ["NoEstimate", "SquarePoses"]


class SquarePoses:
    """The poses of the square target (and of the hand's square marker) by PnP on the
    measured pixels, through the *believed* intrinsics: ``{"T_cam_target": ...}`` and, when
    the marker is seen, ``"T_cam_ee"`` through the marker's known mount on the hand.

    ``pose`` is the loop's :class:`~app.sim.pose_loop.PoseSettings` (believed intrinsics,
    PnP method), read at every sample; ITERATIVE starts from the previous estimate.
    """

    def __init__(self, scene, pose):
        self.scene = scene
        self.pose = pose
        self.guess: dict[str, np.ndarray] = {}  # the previous estimates (ITERATIVE's start)

    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        s, p = self.scene, self.pose
        sides = {"target": s.target_side_m, "marker": s.marker_side_m}
        out = {}
        for name, px in features.items():
            T = estimate_square_pose(sides[name], px, p.intrinsics, p.pnp, self.guess.get(name))
            if T is None:
                raise ServoFault(
                    f"the pose of the {name} could not be estimated (solvePnP {p.pnp} failed)"
                )
            self.guess[name] = T
            out[name] = T
        result = {"T_cam_target": out["target"]}
        if "marker" in out:
            result["T_cam_ee"] = out["marker"] @ geo.inverse(s.T_ee_marker)
        return result

"""Stage 1, sense: what the true camera sees of the world (tutorial Fig. 2)."""

from __future__ import annotations

import numpy as np

from app.core.fault import raise_view_fault
from app.sim.pipeline import Seen

__all__ = ["EyeInHandPoints", "PoseTargets"]


class EyeInHandPoints:
    """The true projections of the target's points in the hand camera of an
    :class:`~app.world.scene.EyeInHandScene`."""

    def sense(self, world) -> Seen:
        obs = world.observe()
        proj = obs.projection
        raise_view_fault(
            proj,
            behind="point {i} is behind the camera (z = {z:.3f} m): it cannot be projected",
            outside="feature {i} left the image at ({u:.1f}, {v:.1f}) px",
            runaway="diverged: the target is {z:.0f} m from the camera",
        )
        return Seen(obs.T_cam_target, {"target": proj}, {"T_world_cam": obs.T_world_cam})


class PoseTargets:
    """The true projections of the target's four points and, when ``observe_marker``, of the
    four points of the marker on the hand, in the camera of a
    :class:`~app.sim.pose_loop.PoseScene` (on the hand or standing)."""

    def __init__(self, observe_marker: bool):
        self.observe_marker = observe_marker

    def sense(self, world) -> Seen:
        obs = world.observe()
        used = {"target": obs.target}
        if self.observe_marker:
            used["marker"] = obs.marker
        for name, proj in used.items():
            what = "target" if name == "target" else "hand marker"
            raise_view_fault(
                proj,
                behind=what + " point {i} is behind the camera: it cannot be seen",
                outside=what + " feature {i} left the image at ({u:.0f}, {v:.0f}) px",
                runaway="diverged: the " + what + " is {z:.0f} m away",
            )
        extra = {"T_world_cam": obs.T_world_cam, "T_cam_marker": obs.T_cam_marker}
        return Seen(obs.T_cam_target, used, extra)

    def pixels_at(self, world, T_world_ee) -> np.ndarray:
        """The used points' true pixels (N,2) with the end-effector at ``T_world_ee``: the
        image taught at the goal."""
        obs = world.observe(T_world_ee)
        used = [obs.target] + ([obs.marker] if self.observe_marker else [])
        return np.concatenate([p.px for p in used])

"""Stage 4, the law: the command of one sample, and what the law records.

The laws themselves are in :mod:`app.control`; a stage here feeds one with what the pipeline
measured and believed, and states when its task is done.
"""

from __future__ import annotations

import numpy as np

from app.control import pbvs_pose
from app.core import geometry as geo
from app.sim.pipeline import Command, LoopSettings, Seen

__all__ = ["ImageLaw", "PoseLaw"]


class ImageLaw:
    """The resolved-rate IBVS law ``u = K J+ e`` (55) of ``controller``
    (:class:`~app.control.ibvs.ResolvedRateIbvs`) on the target's measured pixels and true
    depths; done when ``||f_d - f||`` [px] is below the loop's (noise-raised) tolerance."""

    def __init__(self, controller, n_points: int):
        self.controller = controller
        self.n_points = n_points

    def tolerance_px(self, settings: LoopSettings) -> float:
        return settings.effective_tolerance(2 * self.n_points)

    def meta(self, settings: LoopSettings) -> dict:
        return {"tolerance_px": self.tolerance_px(settings)}

    def command(self, seen: Seen, features, belief, settings: LoopSettings) -> Command:
        c = self.controller
        measured = features["target"]
        screw = c.command(measured, seen.projections["target"].depth)
        error = c.desired_px - measured
        error_norm = float(np.sqrt(np.sum(error * error)))
        columns = {
            "velocity_cam": screw,
            "features_desired_px": c.desired_px.reshape(-1),
            "error_norm": error_norm,
            "condition": c.condition,
        }
        return Command(screw, columns, error_norm < self.tolerance_px(settings))


class PoseLaw:
    """The pose-based law (32)-(34) of :mod:`app.control.pbvs_pose` in end-effector
    coordinates, on the estimated poses of a :class:`~app.sim.pose_loop.PoseScene`; the
    error ``e_x_e*`` (32) as the setup computes it (EOL on the hand, EOL standing, ECL).
    Done when the *estimated* error is below both tolerances of ``pose``."""

    COLUMNS = {
        "T_world_ee": (4, 4),  # the true end-effector pose
        "T_hat_cam_target": (4, 4),  # the target pose estimated from the image
        "error_estimated": (6,),  # [t; theta k] [m, rad] of the estimated e_x_e*
        "error_true": (6,),  # the same of the true e_x_e*
        "velocity_ee": (6,),  # the commanded screw in e coordinates
    }

    def __init__(self, scene, setup: str, pose, desired_px: np.ndarray):
        self.scene = scene
        self.setup = setup
        self.pose = pose
        self.desired_px = desired_px

    def meta(self, settings: LoopSettings) -> dict:
        return {"tolerance_mm": self.pose.tolerance_mm, "tolerance_deg": self.pose.tolerance_deg}

    def T_mount_believed(self) -> np.ndarray:
        """The believed ``e_x_c`` (hand camera) or ``0_x_c`` (standing camera)."""
        if self.pose.T_mount is not None:
            return self.pose.T_mount
        return self.scene.T_mount()

    def pose_error(self, est: dict[str, np.ndarray]) -> np.ndarray:
        """Eq (32) as this setup computes it from the estimates."""
        s = self.scene
        star = s.T_target_ee_star
        if self.setup == "fixed ECL":
            return pbvs_pose.pose_error_ecl(est["T_cam_ee"], est["T_cam_target"], star)
        if s.eye_in_hand:
            return pbvs_pose.pose_error_eol_eye_in_hand(
                self.T_mount_believed(), est["T_cam_target"], star
            )
        return pbvs_pose.pose_error_eol_fixed(
            s.device.T_world_ee(), self.T_mount_believed(), est["T_cam_target"], star
        )

    def true_error(self) -> np.ndarray:
        """The true ``e_x_e*`` now."""
        return geo.inverse(self.scene.device.T_world_ee()) @ self.scene.T_world_ee_star()

    def command(self, seen: Seen, features, est, settings: LoopSettings) -> Command:
        p = self.pose
        E_hat = self.pose_error(est)
        screw = pbvs_pose.law_ee(E_hat, p.k1, p.k2)
        T_world_ee = self.scene.device.T_world_ee().copy()
        T_cam_ee = geo.inverse(seen.extra["T_world_cam"]) @ T_world_ee
        measured = np.concatenate(list(features.values()))
        error = self.desired_px - measured
        err = pbvs_pose.decompose(E_hat)
        columns = {
            "velocity_cam": geo.screw_transform(T_cam_ee, screw),
            "features_desired_px": self.desired_px.reshape(-1),
            "error_norm": float(np.sqrt(np.sum(error * error))),
            "condition": float("nan"),  # no Jacobian is inverted
            "T_world_ee": T_world_ee,
            "T_hat_cam_target": est["T_cam_target"],
            "error_estimated": err.vector,
            "error_true": pbvs_pose.decompose(self.true_error()).vector,
            "velocity_ee": screw,
        }
        done = (
            1e3 * float(np.linalg.norm(err.translation)) < p.tolerance_mm
            and float(np.degrees(err.theta)) < p.tolerance_deg
        )
        return Command(screw, columns, done)

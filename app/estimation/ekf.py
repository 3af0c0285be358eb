"""An extended Kalman filter that smooths an object's pose over time (tutorial IV-C-1b).

"Because of the sensitivity of the reconstruction process to noise, it is often a good idea
to incorporate some type of smoothing or averaging of the computed pose parameters, at the
cost of some delay in response to changes in target pose. A particularly elegant formulation
... results by application of ... the extended Kalman filter [52]" (Wilson [53]: the image
features themselves are the measurements).

**State** (the object's pose in the camera frame and its velocity): position ``p`` [m],
rotation ``R`` (``T_cam_obj = [R, p]``), linear velocity ``v`` [m/s] and angular velocity
``w`` [rad/s], both in the camera frame, ``p_dot = v``, ``R_dot = sk(w) R``.

**Rotation parameterisation**: the filter keeps ``R`` as a matrix and estimates a small
error ``dtheta`` [rad] with ``R_true = exp(dtheta) R`` (an error-state, or multiplicative,
EKF): no angle triple, no gimbal lock, no quaternion norm to keep. The error state is
``delta = [dp, dtheta, dv, dw]`` (12), with covariance ``P``.

**Model** (constant velocity): over a sample ``dt`` the velocities hold; the acceleration is
white noise, constant over each sample, of std ``accel_std`` [m/s^2] and
``angular_accel_std`` [rad/s^2] (Bar-Shalom's discrete white-noise acceleration model).
``p <- p + v dt``, ``R <- exp(w dt) R``; to first order
``dtheta <- exp(w dt) dtheta + J_l(w dt) dt dw`` (``J_l``: the left Jacobian of SO(3)).

**Measurement**: the pixels of the object's points, ``x_i = pi(R P_i + p)`` (16), with
Gaussian noise ``noise_px`` per coordinate. Their Jacobian is that of eq (47): the object
moving with the error screw about its own origin moves its points with the camera-frame
screw ``[dp - dtheta x p; dtheta]``.

Large ``accel_std``: the filter trusts each image, follows quickly and jitters; small: it
trusts its model, smooths and lags whenever the object accelerates.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.features import jacobian_point_motion

__all__ = ["EkfSettings", "PoseEkf", "left_jacobian_so3"]

MIN_NOISE_PX = 0.05  # [px] the measurement noise the filter assumes at least (R > 0)


@dataclass(frozen=True)
class EkfSettings:
    """The filter's model: process noise and the measurement noise it assumes."""

    accel_std: float = 0.1  # [m/s^2]
    angular_accel_std: float = np.radians(20.0)  # [rad/s^2]
    noise_px: float = 1.0  # [px] std of each measured pixel coordinate
    initial_position_std: float = 0.01  # [m] of the first pose (from a per-frame estimate)
    initial_angle_std: float = np.radians(2.0)  # [rad]
    initial_speed_std: float = 0.5  # [m/s] (the velocity starts at 0)
    initial_angular_speed_std: float = np.radians(60.0)  # [rad/s]


def left_jacobian_so3(phi: np.ndarray) -> np.ndarray:
    """``J_l(phi)`` with ``exp(phi + d) = exp(J_l(phi) d) exp(phi)`` to first order in d.

    ``J_l = I + (1 - cos a) / a^2 sk(phi) + (a - sin a) / a^3 sk(phi)^2``, ``a = |phi|``.
    """
    phi = np.asarray(phi, dtype=float)
    a = float(np.linalg.norm(phi))
    S = geo.skew(phi)
    if a < 1e-6:  # series: 1/2 - a^2/24 and 1/6 - a^2/120
        return np.eye(3) + (0.5 - a * a / 24.0) * S + (1.0 / 6.0 - a * a / 120.0) * S @ S
    return np.eye(3) + (1.0 - np.cos(a)) / a**2 * S + (a - np.sin(a)) / a**3 * S @ S


class PoseEkf:
    """The filter (see the module). ``T`` is the current estimate of ``T_cam_obj``."""

    def __init__(
        self,
        T_cam_obj: np.ndarray,
        P_obj: np.ndarray,
        intrinsics: Intrinsics,
        settings: EkfSettings | None = None,
    ):
        self.P_obj = np.asarray(P_obj, dtype=float).reshape(-1, 3)
        self.intrinsics = intrinsics
        self.settings = settings or EkfSettings()
        s = self.settings
        self.p = np.array(T_cam_obj[:3, 3], dtype=float)
        self.R = np.array(T_cam_obj[:3, :3], dtype=float)
        self.v = np.zeros(3)
        self.w = np.zeros(3)
        std = [s.initial_position_std] * 3 + [s.initial_angle_std] * 3
        std += [s.initial_speed_std] * 3 + [s.initial_angular_speed_std] * 3
        self.P = np.diag(np.square(std))

    @property
    def T(self) -> np.ndarray:
        return geo.make_pose(self.R, self.p)

    def copy(self) -> PoseEkf:
        return copy.deepcopy(self)

    def predict(self, dt: float) -> None:
        """Move the state ``dt`` [s] ahead with the constant-velocity model."""
        s = self.settings
        phi = self.w * dt
        E = geo.angle_axis_to_rotation(phi)
        self.p = self.p + self.v * dt
        self.R = E @ self.R
        F = np.eye(12)
        F[0:3, 6:9] = dt * np.eye(3)
        F[3:6, 3:6] = E
        F[3:6, 9:12] = dt * left_jacobian_so3(phi)
        G = np.zeros((12, 6))  # acceleration (linear, angular) held over the sample
        G[0:3, 0:3] = G[3:6, 3:6] = 0.5 * dt * dt * np.eye(3)
        G[6:9, 0:3] = G[9:12, 3:6] = dt * np.eye(3)
        q = np.array([s.accel_std**2] * 3 + [s.angular_accel_std**2] * 3)
        self.P = F @ self.P @ F.T + (G * q) @ G.T

    def predicted_px(self) -> np.ndarray:
        """Pixels (N,2) of the object's points at the current estimate."""
        X = geo.transform_points(self.T, self.P_obj)
        return self.intrinsics.image_to_px(self.intrinsics.focal_m * X[:, :2] / X[:, 2:3])

    def measurement_jacobian(self, visible: np.ndarray | None = None) -> np.ndarray:
        """``d px / d delta`` (2M,12) of the visible points (see the module)."""
        X = geo.transform_points(self.T, self.P_obj)
        if visible is not None:
            X = X[visible]
        lam = self.intrinsics.focal_m
        J = jacobian_point_motion(lam * X[:, :2] / X[:, 2:3], X[:, 2], lam)
        J *= np.tile(1.0 / np.asarray(self.intrinsics.pixel_size_m), len(X))[:, None]
        H = np.zeros((2 * len(X), 12))
        H[:, :6] = J @ geo.adjoint(geo.make_pose(None, self.p))  # screw about p -> about 0
        return H

    def update(self, px: np.ndarray) -> int:
        """Correct the state with measured pixels (N,2) of the object's points.

        Rows with NaN (points not seen) are left out. Returns how many points were used.
        """
        px = np.asarray(px, dtype=float).reshape(-1, 2)
        visible = np.all(np.isfinite(px), axis=1)
        X = geo.transform_points(self.T, self.P_obj)
        visible &= X[:, 2] > 0
        m = int(visible.sum())
        if m == 0:
            return 0
        H = self.measurement_jacobian(visible)
        r = (px[visible] - self.predicted_px()[visible]).reshape(-1)
        sigma = max(self.settings.noise_px, MIN_NOISE_PX)
        S = H @ self.P @ H.T + sigma**2 * np.eye(2 * m)
        K = np.linalg.solve(S, H @ self.P).T
        delta = K @ r
        self.p = self.p + delta[0:3]
        self.R = geo.angle_axis_to_rotation(delta[3:6]) @ self.R
        self.v = self.v + delta[6:9]
        self.w = self.w + delta[9:12]
        A = np.eye(12) - K @ H
        self.P = A @ self.P @ A.T + sigma**2 * K @ K.T  # Joseph form: stays symmetric, > 0
        return m

"""Image-based resolved-rate control (tutorial Section V-C and V-D, eqs 49-55).

The law (55), ``u = K J^+ e(f)`` with ``e(f) = f_d - f``, for an eye-in-hand camera: ``J`` is
the camera-motion Jacobian (:func:`app.core.features.jacobian_camera_motion`), so ``u`` is the
camera's own screw ``[T; Omega]`` in the camera frame. With ``f_dot = J u`` the error then
obeys ``e_dot = -K e``: each image point heads straight for its goal.

Everything here is what the controller *believes*: features are converted from pixels with
the estimated intrinsics, and the depths ``z`` the Jacobian needs come from the chosen
estimate (the true depths, the goal depths, or one fixed value).

The gain ``K`` is a constant, or ViSP's adaptive gain ``lambda(||J^+ e||_inf)``, and the
command may start from rest with ViSP's continuous start (:mod:`app.control.gain_schedule`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.control.gain_schedule import (
    GAIN_SCHEDULE_CHOICES,
    GainSchedule,
    adaptive_gain,
    continuous_start,
    velocity_error_norm,
)
from app.core.camera import Intrinsics
from app.core.choice import Choice
from app.core.fault import ServoFault
from app.core.features import StackedJacobian

__all__ = [
    "DEPTH_CHOICES",
    "JACOBIAN_CHOICES",
    "DepthIn",
    "GainSchedule",
    "JacobianAt",
    "ResolvedRateIbvs",
    "pseudo_inverse_solve",
]


class JacobianAt(Choice):
    """Where J is evaluated (V-D)."""

    CURRENT = "current"  # at the current features and depths: changes every sample
    DESIRED = "desired"  # at the goal: constant, computed once
    MEAN = "mean"  # the mean of the two


class DepthIn(Choice):
    """The depths z in J."""

    TRUE = "true"  # the true depths
    GOAL = "goal"  # those at the goal
    FIXED = "fixed"  # one fixed value (depth_value)


JACOBIAN_CHOICES = tuple(m.value for m in JacobianAt)
DEPTH_CHOICES = tuple(m.value for m in DepthIn)
SINGULAR_CONDITION = 1e6  # cond(J) above this is treated as singular


def pseudo_inverse_solve(J: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, float]:
    """``J^+ e`` and the condition number of ``J`` (full rank assumed, eqs 50 and 52).

    k >= m: ``(J^T J)^-1 J^T e`` (50), the least-squares solution; k < m:
    ``J^T (J J^T)^-1 e`` (52), the minimum-norm solution. Both through one symmetric
    eigendecomposition of the small Gram matrix, which also gives the singular values.
    Raises :class:`ServoFault` when ``J`` is singular (condition number above 1e6).
    """
    k, m = J.shape
    tall = k >= m
    G = J.T @ J if tall else J @ J.T
    if not np.isfinite(G).all():
        raise ServoFault("the image Jacobian is not finite (a depth or a feature is NaN or inf)")
    w, V = np.linalg.eigh(G)
    if w[-1] <= 0.0 or w[0] <= w[-1] / SINGULAR_CONDITION**2:
        raise ServoFault(
            "the image Jacobian is singular (condition number "
            f"{np.sqrt(w[-1] / max(w[0], 1e-300)):.3g}): the features cannot fix the motion"
        )
    cond = float(np.sqrt(w[-1] / w[0]))
    if tall:
        return V @ ((V.T @ (J.T @ e)) / w), cond
    return J.T @ (V @ ((V.T @ e) / w)), cond


@dataclass
class IbvsSettings:
    """The tunable part of the law; the loop may change it between two samples."""

    gain: float = 0.5  # K [1/s]
    jacobian: str = JacobianAt.CURRENT  # where J is evaluated
    depth: str = DepthIn.TRUE  # the depths z in J
    depth_value: float = 1.0  # [m], used when depth is DepthIn.FIXED
    gain_schedule: str = GainSchedule.CONSTANT  # K = gain, or ViSP's adaptive gain
    gain_at_zero: float = 4.0  # lambda(0) [1/s] of the adaptive gain
    gain_at_infinity: float = 0.4  # lambda(inf) [1/s]
    gain_slope_at_zero: float = 30.0  # -lambda'(0) [1/s per m or rad of ||J+ e||_inf]
    continuous_start_mu: float = 0.0  # mu [1/s] of ViSP's continuous start; 0: off
    period: float = 0.04  # T [s]: the k-th command (k = 0, 1, ...) is at t = k T

    def __post_init__(self) -> None:
        if self.jacobian not in JACOBIAN_CHOICES:
            raise ValueError(f"jacobian must be one of {JACOBIAN_CHOICES}, got {self.jacobian!r}")
        if self.depth not in DEPTH_CHOICES:
            raise ValueError(f"depth must be one of {DEPTH_CHOICES}, got {self.depth!r}")
        if self.gain_schedule not in GAIN_SCHEDULE_CHOICES:
            raise ValueError(
                f"gain_schedule must be one of {GAIN_SCHEDULE_CHOICES}, got {self.gain_schedule!r}"
            )
        if self.continuous_start_mu < 0:
            raise ValueError(f"continuous_start_mu must be >= 0, got {self.continuous_start_mu}")


class ResolvedRateIbvs:
    """Eq (55) for point features and an eye-in-hand camera.

    ``desired_px`` (N,2) is the teach-by-showing image: the features seen at the goal;
    ``goal_depth`` (N,) [m] the depths of the points there.

    The law keeps what ViSP's continuous start needs across samples (and across live
    changes of its settings or intrinsics): ``x(0) = J^+ e`` of the first command and the
    number of commands computed, ``samples`` (the k-th is at ``t = k T``).
    """

    frame = "cam"

    def __init__(
        self,
        desired_px: np.ndarray,
        goal_depth: np.ndarray,
        intrinsics: Intrinsics,
        settings: IbvsSettings | None = None,
    ):
        self.desired_px = np.asarray(desired_px, dtype=float).reshape(-1, 2)
        self.goal_depth = np.asarray(goal_depth, dtype=float).reshape(-1)
        self.settings = settings or IbvsSettings()
        self.n = self.desired_px.shape[0]
        self.set_intrinsics(intrinsics)
        self.condition = float("nan")  # cond(J) of the last command
        self.gain_used = float("nan")  # K [1/s] of the last command
        self.samples = 0  # commands computed so far
        self.x_initial: np.ndarray | None = None  # J+ e of the first command

    def set_intrinsics(self, intrinsics: Intrinsics) -> None:
        """Change what the controller believes about the camera (calibration error)."""
        self.intrinsics = intrinsics
        self._jacobian = StackedJacobian(self.n, intrinsics.focal_m)  # camera-motion sign
        self._jacobian_goal = StackedJacobian(self.n, intrinsics.focal_m)  # its own buffer
        self._goal_J: tuple[tuple, np.ndarray] | None = None  # (depth key, J at the goal)
        self.desired_uv = intrinsics.px_to_image(self.desired_px)
        self.f_desired = self.desired_uv.reshape(-1)

    def depths(self, true_depth: np.ndarray) -> np.ndarray:
        """The depths the controller uses for the current-feature Jacobian."""
        mode = self.settings.depth
        if mode == DepthIn.TRUE:
            return true_depth
        if mode == DepthIn.GOAL:
            return self.goal_depth
        return np.full(self.n, self.settings.depth_value)

    def goal_depths(self) -> np.ndarray:
        """The depths the controller uses for the goal-feature Jacobian."""
        if self.settings.depth == DepthIn.FIXED:
            return np.full(self.n, self.settings.depth_value)
        return self.goal_depth

    def goal_jacobian(self) -> np.ndarray:
        """J at the desired features: constant, recomputed only when its depths change."""
        fixed = self.settings.depth == DepthIn.FIXED
        key = (fixed, self.settings.depth_value if fixed else None)
        if self._goal_J is None or self._goal_J[0] != key:
            J = self._jacobian_goal(self.desired_uv, self.goal_depths())
            self._goal_J = (key, J)
        return self._goal_J[1]

    def gain_at(self, x: np.ndarray) -> float:
        """K [1/s] for the velocity-space error ``x = J^+ e`` [m, rad]: the constant ``gain``,
        or ViSP's adaptive gain ``lambda(||x||_inf)`` (``vpServo`` evaluates ``lambda(e1)``,
        ``e1 = J^+ (s - s*) = -x``: on ``J^+ e``, not on the feature error).
        :class:`ServoFault` if that gain is negative or infinite (a schedule whose gain runs
        away, see :func:`~app.control.gain_schedule.adaptive_gain`)."""
        s = self.settings
        if s.gain_schedule == GainSchedule.CONSTANT:
            return s.gain
        norm = velocity_error_norm(x)
        gain = adaptive_gain(norm, s.gain_at_zero, s.gain_at_infinity, s.gain_slope_at_zero)
        if not 0.0 <= gain < np.inf:
            raise ServoFault(
                f"the adaptive gain is {gain:.3g} 1/s at ||J+ e||_inf = {norm:.3g}: with "
                "gain_at_zero below gain_at_infinity and a positive slope, lambda falls "
                "without bound"
            )
        return gain

    def command(self, features_px: np.ndarray, true_depth: np.ndarray) -> np.ndarray:
        """The camera screw ``[T; Omega]`` [m/s, rad/s] in the camera frame, eq (55):
        ``K x``, ``x = J^+ e``, with ``K`` of :meth:`gain_at`; with ``continuous_start_mu``
        ``mu > 0``, ViSP's continuous start ``K x - K x(0) exp(-mu t)``, ``t = k T`` for the
        k-th command (:func:`~app.control.gain_schedule.continuous_start`)."""
        s = self.settings
        uv = self.intrinsics.px_to_image(features_px)
        e = self.f_desired - uv.reshape(-1)
        if s.jacobian == JacobianAt.DESIRED:
            J = self.goal_jacobian()
        else:
            J = self._jacobian(uv, self.depths(true_depth))
            if s.jacobian == JacobianAt.MEAN:
                J = 0.5 * (J + self.goal_jacobian())
        x, self.condition = pseudo_inverse_solve(J, e)
        if self.x_initial is None or self.x_initial.shape != x.shape:
            self.x_initial = x  # ViSP's e1_initial: stored at the first call
        k, self.samples = self.samples, self.samples + 1
        gain = self.gain_used = self.gain_at(x)
        if s.continuous_start_mu > 0:
            return continuous_start(gain, x, self.x_initial, k * s.period, s.continuous_start_mu)
        return gain * x

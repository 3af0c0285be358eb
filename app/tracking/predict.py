"""Feature prediction (tutorial VI-C): where to put the search window in the next image.

"Window-based tracking implicitly assumes that the interframe motions of the tracked feature do
not exceed the size of search window." A predictor moves the window with the feature: from the
commanded motion (:func:`jacobian_prediction`, the tutorial's ``f_{t+tau} = f_t + tau J_v u_t``)
or from the motion observed so far, by an alpha-beta, alpha-beta-gamma or Kalman tracking filter
("Predictors based on alpha-beta tracking filters and Kalman filters have also been used").

**One period.** A predictor holds the estimate of a feature vector ``x`` (n,) [px, or any unit]
and its velocity [unit/s]. Each period ``T``: :meth:`Predictor.predict` advances the state by
``T`` and returns the *prediction* ``x^-`` (where to centre the window); then either
:meth:`Predictor.correct` with the measurement ``z`` (the *update*, returning the filtered
``x^+``) or :meth:`Predictor.coast` (no measurement: the prediction stands). Errors below are
named for the instant they are taken at: the **predict instant** (``z - x^-``: the innovation,
what the search window must absorb) or the **update instant** (``z - x^+``).

**Alpha-beta filter** (:class:`AlphaBeta`)::

    x^- = x + T v                r = z - x^-
    x^+ = x^- + alpha r          v^+ = v + (beta / T) r

- Error dynamics: ``e_{k+1} = M e_k`` with ``M = (I - K H) F = [[1-alpha, (1-alpha) T],
  [-beta/T, 1-beta]]``, characteristic polynomial ``z^2 - (2 - alpha - beta) z + (1 - alpha)``.
  Stable (Jury) iff ``0 < alpha < 2`` and ``0 < beta < 4 - 2 alpha``
  (:func:`alpha_beta_stable`).
- Ramp ``z_k = x_0 + V k T``: zero steady lag at both instants, and ``v -> V``.
- Constant acceleration ``a``: in steady state the velocity estimate must grow by ``a T`` per
  period, and only ``(beta / T) r`` makes it grow, so the innovation settles at
  ``r = a T^2 / beta`` (**predict instant**); the update-instant lag is ``(1 - alpha) a T^2 /
  beta`` and the velocity lags by ``a T (alpha / beta - 1/2)`` (:func:`alpha_beta_lag`).
- Transient: ``e_n = M^n e_0`` exactly; ``|e_n| <= C rho^n |e_0|`` with ``rho`` the spectral
  radius and ``C`` from Sylvester's formula (:func:`alpha_beta_convergence_bound`).
- White measurement noise ``sigma_n`` (update instant, Benedict and Bordner)::

      sigma_x^2 / sigma_n^2 = (2 alpha^2 + 2 beta - 3 alpha beta) / (alpha (4 - 2 alpha - beta))
      sigma_v^2 / sigma_n^2 = (2 beta^2 / T^2) / (alpha (4 - 2 alpha - beta))

  (:func:`alpha_beta_noise`; the full covariance, from the Lyapunov equation
  ``P = M P M^T + K K^T sigma_n^2``, is :func:`alpha_beta_covariance`).

**Alpha-beta-gamma filter** (:class:`AlphaBetaGamma`): the state adds an acceleration::

    x^- = x + T v + T^2/2 a      v^- = v + T a          r = z - x^-
    x^+ = x^- + alpha r          v^+ = v^- + (beta / T) r      a^+ = a + (2 gamma / T^2) r

zero steady lag under constant acceleration; under a constant jerk ``j`` the acceleration
estimate must grow by ``j T`` per period, so the innovation settles at ``j T^3 / (2 gamma)``.

**Kalman filter, constant velocity** (:class:`ConstantVelocityKalman`): the same state ``[x; v]``
per coordinate, driven by a piecewise-constant white acceleration of std ``sigma_a``
(``Q = sigma_a^2 G G^T``, ``G = [T^2/2; T]``) and measured with white noise ``sigma_n``. Its
gain converges to the solution of the discrete Riccati equation (:func:`riccati_steady_state`),
and the steady-state Kalman filter *is* an alpha-beta filter with ``alpha = K_1``,
``beta = T K_2``. Both depend only on Kalata's **tracking index** ``lambda = sigma_a T^2 /
sigma_n`` (:func:`kalata_gains`)::

    alpha = -(lambda^2 + 8 lambda - (lambda + 4) sqrt(lambda^2 + 8 lambda)) / 8
    beta  = (lambda^2 + 4 lambda - lambda sqrt(lambda^2 + 8 lambda)) / 4
    lambda^2 = beta^2 / (1 - alpha)

It runs per coordinate (n independent 2-state filters, each with its own ``sigma_n``) or on the
whole vector (one 2n-state filter with a full n x n measurement covariance); with equal, diagonal
noise the two are the same filter.

The commanded-motion predictor (:class:`CommandedMotion`) applies :func:`jacobian_prediction`
every period with the image velocity ``J_v u_t`` it is given.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from app.core.choice import Choice

__all__ = [
    "AlphaBeta",
    "AlphaBetaGamma",
    "CommandedMotion",
    "ConstantVelocityKalman",
    "Predictor",
    "PredictorKind",
    "alpha_beta_convergence_bound",
    "alpha_beta_covariance",
    "alpha_beta_error_matrix",
    "alpha_beta_lag",
    "alpha_beta_noise",
    "alpha_beta_stable",
    "coast_std",
    "jacobian_prediction",
    "kalata_gains",
    "make_predictor",
    "riccati_steady_state",
    "tracking_index",
    "tuning_of",
]


class PredictorKind(Choice):
    """How the next window position is predicted (VI-C)."""

    NONE = "none"  # the last position: the window stays where the feature was
    ALPHA_BETA = "alpha-beta"
    ALPHA_BETA_GAMMA = "alpha-beta-gamma"
    KALMAN = "kalman"  # constant velocity, white-noise acceleration


@runtime_checkable
class Predictor(Protocol):
    """A tracking filter on a feature vector (n,). Per period: :meth:`predict`, then
    :meth:`correct` or :meth:`coast`. ``position`` [unit], ``velocity`` [unit/s]: the current
    estimate (after ``predict``, the prediction; after ``correct``, the filtered one)."""

    position: np.ndarray
    velocity: np.ndarray

    def predict(self) -> np.ndarray:
        """Advance one period; the predicted position (n,)."""

    def correct(self, measured: np.ndarray) -> np.ndarray:
        """Take this period's measurement (n,); the filtered position (n,)."""

    def coast(self) -> None:
        """No measurement this period: keep the prediction."""


def jacobian_prediction(f, J, u, tau: float) -> np.ndarray:
    """VI-C's prediction from the commanded motion: ``f_{t+tau} = f_t + tau J_v u_t``.

    ``f`` (k,) the features at t, ``J`` (k, m) the image Jacobian that maps the commanded
    velocity ``u`` (m,) to the features' velocity, ``tau`` [s] the inter-frame time. The
    tutorial assumes no target motion. For an eye-in-hand camera moving with the screw ``u``
    (in its own frame) ``J`` is :func:`app.core.features.jacobian_camera_motion`, not (47)'s
    :func:`~app.core.features.jacobian_point_motion`: static points move with ``-u`` (see
    DESIGN.md, "Sign of the image Jacobian"). Exact to first order in ``tau``; the error is
    ``tau^2 / 2`` times the features' acceleration.
    """
    f = np.asarray(f, dtype=float)
    return f + tau * (np.asarray(J, dtype=float) @ np.asarray(u, dtype=float)).reshape(f.shape)


# --- the filters ------------------------------------------------------------------------------
def _vector(x, name: str) -> np.ndarray:
    v = np.array(x, dtype=float).reshape(-1)
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return v


def _period(period_s: float) -> float:
    if not (np.isfinite(period_s) and period_s > 0):
        raise ValueError(f"the period must be positive, got {period_s!r} s")
    return float(period_s)


def _start(x0, v0, n_name: str = "x0") -> tuple[np.ndarray, np.ndarray]:
    x = _vector(x0, n_name)
    v = np.zeros_like(x) if v0 is None else _vector(v0, "v0") * np.ones_like(x)
    return x, v


class AlphaBeta:
    """The alpha-beta tracking filter (module docstring: equations, lags, stability, noise).

    ``x0`` (n,) the first measured position, ``v0`` its velocity [unit/s] (default 0),
    ``period_s`` T [s]. ``alpha``, ``beta``: the gains (stable iff 0 < alpha < 2 and
    0 < beta < 4 - 2 alpha; a ``ValueError`` otherwise).
    """

    kind = PredictorKind.ALPHA_BETA

    def __init__(self, x0, period_s: float, alpha: float = 0.6, beta: float = 0.3, v0=None):
        if not alpha_beta_stable(alpha, beta):
            raise ValueError(
                f"alpha-beta: alpha={alpha:g}, beta={beta:g} is unstable "
                "(need 0 < alpha < 2, 0 < beta < 4 - 2 alpha)"
            )
        self.period_s = _period(period_s)
        self.alpha, self.beta = float(alpha), float(beta)
        self.position, self.velocity = _start(x0, v0)
        self.predicted = self.position.copy()
        self.coasted = 0  # periods since the last measurement

    def predict(self) -> np.ndarray:
        self.position = self.position + self.period_s * self.velocity
        self.predicted = self.position.copy()
        return self.predicted.copy()

    def correct(self, measured) -> np.ndarray:
        r = _vector(measured, "the measurement") - self.predicted
        self.position = self.predicted + self.alpha * r
        self.velocity = self.velocity + (self.beta / self.period_s) * r
        self.coasted = 0
        return self.position.copy()

    def coast(self) -> None:
        self.coasted += 1


class AlphaBetaGamma:
    """The alpha-beta-gamma filter: constant-acceleration model (module docstring).

    ``a += (2 gamma / T^2) r``; ``a0`` the starting acceleration [unit/s^2] (default 0).
    Stability is checked on the error dynamics' spectral radius (< 1).
    """

    kind = PredictorKind.ALPHA_BETA_GAMMA

    def __init__(
        self,
        x0,
        period_s: float,
        alpha: float = 0.7,
        beta: float = 0.4,
        gamma: float = 0.05,
        v0=None,
        a0=None,
    ):
        self.period_s = T = _period(period_s)
        self.alpha, self.beta, self.gamma = float(alpha), float(beta), float(gamma)
        radius = float(np.max(np.abs(np.linalg.eigvals(self.error_matrix()))))
        if not (radius < 1.0 and min(alpha, beta, gamma) > 0):
            raise ValueError(
                f"alpha-beta-gamma: alpha={alpha:g}, beta={beta:g}, gamma={gamma:g} is "
                f"unstable (spectral radius {radius:.3f}; gains must be positive)"
            )
        self.position, self.velocity = _start(x0, v0)
        self.acceleration = np.zeros_like(self.position) if a0 is None else (
            _vector(a0, "a0") * np.ones_like(self.position)
        )  # fmt: skip
        self._T = T
        self.predicted = self.position.copy()
        self.coasted = 0

    def error_matrix(self) -> np.ndarray:
        """``M = (I - K H) F`` of the state error ``[x; v; a]`` (noise-free, per coordinate)."""
        T = self.period_s
        F = np.array([[1.0, T, T * T / 2.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
        K = np.array([[self.alpha], [self.beta / T], [2.0 * self.gamma / (T * T)]])
        H = np.array([[1.0, 0.0, 0.0]])
        return (np.eye(3) - K @ H) @ F

    def predict(self) -> np.ndarray:
        T = self._T
        self.position = self.position + T * self.velocity + 0.5 * T * T * self.acceleration
        self.velocity = self.velocity + T * self.acceleration
        self.predicted = self.position.copy()
        return self.predicted.copy()

    def correct(self, measured) -> np.ndarray:
        T = self._T
        r = _vector(measured, "the measurement") - self.predicted
        self.position = self.predicted + self.alpha * r
        self.velocity = self.velocity + (self.beta / T) * r
        self.acceleration = self.acceleration + (2.0 * self.gamma / (T * T)) * r
        self.coasted = 0
        return self.position.copy()

    def coast(self) -> None:
        self.coasted += 1


class ConstantVelocityKalman:
    """The Kalman filter of a constant-velocity model with white-noise acceleration.

    Per coordinate: state ``[x; v]``, ``F = [[1, T], [0, 1]]``, ``Q = sigma_a^2 G G^T`` with
    ``G = [T^2/2; T]`` (a piecewise-constant acceleration of std ``accel_std``
    [unit/s^2]), ``z = x + n`` with ``n`` of std ``noise_std`` [unit] (a scalar or one per
    coordinate). ``tracking_index`` lambda may replace ``accel_std``
    (``sigma_a = lambda sigma_n / T^2``; with several ``noise_std`` the first is used).
    ``velocity_std0`` [unit/s]: the prior std of ``v0`` (default: 10 noise_std / T).

    ``joint=True`` runs one filter on the whole vector (state ``[x (n); v (n)]``) with the
    measurement covariance ``noise_cov`` (n, n) (default ``diag(noise_std^2)``); otherwise n
    independent 2-state filters. ``covariance`` is the current state covariance: (n, 2, 2)
    per coordinate, (2n, 2n) joint. ``gain`` the last Kalman gain.
    """

    kind = PredictorKind.KALMAN

    def __init__(
        self,
        x0,
        period_s: float,
        noise_std=1.0,
        accel_std: float | None = None,
        tracking_index: float | None = None,
        v0=None,
        velocity_std0: float | None = None,
        joint: bool = False,
        noise_cov=None,
    ):
        self.period_s = T = _period(period_s)
        self.position, self.velocity = _start(x0, v0)
        n = self.position.size
        sn = np.array(noise_std, dtype=float).reshape(-1) * np.ones(n)
        if not np.all(sn > 0):
            raise ValueError(f"kalman: noise_std must be positive, got {noise_std!r}")
        if (accel_std is None) == (tracking_index is None):
            raise ValueError("kalman: give one of accel_std or tracking_index")
        if tracking_index is not None:
            if not tracking_index > 0:
                raise ValueError(f"kalman: tracking_index must be positive, got {tracking_index}")
            accel_std = float(tracking_index) * float(sn[0]) / (T * T)
        if not accel_std > 0:
            raise ValueError(f"kalman: accel_std must be positive, got {accel_std}")
        self.noise_std, self.accel_std = sn, float(accel_std)
        sv0 = 10.0 * float(sn.max()) / T if velocity_std0 is None else float(velocity_std0)
        self.joint = bool(joint)
        G = np.array([T * T / 2.0, T])
        self._F1 = np.array([[1.0, T], [0.0, 1.0]])
        self._Q1 = self.accel_std**2 * np.outer(G, G)
        if self.joint:
            eye = np.eye(n)
            self._F = np.kron(self._F1, eye)
            self._Q = np.kron(self._Q1, eye)
            R = np.diag(sn**2) if noise_cov is None else np.asarray(noise_cov, dtype=float)
            if R.shape != (n, n):
                raise ValueError(f"kalman: noise_cov must be {n}x{n}, got {R.shape}")
            self._R = R
            self._H = np.hstack([eye, np.zeros((n, n))])
            self.covariance = np.kron(np.diag([0.0, sv0**2]), eye)
            self.covariance[:n, :n] = R
        else:
            if noise_cov is not None:
                raise ValueError("kalman: noise_cov needs joint=True (the whole vector)")
            P = np.zeros((n, 2, 2))
            P[:, 0, 0] = sn**2
            P[:, 1, 1] = sv0**2
            self.covariance = P
        self.gain = None
        self.predicted = self.position.copy()
        self.coasted = 0

    def predict(self) -> np.ndarray:
        T = self.period_s
        self.position = self.position + T * self.velocity
        if self.joint:
            self.covariance = self._F @ self.covariance @ self._F.T + self._Q
        else:
            F = self._F1
            self.covariance = F @ self.covariance @ F.T + self._Q1
        self.predicted = self.position.copy()
        return self.predicted.copy()

    def correct(self, measured) -> np.ndarray:
        z = _vector(measured, "the measurement")
        r = z - self.predicted
        n = r.size
        P = self.covariance
        if self.joint:
            S = self._H @ P @ self._H.T + self._R
            K = np.linalg.solve(S, self._H @ P).T  # P H^T S^-1 (S symmetric)
            dx = K @ r
            self.position = self.predicted + dx[:n]
            self.velocity = self.velocity + dx[n:]
            IKH = np.eye(2 * n) - K @ self._H
            self.covariance = IKH @ P @ IKH.T + K @ self._R @ K.T  # Joseph form
        else:
            S = P[:, 0, 0] + self.noise_std**2
            K = P[:, :, 0] / S[:, None]  # (n, 2)
            self.position = self.predicted + K[:, 0] * r
            self.velocity = self.velocity + K[:, 1] * r
            IKH = np.eye(2)[None] - K[:, :, None] * np.array([1.0, 0.0])[None, None, :]
            self.covariance = (
                IKH @ P @ np.swapaxes(IKH, 1, 2)
                + K[:, :, None] * K[:, None, :] * (self.noise_std**2)[:, None, None]
            )
        self.gain = K
        self.coasted = 0
        return self.position.copy()

    def coast(self) -> None:
        self.coasted += 1

    @property
    def position_std(self) -> np.ndarray:
        """The current std of each coordinate's position [unit]."""
        n = self.position.size
        if self.joint:
            return np.sqrt(np.diag(self.covariance)[:n])
        return np.sqrt(self.covariance[:, 0, 0])

    @property
    def velocity_std(self) -> np.ndarray:
        """The current std of each coordinate's velocity [unit/s]."""
        n = self.position.size
        if self.joint:
            return np.sqrt(np.diag(self.covariance)[n:])
        return np.sqrt(self.covariance[:, 1, 1])


class CommandedMotion:
    """VI-C's predictor from the commanded motion: each period ``x^- = x + T J_v u`` with the
    image velocity ``J_v u`` last given to :meth:`command` [unit/s]; a measurement is taken
    as it is (no filtering), and coasting extrapolates with the command."""

    kind = "commanded"

    def __init__(self, x0, period_s: float):
        self.period_s = _period(period_s)
        self.position = _vector(x0, "x0")
        self.velocity = np.zeros_like(self.position)
        self.predicted = self.position.copy()
        self.coasted = 0

    def command(self, J, u) -> None:
        """The image velocity for the next period: ``J_v u_t`` (J (n, m), u (m,))."""
        self.velocity = (np.asarray(J, dtype=float) @ np.asarray(u, dtype=float)).reshape(-1)

    def predict(self) -> np.ndarray:
        # f + tau J u, with J u already multiplied out by command()
        self.position = jacobian_prediction(
            self.position, np.eye(self.position.size), self.velocity, self.period_s
        )
        self.predicted = self.position.copy()
        return self.predicted.copy()

    def correct(self, measured) -> np.ndarray:
        self.position = _vector(measured, "the measurement")
        self.coasted = 0
        return self.position.copy()

    def coast(self) -> None:
        self.coasted += 1


_TUNING = {
    PredictorKind.ALPHA_BETA: ("alpha", "beta", "v0"),
    PredictorKind.ALPHA_BETA_GAMMA: ("alpha", "beta", "gamma", "v0", "a0"),
    PredictorKind.KALMAN: (
        "noise_std", "accel_std", "tracking_index", "v0", "velocity_std0", "joint", "noise_cov",
    ),
}  # fmt: skip


def make_predictor(kind, x0, period_s: float, **tuning: Any) -> Predictor | None:
    """The predictor of ``kind`` (a :class:`PredictorKind` or its value) started at ``x0``
    (n,) with period ``period_s`` [s]; None for ``none`` (the window stays at the last
    position). ``tuning``: the class's keywords (:class:`AlphaBeta`, :class:`AlphaBetaGamma`,
    :class:`ConstantVelocityKalman`; a Kalman filter given neither ``accel_std`` nor
    ``tracking_index`` takes ``tracking_index=0.5``). An unknown kind or key is a
    ``ValueError``."""
    try:
        kind = PredictorKind(kind)
    except ValueError:
        valid = " | ".join(k.value for k in PredictorKind)
        raise ValueError(f"unknown predictor {kind!r}: expected {valid}") from None
    if kind == PredictorKind.NONE:
        if tuning:
            raise ValueError(f"predictor none takes no tuning, got {', '.join(tuning)}")
        return None
    allowed = _TUNING[kind]
    unknown = [k for k in tuning if k not in allowed]
    if unknown:
        raise ValueError(
            f"predictor {kind.value}: unknown tuning {', '.join(unknown)}; valid: "
            f"{', '.join(allowed)}"
        )
    if kind == PredictorKind.ALPHA_BETA:
        return AlphaBeta(x0, period_s, **tuning)
    if kind == PredictorKind.ALPHA_BETA_GAMMA:
        return AlphaBetaGamma(x0, period_s, **tuning)
    if tuning.get("accel_std") is None and tuning.get("tracking_index") is None:
        tuning = {**tuning, "tracking_index": 0.5}
    return ConstantVelocityKalman(x0, period_s, **tuning)


# --- steady-state formulas --------------------------------------------------------------------
def alpha_beta_stable(alpha: float, beta: float) -> bool:
    """Jury's conditions on ``z^2 - (2 - alpha - beta) z + (1 - alpha)``:
    ``0 < alpha < 2`` and ``0 < beta < 4 - 2 alpha``."""
    return bool(0.0 < alpha < 2.0 and 0.0 < beta < 4.0 - 2.0 * alpha)


def alpha_beta_error_matrix(alpha: float, beta: float, period_s: float) -> np.ndarray:
    """``M = (I - K H) F``: the noise-free error ``[x - x^+; v - v^+]`` of one coordinate at
    the update instant goes from ``e_k`` to ``M e_k`` in one period."""
    T = period_s
    return np.array([[1.0 - alpha, (1.0 - alpha) * T], [-beta / T, 1.0 - beta]])


def alpha_beta_lag(alpha: float, beta: float, period_s: float, accel: float) -> dict[str, float]:
    """Steady-state lags of the alpha-beta filter behind a constant acceleration ``accel``
    [unit/s^2] (truth minus estimate): ``predict`` (the innovation, ``a T^2 / beta``),
    ``update`` (``(1 - alpha) a T^2 / beta``) [unit] and ``velocity`` (at the update
    instant, ``a T (alpha / beta - 1/2)``) [unit/s]. A ramp (a = 0) has no lag."""
    T = period_s
    r = accel * T * T / beta
    return {
        "predict": r,
        "update": (1.0 - alpha) * r,
        "velocity": accel * T * (alpha / beta - 0.5),
    }


def alpha_beta_convergence_bound(alpha: float, beta: float, n) -> np.ndarray:
    """A bound ``C rho^n`` on ``||M^n||_2`` (the noise-free error after n periods over the
    error at the start, in the metric of ``[x; T v]``, where M is period-free).

    With eigenvalues ``l1 != l2`` (Sylvester): ``M^n = (l1^n (M - l2 I) - l2^n (M - l1 I)) /
    (l1 - l2)``, so ``||M^n|| <= rho^n (||M - l1 I|| + ||M - l2 I||) / |l1 - l2|``; with a
    double eigenvalue ``l``: ``M^n = l^n I + n l^(n-1) (M - l I)``, so
    ``||M^n|| <= rho^n + n rho^(n-1) ||M - l I||``. ``n`` may be an array."""
    M = alpha_beta_error_matrix(alpha, beta, 1.0)  # [x; T v]: T drops out
    n = np.asarray(n, dtype=float)
    l1, l2 = np.linalg.eigvals(M.astype(complex))
    rho = max(abs(l1), abs(l2))
    I = np.eye(2)
    gap = abs(l1 - l2)
    if gap > 1e-6:
        C = (np.linalg.norm(M - l1 * I, 2) + np.linalg.norm(M - l2 * I, 2)) / gap
        return C * rho**n
    lam = (l1 + l2) / 2.0
    return rho**n + n * rho ** np.maximum(n - 1.0, 0.0) * np.linalg.norm(M - lam * I, 2)


def alpha_beta_noise(alpha: float, beta: float, period_s: float, noise_std: float):
    """Steady-state std of the update-instant position and velocity errors under white
    measurement noise ``noise_std`` (Benedict and Bordner's closed forms, module docstring):
    ``(sigma_x [unit], sigma_v [unit/s])``."""
    d = alpha * (4.0 - 2.0 * alpha - beta)
    sx2 = (2.0 * alpha**2 + 2.0 * beta - 3.0 * alpha * beta) / d
    sv2 = 2.0 * beta**2 / (period_s**2 * d)
    return float(noise_std * np.sqrt(sx2)), float(noise_std * np.sqrt(sv2))


def alpha_beta_covariance(
    alpha: float, beta: float, period_s: float, noise_std: float
) -> np.ndarray:
    """The steady-state covariance (2, 2) of ``[x - x^+; v - v^+]`` under white measurement
    noise: the fixed point of ``P = M P M^T + K K^T sigma_n^2`` (``K = [alpha; beta / T]``),
    solved exactly as a 3x3 linear system in ``(P11, P12, P22)``."""
    M = alpha_beta_error_matrix(alpha, beta, period_s)
    K = np.array([alpha, beta / period_s])
    # vec(P) = kron(M, M) vec(P) + vec(K K^T) s^2, symmetric: solve the full 4x4 system
    A = np.eye(4) - np.kron(M, M)
    P = np.linalg.solve(A, np.outer(K, K).reshape(-1) * noise_std**2).reshape(2, 2)
    return (P + P.T) / 2.0


def coast_std(covariance: np.ndarray, period_s: float, periods: int) -> float:
    """The position std [unit] after coasting ``periods`` periods from a state of
    ``covariance`` (2, 2) of ``[x; v]``: ``sqrt([F^k P F^kT]_11)``, ``F^k = [[1, kT], [0, 1]]``
    (no process noise: a constant-velocity target)."""
    Fk = np.array([[1.0, periods * period_s], [0.0, 1.0]])
    return float(np.sqrt((Fk @ np.asarray(covariance) @ Fk.T)[0, 0]))


def kalata_gains(tracking_index: float) -> tuple[float, float]:
    """The steady-state Kalman gains ``(alpha, beta)`` of the constant-velocity model with
    piecewise-constant white acceleration, as functions of Kalata's tracking index
    ``lambda = sigma_a T^2 / sigma_n`` (module docstring)."""
    lam = float(tracking_index)
    r = np.sqrt(lam * lam + 8.0 * lam)
    alpha = -(lam * lam + 8.0 * lam - (lam + 4.0) * r) / 8.0
    beta = (lam * lam + 4.0 * lam - lam * r) / 4.0
    return float(alpha), float(beta)


def tracking_index(accel_std: float, period_s: float, noise_std: float) -> float:
    """Kalata's tracking index ``lambda = sigma_a T^2 / sigma_n``."""
    return float(accel_std) * period_s**2 / float(noise_std)


def riccati_steady_state(
    period_s: float, accel_std: float, noise_std: float, tol: float = 1e-13
) -> tuple[np.ndarray, np.ndarray]:
    """The discrete Riccati equation of the constant-velocity model, iterated to its fixed
    point: ``(P^-, K)``, the steady prior covariance (2, 2) and gain (2,) with
    ``P^- = F (P^- - P^- H^T (H P^- H^T + R)^-1 H P^-) F^T + Q``, ``K = P^- H^T / (H P^- H^T
    + R)``. The steady filter is the alpha-beta filter ``alpha = K_1``, ``beta = T K_2``."""
    T = period_s
    F = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([T * T / 2.0, T])
    Q = accel_std**2 * np.outer(G, G)
    R = noise_std**2
    P = np.diag([R, (10.0 * noise_std / T) ** 2])
    for _ in range(100_000):
        K = P[:, 0] / (P[0, 0] + R)
        Pu = P - np.outer(K, P[0, :])
        new = F @ Pu @ F.T + Q
        new = (new + new.T) / 2.0
        if np.max(np.abs(new - P)) <= tol * np.max(np.abs(new)):
            P = new
            break
        P = new
    return P, P[:, 0] / (P[0, 0] + R)


def tuning_of(kind, params: Mapping[str, Any]) -> dict[str, Any]:
    """The tuning keywords of ``kind`` found in ``params`` (a settings mapping), for
    :func:`make_predictor`."""
    kind = PredictorKind(kind)
    allowed = _TUNING.get(kind, ())
    return {k: params[k] for k in allowed if k in params}

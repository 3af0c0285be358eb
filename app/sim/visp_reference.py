"""An independent, deliberately plain transcription of ViSP's ``tutorial-ibvs-4pts`` loop.

Used only to cross-check the engine step by step. It shares no code with it: normalised
coordinates ``x = X/Z``, ViSP's interaction matrix ``L`` (``vpFeaturePoint::interaction``),
``v = -lambda L^+ (s - s*)`` with numpy's SVD pseudo-inverse (``vpServo``, relative
threshold 1e-6), the velocity saturation of ``vpSimulatorCamera`` (1 m/s, 90 deg/s, one
scale for the whole screw), and the camera update ``wMc <- wMc exp(v dt)`` with the
exponential written out as in ``vpExponentialMap::direct`` (Rodrigues and its V matrix).

The gain may be ViSP's adaptive gain (``vpAdaptiveGain(l0, linf, l0')``, evaluated as
``vpServo`` does on ``||e1||_inf``, ``e1 = L^+ (s - s*)``), and the law ViSP's continuous
sequencing ``v = -lambda(e1) e1 + lambda(e1) e1_initial exp(-mu t)`` with ``t = iter * dt``, as
``tutorial-ibvs-4pts-plotter-continuous-gain-adaptive.cpp`` calls
``computeControlLaw(iter * robot.getSamplingTime())``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["visp_exponential", "visp_ibvs_4pts"]


def _sk(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]], dtype=float)


def visp_exponential(v: np.ndarray, dt: float) -> np.ndarray:
    """``vpExponentialMap::direct(v, dt)``: the 4x4 displacement of a body screw held dt."""
    vdt = np.asarray(v, dtype=float) * dt
    u = vdt[3:]
    theta = float(np.sqrt(u @ u))
    if theta < 1e-8:  # ViSP's sinc/mcosc/msinc limits
        sinc, mcosc, msinc = 1.0, 0.5, 1.0 / 6.0
    else:
        sinc = np.sin(theta) / theta
        mcosc = (1.0 - np.cos(theta)) / theta**2
        msinc = (1.0 - sinc) / theta**2
    K = _sk(u)
    R = np.eye(3) + sinc * K + mcosc * (K @ K)
    V = sinc * np.eye(3) + msinc * np.outer(u, u) + mcosc * K
    out = np.eye(4)
    out[:3, :3] = R
    out[:3, 3] = V @ vdt[:3]
    return out


def visp_ibvs_4pts(
    cMo: np.ndarray,
    cdMo: np.ndarray,
    points_o: np.ndarray,
    lam: float = 0.5,
    dt: float = 0.04,
    steps: int = 300,
    max_translation: float = 1.0,
    max_rotation: float = np.pi / 2,
    adaptive: tuple[float, float, float] | None = None,
    mu: float | None = None,
) -> dict:
    """Run the loop for ``steps`` passes; per pass the pose ``cMo`` before it, ``v``, ``e``
    and the gain ``lambda``. ``adaptive = (l0, linf, l0')``: ViSP's adaptive gain instead of
    the constant ``lam``; ``mu``: ``computeControlLaw(t)``'s continuous sequencing (None:
    ``computeControlLaw()``)."""
    P = np.c_[points_o, np.ones(len(points_o))]

    def features(M):
        X = (M @ P.T).T
        return X[:, 0] / X[:, 2], X[:, 1] / X[:, 2], X[:, 2]

    xd, yd, _ = features(cdMo)
    s_star = np.ravel(np.c_[xd, yd])
    wMc = np.eye(4)
    wMo = wMc @ cMo
    if adaptive is None:  # vpAdaptiveGain::initFromConstant
        coeff_a, coeff_b, coeff_c = 0.0, 1.0, lam
    else:  # vpAdaptiveGain::initStandard
        l0, linf, slope = adaptive
        coeff_a = l0 - linf
        coeff_b = 0.0 if abs(coeff_a) <= np.finfo(float).eps else slope / coeff_a
        coeff_c = linf
    e1_initial = None
    poses, velocities, errors, gains = [], [], [], []
    for it in range(steps):
        cMo_k = np.linalg.inv(wMc) @ wMo
        x, y, Z = features(cMo_k)
        L = np.zeros((2 * len(x), 6))
        for i in range(len(x)):
            L[2 * i] = [-1 / Z[i], 0, x[i] / Z[i], x[i] * y[i], -(1 + x[i] ** 2), y[i]]
            L[2 * i + 1] = [0, -1 / Z[i], y[i] / Z[i], 1 + y[i] ** 2, -x[i] * y[i], -x[i]]
        e = np.ravel(np.c_[x, y]) - s_star
        Lp = np.linalg.pinv(L, rcond=1e-6)
        e1 = Lp @ e
        gain = coeff_a * np.exp(-coeff_b * np.max(np.abs(e1))) + coeff_c  # lambda(e1)
        if mu is None and adaptive is None:
            v = -lam * Lp @ e  # the constant gain, as this function always computed it
        elif mu is None:
            v = -gain * e1
        else:
            t = it * dt
            if e1_initial is None or abs(t) < np.finfo(float).eps:
                e1_initial = e1
            v = -gain * e1 + gain * e1_initial * np.exp(-mu * t)
        limit = np.r_[np.full(3, max_translation), np.full(3, max_rotation)]
        scale = min(1.0, float(np.min(limit / np.maximum(np.abs(v), 1e-300))))
        v = v * scale
        poses.append(cMo_k)
        velocities.append(v)
        errors.append(e)
        gains.append(gain)
        wMc = wMc @ visp_exponential(v, dt)
    return {
        "cMo": np.array(poses),
        "v": np.array(velocities),
        "e": np.array(errors),
        "lambda": np.array(gains),
    }

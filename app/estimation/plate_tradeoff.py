"""The EKF's jitter against its lag as its process noise is scaled (tutorial IV-C-1b).

Small process noise: the filter trusts its constant-velocity prediction, smooths more, and is
late whenever the plate accelerates; large: it follows each image and jitters.
:func:`tradeoff` measures both (:mod:`app.estimation.jitter_lag`) on one run, for the
process noise scaled by each of :data:`TRADEOFF_FACTORS`, beside the per-frame 6+ point
estimate the filter smooths.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from app.estimation.jitter_lag import jitter, lag
from app.estimation.plate_pipeline import PlateRun, add_points6, ekf_step, measure
from app.estimation.plate_record import SETTLE_S

__all__ = ["TRADEOFF_FACTORS", "TRADEOFF_SAMPLES", "tradeoff"]

TRADEOFF_FACTORS = (4.0, 1.0, 1 / 4, 1 / 16, 1 / 64)
TRADEOFF_SAMPLES = 250  # 10 s


def tradeoff(run: PlateRun) -> dict[str, np.ndarray]:
    """Jitter [mm], lag [ms] and mean position error [mm] of the EKF with its process noise
    scaled by each of ``TRADEOFF_FACTORS``, on one run of ``TRADEOFF_SAMPLES`` frames (after
    the first second); and those of the per-frame 6+ point estimate on the same frames
    (``raw_*``). Sorted by lag. Camera 2 plays no part (its belief is not in the cache key)."""
    return _tradeoff(dataclasses.replace(run, rotation_error_deg=0.0))


@functools.lru_cache(maxsize=8)
def _tradeoff(run: PlateRun) -> dict[str, np.ndarray]:
    rig = run.rig()
    intr = rig[0].intrinsics_believed
    frames = [measure(rig, run, k)[0] for k in range(TRADEOFF_SAMPLES)]
    for f in frames:
        add_points6(f, intr)
    T_cw = rig[0].T_cam_world
    t = np.array([f.t for f in frames])
    truth = np.array([f.T_cam_target[:3, 3] for f in frames])
    settle = t >= SETTLE_S

    def measures(est: np.ndarray) -> tuple[float, float, float]:
        j = 1e3 * jitter((est - truth)[settle])
        lg = 1e3 * lag(t[settle], est[settle], lambda tt: run.path.positions_in(T_cw, tt), 2.0)
        return j, lg, 1e3 * float(np.nanmean(np.linalg.norm((est - truth)[settle], axis=1)))

    raw = np.array(
        [
            f.points6.T_cam_obj[:3, 3] if f.points6 is not None else np.full(3, np.nan)
            for f in frames
        ]
    )
    raw_jitter, raw_lag, raw_error = measures(raw)
    jit, lags, errors = [], [], []
    for factor in TRADEOFF_FACTORS:
        s = dataclasses.replace(
            run,
            ekf_accel=factor * run.ekf_accel,
            ekf_angular_accel_deg=factor * run.ekf_angular_accel_deg,
        ).ekf_settings()
        ekf, est = None, []
        for f in frames:
            ekf = ekf_step(ekf, f, s, intr)
            est.append(ekf.p.copy() if ekf is not None else np.full(3, np.nan))
        j, lg, err = measures(np.array(est))
        jit.append(j)
        lags.append(lg)
        errors.append(err)
    order = np.argsort(lags)
    return {
        "factor": np.array(TRADEOFF_FACTORS)[order],
        "jitter_mm": np.array(jit)[order],
        "lag_ms": np.array(lags)[order],
        "error_mm": np.array(errors)[order],
        "raw_jitter_mm": raw_jitter,
        "raw_lag_ms": raw_lag,
        "raw_error_mm": raw_error,
    }

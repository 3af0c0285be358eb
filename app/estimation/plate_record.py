"""What a run of the plate's estimators records per sample, and what is measured from the
record: mean errors, and the jitter and lag of the per-frame 6+ point estimate and of the EKF
(tutorial IV-C-1b: smoothing "at the cost of some delay")."""

from __future__ import annotations

import numpy as np

from app.estimation.jitter_lag import jitter, lag
from app.estimation.plate_pipeline import Estimates, Estimator, PlateRun, ippe_margin
from app.world.plate_scene import PlateMotion

__all__ = ["SETTLE_S", "SMOOTHED", "record_row", "run_metrics", "smoothing"]

SETTLE_S = 1.0  # [s] the first second belongs to the filter's start
SMOOTHED = (Estimator.POINTS6, Estimator.EKF)  # the per-frame estimate and its filter


def record_row(e: Estimates) -> dict[str, float]:
    """One sample's record: each estimator's errors (``<key>_mm``, ``<key>_deg``; NaN if
    none), IPPE's margin and flip, the true position of the plate in camera 1 and the
    positions estimated by 6+ points and the EKF (``true_x_mm``, ``ekf_z_mm``, ...)."""
    values = {}
    for key in Estimator:
        mm, deg = e.errors.get(key, (np.nan, np.nan))
        values[f"{key}_mm"], values[f"{key}_deg"] = mm, deg
    values["ippe_gap_px"], values["ippe_flip"] = ippe_margin(e)
    truth = e.T_cam_target[:3, 3]
    values.update(true_x_mm=1e3 * truth[0], true_y_mm=1e3 * truth[1], true_z_mm=1e3 * truth[2])
    for key in SMOOTHED:
        T = e.T_cam_estimate(key)
        p = T[:3, 3] if T is not None else np.full(3, np.nan)
        values.update({f"{key}_{c}_mm": 1e3 * p[i] for i, c in enumerate("xyz")})
    return values


def run_metrics(rows: list[dict], run: PlateRun) -> dict:
    """Mean errors over the run, per estimator; the filter's jitter and lag beside 6+ points."""
    out: dict = {"samples": len(rows)}
    if not rows:
        return out
    for key in Estimator:
        for unit in ("mm", "deg"):
            v = np.array([r[f"{key}_{unit}"] for r in rows])
            if np.isfinite(v).any():
                out[f"{key}_mean_error_{unit}"] = float(np.nanmean(v))
    out.update(smoothing(rows, run))
    return out


def smoothing(rows: list[dict], run: PlateRun) -> dict:
    """Jitter [mm] and lag [ms] of the 6+ point estimate and of the EKF, from recorded rows
    (after the first second, which belongs to the filter's start); the lag is NaN for a
    plate that does not move."""
    rows = [r for r in rows if r["t"] >= SETTLE_S]
    if len(rows) < 10:
        return {}
    t = np.array([r["t"] for r in rows])
    T_cam1_world = run.rig()[0].T_cam_world
    truth = np.array([[r[f"true_{c}_mm"] for c in "xyz"] for r in rows]) / 1e3
    out = {}
    for key in SMOOTHED:
        est = np.array([[r[f"{key}_{c}_mm"] for c in "xyz"] for r in rows]) / 1e3
        out[f"{key}_jitter_mm"] = 1e3 * jitter(est - truth)
        moving = run.path.motion != PlateMotion.STILL and run.path.speed > 0
        out[f"{key}_lag_ms"] = (
            1e3 * lag(t, est, lambda tt: run.path.positions_in(T_cam1_world, tt), 1.0)
            if moving
            else float("nan")
        )
    return out

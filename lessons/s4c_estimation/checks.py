"""Lesson 4c's checks: every estimator finds the truth on exact data, its error grows with
the pixel noise, and the EKF trades jitter for lag (tutorial IV-C)."""

from __future__ import annotations

import numpy as np

from app.core.errors import pose_error
from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.estimation.plate_pipeline import Estimator, add_points6, ekf_step, estimate, measure
from app.estimation.plate_pipeline import run_errors as plate_run_errors
from app.estimation.plate_tradeoff import tradeoff
from lessons.s4c_estimation.content import ID, PARAMS
from lessons.s4c_estimation.sample import plate_run

NOISE_FREE_TOLERANCE = {  # key -> ([mm], [deg]); the ellipse's fit is in float32 (cv2)
    Estimator.ELLIPSE: (1e-3, 1e-3),
    Estimator.PLANE: (1e-6, 1e-6),
    Estimator.POINTS6: (1e-6, 1e-6),
    Estimator.EKF: (1e-6, 1e-6),
    Estimator.STEREO_POINT: (1e-6, None),
    Estimator.STEREO_POSE: (1e-6, 1e-6),
}
NOISE_LEVELS = (0.25, 0.5, 1.0, 2.0)  # [px]
NOISE_SEEDS = (0, 1, 2)
NOISE_SAMPLES = 25  # frames per seed (1 s): the EKF's part includes its start
EKF_DRIFT_SAMPLES = 190  # 7.6 s, before the drift reverses at 8 s
PATH_FRAMES = range(0, 250, 25)  # the poses along the path checked noise-free


def _params(**values) -> dict:
    return resolve_params(PARAMS, ID, values)


def _name(key: Estimator) -> str:
    return key.value.replace("_", "-")


def run_errors(params, samples: int) -> dict[str, np.ndarray]:
    """Each estimator's errors (samples, 2) [mm, deg] over the first ``samples`` frames."""
    return plate_run_errors(plate_run(params), samples)


def _ekf_drift_error() -> tuple[float, float]:
    """The EKF's error [mm, deg] at the end of a noise-free constant-velocity leg."""
    run = plate_run(_params(noise_px=0.0, motion="drift"))
    rig = run.rig()
    intr = rig[0].intrinsics_believed
    ekf = None
    for k in range(EKF_DRIFT_SAMPLES):
        e, _ = measure(rig, run, k)
        if ekf is None:
            add_points6(e, intr)
        ekf = ekf_step(ekf, e, run.ekf_settings(), intr)
    return pose_error(e.T_cam_target, ekf.T)


def check_noise_free() -> CheckResult:
    run = plate_run(_params(noise_px=0.0))
    rig = run.rig()
    frames = [estimate(rig, run, k, None) for k in PATH_FRAMES]
    worst = {
        key: (max(f.errors[key][0] for f in frames), max(f.errors[key][1] for f in frames))
        for key in NOISE_FREE_TOLERANCE
        if key != Estimator.EKF
    }
    complete = all(key in f.errors for f in frames for key in worst)
    worst[Estimator.EKF] = _ekf_drift_error()
    claims = [Claim.holds("every-estimate", complete)]
    parts = []
    for key, (mm, deg) in worst.items():
        tol_mm, tol_deg = NOISE_FREE_TOLERANCE[key]
        claims.append(Claim.at_most(f"{_name(key)}-position-mm", mm, tol_mm))
        if tol_deg is not None:
            claims.append(Claim.at_most(f"{_name(key)}-rotation-deg", deg, tol_deg))
        parts.append(f"{key} {mm:.1e} mm" + (f" / {deg:.1e}°" if tol_deg else ""))
    return CheckResult.of(
        f"noise 0, {len(frames)} poses along the path (EKF: end of a {EKF_DRIFT_SAMPLES}-frame "
        f"constant-velocity leg): " + ", ".join(parts) + "; tolerances 1e-6 mm and deg (the "
        "ellipse 1e-3: cv2.fitEllipse works in float32)",
        *claims,
    )


def noise_sweep() -> dict[str, np.ndarray]:
    """Mean errors [mm] and [deg] of each estimator at each of ``NOISE_LEVELS`` (seeds and
    frames averaged)."""
    out = {f"{key}_{unit}": [] for key in Estimator for unit in ("mm", "deg")}
    for level in NOISE_LEVELS:
        runs = [run_errors(_params(noise_px=level, seed=s), NOISE_SAMPLES) for s in NOISE_SEEDS]
        for key in Estimator:
            errors = np.concatenate([r[key] for r in runs])
            out[f"{key}_mm"].append(float(np.nanmean(errors[:, 0])))
            out[f"{key}_deg"].append(
                float(np.nanmean(errors[:, 1])) if key != Estimator.STEREO_POINT else float("nan")
            )
    return {k: np.array(v) for k, v in out.items()}


def check_noise_grows() -> CheckResult:
    sweep = noise_sweep()
    claims = []
    parts = []
    for key in Estimator:
        mm, deg = sweep[f"{key}_mm"], sweep[f"{key}_deg"]
        # the smallest step from one noise level to the next must be a rise
        claims.append(Claim.above(f"{_name(key)}-position-rises", float(np.min(np.diff(mm))), 0))
        if key != Estimator.STEREO_POINT:
            rise = float(np.min(np.diff(deg)))
            claims.append(Claim.above(f"{_name(key)}-rotation-rises", rise, 0))
        parts.append(f"{key} " + "/".join(f"{v:.2f}" for v in mm) + " mm")
    levels = "/".join(f"{v:g}" for v in NOISE_LEVELS)
    return CheckResult.of(
        f"mean position error at {levels} px ({len(NOISE_SEEDS)} seeds x {NOISE_SAMPLES} "
        f"frames): " + "; ".join(parts) + " (rotation errors rise too)",
        *claims,
    )


def _factor(f: float) -> str:
    return f"{f:g}x" if f >= 1 else f"1/{1 / f:g}x"


SLOW_LAG_MS = 50.0  # the smoothest filter is later than this ...
UNBIASED_LAG_MS = 5.0  # ... and the per-frame estimate is not late by more than this


def check_ekf_tradeoff() -> CheckResult:
    curve = tradeoff(plate_run(_params(noise_px=1.0)))
    by_factor = np.argsort(curve["factor"])[::-1]  # the most process noise first
    factor = curve["factor"][by_factor]
    jit, lg = curve["jitter_mm"][by_factor], curve["lag_ms"][by_factor]
    raw_j, raw_l = curve["raw_jitter_mm"], curve["raw_lag_ms"]
    rows = ", ".join(
        f"{_factor(f)} {j:.3f} mm / {d:.1f} ms" for f, j, d in zip(factor, jit, lg, strict=True)
    )
    return CheckResult.of(
        f"1 px, 10 s of the path; per-frame (6+ points): jitter {raw_j:.3f} mm, lag "
        f"{raw_l:.1f} ms; EKF with the process noise from 4x the default down: {rows} "
        "(jitter below the per-frame one and falling, lag rising, past 50 ms)",
        Claim.below("ekf-smoother-than-per-frame", float(np.max(jit)), raw_j),
        Claim.below("jitter-falls", float(np.max(np.diff(jit))), 0),
        Claim.above("lag-rises", float(np.min(np.diff(lg))), 0),
        Claim.above("smoothest-lag-ms", float(lg[-1]), SLOW_LAG_MS),
        Claim.below("per-frame-lag-ms", abs(float(raw_l)), UNBIASED_LAG_MS),
    )


CHECKS = (
    Check("noise-free-ground-truth", "each estimator recovers the ground truth on noise-free "
          "data, to the stated tolerances", check_noise_free),
    Check("error-grows-with-noise", "each estimator's error grows with the pixel noise "
          "(averaged over seeds and frames)", check_noise_grows),
    Check("ekf-jitter-vs-lag", "the EKF lowers the pose jitter at the cost of lag (both "
          "measured), and its process noise trades one for the other", check_ekf_tradeoff),
)  # fmt: skip

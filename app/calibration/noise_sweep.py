"""How the workcell's calibration errors grow with the corner noise (tutorial II-E).

Each function repeats one calibration of :mod:`app.calibration.workcell` over seeds of the
Gaussian corner noise at several noise levels [px] and averages its errors: the intrinsics of
(16) (``cv2.calibrateCamera``) and the mount ``e_x_c`` from ``A X = X B``
(``cv2.calibrateHandEye``). Deterministic, and cached: the same arguments give the same arrays.
"""

from __future__ import annotations

import functools

import numpy as np

from app.calibration.workcell import hand_eye_calibration, intrinsic_calibration

__all__ = ["NOISE_LEVELS", "SWEEP_SEEDS", "hand_eye_sweep", "intrinsic_sweep"]

NOISE_LEVELS = (0.0, 0.25, 0.5, 1.0, 2.0)  # [px] of the error-vs-noise plots
SWEEP_SEEDS = 3


@functools.lru_cache(maxsize=8)
def intrinsic_sweep(
    views: int, distortion: str, seeds: tuple[int, ...] = tuple(range(SWEEP_SEEDS)),
    levels: tuple[float, ...] = NOISE_LEVELS,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Mean |error| of (fx, fy) and of (cx, cy) [px] over ``seeds`` at each noise level [px]."""
    f, c = [], []
    for level in levels:
        runs = [intrinsic_calibration(views, level, distortion, s)[0] for s in seeds]
        f.append(np.mean([np.mean(np.abs(r.focal_error_px)) for r in runs]))
        c.append(np.mean([np.mean(np.abs(r.principal_point_error_px)) for r in runs]))
    return {"noise_px": np.array(levels), "focal_px": np.array(f), "principal_px": np.array(c)}


@functools.lru_cache(maxsize=8)
def hand_eye_sweep(
    motions: int, motion_set: str, method: str, seeds: tuple[int, ...] = tuple(range(SWEEP_SEEDS)),
    levels: tuple[float, ...] = NOISE_LEVELS,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Mean errors of e_x_c [mm, deg] over ``seeds`` at each noise level [px], with PnP
    through the true intrinsics (so that the error is the hand-eye stations' own)."""
    mm, deg = [], []
    for level in levels:
        errors = [
            hand_eye_calibration(motions, level, motion_set, method, None, s)[0].errors
            for s in seeds
        ]
        mm.append(np.mean([e[0] for e in errors]))
        deg.append(np.mean([e[1] for e in errors]))
    return {"noise_px": np.array(levels), "he_mm": np.array(mm), "he_deg": np.array(deg)}

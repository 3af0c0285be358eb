"""Lesson 2e's checks: the intrinsics and the mount e_x_c are recovered under corner noise
(and to detection accuracy without it), their errors grow in proportion to the noise, and a
fixed camera's image of a still target does not depend on the arm."""

from __future__ import annotations

import numpy as np

from app.calibration.noise_sweep import hand_eye_sweep, intrinsic_sweep
from app.calibration.workcell import calibrate, calibration_key
from app.core import geometry as geo
from app.core.camera import Camera
from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.world.configurations import Workcell
from lessons.s2e_configurations.choices import ArmMode, Configuration
from lessons.s2e_configurations.content import ID, PARAMS
from lessons.s2e_configurations.loop import build
from lessons.s2e_configurations.motion import head_turned_deg, moved_px

SEEDS = tuple(range(8))  # the checks hold for each of these seeds of the corner noise
SIGMA_FOCAL_MAX = 0.005  # [fraction] the calibration must be informative: sigma_f / f ...
SIGMA_PRINCIPAL_MAX_PX = 2.0  # ... and sigma_c below these, with the default noise
HAND_EYE_RMS_TOLERANCE = (5.0, 0.5)  # [mm, deg] RMS over SEEDS with the default noise
CLEAN_FOCAL_TOLERANCE = 0.0005  # [fraction] noise-free: limited by corner detection alone
CLEAN_PRINCIPAL_TOLERANCE_PX = 0.5
CLEAN_HAND_EYE_TOLERANCE = (1.0, 0.1)  # [mm, deg]


def _defaults() -> dict:
    return resolve_params(PARAMS, ID)


def _key(**over) -> tuple:
    return calibration_key({**_defaults(), **over})


def check_intrinsics() -> CheckResult:
    p = _defaults()
    runs = [calibrate(*_key(seed=s)).intrinsic for s in SEEDS]
    clean = calibrate(*_key(noise_px=0.0)).intrinsic
    if not (all(r.ok for r in runs) and clean.ok):
        return CheckResult.of(
            "a calibration failed: " + clean.message, Claim.holds("calibrated", False)
        )
    z = np.array(
        [np.abs(np.concatenate([r.focal_error_px, r.principal_point_error_px])) / r.std_camera_px
         for r in runs]
    )  # fmt: skip
    sigma = np.mean([r.std_camera_px for r in runs], axis=0)
    rel_sigma_f = float(np.max(sigma[:2]) / np.max(clean.truth.focal_px))
    worst_f = max(float(np.max(np.abs(r.focal_error))) for r in runs)
    worst_c = max(float(np.max(np.abs(r.principal_point_error_px))) for r in runs)
    clean_f = float(np.max(np.abs(clean.focal_error)))
    clean_c = float(np.max(np.abs(clean.principal_point_error_px)))
    return CheckResult.of(
        f"{runs[0].n_views} views, {p['noise_px']:g} px corner noise, {len(SEEDS)} seeds: "
        f"every error of fx, fy, cx, cy within {z.max():.2f} sigma (<= 3); sigma f "
        f"{100 * rel_sigma_f:.2f} % (< {100 * SIGMA_FOCAL_MAX:g} %), sigma c "
        f"{np.max(sigma[2:]):.2f} px (< {SIGMA_PRINCIPAL_MAX_PX:g} px); worst errors "
        f"f {100 * worst_f:.2f} %, c {worst_c:.2f} px. Noise-free: f {100 * clean_f:.4f} % "
        f"(< {100 * CLEAN_FOCAL_TOLERANCE:g} %), c {clean_c:.3f} px "
        f"(< {CLEAN_PRINCIPAL_TOLERANCE_PX:g} px), RMS reprojection {clean.rms_px:.3f} px",
        Claim.at_most("errors-within-3-sigma", float(z.max()), 3.0),
        Claim.below("sigma-f", rel_sigma_f, SIGMA_FOCAL_MAX),
        Claim.below("sigma-c", float(np.max(sigma[2:])), SIGMA_PRINCIPAL_MAX_PX),
        Claim.below("clean-f", clean_f, CLEAN_FOCAL_TOLERANCE),
        Claim.below("clean-c", clean_c, CLEAN_PRINCIPAL_TOLERANCE_PX),
    )


def check_hand_eye() -> CheckResult:
    p = _defaults()
    runs = [calibrate(*_key(seed=s)).hand_eye for s in SEEDS]
    clean = calibrate(*_key(noise_px=0.0, he_noise_px=0.0)).hand_eye
    if not (all(r.ok for r in runs) and clean.ok):
        return CheckResult.of(
            "a calibration failed: " + clean.message, Claim.holds("calibrated", False)
        )
    e = np.array([r.errors for r in runs])
    rms_mm, rms_deg = np.sqrt(np.mean(e**2, axis=0))
    mm0, deg0 = clean.errors
    return CheckResult.of(
        f"{p['he_method']}, {runs[0].n_stations} stations, {p['he_noise_px']:g} px corner "
        f"noise, PnP through the intrinsics calibrated at {p['noise_px']:g} px, "
        f"{len(SEEDS)} seeds: RMS error of e_x_c {rms_mm:.2f} mm, {rms_deg:.3f} deg "
        f"(< {HAND_EYE_RMS_TOLERANCE[0]:g} mm, {HAND_EYE_RMS_TOLERANCE[1]:g} deg; worst "
        f"{e[:, 0].max():.2f} mm, {e[:, 1].max():.3f} deg). Noise-free: {mm0:.3f} mm, "
        f"{deg0:.4f} deg (< {CLEAN_HAND_EYE_TOLERANCE[0]:g} mm, "
        f"{CLEAN_HAND_EYE_TOLERANCE[1]:g} deg)",
        Claim.below("rms-mm", float(rms_mm), HAND_EYE_RMS_TOLERANCE[0]),
        Claim.below("rms-deg", float(rms_deg), HAND_EYE_RMS_TOLERANCE[1]),
        Claim.below("clean-mm", float(mm0), CLEAN_HAND_EYE_TOLERANCE[0]),
        Claim.below("clean-deg", float(deg0), CLEAN_HAND_EYE_TOLERANCE[1]),
    )


TREND_LEVELS = (0.25, 0.5, 1.0, 2.0)  # [px]
TREND_SEEDS = SEEDS


def check_error_grows_with_noise() -> CheckResult:
    p = _defaults()
    sweep = {
        **intrinsic_sweep(p["views"], p["distortion"], TREND_SEEDS, TREND_LEVELS),
        **hand_eye_sweep(p["motions"], p["motion_set"], p["he_method"], TREND_SEEDS, TREND_LEVELS),
    }
    names = {  # the sweep's key: what the detail and the claims call it
        "focal_px": ("|df| px", "focal"),
        "principal_px": ("|dc| px", "principal-point"),
        "he_mm": ("e_x_c mm", "hand-eye-mm"),
        "he_deg": ("e_x_c deg", "hand-eye-deg"),
    }
    parts, claims = [], []
    span = TREND_LEVELS[-1] / TREND_LEVELS[0]
    for key, (label, name) in names.items():
        e = sweep[key]
        increasing = bool(np.all(np.diff(e) > 0))
        ratio = float(e[-1] / e[0])
        proportional = span / 2 < ratio < span * 1.5  # about proportional to the noise
        claims.append(Claim.holds(f"{name}-increasing", increasing))
        claims.append(Claim.holds(f"{name}-proportional", proportional, ratio))
        parts.append(f"{label}: " + ", ".join(f"{v:.3g}" for v in e) + f" (x{ratio:.1f})")
    return CheckResult.of(
        f"mean over {len(TREND_SEEDS)} seeds at noise "
        + ", ".join(f"{v:g}" for v in TREND_LEVELS)
        + f" px, each increasing and within x{span / 2:g}-x{span * 1.5:g} over the x{span:g} "
        "noise range: " + "; ".join(parts),
        *claims,
    )


def check_fixed_camera_still() -> CheckResult:
    loop = build(resolve_params(PARAMS, ID, {"arm": ArmMode.SWAY}))
    for _ in range(75):
        loop.step()
    eye = moved_px(loop, Configuration.EYE_IN_HAND)
    fixed = moved_px(loop, Configuration.FIXED)
    cell: Workcell = loop.state["cell"]
    T_world_cam = cell.agile_T_world_cam()
    P = geo.transform_points(geo.inverse(T_world_cam), cell.arm.T_world_ee()[:3, 3][None])
    off = float(np.linalg.norm(
        Camera(cell.head.intrinsics).project(P).px[0] - cell.head.intrinsics.principal_point_px
    ))  # fmt: skip
    turned = head_turned_deg(loop)
    return CheckResult.of(
        f"arm swaying for {loop.t:.1f} s: the board moved {eye:.1f} px in the eye-in-hand "
        f"image, {fixed:.1e} px in the fixed camera's; the agile head turned {turned:.1f} deg "
        f"and keeps the hand {off:.1e} px from its image centre",
        Claim.above("eye-in-hand-moved", eye, 20.0),
        Claim.below("fixed-still", fixed, 1e-9),
        Claim.below("agile-centred", off, 1e-6),
        Claim.above("agile-turned", turned, 1.0),
    )


CHECKS = (
    Check(
        "intrinsics-under-noise",
        "the hand camera's intrinsics are recovered within tolerance (and within 3 sigma) "
        "under pixel noise on the corners, and to detection accuracy without it",
        check_intrinsics,
    ),
    Check(
        "hand-eye-recovered",
        "hand-eye calibration recovers e_x_c within tolerance from the arm's motions",
        check_hand_eye,
    ),
    Check(
        "error-grows-with-noise",
        "intrinsic and hand-eye errors grow with the pixel noise, about in proportion",
        check_error_grows_with_noise,
    ),
    Check(
        "fixed-camera-image-still",
        "a fixed camera's image of a still target does not depend on the arm's motion; the "
        "eye-in-hand image does; the agile camera keeps the hand centred",
        check_fixed_camera_still,
    ),
)

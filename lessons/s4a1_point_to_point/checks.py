"""Lesson 4a-point-to-point's checks: where EOL ends under a camera-pose error (eq 21), that
the eye-in-hand law (23) ignores the robot's kinematics, that ECL ends on S under every
error (eqs 24, 25), and that ``u3 = -k E`` decays as ``exp(-kt)``, the full screw (27)
moving P the same way."""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.course.claims import eol_grows_ecl_zero
from app.course.lesson import Check, CheckResult, Claim
from app.course.runs.point_to_point import CameraMount, Screw
from app.course.runs.station import PERIOD_S
from lessons.s4a1_point_to_point.loop import run_headless

CHECK_TOLERANCE_MM = 0.01  # the checks run to this residual (the lesson's default is 0.1)
KINEMATIC_ERRORS = ((0.0, 0.0), (10.0, 0.5), (20.0, 1.0))  # (link_error_mm, joint_offset_deg)
SLUG = {Screw.THREE_DOF: "3dof", Screw.FULL: "full-screw"}  # in the claims' names


def check_fixed_eol_camera_error() -> CheckResult:
    """EOL ends at ``E = 0``, ``P = x_c_hat(^cS)``: ``| ||P - S|| - ||S_hat - S|| |`` is at most
    the residual ``||E||``; ECL's residual is the true error."""
    errors = (0.0, 10.0, 20.0, 40.0)
    eol, predicted, residual, ecl, converged = [], [], [], [], True
    for e in errors:
        for endpoint in Endpoint:
            loop = run_headless(
                camera=CameraMount.FIXED,
                endpoint=endpoint,
                camera_error_mm=e,
                camera_error_deg=e / 20.0,
                gain=3.0,
                tolerance_mm=CHECK_TOLERANCE_MM,
            )
            m = loop.metrics()
            converged &= loop.converged
            if endpoint == Endpoint.EOL:
                eol.append(m["final_true_error_mm"])
                predicted.append(m["predicted_end_mm"])
                residual.append(m["final_error_mm"])
            else:
                ecl.append(m["final_true_error_mm"])
    eol, predicted, residual, ecl = map(np.array, (eol, predicted, residual, ecl))
    tol = CHECK_TOLERANCE_MM
    f = ", ".join
    return CheckResult.of(
        f"fixed camera, pose error {f(f'{e:g} mm/{e / 20:g} deg' for e in errors)}"
        f": EOL ends {f(f'{v:.3f}' for v in eol)} mm from S (predicted "
        f"{f(f'{v:.3f}' for v in predicted)} mm, within the residual < {tol:g} "
        f"mm); ECL ends {f(f'{v:.4f}' for v in ecl)} mm from S",
        *eol_grows_ecl_zero(converged, eol, predicted, residual, ecl, tol),
    )


def check_hand_eol_ignores_kinematics() -> CheckResult:
    """Eq (23) has no x_e_hat: its end point is the same with any kinematic model (within the
    two runs' residuals), and is the predicted hand-eye offset; the fixed EOL run's is not."""
    tol = CHECK_TOLERANCE_MM
    converged, parts, claims = True, [], []
    for cam_mm, cam_deg in ((0.0, 0.0), (10.0, 0.5)):
        ends, residuals = [], []
        for link, offset in KINEMATIC_ERRORS:
            loop = run_headless(
                camera=CameraMount.EYE_IN_HAND,
                camera_error_mm=cam_mm,
                gain=3.0,
                tolerance_mm=tol,
                camera_error_deg=cam_deg,
                link_error_mm=link,
                joint_offset_deg=offset,
            )
            m = loop.metrics()
            converged &= loop.converged
            ends.append(m["final_true_error_mm"])
            residuals.append(m["final_error_mm"])
        spread = max(ends) - min(ends)
        predicted = m["predicted_end_mm"]
        misses = [abs(e - predicted) - r for e, r in zip(ends, residuals, strict=True)]
        claims += [
            Claim.at_most(f"spread-hand-eye-{cam_mm:g}mm", spread, 2 * max(residuals) + 1e-9),
            Claim.holds(
                f"ends-as-predicted-hand-eye-{cam_mm:g}mm",
                all(abs(e - predicted) <= r + 1e-9 for e, r in zip(ends, residuals, strict=True)),
                max(misses),
            ),
        ]
        parts.append(
            f"hand-eye error {cam_mm:g} mm/{cam_deg:g} deg: ends "
            f"{', '.join(f'{e:.3f}' for e in ends)} mm from S (predicted "
            f"{predicted:.3f} mm, spread {spread:.3f} mm)"
        )
    fixed = []
    for link, offset in KINEMATIC_ERRORS:
        loop = run_headless(
            camera=CameraMount.FIXED,
            link_error_mm=link,
            joint_offset_deg=offset,
            gain=3.0,
            tolerance_mm=tol,
        )
        converged &= loop.converged
        fixed.append(loop.metrics()["final_true_error_mm"])
    kin = ", ".join(f"{a:g} mm/{b:g} deg" for a, b in KINEMATIC_ERRORS)
    return CheckResult.of(
        f"kinematic errors {kin}: eye-in-hand EOL (23), "
        + "; ".join(parts)
        + f"; fixed-camera EOL (21) ends {', '.join(f'{e:.2f}' for e in fixed)} "
        "mm from S",
        Claim.holds("all-converge", converged),
        *claims,
        Claim.above("fixed-eol-growth-mm", float(np.min(np.diff(fixed))), 1.0),
        Claim.below("fixed-eol-exact-model-mm", fixed[0], tol),
    )


def check_ecl_zero() -> CheckResult:
    tol = CHECK_TOLERANCE_MM
    errors = dict(
        camera_error_mm=20.0,
        camera_error_deg=1.0,
        link_error_mm=10.0,
        joint_offset_deg=0.5,
        gain=3.0,
        tolerance_mm=tol,
    )
    converged, ends, parts = True, [], []
    for camera in CameraMount:
        for screw in Screw:
            loop = run_headless(camera=camera, endpoint=Endpoint.ECL, screw=screw, **errors)
            m = loop.metrics()
            converged &= loop.converged
            ends.append(m["final_true_error_mm"])
            parts.append(f"{camera} {screw}: {m['final_true_error_mm']:.4f} mm")
    return CheckResult.of(
        "camera pose error 20 mm/1 deg and kinematic error 10 mm/0.5 deg, "
        f"ECL ends at (tolerance {tol:g} mm): " + ", ".join(parts),
        Claim.holds("all-converge", converged),
        Claim.below("ecl-end-mm", max(ends), tol),
    )


def check_exponential_decay() -> CheckResult:
    """Sampled at T the law gives ``E_{n+1} = (1 - kT) E_n`` (Euler's exp(-kT)); the full screw
    (27) moves P the same way to first order, while it turns the hand and 3-DOF does not."""
    k = 2.0
    converged, parts, claims = True, [], []
    for screw in Screw:
        loop = run_headless(camera=CameraMount.FIXED, screw=screw, gain=k)
        e = loop.column("error_mm")
        ratios = e[1:] / e[:-1]
        worst = float(np.max(np.abs(ratios - (1.0 - k * PERIOD_S)))) if ratios.size else np.inf
        rot = float(loop.column("rotation_deg").max())
        converged &= loop.converged
        claims.append(Claim.below(f"per-sample-ratio-{SLUG[screw]}", worst, 1e-3))
        if screw == Screw.THREE_DOF:
            claims.append(Claim.below("hand-still-3dof-deg", rot, 0.05))
        else:
            claims.append(Claim.above("hand-turns-full-screw-deg", rot, 1.0))
        parts.append(
            f"{screw}: per-sample ratio within {worst:.1e} of 1 - kT = "
            f"{1 - k * PERIOD_S:.3f} over {len(e)} samples, hand turned {rot:.3f} deg"
        )
    return CheckResult.of(
        f"k = {k:g} 1/s, T = {PERIOD_S:g} s: " + "; ".join(parts),
        Claim.holds("all-converge", converged),
        *claims,
    )


CHECKS = (
    Check(
        "fixed-eol-grows-with-camera-error",
        "with a fixed camera, the EOL run ends off target by the displacement the "
        "camera-pose error gives S, growing with it; the ECL run ends on S",
        check_fixed_eol_camera_error,
    ),
    Check(
        "eye-in-hand-eol-ignores-kinematics",
        "the eye-in-hand law (23) ends at the same point whatever the robot's kinematic "
        "error (the hand-eye offset it predicts); the fixed-camera EOL run does not",
        check_hand_eol_ignores_kinematics,
    ),
    Check(
        "ecl-zero-under-both",
        "ECL ends on S under camera-pose and kinematic errors, fixed or eye-in-hand, "
        "3-DOF or full screw",
        check_ecl_zero,
    ),
    Check(
        "error-decays-exponentially",
        "u3 = -k E makes the error decay as exp(-kt) (sampled: 1 - kT per sample); the "
        "full screw of (27) moves P the same way while it turns the hand",
        check_exponential_decay,
    ),
)

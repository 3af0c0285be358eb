"""Lesson 3's checks: look-and-move against direct visual servo at the same gains, the
camera-period bound of the direct loop's sampled model, EOL against ECL under a camera
calibration error (eqs 21, 24), and the joint servo's step against the second-order
formulas."""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.course.claims import eol_grows_ecl_zero
from app.course.lesson import Check, CheckResult, Claim, find_param, resolve_params
from app.course.runs.architectures import Task, metrics
from app.robot.joint_servo import overshoot, sampled_equivalent
from app.sim.architectures import Structure, direct_period_limit, direct_spectral_radius
from lessons.s3_architectures.content import ID, PARAMS
from lessons.s3_architectures.loop import build, run_headless


def _summary(loop) -> str:
    m = metrics(loop)
    unit = m.get("error_unit", "")
    errors = loop.trace().error
    low = float(np.min(errors)) if errors.size else float("nan")
    return (
        f"{m['stop_reason']} at t = {m['time_s']:.2f} s, error {m['first_error']:.1f} -> "
        f"lowest {low:.3g} -> last {m['final_error']:.3g} {unit}, {m['error_rises']} rises"
    )


def check_look_and_move_vs_direct() -> CheckResult:
    lam = run_headless(task=Task.IBVS, structure=Structure.LOOK_AND_MOVE)
    direct = run_headless(task=Task.IBVS, structure=Structure.DIRECT)
    d = metrics(direct)
    rho = direct_spectral_radius(direct.plant, direct.gains, 1.0, 1.0, direct.settings.period)
    diverged = "left the image" in d["stop_reason"] or d["max_error_ratio"] > 1.0
    return CheckResult.of(
        f"25 Hz camera, K = 1 1/s, same gains: look-and-move {_summary(lam)}; "
        f"direct {_summary(direct)}, torques saturated: {d['torque_saturated']}; "
        f"its linearised loop has a pole of modulus {rho:.3f} (> 1)",
        Claim.holds("look-and-move-converges", lam.converged),
        Claim.holds("direct-fails", not direct.converged),
        Claim.above("direct-error-rises", d["error_rises"], 0),
        Claim.holds("direct-diverges", diverged, d["stop_reason"]),
        Claim.above("direct-pole-modulus", rho, 1.0),
    )


def check_direct_slower() -> CheckResult:
    common = dict(task=Task.IBVS, gain=2.0, camera_rate_hz=25.0)
    lam = run_headless(**common, structure=Structure.LOOK_AND_MOVE)
    direct = run_headless(**common, structure=Structure.DIRECT, direct_gain_scale=0.2)
    m_lam, m_dir = metrics(lam), metrics(direct)
    t_lam, t_dir = m_lam["time_s"], m_dir["time_s"]
    return CheckResult.of(
        f"K = 2 1/s at 25 Hz, direct velocity gain 0.2 Kd (stable): look-and-move "
        f"{_summary(lam)}; direct {_summary(direct)}; {t_dir / t_lam:.2f}x slower",
        Claim.holds("look-and-move-converges", lam.converged),
        Claim.holds("direct-converges", direct.converged),
        Claim.above("slowdown", t_dir / t_lam, 1.5),
        Claim.above("direct-error-rises", m_dir["error_rises"], m_lam["error_rises"]),
    )


def check_direct_bound() -> CheckResult:
    probe = build(resolve_params(PARAMS, ID, {"task": Task.IBVS, "structure": Structure.DIRECT}))
    limit = direct_period_limit(probe.plant, probe.gains, 1.0, 1.0)
    h = probe.settings.joint_period
    n_stable = int(np.floor(0.9 * limit / h))
    n_unstable = int(np.ceil(1.1 * limit / h))
    direct = dict(task=Task.IBVS, structure=Structure.DIRECT)
    stable = run_headless(**direct, camera_rate_hz=1.0 / (n_stable * h))
    unstable = run_headless(**direct, camera_rate_hz=1.0 / (n_unstable * h))
    return CheckResult.of(
        f"sampled-model bound T* = {1e3 * limit:.2f} ms; T = {n_stable} ms: "
        f"{_summary(stable)}; T = {n_unstable} ms: {_summary(unstable)}",
        Claim.holds("converges-below-bound", stable.converged),
        Claim.holds("fails-above-bound", not unstable.converged),
        Claim.above("error-rises-above-bound", metrics(unstable)["error_rises"], 0),
    )


def check_eol_ecl() -> CheckResult:
    """EOL's error is ``E = P - S_hat`` (eq 21), so at the end ``| ||P - S|| - ||S_hat - S|| |``
    is at most the residual ``||E||`` (triangle inequality); ECL's ``||E|| = ||P - S||``."""
    errors_mm = (0.0, 10.0, 20.0, 40.0)
    tol = find_param(PARAMS, "tolerance_mm", ID).default
    eol, ecl, predicted, residual = [], [], [], []
    converged = True
    for e in errors_mm:
        for endpoint in Endpoint:
            loop = run_headless(task=Task.POINT, endpoint=endpoint, hand_eye_error_mm=e,
                                hand_eye_error_deg=e / 20.0)  # fmt: skip
            m = metrics(loop)
            converged &= loop.converged
            if endpoint == Endpoint.EOL:
                eol.append(m["final_true_error_mm"])
                predicted.append(m["eol_offset_mm"])
                residual.append(m["final_error"])
            else:
                ecl.append(m["final_true_error_mm"])
    eol, ecl, predicted, residual = map(np.array, (eol, ecl, predicted, residual))
    fmt = ", ".join
    return CheckResult.of(
        f"camera calibration error {fmt(f'{e:g} mm/{e / 20:g} deg' for e in errors_mm)}: "
        f"EOL ends at {fmt(f'{v:.2f}' for v in eol)} mm from S (predicted "
        f"{fmt(f'{v:.2f}' for v in predicted)} mm, each within its residual < {tol:g} mm); "
        f"ECL at {fmt(f'{v:.3f}' for v in ecl)} mm (< {tol:g} mm)",
        *eol_grows_ecl_zero(converged, eol, predicted, residual, ecl, tol),
    )


def check_joint_step() -> CheckResult:
    """The default step against the continuous formulas; at zeta = 0.3 the sampled loop's
    overshoot against the half-period-delay estimate (``sampled_equivalent``)."""
    loop = run_headless(task=Task.JOINT_STEP)
    m = metrics(loop)
    run = loop.state["run"]
    h = run.sim.h
    wn_h = m["wn_rad_s"] * h
    low = metrics(run_headless(task=Task.JOINT_STEP, joint_damping=0.3))
    _, zeta_s = sampled_equivalent(low["wn_rad_s"], low["zeta"], h)
    sampled_pct = 100 * overshoot(zeta_s)
    return CheckResult.of(
        f"joint 1, 2 deg at 1 kHz: overshoot {m['overshoot_measured_pct']:.3f} % vs "
        f"{m['overshoot_formula_pct']:.3f} % (formula), peak at "
        f"{1e3 * m['peak_time_measured_s']:.0f} ms vs {1e3 * m['peak_time_formula_s']:.2f} ms, "
        f"largest deviation {m['max_deviation_from_formula']:.4f} of the step "
        f"(< wn h / 2 = {0.5 * wn_h:.4f}), peak torque {m['max_torque_nm']:.1f} N m; "
        f"zeta = 0.3: {low['overshoot_measured_pct']:.2f} % simulated, "
        f"{low['overshoot_formula_pct']:.2f} % continuous formula, {sampled_pct:.2f} % with "
        f"the sampling's half-period delay (zeta' = {zeta_s:.4f})",
        Claim.holds("settles", loop.converged),
        Claim.holds("torque-within-limit", not m["torque_saturated"]),
        Claim.below(
            "overshoot-vs-formula-pct",
            abs(m["overshoot_measured_pct"] - m["overshoot_formula_pct"]),
            0.05,
        ),
        Claim.at_most(
            "peak-time-vs-formula-s",
            abs(m["peak_time_measured_s"] - m["peak_time_formula_s"]),
            3 * h,
        ),
        Claim.below("deviation-from-formula", m["max_deviation_from_formula"], 0.5 * wn_h),
        Claim.below(
            "low-damping-vs-sampled-pct", abs(low["overshoot_measured_pct"] - sampled_pct), 0.1
        ),
        Claim.above(
            "low-damping-vs-continuous-pct",
            abs(low["overshoot_measured_pct"] - low["overshoot_formula_pct"]),
            1.0,
        ),
    )


CHECKS = (
    Check(
        "look-and-move-vs-direct",
        "with the same gains and a 25 Hz camera, look-and-move reaches the goal and direct "
        "visual servo oscillates and diverges",
        check_look_and_move_vs_direct,
    ),
    Check(
        "direct-stable-but-slower",
        "made stable at 25 Hz by a lower velocity gain, direct visual servo is slower than "
        "look-and-move at the same K, and overshoots",
        check_direct_slower,
    ),
    Check(
        "direct-camera-rate-bound",
        "the direct loop converges just below the camera period bound of its sampled model "
        "and diverges just above it",
        check_direct_bound,
    ),
    Check(
        "eol-grows-ecl-zero",
        "with a camera calibration error the EOL run ends off target by the predicted "
        "amount, growing with the error; the ECL run ends at the target",
        check_eol_ecl,
    ),
    Check(
        "joint-servo-second-order",
        "the 1 kHz joint loop's step matches the second-order formulas (overshoot, peak time)",
        check_joint_step,
    ),
)

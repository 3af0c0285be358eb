"""Lesson 6c's checks, on headless runs of the lesson's own scene (three dots, w = 31 px):
prediction holds a faster target with the same window; the filters' velocity converges to the
truth within a derived bound; the alpha-beta lag under acceleration is a T^2 / beta; the
observer coasts through a brief occlusion and gives up on a long one."""

from __future__ import annotations

import math

import numpy as np

from app.course.lesson import Check, CheckResult, Claim
from app.imaging.moving_dots import Motion
from app.tracking.observer import TrackState
from app.tracking.predict import (
    alpha_beta_convergence_bound,
    alpha_beta_lag,
    alpha_beta_noise,
    kalata_gains,
)
from lessons.s6c_prediction.content import PARAMS
from lessons.s6c_prediction.scene import PERIOD, RADIUS_PX, Prediction, Stats, Tracking

DEFAULTS = {p.name: p.default for p in PARAMS}
WINDOW_PX = 31
SPEED_STEP = 1.0  # [px/frame] the grid of the largest speed held
SPEED_TOP = 60.0  # [px/frame] the fastest the lesson offers


def _params(**changes) -> dict:
    return {**DEFAULTS, "window_px": WINDOW_PX, **changes}


def _run(params, frames: int, dots: int | None = None) -> tuple[Tracking, Stats, list]:
    tracking = Tracking(params, dots)
    stats = Stats()
    d = tracking.scene.unit_direction
    out = []
    for _ in range(frames):
        f = tracking.step()
        stats.add(f, d)
        out.append(f)
        if not stats.held and params.get("stop_at_loss", True):
            break
    return tracking, stats, out


# --- 1. the largest speed held --------------------------------------------------------------
def held_at(predictor: Prediction, speed_px: float, window_px: int = WINDOW_PX) -> bool:
    """Whether the tracker holds dot 0 (measured every frame within 0.5 px of the truth) from
    the start at rest, through the cruise, the stop and the turn at the far end, and 10 frames
    of the way back (the constant motion). The card's three dots move together: one tells."""
    params = _params(predictor=predictor, speed_px=speed_px, window_px=window_px)
    trajectory = Tracking.trajectory_of(params)
    frames = int(math.ceil((trajectory.leg_s + trajectory.ramp_s) / PERIOD)) + 10
    return _run(params, frames, dots=1)[1].held


def largest_speed_held(predictor: Prediction, low: float, high: float = SPEED_TOP) -> float:
    """The largest speed [px/frame] on a grid of SPEED_STEP held with ``predictor``, by bisection
    between ``low`` (held) and ``high``; ``high`` if that is held too, NaN if ``low`` is not."""
    if not held_at(predictor, low):
        return math.nan
    if held_at(predictor, high):
        return high
    lo, hi = round(low / SPEED_STEP), round(high / SPEED_STEP)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if held_at(predictor, mid * SPEED_STEP):
            lo = mid
        else:
            hi = mid
    return lo * SPEED_STEP


def check_faster_target() -> CheckResult:
    margin = (WINDOW_PX - 1) / 2.0 - RADIUS_PX
    none = largest_speed_held(Prediction.NONE, 0.4 * margin, 1.6 * margin)
    base = none if np.isfinite(none) else 2.0
    cmd = largest_speed_held(Prediction.COMMANDED, base)
    ab_top = min(4.0 * base, SPEED_TOP)
    ab = largest_speed_held(Prediction.ALPHA_BETA, base, ab_top)

    def shown(v: float, top: float = SPEED_TOP) -> str:
        return f">= {v:g}" if v >= top else f"{v:g}"

    ratio = ab / none if none > 0 else math.nan
    return CheckResult.of(
        f"window {WINDOW_PX} px, dot 0 (r = {RADIUS_PX:g} px), constant motion: largest "
        f"speed held without prediction {none:g} px/frame (the margin (w - 1)/2 - r = "
        f"{margin:g} px); commanded f + tau J u {shown(cmd)}, alpha-beta (0.6, 0.3) "
        f"{shown(ab, ab_top)} px/frame (x{ratio:.1f})",
        Claim.within("none-is-the-window-margin", none, margin, 1.5),
        Claim.at_least("alpha-beta-twice-as-fast", ab, 2.0 * none),
        Claim.at_least("commanded-twice-as-fast", cmd, 2.0 * none),
    )


# --- 2. the velocity estimates converge -----------------------------------------------------
def _cruise_errors(params, cycles: int = 1):
    """The constant motion's first cruise (or ``cycles`` whole cycles): per frame, the
    update-instant errors of dot 0 in the metric [x; T v] along the path."""
    tracking = Tracking(params)
    tj = tracking.scene.trajectory
    frames = int(round(cycles * tj.period_s / PERIOD))
    d = tracking.scene.unit_direction
    rows = []
    for _ in range(frames):
        f = tracking.step()
        if tj.accel(f.t) == 0.0 and f.t > tj.ramp_s:
            ex = (f.truth - f.estimate) @ d
            ev = ((f.true_velocity[None, :] - f.velocity) @ d) * PERIOD
            rows.append((f.k, ex, ev))
    return tracking, rows


def check_velocity_converges() -> CheckResult:
    claims, parts = [], []
    for kind, gains in ((Prediction.ALPHA_BETA, (0.6, 0.3)),
                        (Prediction.KALMAN, kalata_gains(0.5))):  # fmt: skip
        tracking, rows = _cruise_errors(_params(predictor=kind, speed_px=12.0))
        first = [r for r in rows if r[0] < rows[0][0] + 30]  # the first cruise, ~15 frames
        k0 = first[0][0]
        e0 = np.hypot(first[0][1], first[0][2])  # (3,) per dot
        n = np.array([r[0] - k0 for r in first])
        bound = alpha_beta_convergence_bound(*gains, n)[:, None] * e0[None, :] + 0.01
        e = np.array([np.hypot(r[1], r[2]) for r in first])
        worst = float(np.max(e / bound))
        last_v = float(np.max(np.abs(first[-1][2])))
        name = kind.value
        claims += [
            Claim.at_most(f"{name}-within-C-rho^n", worst, 1.0),
            Claim.below(f"{name}-converged-px-per-frame", last_v, 0.01),
        ]
        parts.append(f"{name}: |e_0| = {e0.max():.2f} px, |e_n| <= C rho^n |e_0| + 0.01 px "
                     f"over {len(first)} cruise frames (worst {worst:.2f} of the bound), "
                     f"|v - v_hat| after them {last_v:.4f} px/frame")  # fmt: skip
    # with noise on the measurements: the steady velocity noise is Benedict-Bordner's
    jitter = 0.5
    tracking, rows = _cruise_errors(
        _params(predictor=Prediction.ALPHA_BETA, speed_px=6.0, jitter_px=jitter), cycles=1
    )
    cruise = {r[0] for r in rows}
    steady = [r for r in rows if all(r[0] - j in cruise for j in range(1, 16))]
    ev = np.concatenate([r[2] for r in steady])
    measured = float(np.sqrt(np.mean(ev**2)))
    predicted = alpha_beta_noise(0.6, 0.3, PERIOD, jitter)[1] * PERIOD
    claims.append(Claim.within("noise-floor-is-benedict-bordner", measured / predicted, 1.0, 0.25))
    parts.append(f"with {jitter} px measurement noise: steady RMS velocity error "
                 f"{measured:.3f} px/frame over {len(ev)} samples, closed form sigma_v "
                 f"{predicted:.3f}")  # fmt: skip
    return CheckResult.of("; ".join(parts), *claims)


# --- 3. the lag under acceleration ------------------------------------------------------------
def check_lag() -> CheckResult:
    claims, parts = [], []
    lags = {}
    for beta in (0.3, 0.15):
        params = _params(motion=Motion.ACCELERATING, predictor=Prediction.ALPHA_BETA,
                         speed_px=16.0, beta=beta)  # fmt: skip
        _, stats, _ = _run(params, 100)
        a, lag, lag_update, n = stats.steady_lag()
        want = alpha_beta_lag(0.6, beta, PERIOD, a)
        lags[beta] = lag
        claims += [
            Claim.within(f"beta{beta:g}-predict-lag", lag / want["predict"], 1.0, 0.03),
            Claim.within(f"beta{beta:g}-update-lag", lag_update / want["update"], 1.0, 0.03),
        ]
        parts.append(
            f"beta {beta:g}, a = {a:.0f} px/s^2 ({n} steady frames): lag "
            f"{lag:.3f} px (a T^2/beta = {want['predict']:.3f}), after the update "
            f"{lag_update:.3f} px ((1 - alpha) a T^2/beta = {want['update']:.3f})"
        )
    params = _params(motion=Motion.ACCELERATING, predictor=Prediction.ALPHA_BETA_GAMMA,
                     speed_px=16.0, alpha=0.7, beta=0.4, gamma=0.05)  # fmt: skip
    _, stats, _ = _run(params, 100)
    lag3 = stats.steady_lag()[1]
    claims.append(Claim.below("alpha-beta-gamma-no-lag", abs(lag3) / lags[0.3], 0.05))
    parts.append(f"alpha-beta-gamma: {lag3:.4f} px (its model holds a constant acceleration)")
    return CheckResult.of("; ".join(parts), *claims)


# --- 4. the observer ----------------------------------------------------------------------------
OCCLUSION_BOUND_PX = 0.5  # the coasting prediction's miss on the constant-velocity cruise


def _occluded_run(predictor: Prediction, occlusion_frames: int, frames: int = 60):
    params = _params(predictor=predictor, speed_px=8.0, occluder=True,
                     occlusion_frames=occlusion_frames, stop_at_loss=False)  # fmt: skip
    return _run(params, frames)


def check_observer() -> CheckResult:
    _, brief, frames = _occluded_run(Prediction.ALPHA_BETA, 5)
    coasting = [c for c in brief.coasts if c[1] <= 5]
    worst = max((c[2] for c in coasting), default=math.nan)
    periods = max((c[1] for c in coasting), default=0)
    after = all(s == TrackState.TRACKING for s in frames[-1].states)
    _, hold, hold_frames = _occluded_run(Prediction.NONE, 5)
    _, long, _ = _occluded_run(Prediction.ALPHA_BETA, 20, 70)
    reason = next((e for _, e in long.events if "gave up" in e), "")
    return CheckResult.of(
        f"constant motion at 8 px/frame, the card covers the dots for 5 frames: alpha-beta "
        f"coasts {periods} frames, its prediction at most {worst:.3f} px from the truth "
        f"(bound {OCCLUSION_BOUND_PX} px), re-acquires {brief.reacquired} of 3 dots, then "
        f"tracks: {after}; without prediction the windows stay behind and {hold.gave_up} of 3 "
        f"give up; covered for 20 frames (max_coast 8) alpha-beta gives up on "
        f'{long.gave_up}: "{reason}"',
        Claim.equal("coasted-5-frames", periods, 5),
        Claim.at_most("coasting-within-bound", worst, OCCLUSION_BOUND_PX),
        Claim.equal("re-acquired", brief.reacquired, 3),
        Claim.holds("tracking-after", after and brief.gave_up == 0),
        Claim.equal("hold-gives-up", hold.gave_up, 3),
        Claim.equal("long-gives-up", long.gave_up, 3),
        Claim.holds("says-why", "max_coast" in reason),
    )


CHECKS = (
    Check(
        "prediction-holds-a-faster-target",
        "With the same search window, prediction (commanded f + tau J u, alpha-beta) holds a "
        "target at least twice as fast as the window alone, which holds what its margin "
        "(w - 1)/2 - r allows",
        check_faster_target,
    ),
    Check(
        "velocity-estimates-converge",
        "The alpha-beta and Kalman velocity estimates converge to the true velocity within "
        "C rho^n of the error at the start of a constant-velocity stretch; with measurement "
        "noise the velocity's steady noise is the closed form's",
        check_velocity_converges,
    ),
    Check(
        "alpha-beta-lag-is-aT2-over-beta",
        "Under a constant acceleration a the alpha-beta innovation settles at a T^2 / beta and "
        "the update-instant lag at (1 - alpha) a T^2 / beta, within 3 %; alpha-beta-gamma "
        "has no steady lag",
        check_lag,
    ),
    Check(
        "observer-coasts-through-occlusion",
        "Through a brief occlusion the observer's prediction stays within 0.5 px of a "
        "constant-velocity target and tracking resumes; without prediction, or through a "
        "long occlusion, it gives up and says why",
        check_observer,
    ),
)

"""Lesson 6b's checks, on headless runs of its scene (the truth of every frame is exact):
sub-pixel displacement is recovered (continuous SSD within 0.05 px, discrete search exact to
the integer and refined below 0.1 px); a brightness change biases plain SSD by the amount the
first-order analysis predicts, and normalisation removes the bias; the pyramid extends the
motion one update holds, about as 2^L - 1; robust weights (Tukey) hold a window partly
covered by a flat patch, which plain SSD loses, and reject about the covered fraction of
its pixels."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.tracking.ssd import SsdSettings, SsdTracker
from lessons.s6b_ssd_tracking import scene
from lessons.s6b_ssd_tracking.content import ID, PARAMS
from lessons.s6b_ssd_tracking.loop import frame_row
from lessons.s6b_ssd_tracking.scene import Tracking


def _run(frames: int, **values) -> tuple[Tracking, list[dict]]:
    tracking = Tracking(resolve_params(PARAMS, ID, values))
    return tracking, [frame_row(tracking.step()) for _ in range(frames)]


def _worst(rows: list[dict]) -> float:
    return max(r["error_px"] for r in rows)  # inf if a window was lost


def check_subpixel() -> CheckResult:
    _, cont = _run(50, speed=1.3)
    _, whole = _run(30, search="discrete", subpixel=False, speed=2.0)
    _, sub = _run(30, search="discrete", subpixel=True, speed=1.3)
    c, w, s = _worst(cont), _worst(whole), _worst(sub)
    iterations = float(np.mean([r["iterations"] for r in cont]))
    return CheckResult.of(
        f"texture moving 1.3 px/frame round a square, 1 grey of noise, 8-bit: continuous SSD "
        f"(64), inverse compositional, {iterations:.1f} iterations a frame: largest error "
        f"{c:.4f} px over 50 frames (mean {np.mean([r['error_px'] for r in cont]):.4f}); "
        f"discrete search at 2 px/frame: largest error {w:.2g} px over 30 frames; with the "
        f"quadratic through the 3 x 3 scores at 1.3 px/frame: {s:.4f} px",
        Claim.below("continuous-within-0.05px", c, 0.05),
        Claim.below("discrete-exact-to-the-integer", w, 1e-9),
        Claim.below("discrete-subpixel-within-0.1px", s, 0.1),
    )


LIGHT = {"light_period_s": 2.0, "brightness": 20.0, "speed": 0.7}  # the peak at frame 25
PEAK = 25


def check_light_bias() -> CheckResult:
    """Plain SSD under I' = I + b is off by about -b [sum g g^T]^-1 sum g (the first
    inverse-compositional step from the truth, :meth:`Aligner.light_bias`); mean removal takes
    b out; ZNCC takes out a and b (its error stays what it is in steady light)."""
    tracking, plain = _run(PEAK + 1, normalise="none", **LIGHT)
    predicted = [tracking.tracker.light_bias(1.0, r["brightness_b"]) for r in plain]
    measured = [np.array([r["error_x_px"], r["error_y_px"]]) for r in plain]
    off = max(float(np.hypot(*(m - p))) for m, p in zip(measured, predicted, strict=True))
    peak_pred = float(np.hypot(*predicted[PEAK]))
    _, mean_b = _run(PEAK + 1, normalise="mean", **LIGHT)
    _, mean_ab = _run(PEAK + 1, normalise="mean", contrast=1.3, **LIGHT)
    _, zncc_ab = _run(PEAK + 1, normalise="zncc", contrast=1.3, **LIGHT)
    _, steady = _run(PEAK + 1, normalise="zncc", speed=0.7)
    biased, mb, mab, zab, st = (_worst(x) for x in (plain, mean_b, mean_ab, zncc_ab, steady))
    return CheckResult.of(
        f"light rising to b = +20 grey (a = 1.3 where said) over {PEAK} frames: plain SSD off "
        f"by up to {biased:.3f} px, where -b [Σ g gᵀ]⁻¹ Σ g predicts {peak_pred:.3f} px at the "
        f"peak (measured - predicted at most {off:.3f} px); mean removed: {mb:.4f} px (b), "
        f"{mab:.4f} px (a and b); ZNCC: {zab:.4f} px under a and b, {st:.4f} px in steady light",
        Claim.above("ssd-biased", biased, 0.2),
        Claim.below("bias-as-predicted", off, 0.1 * peak_pred + 0.02),
        Claim.below("mean-removes-b", mb, 0.05),
        Claim.below("zncc-unbiased", zab, 0.05),
        Claim.below("zncc-as-in-steady-light", abs(zab - st), 0.01),
    )


RANGE_WINDOW = 64  # [px] the window of the pyramid's check: 8 px across at its 4th level
RANGE_SIDE, RANGE_MARGIN = 192, 60  # [px] the image, and how far the texture may move in it


def _one_update_range(levels: int, iterations: int, bound_px: float) -> list[float]:
    """The largest motion [px] along each of 8 directions (in whole-pixel steps) that one
    update from the template's place brings within ``bound_px`` of the truth."""
    side, margin, n = RANGE_SIDE, RANGE_MARGIN, RANGE_WINDOW
    big = scene.texture().render((side + 2 * margin, side + 2 * margin))
    c = np.array([(side - 1) / 2.0, (side - 1) / 2.0])
    rect = (c[0] - (n - 1) / 2.0, c[1] - (n - 1) / 2.0, n, n)

    def frame(d):  # the texture moved by the integer d: a shifted view of one image
        return big[margin - d[1] : margin - d[1] + side, margin - d[0] : margin - d[0] + side]

    settings = SsdSettings(levels=levels, iterations=iterations, range_px=2.0 * margin)
    tracker = SsdTracker(frame((0, 0)), rect, settings)
    held = []
    for u in ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)):
        k = 0
        while k < margin - 4:
            d = ((k + 1) * u[0], (k + 1) * u[1])
            r = tracker.update(frame(d), predicted_centre=c)
            if not (r.ok and np.abs(r.centre - c - d).max() < bound_px):
                break
            k += 1
        held.append(k * math.hypot(*u))
    return held


def check_pyramid() -> CheckResult:
    """The tutorial's scheme, one solve of (64) per level: the largest motion one update
    brings within half a pixel (the median over 8 directions), at 1 to 4 levels, against
    d_max(1) (2^L - 1); and the same for Gauss-Newton iterated to convergence."""
    one = [float(np.median(_one_update_range(L, 1, 0.5))) for L in (1, 2, 3, 4)]
    iterated = [float(np.median(_one_update_range(L, 20, 0.05))) for L in (1, 4)]
    ratios = [r / one[0] if one[0] > 0 else 0.0 for r in one]
    claims = [Claim.within("one-solve-holds-about-a-pixel", one[0], 1.0, 0.5)]
    for L, ratio in zip((2, 3, 4), ratios[1:], strict=True):
        claims.append(Claim.above(f"levels-{L}", ratio, 0.6 * (2**L - 1)))
    claims.append(Claim.above("iterated-extended-too", iterated[1], 2.0 * iterated[0]))
    return CheckResult.of(
        f"{RANGE_WINDOW} x {RANGE_WINDOW} window, one solve of (64) per level: one update "
        "holds (median of 8 directions) "
        + ", ".join(
            f"{r:.1f} px at {L} level{'s' if L > 1 else ''} (x{q:.1f}; 2^L - 1 = {2**L - 1})"
            for L, r, q in zip((1, 2, 3, 4), one, ratios, strict=True)
        )
        + f"; Gauss-Newton iterated (to 0.01 px, within 0.05): {iterated[0]:.1f} px at 1 "
        f"level, {iterated[1]:.1f} px at 4",  # fmt: skip
        *claims,
    )


COVERINGS = (("side", 0.3), ("stripe", 0.4))  # where the patch is, and how much it covers
COVER_FRAMES = 40
NO_RESIDUAL_TEST = 1e9  # max_residual that never loses a window


def _covered(at: str, fraction: float) -> list:
    """The lesson's frames (default scene: 0.7 px/frame, 1 grey of noise) with a flat patch
    at 40 grey covering ``fraction`` of the window's width (its side, or a stripe)."""
    tracking = Tracking(resolve_params(PARAMS, ID, {"cover_fraction": fraction,
                                                    "cover_at": at}))  # fmt: skip
    return [tracking.last] + [tracking.step() for _ in range(COVER_FRAMES)]


def _follow(frames: list, **settings) -> tuple[float, int, float, str]:
    """The tracker of the lesson's window (its settings as the lesson's, changed by
    ``settings``) on ``frames``, put back on the truth when lost as the lesson does:
    ``(largest error [px] (inf if lost), frames lost, mean fraction rejected, the first
    loss's reason)``."""
    params = resolve_params(PARAMS, ID, {})
    settings = dataclasses.replace(scene.settings_of(params), **settings)
    tracker = SsdTracker(frames[0].image, scene.rect_of(params), settings)
    worst, lost, rejected, why = 0.0, 0, [], ""
    for f in frames[1:]:
        r = tracker.update(f.image)
        if r.ok:
            worst = max(worst, float(np.hypot(*(r.centre - f.truth))))
            rejected.append(r.rejected)
        else:
            worst, lost, why = math.inf, lost + 1, why or r.reason
            tracker.centre = f.truth.copy()
    return worst, lost, float(np.mean(rejected)) if rejected else math.nan, why


def check_robust() -> CheckResult:
    """A flat patch (40 grey) covering the window's side (30 %) or a stripe through its
    middle (40 %): plain SSD is lost at every frame (its residual far above max_residual),
    and off by more than 0.5 px where nothing loses it; Tukey's weights hold it within
    0.1 px, rejecting about the covered fraction of the pixels (the rounding of the patch to
    whole pixels and the window's bilinear samples add up to a column per edge), with the
    windows normalised (ZNCC over the inliers) too."""
    parts, lost_share, biased, tukey, off, zncc = [], [], [], [], [], []
    for at, fraction in COVERINGS:
        frames = _covered(at, fraction)
        n = len(frames) - 1
        _, plain_lost, _, _ = _follow(frames)
        plain_err, _, _, why = _follow(frames, max_residual=NO_RESIDUAL_TEST)
        t_err, t_lost, t_rej, _ = _follow(frames, robust="tukey")
        z_err, _, _, _ = _follow(frames, robust="tukey", normalise="zncc")
        lost_share.append(plain_lost / n)
        biased.append(plain_err)
        tukey.append(t_err)
        off.append(abs(t_rej - fraction) if t_lost == 0 else math.inf)
        zncc.append(z_err)
        parts.append(
            f"{100 * fraction:.0f} % covered ({at}): plain SSD lost in {plain_lost} of {n} "
            "frames, and without the residual test "
            + (
                f"off by up to {plain_err:.2f} px"
                if math.isfinite(plain_err)
                else f"pulled off ({why})"
            )
            + f"; Tukey within "
            f"{t_err:.3f} px, rejecting {100 * t_rej:.1f} % of the pixels; Tukey with ZNCC "
            f"{z_err:.3f} px"
        )
    return CheckResult.of(
        "; ".join(parts),
        Claim.above("ssd-lost", min(lost_share), 0.9),
        Claim.above("ssd-biased-without-the-residual-test", min(biased), 0.5),
        Claim.below("tukey-within-0.1px", max(tukey), 0.1),
        Claim.below("rejected-as-covered", max(off), 0.05),
        Claim.below("tukey-zncc-within-0.1px", max(zncc), 0.1),
    )


CHECKS = (
    Check(
        "subpixel-displacement-recovered",
        "On a texture with exactly known motion, continuous SSD (64) is within 0.05 px of the "
        "truth; discrete search over D is exact at whole-pixel motion and within 0.1 px once "
        "its scores are interpolated",
        check_subpixel,
    ),
    Check(
        "normalisation-removes-light-bias",
        "A brightness change biases plain SSD (as -b [Σ g gᵀ]⁻¹ Σ g predicts); with the mean "
        "removed the bias of b vanishes, with ZNCC that of a and b",
        check_light_bias,
    ),
    Check(
        "pyramid-extends-range",
        "The motion one update holds grows with the pyramid's levels about as 2^L - 1 (one "
        "solve of (64) per level)",
        check_pyramid,
    ),
    Check(
        "robust-weights-hold-a-covered-patch",
        "A flat patch covering 30-40 % of the window loses plain SSD (or biases it by more "
        "than 0.5 px); Tukey's weights hold it within 0.1 px and reject about the covered "
        "fraction of its pixels, with and without ZNCC",
        check_robust,
    ),
)

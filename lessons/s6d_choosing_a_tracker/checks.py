"""Lesson 6d's checks: each method accurate in its regime and failing outside it as VI-D says;
the observer through an occlusion, here and in the servo loop (tutorial VI-D)."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.course.runs import ibvs as ibvs_run
from app.course.runs.tracked_image import Features
from app.tracking.opening_methods import Method
from lessons.s6d_choosing_a_tracker.content import ID, PARAMS
from lessons.s6d_choosing_a_tracker.loop import new_run

MOMENTS, NORMALISED, FIRST, EDGES = Method
FRAMES = 120  # 4.8 s of the opening's path
ACCURATE_PX = 0.1  # "accurate": the centre within this of the truth [px]


def _run(frames: int = FRAMES, methods=tuple(Method), **over):
    run = new_run(resolve_params(PARAMS, ID, over), methods)
    for _ in range(frames):
        run.step()
    return run


def _figures(run, methods) -> str:
    parts = []
    for m in methods:
        s = run.error_summary(m)
        lost = f", lost at frame {s['lost_at']}" if s["lost_at"] is not None else ""
        parts.append(f"{m.value} max {s['max_px']:.3f} px{lost}")
    return "; ".join(parts)


def check_steady() -> CheckResult:
    run = _run()
    s = {m: run.error_summary(m) for m in Method}
    offset = float(np.nanmean(run.errors[FIRST][:30]))
    claims = [Claim.below(f"{m.value}-max-px", s[m]["max_px"], ACCURATE_PX)
              for m in (MOMENTS, NORMALISED, EDGES)]  # fmt: skip
    claims += [Claim.holds(f"{m.value}-held", s[m]["lost_at"] is None)
               for m in (MOMENTS, NORMALISED, EDGES)]  # fmt: skip
    claims.append(Claim.within("ssd-first-image-is-the-box-not-the-centre-px", offset, 7.8, 0.5))
    return CheckResult.of(
        f"steady light, plain surround, {FRAMES} frames: {_figures(run, Method)}; method 3's "
        f"mean error over the first 30 frames {offset:.2f} px (its box was drawn 7.8 px off)",
        *claims,
    )


def check_light() -> CheckResult:
    run = _run(light_swing=1.0)
    s = {m: run.error_summary(m) for m in Method}
    claims = [Claim.below(f"{m.value}-max-px", s[m]["max_px"], ACCURATE_PX)
              for m in (MOMENTS, NORMALISED, EDGES)]  # fmt: skip
    claims += [Claim.holds(f"{m.value}-held", s[m]["lost_at"] is None)
               for m in (MOMENTS, NORMALISED, EDGES)]  # fmt: skip
    lost = s[FIRST]["lost_at"]
    claims.append(Claim.holds("ssd-first-image-lost-within-1s", lost is not None and lost <= 25,
                              lost))  # fmt: skip
    return CheckResult.of(
        f"light gain swinging 0.4-1.6: {_figures(run, Method)} ({s[FIRST]['reason']})", *claims
    )


def check_background() -> CheckResult:
    steady = _run(methods=(NORMALISED,))
    run = _run(clutter=0.5)
    s = {m: run.error_summary(m) for m in Method}
    moments_fail = s[MOMENTS]["lost_at"] is not None or s[MOMENTS]["max_px"] > 2.0
    growth = s[NORMALISED]["max_px"] / steady.error_summary(NORMALISED)["max_px"]
    return CheckResult.of(
        f"textured surround sliding past: {_figures(run, Method)}; normalised SSD's worst "
        f"error {growth:.0f} x its steady one",
        Claim.holds("moments-mistrack", moments_fail),
        Claim.above("ssd-normalised-error-growth", growth, 10.0),
        Claim.below("edges-ellipse-max-px", s[EDGES]["max_px"], 0.25),
        Claim.holds("edges-ellipse-held", s[EDGES]["lost_at"] is None),
    )


def check_observer() -> CheckResult:
    frames = 160
    blind = _run(frames, (MOMENTS,), occluder_speed_px_s=120.0)
    seen = _run(frames, (MOMENTS,), occluder_speed_px_s=120.0, coast_samples=25)
    e = np.array(seen.errors[MOMENTS])
    s = seen.error_summary(MOMENTS)
    tail = float(np.max(e[-20:]))  # NaN (the claim fails) if it was lost there
    return CheckResult.of(
        f"a bar crossing at 120 px/s: without an observer method 1 lost the opening at frame "
        f"{blind.error_summary(MOMENTS)['lost_at']}; with it, {seen.coasted} frames predicted "
        f"(worst {s['max_px']:.2f} px), {seen.reacquired} re-acquisition, last 20 frames "
        f"within {tail:.3f} px",
        Claim.holds("without-observer-lost", blind.error_summary(MOMENTS)["lost_at"] is not None),
        Claim.holds("with-observer-held", s["lost_at"] is None),
        Claim.at_least("reacquired", seen.reacquired, 1),
        Claim.below("predicted-error-px", s["max_px"], 10.0),
        Claim.below("after-reacquisition-px", tail, 0.05),
    )


SERVO_OCCLUSION = {"occluder_width_px": 30.0, "occluder_x_px": 380.0}


def check_servo_occlusion() -> CheckResult:
    def run(**over):
        params = resolve_params(ibvs_run.PARAMS, ibvs_run.LESSON_ID,
                                {"features": Features.TRACKED, **over})  # fmt: skip
        return ibvs_run.build(params).run()

    clear = run()
    blind = run(**SERVO_OCCLUSION)
    observed = run(**SERVO_OCCLUSION, coast_samples=20)
    return CheckResult.of(
        f"lesson 5d's IBVS on the Panda with tracked dots and a 30 px bar: without an observer "
        f"'{blind.stop_reason}' at sample {len(blind)}; with it {observed.stop_reason} in "
        f"{len(observed)} samples (no bar: {len(clear)})",
        Claim.holds("without-observer-stops", "tracker lost" in blind.stop_reason),
        Claim.holds("with-observer-converges", observed.stop_reason == "converged"),
        Claim.below("extra-samples", abs(len(observed) - len(clear)), 10),
    )


CHECKS = (
    Check("steady-regime", "steady light, plain surround: moments, normalised SSD and edges + "
          "ellipse within 0.1 px; SSD on the first image reports its box, not the centre",
          check_steady),
    Check("light-changes", "a swinging light: raw SSD loses the opening within a second, the "
          "other three stay within 0.1 px", check_light),
    Check("background-changes", "a changing surround: the moments mistrack, normalised SSD's "
          "error grows tenfold, edges + ellipse stay within 0.25 px", check_background),
    Check("observer-through-occlusion", "an occluding bar: method 1 loses the opening; with "
          "the observer it predicts through and re-acquires it", check_observer),
    Check("servo-through-occlusion", "in the servo loop (lesson 5d, tracked dots): a bar "
          "stops the run; with the observer it converges", check_servo_occlusion),
)  # fmt: skip

"""Lesson 6a's checks, on headless runs against the exact truth of the rendered edges.

The stated noise: Gaussian, sigma 2 grey levels, on the bar's contrast of 90 (and, for the
still edges, on a contrast of 100), 8-bit images.
"""

from __future__ import annotations

import math

import numpy as np

from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.imaging.edge_images import step_edge_image
from app.tracking.edges import EdgeWindow
from app.tracking.line_fit import LineLoss
from lessons.s6a_edge_tracking.content import ID, PARAMS
from lessons.s6a_edge_tracking.loop import build, column

NOISE = 2.0  # [grey levels]
FRAMES = 60  # [frames] of each run (2.4 s)
PRIOR_TILT_DEG = 1.5  # the still edges' window turned this much off the truth, either way


def run(frames: int = FRAMES, **values) -> dict[str, np.ndarray]:
    """The lesson's loop at ``values`` for ``frames`` frames: its recorded columns."""
    loop = build(resolve_params(PARAMS, ID, {"noise": NOISE, **values}))
    for _ in range(frames):
        if not loop.step():
            break
    names = ("offset_err_px", "angle_err_deg", "sites_rejected", "ok")
    out = {name: column(loop, name) for name in names}
    out["stop_reason"] = loop.stop_reason or ""
    return out


def _worst(values: np.ndarray) -> float:
    """The largest |value|; infinite if none is finite (a lost run)."""
    finite = values[np.isfinite(values)]
    return float(np.abs(finite).max()) if finite.size else math.inf


def still_edges(noise: float = NOISE) -> tuple[float, float, int]:
    """One window, one pass, on still step edges (contrast 100, 8 bits) at 24 angles (every
    15 deg from 4 deg) and 5 sub-pixel offsets in +/- 4 px from the window's centre, the
    window turned 1.5 deg off the truth (either way): the worst position [px] and angle
    [deg] errors after the pass, and the count."""
    win = EdgeWindow()
    centre = np.array([32.0, 32.0])
    pos, ang = [], []
    for i, deg in enumerate(np.arange(4.0, 364.0, 15.0)):
        theta = math.radians(deg)
        normal = np.array([math.cos(theta), math.sin(theta)])
        for j, d in enumerate((-3.7, -1.45, 0.2, 1.85, 3.9)):
            rho = float(normal @ centre) + d
            img = step_edge_image((64, 64), rho, theta, noise_sigma=noise, seed=100 * i + j,
                                  quantise=True)  # fmt: skip
            prior = theta + math.radians(PRIOR_TILT_DEG * (-1) ** (i + j))
            fit = win.locate(img, centre, prior)
            pos.append(float(normal @ fit.centre - rho))
            ang.append(math.degrees(math.remainder(fit.theta_rad - theta, 2 * math.pi)))
    return _worst(np.array(pos)), _worst(np.array(ang)), len(pos)


def check_accuracy() -> CheckResult:
    """Still edges over sub-pixel offsets and angles, and the moving bar at twice the
    default speed with one window and with six: within 0.1 px and 1 degree."""
    p_still, a_still, n = still_edges()
    one = run(speed=2.0)
    six = run(speed=2.0, sites=6)
    p1, a1 = _worst(one["offset_err_px"]), _worst(one["angle_err_deg"])
    p6, a6 = _worst(six["offset_err_px"]), _worst(six["angle_err_deg"])
    detail = (
        f"sigma {NOISE:g} grey levels, 8 bits. Still edges ({n}: 24 angles x 5 sub-pixel "
        f"offsets, the window {PRIOR_TILT_DEG:g} deg off, one pass): {p_still:.3f} px, "
        f"{a_still:.2f} deg. The moving bar at speed 2 "
        f"({FRAMES} frames, up to 1.6 px and 0.75 deg per frame), one window: {p1:.3f} px, "
        f"{a1:.2f} deg; six windows and the Tukey line: {p6:.3f} px, {a6:.3f} deg"
    )
    return CheckResult.of(
        detail,
        Claim.below("still-offset", p_still, 0.1),
        Claim.below("still-angle", a_still, 1.0),
        Claim.below("moving-offset", p1, 0.1),
        Claim.below("moving-angle", a1, 1.0),
        Claim.below("segment-offset", p6, 0.1),
        Claim.below("segment-angle", a6, 1.0),
        Claim.equal("frames-tracked", int(np.sum(one["ok"]) + np.sum(six["ok"])), 2 * FRAMES),
    )


def check_distractor() -> CheckResult:
    """One window: a stronger parallel edge 6 px beyond the edge (inside the +/-10 px range)
    captures it; 14 px beyond (outside) it does not, until the range is widened to 16 px."""
    strip = {"distractor": True, "distractor_length_px": 40.0}
    clean = run(frames=30)
    near = run(frames=30, distractor_offset_px=6.0, **strip)
    far = run(frames=30, distractor_offset_px=14.0, **strip)
    wide = run(frames=30, distractor_offset_px=14.0, range_px=16, **strip)
    e_clean, e_near = _worst(clean["offset_err_px"]), _worst(near["offset_err_px"])
    e_far, e_wide = _worst(far["offset_err_px"]), _worst(wide["offset_err_px"])
    median_near = float(np.nanmedian(np.abs(near["offset_err_px"])))
    detail = (
        f"one window, 30 frames, sigma {NOISE:g}: no strip {e_clean:.3f} px; the strip "
        f"(110 grey levels against 90) 6 px beyond the edge, inside the +/-10 px range: "
        f"mistracked, median error {median_near:.2f} px (worst {e_near:.2f}: the two "
        f"triangular responses overlap and pull the peak in from 6); 14 px beyond: "
        f"{e_far:.3f} px; with the range widened to 16 px: {e_wide:.2f} px"
    )
    return CheckResult.of(
        detail,
        Claim.below("clean", e_clean, 0.1),
        Claim.above("distracted", median_near, 4.0),
        Claim.below("out-of-range", e_far, 0.1),
        Claim.above("wider-range-distracted", e_wide, 10.0),
    )


def check_robust_fit() -> CheckResult:
    """Six windows, the strip covering two of them: Tukey's fit rejects them (in every frame)
    and stays near the edge; least squares is pulled by them. The bound, 0.2 px and not the
    clean edge's 0.1: as the bar slides along its edge (4 px, which the windows cannot see),
    the strip's end comes to cover a few rows of a third window, which is pulled part way
    (0.3-0.5 px) and kept by the fit; over 200 frames the worst was 0.16 px."""
    strip = {"distractor": True, "distractor_offset_px": 6.0, "distractor_length_px": 40.0}
    tukey = run(sites=6, **strip)
    ls = run(sites=6, fit=LineLoss.LEAST_SQUARES, **strip)
    e_t, e_ls = _worst(tukey["offset_err_px"]), _worst(ls["offset_err_px"])
    a_t, a_ls = _worst(tukey["angle_err_deg"]), _worst(ls["angle_err_deg"])
    rejected = tukey["sites_rejected"]
    detail = (
        f"6 windows ({FRAMES} frames, sigma {NOISE:g}), the strip 6 px beyond the edge over "
        f"the 40 px at the right end (2 windows, more or less as the bar slides along): "
        f"Tukey rejects {int(rejected.min())}-{int(rejected.max())} sites a frame, worst "
        f"{e_t:.3f} px and {a_t:.2f} deg; least squares {e_ls:.2f} px and {a_ls:.2f} deg"
    )
    return CheckResult.of(
        detail,
        Claim.below("robust-offset", e_t, 0.2),
        Claim.below("robust-angle", a_t, 1.0),
        Claim.holds(
            "captured-sites-rejected", bool(np.all(rejected >= 1)), int(rejected.min())
        ),  # fmt: skip
        Claim.above("least-squares-pulled", e_ls, 1.0),
        Claim.above("robust-beats-least-squares", e_ls / max(e_t, 1e-9), 5.0),
    )


CHECKS = (
    Check(
        "edge-within-a-tenth-of-a-pixel-and-a-degree",
        "On rendered edges (noise sigma 2 grey levels) the edge's offset is found within "
        "0.1 px and its orientation within 1 degree: still edges over sub-pixel offsets and "
        "angles, and the moving bar with one window and with six",
        check_accuracy,
    ),
    Check(
        "distracting-edge-causes-mistracking",
        "A stronger parallel edge inside the window's search range captures one window "
        "(it mistracks by about the distractor's offset); outside the range it is harmless, "
        "until the range is widened to reach it",
        check_distractor,
    ),
    Check(
        "robust-fit-rejects-a-short-distractor",
        "With six windows and a distractor covering two, Tukey's line rejects the captured "
        "sites and stays within 0.2 px while least squares is pulled by over 1 px",
        check_robust_fit,
    ),
)

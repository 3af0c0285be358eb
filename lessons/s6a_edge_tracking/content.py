"""Lesson 6a's content: its parameters, the tutorial's equations (with the lesson's numbers)
and the guided steps."""

from __future__ import annotations

import math

import numpy as np

from app.course.frame_feed import IMAGES_PARAM
from app.course.lesson import Equation, Param, Step
from app.tracking.line_fit import LineLoss
from lessons.s6a_edge_tracking.loop import column

ID = "6a-edge-tracking"
WATCH = 25  # frames (1 s) a step watches before it judges

_WINDOW = "the edge windows (VI-A)"
_IMAGE = "the image"
_DISTRACTOR = "a distracting edge"
PARAMS = (
    Param.int("window_length_px", 20, low=6, high=40, step=2, unit="px", group=_WINDOW,
              help="rows of each window, along the edge (the tutorial's 20 px)"),
    Param.int("mask_size_px", 15, low=3, high=31, step=2, unit="px", group=_WINDOW,
              help="width of the Prewitt-like row mask e, odd (the tutorial's 15 px)"),
    Param.int("range_px", 10, low=1, high=20, unit="px", group=_WINDOW,
              help="search range along the normal, +/- (the tutorial's 10 px)"),
    Param.float("alpha_deg", 15.0, low=1.0, high=30.0, step=0.5, unit="deg", group=_WINDOW,
                help="the orientation brackets theta +/- alpha (the tutorial's 15 deg)"),
    Param.int("sites", 1, low=1, high=8, group=_WINDOW,
              help="windows end to end along the segment (1: the tutorial's one window)"),
    Param.choice("fit", LineLoss.TUKEY, group=_WINDOW,
                 help="the M-estimator of the line through the sites' edge points"),
    Param.float("noise", 2.0, low=0.0, high=20.0, step=0.5, unit="grey levels", group=_IMAGE,
                help="std of the Gaussian noise on each pixel (the edge's contrast is 90)"),
    Param.float("blur_px", 0.0, low=0.0, high=3.0, step=0.1, unit="px", group=_IMAGE,
                help="std of the optics' Gaussian blur"),
    Param.float("speed", 1.0, low=0.0, high=5.0, step=0.1, group=_IMAGE,
                help="how fast the bar moves (1: at most 0.8 px per frame across the edge)"),
    Param.bool("distractor", False, group=_DISTRACTOR,
               help="a lit strip of the background along the edge: a stronger edge (110 "
               "grey levels against the bar's 90), moving with the bar"),
    Param.float("distractor_offset_px", 6.0, low=2.0, high=25.0, step=0.5, unit="px",
                group=_DISTRACTOR, help="how far beyond the bar's edge the strip begins"),
    Param.float("distractor_length_px", 40.0, low=5.0, high=200.0, step=5.0, unit="px",
                group=_DISTRACTOR,
                help="the strip's length, from the tracked segment's right end leftwards"),
    Param.int("seed", 0, low=0, high=2**31 - 1, live=False, help="seed of the image noise"),
    IMAGES_PARAM,
)  # fmt: skip

EQUATIONS = (
    Equation("60", r"\mathcal{W}(\boldsymbol{x};\boldsymbol{c},\theta,t) = "
             r"I\big(\boldsymbol{c} + R(\theta)\,\boldsymbol{x},\,t\big)",
             "the window: 20 rows along the edge by 43 = 2 × (10 + 1 + 7 + 3) + 1 columns "
             "across it (the ±10 px search and one offset more for the parabola, the mask's "
             "7 px, and 3 px for the diagonals: 9.5 × tan 15° = 2.5 px, read by "
             "interpolation); its columns run along the normal n(θ) = (cos θ, sin θ), so the "
             "edge stands vertical in it"),
    Equation("VI-A, e", r"\mathcal{W}_1 = \mathcal{W}^{-} * e, \qquad e = "
             r"[\,\underbrace{-1\,\cdots\,-1}_{7}\;\;0\;\;\underbrace{1\,\cdots\,1}_{7}\,]",
             "the Prewitt-like row mask, 15 px: on a step of 90 grey levels each row's "
             "response is a triangle 7 × 90 = 630 high"),
    Equation("VI-A, sums", r"S_{\alpha}(k) = \sum_{i} \mathcal{W}_1\big(i,\; k + v_i\tan\alpha"
             r"\big), \qquad \alpha \in \{-15^\circ,\, 0,\, +15^\circ\}",
             "the column sums (α = 0) and the diagonal sums at ±α (read by linear "
             "interpolation), at offsets k = −10 … 10 px: 20 aligned rows peak at "
             "20 × 630 = 12600"),
    Equation("VI-A, peak", r"\delta = \frac{S(k-1) - S(k+1)}{2\,\big(S(k-1) - 2S(k) + S(k+1)"
             r"\big)}, \qquad p = k + \delta",
             "the sub-pixel peak: the vertex of the parabola through the maximum and its two "
             "neighbours"),
    Equation("VI-A, angle", r"\varphi = \alpha\,\frac{M_{-} - M_{+}}{2\,(M_{-} - 2M_{0} + "
             r"M_{+})}, \qquad u = p + v\tan\varphi",
             "quadratic interpolation of the three maxima: the edge's angle in the window; "
             "one pass recovers about 2/3 of a small tilt (the maxima fall off linearly, "
             "like a tent, not a parabola), and every frame re-acquires at the new angle"),
    Equation("VI-A, update", r"\theta^{+} = \theta^{-} + \delta\theta, \quad u^{+} = u^{-} - "
             r"\delta o \sin\theta_t^{+}, \quad v^{+} = v^{-} + \delta o \cos\theta_t^{+}",
             "the tutorial's update, θ_t the segment's direction. Here θ = θ_t + 90° is the "
             "normal's (the line x cos θ + y sin θ = ρ), δθ = −φ and δo = p cos φ, so "
             "c⁺ = c⁻ + δo (cos θ⁺, sin θ⁺): the foot of the perpendicular on the edge"),
    Equation("line", r"\min_{\rho,\theta}\sum_i \rho_c\!\Big(\frac{x_i\cos\theta + y_i\sin"
             r"\theta - \rho}{s}\Big), \qquad s = 1.4826\,\operatorname{med}_i|r_i|",
             "the robust line through the sites (IRLS from the least-median line): Tukey's "
             "biweight with c = 4.685 gives no weight to a site more than c s from it"),
)  # fmt: skip


# --- the steps' conditions: claims on the running loop --------------------------------------


def _watched(loop, frames: int = WATCH) -> bool:
    return len(loop.rows) >= frames and not loop.stopped


def _worst(loop, name: str, frames: int = WATCH) -> float:
    values = column(loop, name, frames)
    return float(np.nanmax(np.abs(values))) if np.isfinite(values).any() else math.inf


def _tracks_within(loop, p) -> bool:
    """Step 1: a second of frames within 0.1 px and 1 deg of the truth."""
    return (
        _watched(loop)
        and _worst(loop, "offset_err_px") < 0.1
        and _worst(loop, "angle_err_deg") < 1.0
    )


def _peak_height_is_rows_h_contrast(loop, p) -> bool:
    """Step 2: with a 5 px mask the column-sum peak is about rows x 2 x 90 (within 10 %)."""
    if p["mask_size_px"] != 5 or not _watched(loop, 5):
        return False
    m0 = column(loop, "window_m0", 5)
    want = p["window_length_px"] * 2 * 90.0
    return bool(np.all(np.abs(m0 - want) < 0.1 * want)) and _worst(loop, "offset_err_px", 5) < 0.1


def _narrow_brackets_are_noisy(loop, p) -> bool:
    """Step 3: with alpha <= 3 deg the angle's rms error over a second exceeds 0.2 deg."""
    if p["alpha_deg"] > 3.0 or not _watched(loop):
        return False
    angle = column(loop, "angle_err_deg", WATCH)
    return float(np.sqrt(np.nanmean(angle**2))) > 0.2


def _lost_by_speed(loop, p) -> bool:
    """Step 4: the run stopped because the edge was lost."""
    return bool(loop.stop_reason and loop.stop_reason.startswith("the edge was lost"))


def _captured_beyond_old_range(loop, p) -> bool:
    """Step 5: with the range widened past the strip's offset, the window jumped to it."""
    return (
        p["distractor"]
        and p["range_px"] > p["distractor_offset_px"]
        and len(loop.rows) >= 5
        and _worst(loop, "offset_err_px", len(loop.rows)) > 0.7 * p["distractor_offset_px"]
    )


def _robust_line_holds(loop, p) -> bool:
    """Step 6: several sites, the Tukey fit: within 0.2 px for a second, some site rejected
    in every frame of it."""
    return (
        p["distractor"]
        and p["sites"] >= 5
        and p["fit"] == LineLoss.TUKEY
        and _watched(loop)
        and _worst(loop, "offset_err_px") < 0.2
        and bool(np.all(column(loop, "sites_rejected", WATCH) >= 1))
    )


def _least_squares_pulled(loop, p) -> bool:
    """Step 7: the least-squares line is pulled more than 0.5 px."""
    return (
        p["distractor"]
        and p["fit"] == LineLoss.LEAST_SQUARES
        and len(loop.rows) >= 5
        and _worst(loop, "offset_err_px", len(loop.rows)) > 0.5
    )


STEPS = (
    Step(
        "One oriented window (60)",
        "A dark bar moves slowly over a light background; the camera image is rendered with "
        "its edges exactly known (green). One **window** W(x; c, θ) = I(c + R(θ) x) sits on "
        "the bar's top edge: 20 rows along the edge, 43 columns across it. Because its "
        "columns run along the edge's normal, the edge stands **vertical** in the window "
        "(the second image). Each frame the window finds the edge in itself and moves "
        "there: that is all the tracking there is.",
        "Press Play and watch the window follow the edge; the plots show its offset and "
        "orientation errors against the truth: within 0.1 px and 1° at 2 grey levels of "
        "noise on a contrast of 90.",
        _tracks_within,
        setup={},
        tries={},
    ),
    Step(
        "Row convolution, column sums, the sub-pixel peak",
        "Every row of the window is convolved with the row mask e (−1 seven times, 0, +1 "
        "seven times): W1 = W * e, a triangle peaking at the edge in each row (the lighter "
        "stripe under the window). Summing W1 down its columns superimposes the rows: the "
        "orange curve S(k), 20 × 7 × 90 = 12600 high. The parabola through its maximum and "
        "two neighbours puts the edge between pixels.",
        "Set mask_size_px = 5: the triangle narrows and the peak M0 drops to "
        "20 × 2 × 90 = 3600 (the readout's M for the column sums); the edge is still found "
        "within 0.1 px.",
        _peak_height_is_rows_h_contrast,
        setup={},
        tries={"mask_size_px": 5},
    ),
    Step(
        "Orientation by brackets ±α",
        "If the window's angle is a little off, the rows' triangles no longer line up and "
        "the column sum is lower and wider. The tutorial sums W1 along two diagonals too, "
        "at ±α = ±15° (violet and blue), and interpolates the three maxima with a "
        "parabola: φ = α (M₋ − M₊) / (2 (M₋ − 2M₀ + M₊)). The window turns by −φ. One pass "
        "recovers about two thirds of a small tilt; the next frame the rest.",
        "Set alpha_deg = 2: the three sums barely differ, the parabola's curvature is "
        "mostly noise, and the orientation error grows (rms above 0.2° over a second).",
        _narrow_brackets_are_noisy,
        setup={},
        tries={"alpha_deg": 2.0},
    ),
    Step(
        "The search range and the speed",
        "The window looks only ±range_px along the normal from where the edge was. "
        "The tutorial's update moves it onto the edge, c⁺ = c⁻ + δo (cos θ⁺, sin θ⁺), and "
        "rotates it by δθ; if the edge moved farther than the range between two frames, "
        "the window finds no peak inside its range: the response still rises at the range's "
        "end, and the window says the edge is beyond its range instead of guessing.",
        "Set range_px = 2 and speed = 4 (the bar moves up to 3.1 px per frame): the run "
        "stops, the edge lost.",
        _lost_by_speed,
        setup={},
        tries={"range_px": 2, "speed": 4.0},
    ),
    Step(
        "A distracting edge",
        "A lit strip of the background now runs 14 px beyond the bar's edge: a stronger "
        "edge (110 grey levels against 90) of the same polarity. With a ±10 px range the "
        "window never looks that far, and tracks as before. The tutorial: large windows "
        "increase the range of motion that can be tracked, and the likelihood that a "
        "distracting edge disrupts tracking.",
        "Set range_px = 16: the window now reaches the strip and jumps to it, 14 px off "
        "the bar's edge.",
        _captured_beyond_old_range,
        setup={"distractor": True, "distractor_offset_px": 14.0},
        tries={"range_px": 16},
    ),
    Step(
        "Many windows and a robust line",
        "With the strip 6 px beyond the edge, the one window is captured at once (the "
        "offset error plot: about 5 px). Put several windows along the segment and fit "
        "one line through their edge points with an M-estimator: the windows the strip "
        "captured are far from the line the others agree on, and Tukey's biweight gives "
        "them no weight (red).",
        "Set sites = 6: the strip covers 2 of the 6 windows; they are rejected and the "
        "line stays within 0.2 px of the edge.",
        _robust_line_holds,
        setup={"distractor": True, "distractor_offset_px": 6.0, "distractor_length_px": 40.0},
        tries={"sites": 6},
    ),
    Step(
        "Least squares is pulled",
        "The same six windows, but a least-squares line: every site has its full say, so "
        "the two captured ones pull the line toward the strip and turn it.",
        "Set fit = least-squares: the offset error grows past 0.5 px (about 2 × 5 / 6).",
        _least_squares_pulled,
        setup={"distractor": True, "distractor_offset_px": 6.0, "distractor_length_px": 40.0,
               "sites": 6},
        tries={"fit": "least-squares"},
    ),
)  # fmt: skip

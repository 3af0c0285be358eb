"""Lesson 6b's content: its parameters, the equations and the guided steps."""

from __future__ import annotations

import numpy as np

from app.course.frame_feed import IMAGES_PARAM
from app.course.lesson import Equation, Param, Step
from app.tracking.ssd import Measure, Model, Normalise, Robust, Search
from lessons.s6b_ssd_tracking.scene import PERIOD, CoverAt, Motion

ID = "6b-ssd-tracking"

_TRACKER = "the tracker"
_SCENE = "the scene"
_LIGHT = "the light"
_COVER = "the cover"
PARAMS = (
    Param.choice("search", Search.CONTINUOUS, help="discrete: (61) over the displacements "
                 "within range_px; continuous: Gauss-Newton on (64)", group=_TRACKER),
    Param.choice("measure", Measure.SSD, help="discrete search: f of (61), squared (SSD) or "
                 "absolute (SAD) differences", group=_TRACKER),
    Param.int("levels", 1, low=1, high=4, help="pyramid levels, the full resolution "
              "included; each level halves the resolution by summing 2 x 2 pixels",
              group=_TRACKER),
    Param.choice("normalise", Normalise.NONE, help="the windows compared as they are, with "
                 "their mean removed (brightness), or standardised (ZNCC: brightness and "
                 "contrast)", group=_TRACKER),
    Param.choice("model", Model.TRANSLATION, help="continuous search: the warp estimated, a "
                 "translation c or an affine c + A x", group=_TRACKER),
    Param.choice("robust", Robust.NONE, help="continuous search: least squares, or an "
                 "M-estimator (iteratively reweighted least squares) that down-weights "
                 "(Huber) or rejects (Tukey) the pixels that do not match", group=_TRACKER),
    Param.int("iterations", 20, low=1, high=30, help="continuous: Gauss-Newton iterations per "
              "level at most (1: the tutorial's one solve of (64) per image)", group=_TRACKER),
    Param.float("accept", 0.0, low=0.0, high=1.0, step=0.01, help="discrete: stop at the "
                "first candidate whose score (RMS difference / template sd) is this low; 0: "
                "search them all", group=_TRACKER),
    Param.bool("subpixel", True, help="discrete: refine the minimum by a quadratic through "
               "the 3 x 3 scores about it", group=_TRACKER),
    Param.int("range_px", 8, low=1, high=16, unit="px", help="the largest motion an update "
              "takes; discrete: D = [-range, range]^2", group=_TRACKER),
    Param.float("max_residual", 0.8, low=0.05, high=2.0, step=0.05, help="the window is "
                "lost when its residual (RMS difference / template sd) is above this",
                group=_TRACKER),
    Param.int("window", 32, low=16, high=64, step=4, unit="px", help="the side of the "
              "square window (the template: the first image's)", group=_TRACKER),
    Param.float("speed", 0.7, low=0.0, high=8.0, step=0.1, unit="px/frame", help="how far "
                "the texture moves each frame (T = 40 ms) along its square path",
                group=_SCENE),
    Param.choice("motion", Motion.SLIDE, help="slide; or slide, turn (±12°) and breathe "
                 "(±8 %) about the window's centre", live=False, group=_SCENE),
    Param.float("noise", 1.0, low=0.0, high=20.0, step=0.5, unit="grey levels",
                help="std of the Gaussian noise on each pixel (the texture's sd is 32)",
                group=_SCENE),
    Param.float("brightness", 0.0, low=-60.0, high=60.0, step=1.0, unit="grey levels",
                help="b of I' = a I + b at the light's peak", group=_LIGHT),
    Param.float("contrast", 1.0, low=0.5, high=1.5, step=0.05, help="a of I' = a I + b at "
                "the light's peak", group=_LIGHT),
    Param.float("light_period_s", 3.0, low=1.0, high=20.0, step=0.5, unit="s",
                help="the light goes from as it was (the template's) to its peak and back "
                "in this time", group=_LIGHT),
    Param.float("cover_fraction", 0.0, low=0.0, high=0.6, step=0.05, help="a flat patch in "
                "front of the texture, moving with the window, covers this fraction of its "
                "width (all its height; never the first image, the template's)",
                group=_COVER),
    Param.choice("cover_at", CoverAt.SIDE, help="the patch covers the window's left side or a "
                 "stripe through its middle", group=_COVER),
    Param.float("cover_grey", 40.0, low=0.0, high=255.0, step=1.0, unit="grey levels",
                help="the patch's grey (the texture's mean is 128, its sd 32)", group=_COVER),
    IMAGES_PARAM,
)  # fmt: skip

EQUATIONS = (
    Equation("61", r"O(\mathbf d) = \sum_{\mathbf x \in \mathcal X} f\big(\mathcal W(\mathbf x;"
             r" \mathbf c, t) - \mathcal W(\mathbf x; \mathbf c + \mathbf d, t + \tau)\big)\,"
             r"w(\mathbf x), \qquad \hat{\mathbf d} = \arg\min_{\mathbf d \in \mathcal D} "
             r"O(\mathbf d)", "f(x) = x² (SSD) or |x| (SAD) over a set D of displacements, "
             "tried from the most likely outwards"),
    Equation("61, sub-pixel", r"\delta = -H^{-1}\mathbf g,\quad \mathbf g = \tfrac12\big(O_{+x}"
             r" - O_{-x},\; O_{+y} - O_{-y}\big),\quad H = \text{second differences of } O",
             "the minimum refined by a quadratic through the 3 x 3 SSD scores about it"),
    Equation("62", r"O(\mathbf d) \approx \sum_{\mathbf x \in \mathcal X}\big(\mathcal W_x "
             r"d_x + \mathcal W_y d_y + \mathcal W_t \tau\big)^2 w(\mathbf x)",
             "the window expanded to first order about (c, t)"),
    Equation("masks", r"\mathcal W_x = \mathcal W * \tfrac12\begin{bmatrix}1 & -1\\ 1 & -1"
             r"\end{bmatrix},\ \mathcal W_y = \mathcal W * \tfrac12\begin{bmatrix}1 & 1\\ -1 & "
             r"-1\end{bmatrix},\ \mathcal W_t \tau = (\mathcal W_{t+\tau} - \mathcal W_t) * "
             r"\tfrac14\begin{bmatrix}1 & 1\\ 1 & 1\end{bmatrix}", "the tutorial's masks, "
             "scaled to give derivatives (as printed they give 2 W_x and 4 W_t); exact for "
             "quadratic images at the centres of the 2 x 2 cells"),
    Equation("63", r"O(\mathbf d) \approx \sum_{\mathbf x \in \mathcal X}\big(\mathbf g("
             r"\mathbf x) \cdot \mathbf d + h(\mathbf x)\,\tau\big)^2,\quad \mathbf g = "
             r"\sqrt{w}\,[\mathcal W_x, \mathcal W_y]^T,\ h = \sqrt{w}\,\mathcal W_t",
             "a quadratic in d"),
    Equation("64", r"\Big[\sum_{\mathbf x \in \mathcal X} \mathbf g(\mathbf x)\, \mathbf g("
             r"\mathbf x)^T\Big]\, \mathbf d = \sum_{\mathbf x \in \mathcal X} h(\mathbf x)\,"
             r"\mathbf g(\mathbf x),\qquad \mathbf c^{+} = \mathbf c^{-} + \hat{\mathbf d}",
             "with h the template minus the current window (the printed sign assumes it); "
             "iterated, and for an affine warp c + A x, it is Gauss-Newton"),
    Equation("64, robust", r"\Big[\sum_{\mathbf x} w_i\, \mathbf g\, \mathbf g^T\Big]\, "
             r"\mathbf d = \sum_{\mathbf x} w_i\, h\, \mathbf g,\quad w_i = "
             r"\frac{\psi(r_i / s)}{r_i / s},\quad s = 1.4826\, \operatorname{median}_i "
             r"|r_i|", "an M-estimator, min Σ ρ(r/s), by reweighted least squares: s and w "
             "made again at every iteration; Tukey's ψ is 0 beyond 4.685 s (rejected), "
             "Huber's bounded beyond 1.345 s"),
    Equation("pyramid", r"d_{\max}(L) \approx d_{\max}(1)\,(2^{L} - 1)", "L levels, each "
             "made by summing 2 x 2 pixels of the one below, each correcting what the one "
             "above left"),
    Equation("ZNCC", r"\rho = \frac{\sum (\mathcal T - \bar{\mathcal T})(\mathcal W - "
             r"\bar{\mathcal W})}{\|\mathcal T - \bar{\mathcal T}\|\,\|\mathcal W - \bar{"
             r"\mathcal W}\|},\qquad \tfrac1n \textstyle\sum (\hat{\mathcal T} - \hat{"
             r"\mathcal W})^2 = 2 (1 - \rho)", "the windows standardised (zero mean, unit "
             "variance): blind to I' = a I + b; minimising their SSD maximises ρ"),
)  # fmt: skip


# --- the steps' conditions (on the frames since the settings last changed) ----------------
def recent(loop) -> list[dict]:
    """The recorded frames since the parameters last changed; none on a video (the steps
    judge errors against the truth, which only the rendered scene has)."""
    if loop.state["tracking"].video:
        return []
    since = loop.state["tracking"].since
    return [f for f in loop.state["history"] if f["k"] > since]


def _held(rows: list[dict], frames: int, bound_px: float) -> bool:
    """The last ``frames`` frames were tracked (none lost) within ``bound_px`` of the truth."""
    last = rows[-frames:]
    return (len(last) >= frames and not any(f["lost"] for f in last)
            and max(f["error_px"] for f in last) < bound_px)  # fmt: skip


def _light_frames(p) -> int:
    return int(round(p["light_period_s"] / PERIOD))


def _subpixel_continuous(loop, p) -> bool:
    return p["search"] == Search.CONTINUOUS and p["speed"] >= 1.4 and _held(recent(loop), 30,
                                                                             0.05)  # fmt: skip


def _exact_to_the_integer(loop, p) -> bool:
    rows = recent(loop)
    whole = p["speed"] >= 1 and float(p["speed"]).is_integer()
    return (p["search"] == Search.DISCRETE and not p["subpixel"] and whole
            and _held(rows, 20, 1e-9))  # fmt: skip


def _subpixel_discrete(loop, p) -> bool:
    rows = recent(loop)
    fraction = not float(p["speed"]).is_integer()
    return (p["search"] == Search.DISCRETE and p["subpixel"] and fraction
            and _held(rows, 30, 0.1))  # fmt: skip


def _coarse_to_fine(loop, p) -> bool:
    rows = recent(loop)[-25:]
    full = (2 * p["range_px"] + 1) ** 2
    return (p["search"] == Search.DISCRETE and (p["levels"] > 1 or p["accept"] > 0)
            and _held(rows, 25, 0.1)
            and float(np.mean([f["evaluated"] for f in rows])) < 0.35 * full)  # fmt: skip


def _pyramid_holds(loop, p) -> bool:
    return (p["search"] == Search.CONTINUOUS and p["iterations"] == 1 and p["levels"] >= 3
            and p["speed"] >= 2.5 and _held(recent(loop), 40, 0.5))  # fmt: skip


def _light_biases(loop, p) -> bool:
    rows = recent(loop)
    tracked = [f["error_px"] for f in rows if not f["lost"]]
    return (p["normalise"] == Normalise.NONE and abs(p["brightness"]) >= 15
            and len(tracked) >= 10 and max(tracked) > 0.15)  # fmt: skip


def _normalised_unbiased(loop, p) -> bool:
    return (p["normalise"] == Normalise.ZNCC and (p["brightness"] != 0 or p["contrast"] != 1)
            and _held(recent(loop), _light_frames(p), 0.05))  # fmt: skip


def _robust_holds(loop, p) -> bool:
    """Tukey's weights hold a window a quarter or more covered: 30 frames within 0.1 px, and
    the fraction of its pixels rejected within 0.1 of the fraction covered."""
    rows = recent(loop)[-30:]
    return (p["robust"] == Robust.TUKEY and p["search"] == Search.CONTINUOUS
            and p["cover_fraction"] >= 0.25 and _held(rows, 30, 0.1)
            and abs(float(np.mean([f["rejected"] for f in rows])) - p["cover_fraction"]) < 0.1
            )  # fmt: skip


def _affine_holds(loop, p) -> bool:
    return (p["model"] == Model.AFFINE and p["motion"] == Motion.TURN
            and _held(recent(loop), 50, 0.05))  # fmt: skip


STEPS = (
    Step(
        "Continuous SSD: (64) finds a fraction of a pixel",
        "The orange window follows a patch of texture; the green one is where the patch "
        "truly is (the images are rendered with exactly known motion). Each image, the "
        "tracker compares the window with the **template** (the first image's window): "
        "expanding the window to first order (62) makes the SSD (61) a quadratic in the "
        "displacement d, whose minimum solves the 2 x 2 system (64). One solve is right "
        "only for a fraction of a pixel, so it is repeated (Gauss-Newton) until the update "
        "is below 0.01 px. Inverse composition takes the gradients from the template, so "
        "the matrix of (64) and its inverse are computed once.",
        "Set speed = 1.5 px/frame: the error against the truth stays under 0.05 px.",
        _subpixel_continuous,
        setup={},
        tries={"speed": 1.5},
    ),
    Step(
        "Discrete search over D: exact to the integer",
        "(61) can also be minimised by trying every displacement of a set D: here "
        "D = [-range, range]², 289 candidates for range 8. The true minimum in D is "
        "guaranteed; nothing finer than D is.",
        "Set search = discrete, subpixel off and speed = 2 (whole pixels a frame): the "
        "error is exactly 0 px, frame after frame.",
        _exact_to_the_integer,
        setup={},
        tries={"search": "discrete", "subpixel": False, "speed": 2.0},
    ),
    Step(
        "Sub-pixel by interpolating the scores",
        'At a fractional motion the best candidate is up to half a pixel off. "The location '
        "can be refined to sub-pixel accuracy by interpolation of the SSD values about the "
        'minimum": a quadratic through the 3 x 3 scores about it.',
        "Set subpixel on and speed = 1.3: the error stays under 0.1 px (typically a few "
        "hundredths).",
        _subpixel_discrete,
        setup={"search": "discrete", "subpixel": False},
        tries={"subpixel": True, "speed": 1.3},
    ),
    Step(
        "Coarse to fine, most likely first",
        "A complete search costs (2 range + 1)² windows. The tutorial's two savings: search "
        '"starting at low resolution" (the pyramid: at 3 levels the top searches ±2 '
        "pixels, each finer level ±1 about twice the answer above), and order the "
        'candidates "from most to least likely" (outwards from the prediction) and stop '
        "at an acceptably low score. The plot of work per frame shows the candidates scored.",
        "Set levels = 3 and accept = 0.35: the candidates scored drop from 289 to a few "
        "dozen, and the error stays under 0.1 px.",
        _coarse_to_fine,
        setup={"search": "discrete"},
        tries={"levels": 3, "accept": 0.35},
    ),
    Step(
        "One solve of (64) per image; the pyramid extends it",
        "With iterations = 1 the tracker does what the tutorial describes: one solve of "
        '(64) per image, c+ = c- + d, "a proportional control algorithm". It holds about '
        "one pixel of motion: at 2.5 px a frame the window is lost again and again (the "
        'lesson puts it back on the truth). "Reducing the resolution by a factor of two '
        'by summing groups of four neighboring pixels doubles the maximum displacement": '
        "with L levels, one solve at each, about 2^L - 1 times as much.",
        "Set levels = 3: the window holds at 2.5 px a frame (within half a pixel).",
        _pyramid_holds,
        setup={"iterations": 1, "speed": 2.5},
        tries={"levels": 3},
    ),
    Step(
        "A change of light biases plain SSD",
        'SSD "relies on an exact match of the gray values". The light changes the image to '
        "I' = a I + b, from none at the first image (the template's) to its peak at half "
        "the light's period, and back.",
        "Set brightness = 20: as the light rises the error grows to tenths of a pixel, "
        "though nothing moved differently (see the error plot). The readout gives what a "
        "first-order analysis predicts: -b [Σ g gᵀ]⁻¹ Σ g, the window's gradients summed.",
        _light_biases,
        setup={},
        tries={"brightness": 20.0},
    ),
    Step(
        "Normalised, the bias vanishes",
        '"It is common to normalize the images to have zero mean and consistent '
        'variance": standardised windows are blind to a and b, and minimising their SSD '
        "maximises their correlation (ZNCC). Mean removal alone takes out b, not a.",
        "Set normalise = zncc: through a whole period of the light the error stays under "
        "0.05 px, as in steady light.",
        _normalised_unbiased,
        setup={"brightness": 20.0, "contrast": 1.3},
        tries={"normalise": "zncc"},
    ),
    Step(
        "An affine warp",
        '"It is easy to incorporate other window parameters such as rotation and scaling": '
        "the warp c + A x has 6 parameters, and (64) becomes a 6 x 6 system. Here the "
        "texture turns by up to 12° and breathes by 8 %: a translation cannot follow it "
        "(its error grows to tenths of a pixel, its residual with it).",
        "Set model = affine: the window turns and breathes with the texture, within 0.05 px.",
        _affine_holds,
        setup={"motion": "turn"},
        tries={"model": "affine"},
    ),
    Step(
        "A patch partly covered: robust weights",
        "Here a flat dark patch covers 30 % of the window (its left side). Plain SSD sums "
        "the squared differences over every pixel, and the covered ones differ by about 90 "
        "grey levels: the residual is far above max_residual and the window is lost at "
        "every frame (without that test it is pulled off by up to 0.6 px). An "
        "M-estimator minimises Σ ρ(r/s) instead, by iteratively reweighted least squares "
        "inside the Gauss-Newton of (64): each iteration takes the scale s = 1.4826 × the "
        "median |r| (re-estimated as the fit converges), gives each pixel the weight "
        "w = ψ(r/s)/(r/s) and solves [Σ w g gᵀ] d = Σ w h g. With inverse composition only "
        "the weights change: the gradients are still the template's. Tukey's biweight "
        "gives 0 to a residual beyond 4.685 s, so the covered pixels are rejected, not "
        "averaged in. The median breaks down at half the window: past 50 % covered, no "
        "weights can tell which pixels are the texture's.",
        "Set robust = tukey: the window holds within a few hundredths of a pixel of the "
        "truth, and the readout says about 31 % of its pixels are rejected: the covered ones "
        "and a mixed column at the patch's edge (the weights panel shows them black). Try "
        "cover_at = stripe, or cover_fraction = 0.55.",
        _robust_holds,
        setup={"cover_fraction": 0.3},
        tries={"robust": "tukey"},
    ),
)

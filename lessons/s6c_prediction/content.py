"""Lesson 6c's content: its parameters, the equations and the guided steps."""

from __future__ import annotations

from app.course.frame_feed import IMAGES_PARAM
from app.course.lesson import Equation, Param, Step
from app.imaging.moving_dots import Motion
from app.tracking.predict import kalata_gains
from lessons.s6c_prediction.scene import PERIOD, RADIUS_PX, Prediction

ID = "6c-prediction"

_MOTION = "the target"
_TRACKER = "the tracker"
_FILTER = "filter tuning"
_OCCLUSION = "occlusion"
PARAMS = (
    Param.choice("motion", Motion.CONSTANT, help="constant: cruise at the speed, turning "
                 "round at the ends; sinusoid; accelerating: constant acceleration, reversing",
                 live=False, group=_MOTION),
    Param.float("speed_px", 8.0, low=1.0, high=60.0, step=0.5, unit="px/frame",
                help="the dots' peak speed, in pixels per frame (T = 40 ms)", live=False,
                group=_MOTION),
    Param.int("window_px", 31, low=11, high=101, step=2, unit="px",
              help="side of each dot's square search window, centred on its prediction",
              group=_TRACKER),
    Param.choice("predictor", Prediction.NONE, help="where the windows go: the last position, "
                 "the commanded motion f + τ J u, or a tracking filter", live=False,
                 group=_TRACKER),
    Param.float("noise", 0.0, low=0.0, high=40.0, step=1.0, unit="grey levels",
                help="std of the Gaussian noise on the image (dots 200 grey levels darker)",
                group=_TRACKER),
    Param.float("jitter_px", 0.0, low=0.0, high=3.0, step=0.05, unit="px",
                help="std of Gaussian noise added to every measured centroid (a poorer "
                "feature): what the filters must smooth", group=_TRACKER),
    Param.float("alpha", 0.6, low=0.01, high=1.99, step=0.01, help="α: the share of the "
                "innovation added to the position", live=False, group=_FILTER),
    Param.float("beta", 0.3, low=0.01, high=2.0, step=0.01, help="β: the share of the "
                "innovation, over T, added to the velocity (stable: β < 4 − 2α)", live=False,
                group=_FILTER),
    Param.float("gamma", 0.05, low=0.001, high=1.0, step=0.001, help="γ (alpha-beta-gamma): "
                "2γ/T² of the innovation goes to the acceleration", live=False, group=_FILTER),
    Param.float("kalman_index", 0.5, low=0.01, high=20.0, step=0.01,
                help="the Kalman filter's tracking index λ = σ_a T² / σ_n (acceleration noise "
                "over measurement noise)", live=False, group=_FILTER),
    Param.bool("occluder", False, help="a light card passes in front of the dots every 4 s "
               "(first at 1.4 s)", group=_OCCLUSION),
    Param.int("occlusion_frames", 5, low=1, high=40, unit="frames",
              help="how long the card covers the dots", group=_OCCLUSION),
    Param.int("max_coast", 8, low=0, high=30, unit="frames", help="the observer predicts "
              "an unseen dot for at most this many frames, then gives up", group=_OCCLUSION),
    Param.int("seed", 0, low=0, high=2**31 - 1, step=1, help="seed of the noise", live=False),
    IMAGES_PARAM,
)  # fmt: skip

EQUATIONS = (
    Equation("VI-C", r"f_{t+\tau} = f_{t} + \tau\, J_{v}\, u_{t}",
             "the commanded-motion prediction (no target motion); for an eye-in-hand camera "
             "J_v is (47) negated, here -λ/Z for a card at depth Z"),
    Equation("VI-C, window", r"\| f_{t+\tau} - \hat f_{t+\tau} \| + r < \frac{w - 1}{2}",
             "the dot (radius r) must lie inside the window of side w centred on the "
             "prediction: with none, the prediction is f_t and the miss is the motion v τ"),
    Equation("α-β", r"\hat x^{-} = \hat x + T \hat v,\quad r = z - \hat x^{-},\quad "
             r"\hat x^{+} = \hat x^{-} + \alpha r,\quad \hat v^{+} = \hat v + \frac{\beta}{T}"
             r" r", "the alpha-beta tracking filter; stable iff 0 < α < 2, 0 < β < 4 − 2α"),
    Equation("α-β lag", r"r_{ss} = \frac{a T^{2}}{\beta},\quad z - \hat x^{+} = (1 - \alpha)"
             r"\frac{a T^{2}}{\beta},\quad v - \hat v = a T \left(\frac{\alpha}{\beta} - "
             r"\frac{1}{2}\right)", "the steady lags behind a constant acceleration a (zero "
             "on a ramp): the velocity estimate grows by a T per frame only through β r / T"),
    Equation("α-β noise", r"\frac{\sigma_{v}^{2}}{\sigma_{n}^{2}} = \frac{2 \beta^{2} / T^{2}}"
             r"{\alpha (4 - 2\alpha - \beta)}", "the velocity estimate's steady noise under "
             "white measurement noise σ_n (Benedict and Bordner)"),
    Equation("Kalman", r"\lambda = \frac{\sigma_{a} T^{2}}{\sigma_{n}},\quad \alpha = "
             r"-\frac{\lambda^{2} + 8\lambda - (\lambda + 4)\sqrt{\lambda^{2} + 8\lambda}}{8},"
             r"\quad \beta = \frac{\lambda^{2} + 4\lambda - \lambda\sqrt{\lambda^{2} + "
             r"8\lambda}}{4}", "the steady Kalman filter of the constant-velocity model is "
             "an alpha-beta filter with these gains (Kalata's tracking index)"),
)  # fmt: skip


# --- the steps' conditions (on the running loop's statistics) --------------------------------
# The steps teach on the rendered scene, whose truth they read: on the server's video
# (images = video) no step's condition holds.
def _stats(loop):
    return loop.state["stats"]


def _video(loop) -> bool:
    return loop.state.get("feed") is not None


def _cycle_done(loop) -> bool:
    """The run has gone through one whole cycle of the motion (there and back)."""
    return loop.t >= loop.state["tracking"].scene.trajectory.period_s


def _lost_without_prediction(loop, p) -> bool:
    return (
        not _video(loop)
        and p["predictor"] == Prediction.NONE
        and _stats(loop).first_loss is not None
    )


def _held_with(predictor: Prediction, speed: float, window: int | None = None):
    def held(loop, p) -> bool:
        return (
            not _video(loop)
            and p["predictor"] == predictor
            and p["speed_px"] >= speed
            and (window is None or p["window_px"] >= window)
            and _cycle_done(loop)
            and _stats(loop).held
        )

    return held


def _velocity_learnt(loop, p) -> bool:
    s = _stats(loop)
    return (
        _held_with(Prediction.ALPHA_BETA, 12.0)(loop, p)
        and len(s.cruise_velocity_px) > 0
        and min(s.cruise_velocity_px) < 0.05
    )


LAG_TOLERANCE = 0.03  # the measured steady lag agrees with a T^2 / beta within 3 %


def lag_agrees(loop, p) -> bool:
    """The alpha-beta filter's measured steady lag is a T^2 / beta within 3 %."""
    if _video(loop) or p["predictor"] != Prediction.ALPHA_BETA:
        return False
    a, lag, _, n = _stats(loop).steady_lag()
    if n < 10:
        return False
    want = a * PERIOD**2 / p["beta"]
    return abs(lag - want) <= LAG_TOLERANCE * want


def _kalman_gains_are_kalatas(loop, p) -> bool:
    """The Kalman filter's gains have converged to Kalata's alpha(lambda), beta(lambda)."""
    if _video(loop) or p["predictor"] != Prediction.KALMAN or p["kalman_index"] > 0.2:
        return False
    obs = loop.state["tracking"].observers[0]
    K = getattr(obs.predictor, "gain", None)
    if K is None or loop.k < 30:
        return False
    a, b = kalata_gains(p["kalman_index"])
    return abs(K[0, 0] - a) < 1e-3 and abs(K[0, 1] * PERIOD - b) < 1e-3


def _coasted_through(loop, p) -> bool:
    s = _stats(loop)
    return not _video(loop) and p["occluder"] and s.reacquired > 0 and s.gave_up == 0


def _gave_up(loop, p) -> bool:
    return (
        not _video(loop)
        and p["occluder"]
        and p["occlusion_frames"] > p["max_coast"]
        and _stats(loop).gave_up > 0
    )


_SLACK = f"(w − 1)/2 − r = 15 − {RADIUS_PX:g}"
STEPS = (
    Step(
        "The window must hold the motion",
        "Three dots on a card shuttle across the image; each is found by threshold and "
        "moments in a square **search window** (blue). With **no prediction** the window "
        "is centred where the dot was in the last frame, so the dot must not move farther "
        f"in one frame than the window allows: v τ + r < (w − 1)/2. With w = 31 px and "
        f"r = {RADIUS_PX:g} px that is about {_SLACK} ≈ 10 px per frame. "
        "The error plot shows the miss (prediction − truth) against that margin.",
        "Press Play at 6 px/frame: the dots are held. Now set speed_px = 12 and play: as "
        "the card speeds up, a dot leaves its window and is lost.",
        _lost_without_prediction,
        setup={"predictor": "none", "speed_px": 6.0},
        tries={"speed_px": 12.0},
    ),
    Step(
        "A bigger window holds more, at a price",
        '"As feature velocity increases the search window must be enlarged which adversely '
        "affects computation time\" (VI-C): the work grows with the window's area.",
        "Set window_px = 41 and play a whole cycle (there and back): at 12 px/frame the dots "
        "are held, with 1.75 times the pixels of the 31 px window.",
        _held_with(Prediction.NONE, 12.0, 41),
        setup={"predictor": "none", "speed_px": 12.0},
        tries={"window_px": 41},
    ),
    Step(
        "Predict from the commanded motion: f + τ J u",
        "The card's image moves as a camera translating over it with u would see it: "
        "static points move with −u, so f_dot = J_v u with J_v = −λ/Z (eq 47 negated: "
        "the eye-in-hand sign). The window for the next frame is put at f_t + τ J_v u_t: "
        "the motion is known before the image is taken.",
        "Keep w = 31 and 12 px/frame, set predictor = commanded and play a cycle: the "
        "windows move with the dots and hold them; the miss is only a τ²/2 in the turns.",
        _held_with(Prediction.COMMANDED, 12.0),
        setup={"predictor": "none", "speed_px": 12.0},
        tries={"predictor": "commanded"},
    ),
    Step(
        "Alpha-beta: learn the velocity from the images",
        "Without the command, a tracking filter learns the motion from the measurements: "
        "x⁻ = x + T v, r = z − x⁻, x⁺ = x⁻ + α r, v⁺ = v + (β/T) r. On a constant velocity "
        "its steady lag is zero, so the window follows a fast dot as if it stood still.",
        "Set predictor = alpha-beta (α = 0.6, β = 0.3) at 12 px/frame and play a cycle: held, "
        "and in the cruise the estimated velocity meets the true one (velocity plot).",
        _velocity_learnt,
        setup={"predictor": "none", "speed_px": 12.0},
        tries={"predictor": "alpha-beta"},
    ),
    Step(
        "Under acceleration the filter lags by a T²/β",
        "With a constant acceleration a the velocity estimate must grow by a T per frame, "
        "and only β r / T makes it grow: the innovation settles at r = a T²/β (at the "
        "predict instant; (1 − α) a T²/β after the update). Here a = v²/L = 400 px/s².",
        "Set beta = 0.15 and play: the readout's measured lag comes to a T²/β = 4.27 px "
        "(twice the 2.13 px of β = 0.3) within 3 %.",
        lag_agrees,
        setup={"motion": "accelerating", "predictor": "alpha-beta", "speed_px": 16.0},
        tries={"beta": 0.15},
    ),
    Step(
        "Kalman: the tracking index",
        "A Kalman filter of the constant-velocity model with white acceleration noise σ_a and "
        "measurement noise σ_n converges to an alpha-beta filter whose gains depend only on "
        "λ = σ_a T²/σ_n (Kalata). Small λ trusts the model: smooth, but slow in the turns.",
        "Set kalman_index = 0.1 and play: the readout's Kalman gains reach Kalata's "
        "α = 0.36 and β = 0.08.",
        _kalman_gains_are_kalatas,
        setup={"predictor": "kalman", "speed_px": 8.0},
        tries={"kalman_index": 0.1},
    ),
    Step(
        "Occlusion: coast on the prediction",
        "VI-D's observer notes the disappearance of a feature and keeps predicting it from "
        "its observed motion: the window moves on with the prediction, and the dot is "
        "found again when the card has passed.",
        "Set occluder on and play: at 1.4 s the dots vanish for 5 frames, the windows coast "
        "(dashed), and the dots are re-acquired where the prediction put them.",
        _coasted_through,
        setup={"predictor": "alpha-beta", "speed_px": 8.0},
        tries={"occluder": True},
    ),
    Step(
        "A long occlusion: give up",
        "An extrapolation is trusted only so long: after max_coast frames without a "
        "measurement the observer gives up, says so, and holds the window where it last "
        "predicted the dot.",
        "Set occlusion_frames = 20 (more than max_coast = 8) and play: the observers give up "
        "(see the events), and re-acquire the dots when the card brings them back.",
        _gave_up,
        setup={"predictor": "alpha-beta", "speed_px": 8.0, "occluder": True},
        tries={"occlusion_frames": 20},
    ),
)

"""Lesson 6d's declarations: parameters, equations, guided steps (tutorial VI-D)."""

from __future__ import annotations

import numpy as np

from app.course.frame_feed import IMAGES_PARAM
from app.course.lesson import Equation, Param, Step
from app.tracking.opening_methods import Method

ID = "6d-choosing-a-tracker"

PARAMS = (
    Param.float("light_swing", 0.0, low=0.0, high=1.0, step=0.05, unit="fraction",
                help="the ambient light I' = a(t) I + b(t): 0 steady, 1 the gain a swings "
                "0.4-1.6 every 4 s"),
    Param.float("clutter", 0.0, low=0.0, high=0.8, step=0.05, unit="fraction",
                help="a textured surround sliding past the opening: the texture's contrast "
                "(0: a plain surround)"),
    Param.float("contrast", 0.85, low=0.05, high=1.0, step=0.01, unit="fraction",
                help="how much darker the opening is than its surround"),
    Param.float("noise", 0.0, low=0.0, high=20.0, step=0.5, unit="grey levels",
                help="std of the sensor noise"),
    Param.float("speed", 1.0, low=0.0, high=3.0, step=0.1, unit="factor",
                help="how fast the opening moves in the image"),
    Param.float("occluder_speed_px_s", 0.0, low=0.0, high=300.0, step=10.0, unit="px/s",
                help="a dark bar crossing the image from the left at this speed (0: none; "
                "Reset to send it again)"),
    Param.int("coast_samples", 0, low=0, high=60, unit="frames",
              help="method 1's observer: frames it predicts the opening (alpha-beta) while it "
              "cannot measure it (0: no observer)"),
    Param.float("selection_offset_px", 7.8, low=0.0, high=20.0, step=0.2, unit="px",
                help="method 3: how far off the opening's centre the student's box was drawn "
                "in the first image", live=False),
    Param.int("seed", 0, low=0, high=2**31 - 1, help="seed of the sensor noise", live=False),
    IMAGES_PARAM,
)  # fmt: skip

EQUATIONS = (
    Equation("VI-D.1", r"\bar x = \frac{m_{10}}{m_{00}},\quad \bar y = \frac{m_{01}}{m_{00}},"
             r"\quad a = 2\sqrt{\lambda_1(\mu / m_{00})}",
             "threshold, then first and second central moments of the dark region"),
    Equation("61", r"O(d) = \sum_{x} f\big(W(x; c, t) - W(x; c + d, t + \tau)\big)\, w(x)",
             "methods 2 and 3 minimise it; 2 over an affine warp after removing a I + b"),
    Equation("60", r"W(x; c, \theta) = I(c + R(\theta)\,x)",
             "method 4: short edge windows across the boundary, normal to the ellipse"),
    Equation("VI-D.4", r"a x^2 + b xy + c y^2 + d x + e y + f = 0,\quad 4ac - b^2 = 1",
             "the ellipse through the edge points (direct least squares)"),
)  # fmt: skip


def _run(loop):
    return loop.state["run"]


def _error(loop, method: Method) -> float:
    e = _run(loop).errors[method]
    return e[-1] if e else np.nan


def _lost(loop, method: Method) -> bool:
    return method in _run(loop).lost


def _held_within(loop, method: Method, px: float) -> bool:
    e = np.array(_run(loop).errors[method], float)
    return e.size > 0 and bool(np.all(np.isfinite(e))) and float(e.max()) < px


MOMENTS, NORMALISED, FIRST, EDGES = Method

STEPS = (
    Step(
        "One opening, four trackers",
        "The camera watches a circular opening: its image is an ellipse that moves, turns and "
        "changes shape. VI-D lists four ways to track it, and all four run here on the same "
        "frames, each drawn in its colour; the white cross is the true centre. With steady "
        "light and a plain surround, 1 (moments), 2 (normalised SSD, affine) and 4 (edges + "
        "ellipse) find the centre to a few hundredths of a pixel (the magnified panel).",
        "Press play and watch the table: errors of methods 1, 2 and 4 stay below 0.1 px.",
        lambda loop, p: (
            _run(loop).k >= 50
            and all(_held_within(loop, m, 0.1) for m in (MOMENTS, NORMALISED, EDGES))
        ),
        setup={},
        tries={},
    ),
    Step(
        "Correlation is not the centre",
        "Method 3 matches the box the student drew in the first image, as it was. It follows "
        "that patch, so its answer is the box's centre, off the opening's by as much as the "
        "box was: 'this calculation does not compute the center of the opening, only its "
        "correlation with the starting image'. And as the ellipse turns and shrinks, the "
        "patch stops matching: its residual grows until it gives up.",
        "Set selection_offset_px = 3 and play: its error is about 3 px from the start.",
        lambda loop, p: (
            _run(loop).k >= 20
            and abs(np.nanmean(_run(loop).errors[FIRST][:20]) - p["selection_offset_px"]) < 0.5
            and p["selection_offset_px"] != 7.8
        ),
        setup={},
        tries={"selection_offset_px": 3.0},
    ),
    Step(
        "The light changes",
        "Now the ambient light swings: every grey level becomes a(t) I + b(t). Raw SSD (3) "
        "compares grey levels with the first image, and loses the opening within a fraction "
        "of a second. Normalised SSD (2) removes a and b from both windows; the moments (1) "
        "cut the window halfway between its darkest and brightest levels; the edges (4) "
        "look for the steepest change: all three stay accurate.",
        "Set light_swing = 1 and play.",
        lambda loop, p: (
            p["light_swing"] >= 0.5
            and _run(loop).k >= 60
            and _lost(loop, FIRST)
            and all(_held_within(loop, m, 0.1) for m in (MOMENTS, NORMALISED, EDGES))
        ),
        setup={},
        tries={"light_swing": 1.0},
    ),
    Step(
        "The background changes",
        "Now the surround is a texture sliding past the opening. The moments (1) threshold "
        "the window: dark patches of the surround join the opening's region, and the method "
        "mistracks or loses it. Normalised SSD (2) keeps the opening but its template holds "
        "background pixels that no longer match, so its error grows tenfold. The edges (4) "
        "only look across the boundary, and the robust ellipse fit drops the sites a texture "
        "edge pulls away: 'edge-based methods are clearly faster and more robust'.",
        "Set clutter = 0.5 and play.",
        lambda loop, p: (
            p["clutter"] >= 0.3
            and _run(loop).k >= 60
            and (_lost(loop, MOMENTS) or _error(loop, MOMENTS) > 2.0)
            and _held_within(loop, EDGES, 0.25)
        ),
        setup={},
        tries={"clutter": 0.5},
    ),
    Step(
        "A faint, noisy opening",
        "With little contrast and sensor noise, every method is noisier: the moments and the "
        "edges average fewer grey levels of signal over the same noise, the SSD compares "
        "noisy windows. None is free: each measures with the contrast it is given.",
        "Set contrast = 0.12 and noise = 4 and play: the errors rise from hundredths to "
        "tenths of a pixel.",
        lambda loop, p: (
            p["contrast"] <= 0.2
            and p["noise"] >= 3
            and _run(loop).k >= 60
            and np.nanmax(_run(loop).errors[EDGES]) > 0.05
        ),
        setup={},
        tries={"contrast": 0.12, "noise": 4.0},
    ),
    Step(
        "Occlusion, and an observer",
        "A dark bar crosses the image. When it reaches the opening, the dark region joins "
        "the bar and method 1 has nothing it can measure: it loses the opening. VI-D's answer "
        "is an observer that notes the disappearance and keeps predicting the feature from "
        "its observed motion (an alpha-beta filter, VI-C): the window moves on with the "
        "prediction until the opening comes out from under the bar. The other three have no "
        "observer here, and the bar takes them all (the edges are pulled by its edge first).",
        "Set occluder_speed_px_s = 120 and coast_samples = 25 and play: method 1 shows "
        "'(predicted)' while the bar covers the opening, then measures again, and its error "
        "returns to hundredths of a pixel. (Lesson 5d's last steps do the same inside the "
        "servo loop: the observer keeps the servo converging.)",
        lambda loop, p: (
            p["coast_samples"] > 0
            and p["occluder_speed_px_s"] > 0
            and _run(loop).reacquired > 0
            and not _lost(loop, MOMENTS)
            and _error(loop, MOMENTS) < 0.1
        ),
        setup={},
        tries={"occluder_speed_px_s": 120.0, "coast_samples": 25},
    ),
)

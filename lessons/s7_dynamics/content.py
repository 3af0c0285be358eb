"""Lesson 7-dynamics' declarations: parameters, equations, guided steps (tutorial VII)."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Equation, Step
from app.course.runs.dynamics import PARAMS, Plant, latency_budget, loop_model

__all__ = ["EQUATIONS", "ID", "PARAMS", "STEPS"]

ID = "7-dynamics"

EQUATIONS = (
    Equation("55", r"u = K\,J^{+}(r)\,e(f)", "the proportional law, near its goal one scalar "
             "mode per controlled direction"),
    Equation("VII", r"e_{k+1} = e_k - K T\, e_{k-d}", "sampled at T with d samples of latency "
             "(the command acts on an old image)"),
    Equation("VII", r"p(z) = z^{d+1} - z^{d} + K T", "the characteristic polynomial: stable "
             "iff every root is inside |z| = 1"),
    Equation("VII", r"(K T)^{*} = 2 \sin\frac{\pi}{2(2d+1)}", "the largest stable gain: 2, 1, "
             "0.618, 0.445 for d = 0, 1, 2, 3"),
    Equation("VII", r"(K T)_{\mathrm{fast}} = \frac{d^{d}}{(d+1)^{d+1}}", "the fastest gain: "
             "a double pole at d / (d + 1), the smallest spectral radius"),
    Equation("VII", r"p(z) = z^{d+2} - z^{d+1} + K T (1 - f) z + K T f", "a fractional delay "
             "D = d + f (the latency line holds the older command for f T)"),
)  # fmt: skip


def _errors(loop) -> np.ndarray:
    column = "error" if "error" in loop.recorder.rows else "error_norm"
    return np.asarray(loop.recorder.rows[column], dtype=float)


def _oscillates(loop, p) -> bool:
    """Step 1: K T > 1 puts the pole 1 - K T below 0: point 1's error changes sign each
    sample (at least 5 times in the run)."""
    if p["gain"] * p["period"] <= 1.0:
        return False
    f = np.asarray(loop.recorder.rows["features_px"], dtype=float)
    if len(f) < 8:
        return False
    controller = loop.task.controller if hasattr(loop, "task") else loop.controller
    e1 = controller.desired_px.reshape(-1)[0] - f[:, 0]
    e1 = e1[np.abs(e1) > 1e-9]
    return int(np.sum(np.diff(np.sign(e1)) != 0)) >= 5


def _grows(loop, p) -> bool:
    """Step 2: with two samples of delay the bound is 0.618 / T; above it the error grows."""
    model = loop_model(p)
    e = _errors(loop)
    return model.whole >= 2 and not model.stable and e.size >= 60 and e[-1] > 2.0 * e[0]


def _fastest(loop, p) -> bool:
    """Step 3: at the fastest gain (within 2 %) the error falls by 1e4 within 60 samples."""
    model = loop_model(p)
    e = _errors(loop)
    near = abs(model.gain_per_sample / model.fastest_per_sample - 1.0) < 0.02
    return model.whole >= 1 and near and e.size >= 60 and e[59] < 1e-4 * e[0]


def _fraction(loop, p) -> bool:
    """Step 4: a quarter sample of delay, K T = 3 (above no delay's 2) and the run decays."""
    model = loop_model(p)
    e = _errors(loop)
    frac = model.whole == 0 and model.fraction > 0
    return frac and model.gain_per_sample > 2.0 and e.size >= 60 and e[-1] < 1e-2 * e[0]


def _joint(loop, p) -> bool:
    """Step 5: with the joint servo, K T above 2 (the ideal device's bound) and it decays."""
    e = _errors(loop)
    joint = p["plant"] == Plant.JOINT_SERVO and latency_budget(p)[1] == 0.0
    return joint and p["gain"] * p["period"] > 2.0 and e.size >= 40 and e[-1] < 0.1 * e[0]


STEPS = (
    Step(
        "Raise the gain until it oscillates",
        "With no latency, e_{k+1} = (1 - K T) e_k: one pole at z = 1 - K T. At K = 5 1/s "
        "(K T = 0.2) it sits at 0.8 and the error falls by 0.8 a sample. Past K T = 1 the "
        "pole crosses 0 into negative z: the error overshoots and changes sign every sample; "
        "past K T = 2 (K = 50 1/s at 40 ms) the pole leaves the circle at z = -1.",
        "Set gain = 40 (K T = 1.6, the pole at -0.6) and play: point 1's signed error flips "
        "sign each sample while its norm still falls.",
        _oscillates,
        setup={},
        tries={"gain": 40.0},
    ),
    Step(
        "Two samples of delay",
        "transport_ms = 80 is two frames at 40 ms: D = 2, p(z) = z^3 - z^2 + K T. The bound "
        "falls from 2/T to 2 sin(π/10)/T = 0.618/T = 15.45 1/s; the poles cross the circle "
        "at angle ±π/5, so the error rings with a period of 10 samples.",
        "Set gain = 16 (K T = 0.64, ρ = 1.010) and play: the error grows, ringing.",
        _grows,
        setup={"transport_ms": 80.0},
        tries={"gain": 16.0},
    ),
    Step(
        "The fastest gain",
        "Raising the gain is not always faster. For d = 2 the smallest spectral radius is at "
        "K T = 2^2 / 3^3 = 0.148 (K = 3.70 1/s): a double pole at z = 2/3, ρ = 0.667. At K = 5 "
        "(K T = 0.2) ρ is already 0.725: the complex pair moves out towards the circle.",
        "Set gain = 3.70 and play: the error falls by 10^4 within 60 samples (ρ = 0.679: the "
        "minimum is a sharp V, and 3.70 is 0.1 % off 3.7037).",
        _fastest,
        setup={"transport_ms": 80.0},
        tries={"gain": 3.7},
    ),
    Step(
        "A fraction of a sample",
        "computation_ms = 10 is a quarter frame: D = 0.25. The bound is not monotone in a "
        "fractional delay: below one sample it is min(1/f, 2/(1 - 2f)), 2 at f = 0, 4 at "
        "f = 1/4, 2 again at f = 1/2, 1 at f = 1. Holding the old command for f T averages two "
        "successive, opposite commands and weakens the flip at z = -1 (between the samples the "
        "camera swings widely; the sampled loop does not see it).",
        "Set gain = 75 (K T = 3, unstable without delay) and play: the error decays (ρ = 0.866).",
        _fraction,
        setup={"computation_ms": 10.0},
        tries={"gain": 75.0},
    ),
    Step(
        "The joint servo in the plant",
        "plant = joint servo puts lesson 3's PD joint loops (10 Hz, damping 0.7, at 1 kHz) "
        "between the command and the motion. Their lag moves the bound: with no delay from "
        "K T = 2 to 2.75 (+37 %), with one sample from 1 to 0.92 (-8 %). On a slower joint "
        "clock the bound falls: joint_period_ms = 20 gives 1.81.",
        "Set gain = 60 (K T = 2.4, past the ideal device's bound) and play: the error decays "
        "(the model's ρ = 0.927).",
        _joint,
        setup={"plant": Plant.JOINT_SERVO},
        tries={"gain": 60.0},
    ),
)

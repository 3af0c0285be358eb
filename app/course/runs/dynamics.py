"""Lesson 7-dynamics' runs: the servo loop as a discrete-time system (tutorial Section VII).

The loop is lesson 5d's four-point IBVS (eq 55, :mod:`app.course.runs.ibvs`) started near its
goal (:data:`app.sim.stability.NEAR_GOAL`: 1 mm and 0.1 deg away), where it is the linear loop
``e_{k+1} = e_k - K T e_{k-D}`` of :mod:`app.control.discrete_loop`; the camera moves on the
ideal device (:func:`ideal_ibvs`) or on lesson 3's Panda with its PD joint servo in the plant
(:func:`joint_ibvs`, :func:`app.sim.stability.joint_servo_ibvs_loop`). Both set the law's gain
``K = gain_T / T`` [1/s] and the latency ``delay_frames`` (whole or fractional) on the loop
itself: 5d's sliders stop at 10 1/s and whole samples.

The latency is a budget in milliseconds (:func:`latency_budget`): camera integration, pixel
transport, feature computation and the link to the robot add up to the delay the loop gets,
``D = (sum of the parts) / T`` samples, ``d = floor(D)`` whole and ``f = D - d`` a fraction.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.control.discrete_loop import (
    closed_loop_poles,
    fastest_gain,
    joint_servo_loop_matrix,
    joint_servo_stability_bound,
    spectral_radius,
    split_delay,
    stability_bound,
)
from app.core.choice import Choice
from app.course.lesson import Param, ParamError, resolve_params
from app.course.runs import ibvs
from app.sim.architectures import ArchitectureRun
from app.sim.servo_loop import ServoLoop
from app.sim.stability import NEAR_GOAL, joint_servo_ibvs_loop

__all__ = [
    "LATENCY_PARTS",
    "LoopModel",
    "Plant",
    "build",
    "configure",
    "ideal_ibvs",
    "joint_settings",
    "joint_ibvs",
    "latency_budget",
    "loop_model",
]

LATENCY_PARTS = ("integration_ms", "transport_ms", "computation_ms", "link_ms")
JOINT_DAMPING = 0.7  # zeta of lesson 3's PD joint servo
LONG_RUN = 20000  # [samples] the ideal builder's max_steps: runs end by their own length


class Plant(Choice):
    """What moves the camera between the command and the next image."""

    IDEAL = "ideal"  # the ideal Cartesian device: the held screw applied exactly
    JOINT_SERVO = "joint-servo", "joint servo (lesson 3)"  # the Panda's PD joint loops


def ideal_ibvs(
    gain_T: float,
    delay_frames: float,
    period: float = 0.04,
    start: str = NEAR_GOAL,
    max_steps: int = LONG_RUN,
) -> ServoLoop:
    """5d's run on the ideal device with the target at ``start`` (a pose in the camera frame;
    near the goal by default), ``K = gain_T / period`` [1/s] and ``delay_frames`` [samples]
    (fractional allowed) set on the loop, no convergence stop and a tolerance of 1e-6 px: the
    run goes on for ``max_steps`` samples unless it diverges."""
    params = resolve_params(ibvs.PARAMS, ibvs.LESSON_ID, {
        "robot": "ideal", "start": start, "max_steps": max_steps, "tolerance_px": 1e-6,
        "period": period,
    })  # fmt: skip
    loop = ibvs.build(params)
    loop.settings.stop_on_convergence = False
    loop.settings.delay_frames = delay_frames
    loop.controller.settings.gain = gain_T / period
    return loop


def joint_ibvs(
    gain_T: float,
    delay_frames: float,
    period: float = 0.04,
    joint_period: float = 1e-3,
    joint_bandwidth_hz: float = 10.0,
    start: str = NEAR_GOAL,
) -> ArchitectureRun:
    """Lesson 3's IBVS under dynamic look-and-move (the PD joint servo of
    ``joint_bandwidth_hz`` and damping 0.7 at ``joint_period`` [s] in the plant), as
    :func:`app.sim.stability.joint_servo_ibvs_loop` builds it. ``ParamError`` unless the
    camera period is a whole number of joint periods (the simulation keeps the two clocks in
    step)."""
    steps = period / joint_period
    if steps < 1 or abs(steps - round(steps)) > 1e-6:
        raise ParamError(f"period: {period * 1e3:g} ms is not a whole number of joint periods "
                         f"({joint_period * 1e3:g} ms)")  # fmt: skip
    return joint_servo_ibvs_loop(gain_T, delay_frames, period, joint_period, joint_bandwidth_hz,
                                 JOINT_DAMPING, start=start)  # fmt: skip


def latency_budget(params: Mapping[str, Any]) -> tuple[float, float]:
    """``(total_ms, delay_frames)``: the sum of the latency parts [ms] (integration, pixel
    transport, computation, link) and that sum over the camera period, in samples."""
    total_ms = float(sum(params[name] for name in LATENCY_PARTS))
    return total_ms, total_ms * 1e-3 / params["period"]


@dataclass(frozen=True)
class LoopModel:
    """What :mod:`app.control.discrete_loop` says of the loop the parameters make."""

    gain_per_sample: float  # K T
    delay_frames: float  # D = d + f
    whole: int  # d
    fraction: float  # f
    poles: np.ndarray  # the closed-loop poles (largest modulus first)
    radius: float  # their spectral radius
    bound_per_sample: float  # the ideal loop's largest stable K T for this D
    fastest_per_sample: float  # the ideal loop's fastest K T for this D
    joint_bound_per_sample: float  # with the joint servo: the model's bound (NaN: ideal)

    @property
    def stable(self) -> bool:
        return self.radius < 1.0


def joint_settings(params: Mapping[str, Any]) -> tuple[float, float, float]:
    """``(T, h, wn)``: the camera period [s], the joint period [s], the joints' wn [rad/s]."""
    return (params["period"], params["joint_period_ms"] * 1e-3,
            2.0 * math.pi * params["joint_bandwidth_hz"])  # fmt: skip


def loop_model(params: Mapping[str, Any]) -> LoopModel:
    """The model of the loop of ``params``: the ideal device's polynomial, or the joint-servo
    loop's matrix (:func:`~app.control.discrete_loop.joint_servo_loop_matrix`)."""
    _, delay = latency_budget(params)
    d, f = split_delay(delay)
    g = params["gain"] * params["period"]
    if params["plant"] == Plant.JOINT_SERVO:
        T, h, wn = joint_settings(params)
        M = joint_servo_loop_matrix(g, delay, T, h, wn, JOINT_DAMPING)
        poles = np.linalg.eigvals(M).astype(complex)
        poles = poles[np.argsort(-np.abs(poles), kind="stable")]
        joint_bound = joint_servo_stability_bound(delay, T, h, wn, JOINT_DAMPING)
        radius = float(np.abs(poles).max())
    else:
        poles = closed_loop_poles(g, delay)
        radius = spectral_radius(g, delay)
        joint_bound = float("nan")
    return LoopModel(g, delay, d, f, poles, radius, stability_bound(delay), fastest_gain(delay),
                     joint_bound)  # fmt: skip


PARAMS = (
    Param.float("gain", 5.0, low=0.0, high=200.0, step=0.05, unit="1/s",
                help="K in u = K J+ e (55); K T is the gain per sample"),
    Param.float("period", 0.04, low=0.01, high=0.1, step=0.001, unit="s",
                help="the camera's frame period T: 40 ms CCIR (25 Hz), 33 ms NTSC (30 Hz)"),
    Param.float("integration_ms", 0.0, low=0.0, high=100.0, step=1.0, unit="ms",
                help="latency part: the camera integrates light (the image is of its middle)",
                group="latency budget"),
    Param.float("transport_ms", 0.0, low=0.0, high=100.0, step=1.0, unit="ms",
                help="latency part: the pixels are read out and sent (a whole frame: T)",
                group="latency budget"),
    Param.float("computation_ms", 0.0, low=0.0, high=100.0, step=1.0, unit="ms",
                help="latency part: features and the control law are computed",
                group="latency budget"),
    Param.float("link_ms", 0.0, low=0.0, high=100.0, step=1.0, unit="ms",
                help="latency part: the command travels to the robot's controller",
                group="latency budget"),
    Param.choice("plant", Plant.IDEAL, live=False,
                 help="between the command and the motion: the ideal device, or lesson 3's "
                 "Panda with its PD joint servo (dynamic look-and-move)"),
    Param.float("joint_period_ms", 1.0, low=1.0, high=20.0, step=1.0, unit="ms", live=False,
                help="plant = joint servo: the joint loop's own period h (T must be a whole "
                "number of them)", group="joint servo"),
    Param.float("joint_bandwidth_hz", 10.0, low=1.0, high=50.0, step=0.5, unit="Hz",
                live=False, help="plant = joint servo: the closed joint loop's bandwidth "
                "(damping 0.7)", group="joint servo"),
    Param.pose("start", NEAR_GOAL, live=False,
               help="the target in the camera at the start: x,y,z [m], rx,ry,rz [deg] (near "
               "the goal 0,0,0.75,0,0,0 the loop is linear)"),
    Param.int("max_steps", 400, low=10, high=5000, unit="samples",
              help="samples the run goes on for (it does not stop when it converges)"),
)  # fmt: skip


LESSON_ID = "7-dynamics"  # the lesson that teaches these runs: every trace's meta names it


def build(params, draw: Callable[[Any], Any] | None = None) -> ServoLoop | ArchitectureRun:
    """The loop of ``params`` (the plant, the start), drawn by ``draw``, configured."""
    _, delay = latency_budget(params)
    g = params["gain"] * params["period"]
    if params["plant"] == Plant.JOINT_SERVO:
        T, h, _ = joint_settings(params)
        loop = joint_ibvs(g, delay, T, h, params["joint_bandwidth_hz"], params["start"])
    else:
        loop = ideal_ibvs(g, delay, params["period"], params["start"], params["max_steps"])
    loop.draw = draw
    loop.recorder.meta["lesson"] = LESSON_ID  # the trace is this lesson's, not 5d's or 3's
    configure(loop, params)
    return loop


def configure(loop: ServoLoop | ArchitectureRun, params) -> None:
    """The live parameters: the gain, the period, the latency budget, the run's length."""
    _, delay = latency_budget(params)
    if isinstance(loop, ArchitectureRun):
        T, h, _ = joint_settings(params)
        steps = T / h
        if abs(steps - round(steps)) > 1e-6:
            raise ParamError(f"period: {T * 1e3:g} ms is not a whole number of joint periods "
                             f"({h * 1e3:g} ms)")  # fmt: skip
        loop.settings.camera_steps = int(round(steps))
        loop.settings.gain = params["gain"]
        loop.settings.max_time_s = params["max_steps"] * T
    else:
        loop.controller.settings.gain = params["gain"]
        loop.controller.settings.period = params["period"]
        loop.settings.period = params["period"]
        loop.settings.max_steps = params["max_steps"]
    loop.settings.delay_frames = delay
    loop.recorder.meta["params"] = dict(params)

"""Lesson 6c's scene: three dots on a card that shuttles across the image, tracked by
threshold and moments in search windows centred on each dot's prediction (VI-C).

The card is a plane at depth ``Z`` facing the camera; its motion in the image is what a camera
translating parallel to it with the screw ``u_t = [T; 0]`` would see (static points move with
``-u``, so ``f_dot = J_v u`` with :func:`app.core.features.jacobian_camera_motion`). The
"commanded" predictor applies the tutorial's ``f_{t+tau} = f_t + tau J_v u_t`` with that u;
the filters learn the motion from the measurements alone.

One frame (:meth:`Tracking.step`): every dot's observer predicts where to search; the image of
time t is rendered; the dot tracker measures in windows centred on the predictions; each
observer takes its measurement (or coasts: VI-D's observer). Everything is recorded against
the truth, which the scene knows exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.core.camera import Intrinsics
from app.core.features import jacobian_camera_motion
from app.course.lesson import Choice
from app.imaging.moving_dots import DotsScene, Occluder, Rendering, trajectory
from app.tracking.blobs import DotSettings, DotTracker
from app.tracking.observer import Observer, TrackState
from app.tracking.predict import CommandedMotion, PredictorKind, make_predictor

PERIOD = 0.04  # T [s]: the 40 ms of CCIR video (tutorial VII)
INTRINSICS = Intrinsics()  # 640 x 480, lambda = 8 mm, 10 um pixels: 800 px focal length
DEPTH_M = 1.0  # Z of the card [m]
START_PX = (110.0, 150.0)  # the first dot at the start of the path [px]
ANGLE_DEG = 15.0  # the path's direction below the x axis [deg]
LENGTH_PX = 400.0  # the path's length [px]
TURN_PX = 100.0  # the constant motion starts, stops and turns over this distance [px]
OFFSETS_PX = np.array([[0.0, 0.0], [40.0, 0.0], [20.0, 34.0]])  # the dots on the card [px]
RADIUS_PX = 5.0
OCCLUDER_START_S = 1.4  # the occluder first covers the dots at this time [s] ...
OCCLUDER_EVERY_S = 4.0  # ... and again every 4 s
MIN_AREA_RATIO = 0.8  # a dot measured with less area than this share is partly covered


class Prediction(Choice):
    """Where each search window is centred (VI-C)."""

    NONE = "none", "none (last position)"
    COMMANDED = "commanded", "commanded: f + τ J u"
    ALPHA_BETA = "alpha-beta"
    ALPHA_BETA_GAMMA = "alpha-beta-gamma"
    KALMAN = "kalman"


def dots_scene(params, dots: int | None = None) -> DotsScene:
    """The moving dots of these parameters (speed in px per frame); ``dots``: only the first
    so many of the card's three (they move together)."""
    speed_px_s = float(params["speed_px"]) / PERIOD
    a = math.radians(ANGLE_DEG)
    occluder = None
    if params["occluder"]:
        x0 = int(START_PX[0]) - 30
        y0 = int(START_PX[1]) - 30
        w = int(LENGTH_PX * math.cos(a) + OFFSETS_PX[:, 0].max()) + 60
        h = int(LENGTH_PX * math.sin(a) + OFFSETS_PX[:, 1].max()) + 60
        occluder = Occluder((x0, y0, w, h), OCCLUDER_START_S,
                            params["occlusion_frames"] * PERIOD, OCCLUDER_EVERY_S)  # fmt: skip
    return DotsScene(
        trajectory(params["motion"], LENGTH_PX, speed_px_s, TURN_PX),
        START_PX,
        (math.cos(a), math.sin(a)),
        OFFSETS_PX[:dots],
        RADIUS_PX,
        INTRINSICS.resolution_px,
        rendering=Rendering.EXACT,
        occluder=occluder,
        noise_std=float(params["noise"]),
        seed=int(params["seed"]),
    )


def commanded_screw(scene: DotsScene, t: float) -> np.ndarray:
    """The camera screw ``u_t = [T; 0]`` [m/s, rad/s] (camera frame) that makes the card's image
    move as it does at ``t``: ``f_dot = -lambda / Z T`` for a fronto-parallel card, so
    ``T = -Z v_px pixel_size / lambda``."""
    v_m = scene.velocity(t) * np.asarray(INTRINSICS.pixel_size_m)
    return np.concatenate([-DEPTH_M * v_m / INTRINSICS.focal_m, [0.0], np.zeros(3)])


def image_jacobian_px(points_px: np.ndarray) -> np.ndarray:
    """``J_v`` (2N, 6) of static points at ``points_px`` (N, 2) on the card, for a camera
    screw, in px/s per (m/s, rad/s): (47) negated (eye-in-hand), divided by the pixel size."""
    uv = INTRINSICS.px_to_image(np.asarray(points_px, dtype=float))
    J = jacobian_camera_motion(uv, np.full(len(uv), DEPTH_M), INTRINSICS.focal_m)
    scale = np.tile(1.0 / np.asarray(INTRINSICS.pixel_size_m), len(uv))
    return J * scale[:, None]


def tuning(params) -> dict:
    """The filter's keywords for :func:`app.tracking.predict.make_predictor`."""
    kind = params["predictor"]
    if kind == Prediction.ALPHA_BETA:
        return {"alpha": params["alpha"], "beta": params["beta"]}
    if kind == Prediction.ALPHA_BETA_GAMMA:
        return {"alpha": params["alpha"], "beta": params["beta"], "gamma": params["gamma"]}
    if kind == Prediction.KALMAN:
        return {"tracking_index": params["kalman_index"], "noise_std": 1.0}
    return {}


def new_predictor(params):
    """``x0 -> Predictor`` (None for none) for these parameters."""
    kind = params["predictor"]
    if kind == Prediction.COMMANDED:
        return lambda x0: CommandedMotion(x0, PERIOD)
    if kind == Prediction.NONE:
        return lambda x0: None
    filt = PredictorKind(kind.value)
    return lambda x0: make_predictor(filt, x0, PERIOD, **tuning(params))


@dataclass
class Frame:
    """One frame's numbers, dot by dot: (N, 2) arrays [px] (NaN where not measured)."""

    k: int
    t: float
    truth: np.ndarray
    predicted: np.ndarray  # the centres of the search windows
    measured: np.ndarray
    estimate: np.ndarray  # the observers' positions after this frame
    velocity: np.ndarray  # the observers' velocity estimates [px/s]
    true_velocity: np.ndarray  # (2,) [px/s]
    true_accel: np.ndarray  # (2,) [px/s^2]
    states: tuple[TrackState, ...]
    coasted: tuple[int, ...]  # periods each dot has gone unmeasured
    occluded: np.ndarray  # (N,) bool
    events: tuple[str, ...]
    reasons: tuple[str, ...]
    windows: np.ndarray  # (N, 4) x, y, w, h


class Tracking:
    """The dots, their tracker and their observers, frame by frame."""

    def __init__(self, params, dots: int | None = None):
        self.params = dict(params)
        self.scene = dots_scene(params, dots)
        self.k = 0
        image = self.scene.image(0.0, 0)
        self.image = image
        self.settings = DotSettings(window_px=int(params["window_px"]))
        truth = self.scene.centres(0.0)
        self.tracker = DotTracker(image, truth, self.settings)
        self.nominal_area = math.pi * RADIUS_PX**2
        make = new_predictor(params)
        self.observers = [
            Observer(make, c, int(params["max_coast"]), name=f"dot {i}", period_s=PERIOD)
            for i, c in enumerate(self.tracker.centres)
        ]
        n = len(truth)
        self.last = Frame(0, 0.0, truth, truth.copy(), self.tracker.centres.copy(),
                          self.tracker.centres.copy(), np.zeros((n, 2)),
                          self.scene.velocity(0.0), self.scene.acceleration(0.0),
                          tuple(o.state for o in self.observers), (0,) * n, np.zeros(n, bool),
                          (), (),
                          np.zeros((n, 4), int))  # fmt: skip

    @staticmethod
    def trajectory_of(params):
        """The motion of these parameters (:mod:`app.imaging.moving_dots`)."""
        return dots_scene(params).trajectory

    @staticmethod
    def period_of(params) -> float:
        """The time [s] of one whole cycle of the motion (there and back)."""
        return float(dots_scene(params).trajectory.period_s)

    def configure(self, params) -> None:
        """The live parameters: window, image noise, jitter, occluder, max_coast."""
        self.params.update(params)
        self.set_window(params["window_px"])
        fresh = dots_scene(self.params, len(self.scene.offsets_px))
        self.scene.noise_std = fresh.noise_std
        self.scene.occluder = fresh.occluder
        for obs in self.observers:
            obs.max_coast = int(params["max_coast"])

    def set_window(self, window_px: int) -> None:
        """A new search window size (live: the next frame uses it)."""
        self.settings = DotSettings(window_px=int(window_px))
        self.tracker.settings = self.settings

    def step(self) -> Frame:
        """The next frame: predict, render, measure, observe."""
        t_prev = self.k * PERIOD
        self.k += 1
        t = self.k * PERIOD
        scene = self.scene
        if self.params["predictor"] == Prediction.COMMANDED:
            u = commanded_screw(scene, t_prev)  # the command held over the last period
            for obs in self.observers:
                if isinstance(obs.predictor, CommandedMotion):
                    J = image_jacobian_px(obs.predictor.position[None])
                    obs.predictor.command(J, u)
        predicted = np.array([obs.predict() for obs in self.observers])
        image = scene.image(t, self.k)
        self.image = image
        result = self.tracker.update(image, predicted)
        measured = result.centres.copy()
        jitter = float(self.params["jitter_px"])
        if jitter > 0:  # a poorer feature: noise on every measured centroid, seeded by frame
            rng = np.random.default_rng((int(self.params["seed"]), self.k, 1))
            measured = measured + jitter * rng.standard_normal(measured.shape)
        events, reasons = [], []
        for i, obs in enumerate(self.observers):
            z, why = measured[i], ""
            if i in result.lost:
                z, why = None, result.reasons.get(i, "not found")
            elif result.areas[i] < MIN_AREA_RATIO * self.nominal_area:
                z = None
                why = (f"partly covered: area {result.areas[i]:.0f} of "
                       f"{self.nominal_area:.0f} px²")  # fmt: skip
                measured[i] = np.nan
            o = obs.update(z, why)
            if o.event:
                events.append(o.event)
            if o.reason:
                reasons.append(o.reason)
        self.last = Frame(
            self.k, t, scene.centres(t), predicted, measured,
            np.array([obs.position for obs in self.observers]),
            np.array([obs.velocity for obs in self.observers]),
            scene.velocity(t), scene.acceleration(t),
            tuple(obs.state for obs in self.observers),
            tuple(obs.coasted for obs in self.observers), scene.occluded(t),
            tuple(events), tuple(reasons), result.windows.copy(),
        )  # fmt: skip
        return self.last


def run(params, frames: int) -> list[Frame]:
    """``frames`` frames of these parameters, headless."""
    tracking = Tracking(params)
    return [tracking.step() for _ in range(frames)]


SETTLE_FRAMES = 15  # frames after a change of acceleration before the lag counts as steady
HELD_PX = 0.5  # a measurement farther than this from the truth is a mistrack [px]


@dataclass
class Stats:
    """What a run has shown so far (the steps' conditions and the readout read it)."""

    frames: int = 0
    first_loss: tuple[int, str] | None = None  # (frame, reason): a dot not measured unseen
    mistracks: int = 0  # measurements farther than HELD_PX from the truth
    worst_prediction_px: float = 0.0  # |window centre - truth| over the measured frames
    events: list[tuple[int, str]] | None = None
    coasts: list[tuple[int, int, float]] | None = None  # (frame, periods coasted, error px)
    reacquired: int = 0  # re-acquisitions after coasting
    gave_up: int = 0
    lag_samples: list[tuple[float, float, float]] | None = None  # (a, predict lag, update lag)
    cruise_velocity_px: list[float] | None = None  # |v - v_hat| T in steady cruise [px/frame]
    accel_since: int = 0  # the frame the current acceleration began
    last_accel: float = 0.0

    def __post_init__(self) -> None:
        self.events = []
        self.coasts = []
        self.lag_samples = []
        self.cruise_velocity_px = []

    @property
    def held(self) -> bool:
        """No dot lost (outside an occlusion) and no mistrack so far."""
        return self.first_loss is None and self.mistracks == 0

    def add(self, f: Frame, direction: np.ndarray) -> None:
        self.frames += 1
        for i, state in enumerate(f.states):
            if state == TrackState.TRACKING:
                err = float(np.linalg.norm(f.measured[i] - f.truth[i]))
                if err > HELD_PX:
                    self.mistracks += 1
                self.worst_prediction_px = max(
                    self.worst_prediction_px, float(np.linalg.norm(f.predicted[i] - f.truth[i]))
                )
            elif self.first_loss is None and not f.occluded[i]:
                self.first_loss = (f.k, f.reasons[0] if f.reasons else f"dot {i} lost")
            if state == TrackState.COASTING:
                err = float(np.linalg.norm(f.predicted[i] - f.truth[i]))
                self.coasts.append((f.k, f.coasted[i], err))
        for e in f.events:
            self.events.append((f.k, e))
            if "re-acquired after coasting" in e:
                self.reacquired += 1
            if "gave up" in e:
                self.gave_up += 1
        a = float(f.true_accel @ direction)
        if a != self.last_accel:
            self.accel_since, self.last_accel = f.k, a
        steady = f.k - self.accel_since >= SETTLE_FRAMES
        tracking = all(s == TrackState.TRACKING for s in f.states)
        if steady and tracking and a != 0.0:
            sign = np.sign(a)
            self.lag_samples.append((
                a,
                float(np.mean((f.truth - f.predicted) @ direction)) * sign,
                float(np.mean((f.truth - f.estimate) @ direction)) * sign,
            ))  # fmt: skip
        if steady and tracking and a == 0.0 and np.linalg.norm(f.true_velocity) > 0:
            dv = np.linalg.norm(f.velocity - f.true_velocity[None, :], axis=1)
            self.cruise_velocity_px.append(float(np.max(dv)) * PERIOD)

    def steady_lag(self) -> tuple[float, float, float, int]:
        """``(|a|, predict-instant lag, update-instant lag, samples)`` averaged over the steady
        frames of constant acceleration (NaN if none)."""
        if not self.lag_samples:
            return math.nan, math.nan, math.nan, 0
        arr = np.array(self.lag_samples)
        return float(np.mean(np.abs(arr[:, 0]))), float(arr[:, 1].mean()), float(
            arr[:, 2].mean()), len(arr)  # fmt: skip

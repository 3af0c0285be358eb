"""The discrete-time servo loop (tutorial Section III, dynamic look-and-move; Section VII).

One tick at sample period ``T``:

1. **sense**: the true scene gives the true projections of the target points;
2. **extract**: measured features = true pixels + Gaussian pixel noise (seeded);
3. **estimate**: the controller converts them with what it believes (estimated intrinsics,
   depths); the device resolves the screw with the *estimated* hand-eye pose;
4. **control**: the law returns a camera screw ``[T; Omega]`` (camera frame);
5. **act**: the screw passes a latency line of ``delay_frames`` samples (whole and
   fractional) and is held by the device for one period.

A run is a pure function of the scene, the law, the settings and the seed. It never raises on
a bad state: a point behind the camera, a feature leaving the image, a singular Jacobian, a
non-finite command or a runaway camera stop it with a readable ``stop_reason``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.control.ibvs import ServoFault
from app.core.camera import Projection
from app.sim.trace import Trace, TraceRecorder
from app.world.scene import EyeInHandScene

__all__ = ["LatencyLine", "LoopSettings", "RunState", "ServoLoop", "command_fault", "view_fault"]

RUNAWAY_DEPTH_M = 100.0  # a camera this far from the target has diverged
RUNAWAY_SPEED = 1e3  # a commanded speed above this [m/s or rad/s] has diverged


def view_fault(proj: Projection) -> tuple[str, int] | None:
    """The first thing that makes projected points unusable to a loop, as ``(kind, i)``:
    ``"behind"`` (point i is behind the camera), ``"outside"`` (feature i has left the image)
    or ``"runaway"`` (point i, the farthest, is more than :data:`RUNAWAY_DEPTH_M` away: the
    camera has diverged); None when every point can be used. Each loop words its stop."""
    if proj.behind.any():
        return "behind", int(np.flatnonzero(proj.behind)[0])
    if proj.outside.any():
        return "outside", int(np.flatnonzero(proj.outside)[0])
    if float(proj.depth.max()) > RUNAWAY_DEPTH_M:
        return "runaway", int(np.argmax(proj.depth))
    return None


def command_fault(screw: np.ndarray) -> str | None:
    """Why a commanded screw stops a run (not finite, or faster than :data:`RUNAWAY_SPEED`),
    or None."""
    if not np.all(np.isfinite(screw)):
        return "diverged: the commanded velocity is not finite"
    if float(np.abs(screw).max()) > RUNAWAY_SPEED:
        return "diverged: the commanded velocity exceeds 1000 m/s or rad/s"
    return None


@dataclass
class LoopSettings:
    """The loop's own knobs; the UI may change any of them between two ticks."""

    period: float = 0.04  # T [s]
    delay_frames: float = 0.0  # latency between the image and the applied command [samples]
    noise_px: float = 0.0  # std of the Gaussian noise on each measured coordinate [px]
    max_steps: int = 1000  # samples recorded before the run gives up
    tolerance_px: float = 0.5  # converged when ||f_d - f|| falls below this [px] (noise-free)
    stop_on_convergence: bool = True

    def take(self, params) -> None:
        """Set the knobs that the parameter values ``params`` name (the rest stay)."""
        for name in ("period", "delay_frames", "noise_px", "tolerance_px", "max_steps"):
            if name in params:
                setattr(self, name, params[name])

    def effective_tolerance(self, n_coordinates: int) -> float:
        """The convergence threshold [px]: ``tolerance_px``, or 3 sigma of the noise floor.

        With noise of std ``s`` on each of ``n`` coordinates, a perfect pose still shows
        ``||e|| ~ s sqrt(n)``; the threshold is raised to ``3 s sqrt(n)``.
        """
        return max(self.tolerance_px, 3.0 * self.noise_px * math.sqrt(n_coordinates))


class RunState:
    """What every lesson loop shares: ``stopped`` and ``converged`` from ``stop_reason``, and
    the time ``t`` [s] of the next sample from ``k`` samples of ``settings.period``."""

    k: int
    stop_reason: str | None
    settings: LoopSettings
    draw: Callable[[Any], Any] | None = None  # what the course shows of the loop: loop -> View

    def view(self) -> Any:
        """What the browser shows of this loop now: its ``draw(loop)`` (None without one)."""
        return None if self.draw is None else self.draw(self)

    @property
    def t(self) -> float:
        """Time of the next sample [s]."""
        return self.k * self.settings.period

    @property
    def stopped(self) -> bool:
        return self.stop_reason is not None

    @property
    def converged(self) -> bool:
        return self.stop_reason == "converged"

    def _stop(self, reason: str) -> bool:
        """End the run with ``reason``; False, for ``return self._stop(...)`` in ``step``."""
        self.stop_reason = reason
        return False


class LatencyLine:
    """Delays commands by ``delay`` samples (a whole number plus a fraction).

    :meth:`push` takes the command computed at sample k and returns the commands that act
    during the period ``[kT, (k+1)T)`` as ``(screw, fraction_of_period)`` pieces: with
    ``delay = n + phi`` the command of sample ``k - n - 1`` for the first ``phi`` of the
    period, then that of sample ``k - n``. Before any command arrives the device is at rest.
    """

    def __init__(self, delay: float = 0.0, width: int = 6):
        self.history: deque[np.ndarray] = deque()
        self.rest = np.zeros(width)  # the command before any arrives (a screw: 6 zeros)
        self.set_delay(delay)

    def set_delay(self, delay: float) -> None:
        if not delay >= 0:
            raise ValueError(f"delay must be >= 0 samples, got {delay}")
        self.delay = float(delay)
        self.whole = int(math.floor(self.delay))
        self.fraction = self.delay - self.whole

    def _issued(self, ago: int) -> np.ndarray:
        if ago < len(self.history):
            return self.history[-1 - ago]
        return self.rest

    def push(self, screw: np.ndarray) -> list[tuple[np.ndarray, float]]:
        self.history.append(np.array(screw, dtype=float))
        while len(self.history) > self.whole + 2:
            self.history.popleft()
        if self.fraction == 0.0:
            return [(self._issued(self.whole), 1.0)]
        return [
            (self._issued(self.whole + 1), self.fraction),
            (self._issued(self.whole), 1.0 - self.fraction),
        ]


class ServoLoop(RunState):
    """An eye-in-hand point-feature servo loop; ``step()`` for the UI, ``run()`` headless.

    ``T_ee_cam_estimated`` is the hand-eye pose the controller believes; the device resolves
    the camera screw with it, while the camera truly sits at ``scene.device.T_ee_cam``.
    ``draw(loop)`` makes what the browser shows (given by the course layer).
    """

    def __init__(
        self,
        scene: EyeInHandScene,
        controller,
        T_ee_cam_estimated: np.ndarray,
        settings: LoopSettings,
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[ServoLoop], Any] | None = None,
    ):
        self.scene = scene
        self.controller = controller
        self.T_ee_cam_estimated = np.array(T_ee_cam_estimated, dtype=float)
        self.settings = settings
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.latency = LatencyLine(settings.delay_frames)
        self.k = 0  # samples taken
        self.stop_reason: str | None = None
        self.recorder = TraceRecorder(
            dict(meta or {}), scene.points_target.shape[0], scene.device.q.size
        )
        self.recorder.meta.setdefault("tolerance_px", self.tolerance_px)
        self.draw = draw

    # --- state the UI binds to (t, stopped, converged: RunState) ----------------------
    @property
    def tolerance_px(self) -> float:
        """The convergence threshold in force [px] (see LoopSettings.effective_tolerance)."""
        return self.settings.effective_tolerance(2 * self.scene.points_target.shape[0])

    # --- one tick ----------------------------------------------------------------------
    def step(self) -> bool:
        """Take one sample and act on it; False once the run has stopped."""
        if self.stopped:
            return False
        s = self.settings
        if self.k >= s.max_steps:
            return self._stop(f"max_steps ({s.max_steps}) reached without converging")
        self.latency.set_delay(s.delay_frames)
        self.recorder.meta["tolerance_px"] = self.tolerance_px

        obs = self.scene.observe()  # 1. sense
        proj = obs.projection
        fault = view_fault(proj)
        if fault is not None:
            kind, i = fault
            if kind == "behind":
                return self._stop(
                    f"point {i} is behind the camera (z = {proj.depth[i]:.3f} m): "
                    "it cannot be projected"
                )
            if kind == "outside":
                u, v = proj.px[i]
                return self._stop(f"feature {i} left the image at ({u:.1f}, {v:.1f}) px")
            return self._stop(f"diverged: the target is {proj.depth[i]:.0f} m from the camera")

        measured = proj.px  # 2. extract
        if s.noise_px > 0:
            measured = measured + self.rng.normal(0.0, s.noise_px, measured.shape)

        try:  # 3-4. estimate and control
            screw = self.controller.command(measured, proj.depth)
        except ServoFault as fault:
            return self._stop(str(fault))
        except np.linalg.LinAlgError as err:
            return self._stop(f"the control law failed: {err}")
        fault = command_fault(screw)
        if fault is not None:
            return self._stop(fault)

        error = self.controller.desired_px - measured
        error_norm = float(np.sqrt(np.sum(error * error)))
        device = self.scene.device
        self.recorder.append(
            t=self.t,
            T_cam_target=obs.T_cam_target,
            velocity_cam=screw,
            features_px=measured.reshape(-1),
            features_desired_px=self.controller.desired_px.reshape(-1),
            error_norm=error_norm,
            depth=proj.depth,
            condition=self.controller.condition,
            limited=False,
            q=device.q.copy(),
        )
        self.k += 1
        if s.stop_on_convergence and error_norm < self.tolerance_px:
            return self._stop("converged")

        limited = False  # 5. act
        for piece, fraction in self.latency.push(screw):
            report = device.apply(piece, self.T_ee_cam_estimated, fraction * s.period)
            limited |= report.limited
        self.recorder.rows["limited"][-1] = limited
        return True

    def run(self) -> Trace:
        """Step until the run stops; the trace of the whole run."""
        while self.step():
            pass
        return self.trace()

    def trace(self) -> Trace:
        """The record so far (``stop_reason`` is "running" until the run stops)."""
        return self.recorder.finish(self.stop_reason or "running")

    def csv(self) -> str:
        """The run so far as CSV (the trace's columns)."""
        return self.trace().to_csv()

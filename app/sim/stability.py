"""The gain at which a simulated servo loop loses stability, measured (tutorial Section VII).

:mod:`app.control.discrete_loop` predicts the largest stable gain per sample ``(K T)*`` of the
linearised loop with ``D`` samples of latency. Here it is *measured* on a simulated loop: any
:class:`~app.sim.pipeline.Pipeline` made by ``make_loop(gain_T, delay_frames)``, started near
its goal (so that it is linear: a start a millimetre and a tenth of a degree away, say), its
convergence stop off and nothing else that ends it early.

**One run** (:func:`probe`): step the loop for ``samples`` samples, reading the error
(``error_column`` of its record, ``||f_d - f||`` [px] for IBVS). Near the goal every
controlled direction is a mode of the same characteristic polynomial, so
``||e_k||^2 = rho^(2k) (A + B cos(2 w k + psi))`` once the faster poles have died out
(``rho e^(jw)`` the dominant pole). The *windowed energy*
``E_k = sum_{j=k-W+1..k} ||e_j||^2`` over ``W`` samples removes the ripple (exactly when
``2 w W`` is a multiple of ``2 pi``: ``W = 2 d + 1`` at the bound of ``d`` whole samples, where
``w = pi / (2 d + 1)``; nearly so around it), and the least-squares slope of ``ln E_k``
against ``k`` over the last part of the run is ``2 ln rho``: the run's ``rate`` [1/sample]
is half of it, the measured ``ln rho``. The run is *growing* when that slope is positive.
A run that grows past :data:`GREW` times its first error is growing, one that falls below
:data:`DIED` times it is decaying, and either ends there (far from the bound: no need to
wait); a run the loop itself stops (a fault, a divergence guard) is growing.

**The bound** (:func:`measure_bound`): bisection on the gain (geometric midpoints) between a
decaying and a growing run, from a bracket around a first guess (widened until its ends are a
decaying and a growing run), until the bracket is narrower than ``rtol`` (relative). The
measured bound is the bracket's geometric middle; ``interpolated`` is where the line
through the two bracketing runs' rates crosses zero (the rates are ``ln rho``, nearly linear
in ``ln g`` near the bound), a finer figure from the same runs.

**The joint loop in the plant** (:func:`joint_servo_ibvs_loop`): lesson 3's dynamic
look-and-move (:class:`~app.sim.architectures.ArchitectureRun` with the image task: the screw
resolved into joint-velocity set-points held by the PD joint servo at 1 kHz) started near the
goal, a loop :func:`measure_bound` measures as it does the ideal device's; its bound is
predicted by :func:`app.control.discrete_loop.joint_servo_stability_bound`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.control.ibvs import ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.robot.joint_servo import panda_joint_plant
from app.sim.architectures import ArchitectureRun, DynamicPanda, ImageTask, RunSettings
from app.sim.pipeline import Pipeline
from app.world.scene import EyeInHandScene, square_target

__all__ = [
    "DIED",
    "GREW",
    "NEAR_GOAL",
    "MeasuredBound",
    "RunFigures",
    "default_window",
    "growth_rate",
    "joint_servo_ibvs_loop",
    "measure_bound",
    "probe",
]

GREW = 20.0  # a run whose error exceeds this many times its first one is growing
DIED = 1e-6  # ... and one whose error falls below this fraction of it is decaying
FIT_FRACTION = 0.5  # the rate is fitted on this last fraction of the run (after the transient)
GOAL = "0,0,0.75,0,0,0"  # target in the camera frame at the goal (5d's and lesson 3's)
NEAR_GOAL = "0.001,0,0.75,0,0,0.1"  # 1 mm, 0.1 deg from it: where the loop is linear


@dataclass(frozen=True)
class RunFigures:
    """What one run at one gain showed."""

    gain_per_sample: float  # K T
    delay_frames: float
    growing: bool
    rate: float  # [1/sample] the fitted ln rho (NaN when the run ended early)
    samples: int  # samples taken
    first_error: float  # in the error column's unit (px for IBVS)
    last_error: float
    ended: str  # "ran" | "grew" | "died" | the loop's stop reason

    @property
    def radius(self) -> float:
        """``e^rate``: the measured spectral radius (NaN when the run ended early)."""
        return math.exp(self.rate) if math.isfinite(self.rate) else float("nan")


@dataclass
class MeasuredBound:
    """The measured largest stable gain per sample ``(K T)*``, and every run that found it
    (all gains are per sample, ``K T``)."""

    delay_frames: float
    bound: float  # the middle (geometric) of the final bracket
    stable: float  # the largest gain whose run decayed
    unstable: float  # the smallest gain whose run grew
    interpolated: float  # where the bracketing runs' rate line crosses zero
    runs: list[RunFigures] = field(default_factory=list)

    @property
    def bracket_width(self) -> float:
        """``unstable / stable - 1``: the relative width of the final bracket."""
        return self.unstable / self.stable - 1.0

    def figures(self) -> dict:
        """The measurement as plain numbers (for a check's report or ``--json``)."""
        return {
            "delay_frames": self.delay_frames,
            "bound_gain_per_sample": self.bound,
            "stable_gain_per_sample": self.stable,
            "unstable_gain_per_sample": self.unstable,
            "interpolated_gain_per_sample": self.interpolated,
            "runs": len(self.runs),
            "samples": sum(r.samples for r in self.runs),
        }


def growth_rate(errors: np.ndarray, window: int, fit_fraction: float = FIT_FRACTION) -> float:
    """The fitted ``ln rho`` [1/sample] of a run's error norms: half the least-squares slope
    of ``ln E_k`` (``E_k`` the sum of ``||e_j||^2`` over the last ``window`` samples) over the
    last ``fit_fraction`` of the run (module docstring)."""
    e = np.asarray(errors, dtype=float).reshape(-1)
    window = max(1, int(window))
    if e.size < window + 2:
        raise ValueError(f"{e.size} samples are too few to fit a rate over a window of {window}")
    energy = np.convolve(e * e, np.ones(window), mode="valid")  # E_k for k >= window - 1
    k = np.arange(window - 1, e.size)
    start = int(round((1.0 - fit_fraction) * e.size))
    keep = k >= max(start, window - 1)
    if keep.sum() < 2:
        keep[-2:] = True
    slope = np.polyfit(k[keep], np.log(energy[keep]), 1)[0]
    return 0.5 * float(slope)


def default_window(delay_frames: float) -> int:
    """``W = 2 ceil(D) + 1`` samples: a half-period of the ringing at the bound of
    ``ceil(D)`` whole samples of delay (module docstring)."""
    return 2 * int(math.ceil(delay_frames)) + 1


def probe(
    make_loop: Callable[[float, float], Pipeline],
    gain_T: float,
    delay_frames: float,
    samples: int,
    error_column: str = "error_norm",
    window: int | None = None,
) -> RunFigures:
    """One run of ``make_loop(gain_T, delay_frames)`` for at most ``samples`` samples,
    classified as growing or decaying (module docstring). A run the loop ends by converging
    decays; one it ends otherwise (a fault, its divergence guard) grows. ``ValueError`` if the
    loop would stop at its ``max_steps`` before ``samples``."""
    loop = make_loop(gain_T, delay_frames)
    if loop.settings.max_steps < samples:
        raise ValueError(f"the loop stops after {loop.settings.max_steps} < {samples} samples")
    errors = loop.recorder.rows[error_column]
    ended = "ran"
    while len(errors) < samples:
        if not loop.step():
            ended = "died" if loop.converged else (loop.stop_reason or "stopped")
            break
        if len(errors) == 1:
            continue
        ratio = errors[-1] / errors[0]
        if ratio > GREW:
            ended = "grew"
            break
        if ratio < DIED:
            ended = "died"
            break
    e = np.asarray(errors, dtype=float)
    if e.size == 0:
        raise RuntimeError(f"the loop stopped before its first sample: {loop.stop_reason}")
    first, last = float(e[0]), float(e[-1])
    if ended == "ran":
        rate = growth_rate(e, window or default_window(delay_frames))
        growing = rate > 0.0
    else:
        rate = float("nan")
        growing = ended != "died"
    return RunFigures(float(gain_T), float(delay_frames), growing, rate, int(e.size), first,
                      last, ended)  # fmt: skip


def measure_bound(
    make_loop: Callable[[float, float], Pipeline],
    delay_frames: float,
    guess_gain_T: float,
    samples: int,
    rtol: float = 0.005,
    spread: float = 0.1,
    error_column: str = "error_norm",
    window: int | None = None,
    max_runs: int = 40,
) -> MeasuredBound:
    """The largest stable gain per sample of the loops ``make_loop`` builds, measured by
    bisection on runs of ``samples`` samples (module docstring): from the bracket
    ``guess / (1 + spread), guess (1 + spread)``, widened by that factor until its low end
    decays and its high end grows, halved (geometrically) until ``high / low - 1 < rtol``."""
    runs: list[RunFigures] = []

    def run(g: float) -> RunFigures:
        if len(runs) >= max_runs:
            raise RuntimeError(f"no bound found in {max_runs} runs (last gain {g:g})")
        figures = probe(make_loop, g, delay_frames, samples, error_column, window)
        runs.append(figures)
        return figures

    factor = 1.0 + spread
    low, high = run(guess_gain_T / factor), run(guess_gain_T * factor)
    while low.growing:
        low = run(low.gain_per_sample / factor)
    while not high.growing:
        high = run(high.gain_per_sample * factor)
    while high.gain_per_sample / low.gain_per_sample - 1.0 >= rtol:
        mid = run(math.sqrt(low.gain_per_sample * high.gain_per_sample))
        if mid.growing:
            high = mid
        else:
            low = mid
    return MeasuredBound(
        delay_frames=float(delay_frames),
        bound=math.sqrt(low.gain_per_sample * high.gain_per_sample),
        stable=low.gain_per_sample,
        unstable=high.gain_per_sample,
        interpolated=_zero_of_rates(low, high),
        runs=runs,
    )


def _zero_of_rates(low: RunFigures, high: RunFigures) -> float:
    """Where the line through ``(ln g, rate)`` of the two runs crosses zero (the geometric
    middle when a rate is missing or the line is flat)."""
    middle = math.sqrt(low.gain_per_sample * high.gain_per_sample)
    if not (math.isfinite(low.rate) and math.isfinite(high.rate)) or high.rate <= low.rate:
        return middle
    a, b = math.log(low.gain_per_sample), math.log(high.gain_per_sample)
    return math.exp(a + (b - a) * (0.0 - low.rate) / (high.rate - low.rate))


def joint_servo_ibvs_loop(
    gain_T: float,
    delay_frames: float,
    period: float = 0.04,
    joint_period: float = 1e-3,
    joint_bandwidth_hz: float = 10.0,
    joint_zeta: float = 0.7,
    start: str = NEAR_GOAL,
    goal: str = GOAL,
    side: float = 0.2,
) -> ArchitectureRun:
    """Lesson 3's four-point IBVS under dynamic look-and-move (eq 55 on the Panda with its
    joint dynamics, :mod:`app.sim.architectures`; the defaults are lesson 3's: 25 Hz camera,
    1 kHz joint servo of 10 Hz bandwidth and damping 0.7), with the target at ``start`` (a pose
    in the camera frame, x,y,z [m], rx,ry,rz [deg]) and the goal image taught at ``goal``, the
    gain ``K = gain_T / period`` [1/s], ``delay_frames`` of latency, and nothing that ends the
    run early but its divergence guard (no convergence stop, no time limit). Its error column
    is ``error`` (``||f_d - f||`` [px])."""
    arm = DynamicPanda()
    plant = panda_joint_plant(arm.model, arm.q)
    camera = Camera(Intrinsics())
    points = square_target(side)
    T_goal = geo.parse_pose(goal)
    goal_view = camera.project(geo.transform_points(T_goal, points))
    scene = EyeInHandScene(arm, camera, arm.T_world_cam() @ geo.parse_pose(start), points, T_goal)
    controller = ResolvedRateIbvs(goal_view.px, goal_view.depth, camera.intrinsics)
    settings = RunSettings(
        period=period,
        joint_period=joint_period,
        gain=gain_T / period,
        delay_frames=delay_frames,
        joint_bandwidth_hz=joint_bandwidth_hz,
        joint_zeta=joint_zeta,
        tolerance=0.0,
        max_time_s=math.inf,
        stop_on_convergence=False,
    )
    return ArchitectureRun(arm, plant, ImageTask(scene, controller, arm.T_ee_cam), settings)

"""Speed of the batch engine (:class:`app.sim.batch.BatchIbvs`) against the single loop.

* ``single_steps_per_s``: samples per second of one :class:`~app.sim.servo_loop.ServoLoop`
  on the ideal device (lesson 5d's default run, four points, the Jacobian at the current
  features), median of the repeats;
* ``batch_steps_per_s[N]``: run-steps per second of a batch of N such runs (N = 1, 10, 100,
  1000; starts spread around 5d's), one pass advancing all N, and ``speedup[N]`` its ratio to
  the single loop; ``solve_steps_per_s[N]`` the same with ``solver="solve"``;
* ``batch_ibvs_run_step_us_4pts``: microseconds per run-step at N = 1000 (issue 14's figure,
  against ViSP's C++ single step, about 7-15 us on these machines);
* ``batch_map_50x50_s``: wall seconds of a 50 x 50 stability map (gain x delay, 200-sample
  runs that stop by the usual rules) in one batch of 2500 runs on one core.

The runs never converge in the timed window (``stop_on_convergence`` off) and record
nothing but their summaries, as a map would.
"""

from __future__ import annotations

import time

import numpy as np

import benchmarks
from app.control.ibvs import ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.robot.devices import IdealDevice, panda_home_T_world_ee
from app.sim.batch import BatchIbvs
from app.sim.pipeline import LoopSettings
from app.sim.servo_loop import ServoLoop
from app.world.scene import EyeInHandScene, square_target

__all__ = ["run", "print_table"]

START = geo.pose_from_xyz_deg([0.15, -0.1, 1.0, 10, -10, 50])  # 5d's default start
GOAL = geo.pose_from_xyz_deg([0, 0, 0.75, 0, 0, 0])
POINTS = square_target(0.2)
SIZES = (1, 10, 100, 1000)


def _starts(count: int) -> np.ndarray:
    """``count`` starts around 5d's: a few cm and degrees apart (seeded)."""
    rng = np.random.default_rng(14)
    base = np.array([0.15, -0.1, 1.0, 10, -10, 50])
    spread = np.array([0.03, 0.03, 0.1, 3, 3, 10])
    return np.array(
        [geo.pose_from_xyz_deg(base + spread * rng.uniform(-1, 1, 6)) for _ in range(count)]
    )


def single_steps_per_s(steps: int, repeat: int) -> float:
    """Samples per second of one ServoLoop (ideal device), median of ``repeat`` runs."""
    camera = Camera(Intrinsics())
    goal_view = camera.project(geo.transform_points(GOAL, POINTS))
    rates = []
    for _ in range(repeat):
        device = IdealDevice(panda_home_T_world_ee())
        scene = EyeInHandScene(device, camera, device.T_world_cam() @ START, POINTS)
        controller = ResolvedRateIbvs(goal_view.px, goal_view.depth, camera.intrinsics)
        settings = LoopSettings(max_steps=10**9, stop_on_convergence=False)
        loop = ServoLoop(scene, controller, device.T_ee_cam, settings)
        loop.step()  # warm up
        t0 = time.perf_counter()
        for _ in range(steps):
            loop.step()
        rates.append(steps / (time.perf_counter() - t0))
    return float(np.median(rates))


def batch_steps_per_s(count: int, steps: int, repeat: int, solver: str = "eigh") -> float:
    """Run-steps per second of a batch of ``count`` runs, median of ``repeat`` batches."""
    starts = _starts(count)
    rates = []
    for _ in range(repeat):
        batch = BatchIbvs(
            starts,
            GOAL,
            POINTS,
            max_steps=steps + 1,
            stop_on_convergence=False,
            record=(),
            solver=solver,
        )
        batch.step()  # warm up
        t0 = time.perf_counter()
        for _ in range(steps):
            batch.step()
        rates.append(count * steps / (time.perf_counter() - t0))
    return float(np.median(rates))


def map_seconds(side: int = 50, samples: int = 200) -> tuple[float, int]:
    """Wall seconds of a ``side`` x ``side`` gain x delay map of ``samples``-sample runs
    (gain 0.1-10 1/s, delay 0-5 samples, 5d's start), and how many runs converged."""
    gain, delay = np.meshgrid(np.linspace(0.1, 10.0, side), np.linspace(0.0, 5.0, side))
    t0 = time.perf_counter()
    batch = BatchIbvs(
        np.broadcast_to(START, (side * side, 4, 4)),
        GOAL,
        POINTS,
        gain=gain.ravel(),
        delay_frames=delay.ravel(),
        max_steps=samples,
        record=(),
    ).run()
    return time.perf_counter() - t0, int(batch.converged.sum())


def run(quick: bool = False) -> dict:
    steps, repeat = (50, 3) if quick else (200, 5)
    single = single_steps_per_s(steps, repeat)
    batch = {str(n): batch_steps_per_s(n, steps, repeat) for n in SIZES}
    solve = {str(n): batch_steps_per_s(n, steps, repeat, "solve") for n in SIZES}
    map_s, converged = map_seconds()
    return {
        "single_steps_per_s": single,
        "batch_steps_per_s": batch,
        "speedup": {n: rate / single for n, rate in batch.items()},
        "solve_steps_per_s": solve,
        "batch_ibvs_run_step_us_4pts": 1e6 / batch[str(SIZES[-1])],
        "batch_map_50x50_s": map_s,
        "batch_map_50x50_converged": converged,
    }


def print_table(results: dict) -> None:
    single = results["single_steps_per_s"]
    print("vservo batch_runs: IBVS run-steps per second, ideal device, 4 points (one core)")
    print(f"  single loop (ServoLoop)  {single:12.0f} steps/s  ({1e6 / single:.1f} us/step)")
    print(f"  {'N runs':>8}{'eigh steps/s':>15}{'speed-up':>10}{'us/run-step':>13}"
          f"{'solve steps/s':>15}")  # fmt: skip
    for n, rate in results["batch_steps_per_s"].items():
        print(
            f"  {n:>8}{rate:15.0f}{results['speedup'][n]:10.1f}{1e6 / rate:13.2f}"
            f"{results['solve_steps_per_s'][n]:15.0f}"
        )
    print(
        f"  batch_ibvs_run_step_us_4pts {results['batch_ibvs_run_step_us_4pts']:.2f} us "
        "(ViSP C++ single step ~7-15 us)"
    )
    print(
        f"  batch_map_50x50_s {results['batch_map_50x50_s']:.2f} s "
        f"(2500 runs x 200 samples, {results['batch_map_50x50_converged']} converged)"
    )


if __name__ == "__main__":
    raise SystemExit(benchmarks.main(__spec__.name, __doc__, run, print_table))

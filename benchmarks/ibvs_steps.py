"""Per-iteration cost of the IBVS servo loop, median of many runs.

* ``ibvs_step_us_4pts`` / ``ibvs_step_us_100pts``: features (transform and project the points,
  pixels to image plane), the stacked Jacobian (48) and the law (55) with its pseudo-inverse:
  what ViSP's ``vpServo::computeControlLaw`` plus ``vpPoint::track`` do per iteration.
* ``loop_step_us_4pts``: one whole :meth:`ServoLoop.step` on the ideal device (adds the
  checks, the recording and the SE(3) exponential).
* ``panda_step_us``: one loop step on the Panda (its joint loop at 2 ms: 20 resolutions of
  the screw per 40 ms sample).
* ``rendered_step_us``: the image (OpenCV warp and overlays) + features + law + Panda.
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from app.control.ibvs import ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.imaging.render import Overlay, TargetRenderer
from app.robot.devices import IdealDevice, PandaArm, panda_home_T_world_ee
from app.sim.pipeline import LoopSettings
from app.sim.servo_loop import ServoLoop
from app.world.scene import EyeInHandScene, square_target

START = geo.pose_from_xyz_deg([0.15, -0.1, 1.0, 10, -10, 50])
GOAL = geo.pose_from_xyz_deg([0, 0, 0.75, 0, 0, 0])


def _grid_target(n_side: int, side_m: float = 0.2) -> np.ndarray:
    g = np.linspace(-side_m / 2, side_m / 2, n_side)
    X, Y = np.meshgrid(g, g)
    return np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])


def _median_us(fn, repeat: int, number: int) -> float:
    fn()  # warm up
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return float(np.median(samples) * 1e6)


def _loop(points: np.ndarray, device) -> ServoLoop:
    camera = Camera(Intrinsics())
    goal_view = camera.project(geo.transform_points(GOAL, points))
    scene = EyeInHandScene(device, camera, device.T_world_cam() @ START, points)
    controller = ResolvedRateIbvs(goal_view.px, goal_view.depth, camera.intrinsics)
    settings = LoopSettings(max_steps=10**9, stop_on_convergence=False)
    return ServoLoop(scene, controller, device.T_ee_cam, settings)


def ibvs_step_us(points: np.ndarray, repeat: int = 15, number: int = 2000) -> float:
    loop = _loop(points, IdealDevice(panda_home_T_world_ee()))
    scene, controller = loop.scene, loop.controller

    def step():
        obs = scene.observe()
        controller.command(obs.projection.px, obs.projection.depth)

    return _median_us(step, repeat, number)


def loop_step_us(points: np.ndarray, repeat: int = 15, number: int = 1000) -> float:
    loop = _loop(points, IdealDevice(panda_home_T_world_ee()))
    state = {"loop": loop}

    def step():
        if state["loop"].k > 150:  # stay in the transient, away from convergence
            state["loop"] = _loop(points, IdealDevice(panda_home_T_world_ee()))
        state["loop"].step()

    return _median_us(step, repeat, number)


def panda_step_us(repeat: int = 9, number: int = 40) -> float:
    state = {"loop": _loop(square_target(0.2), PandaArm())}

    def step():
        if state["loop"].k > 150:
            state["loop"] = _loop(square_target(0.2), PandaArm())
        state["loop"].step()

    return _median_us(step, repeat, number)


def rendered_step_us(repeat: int = 9, number: int = 40) -> float:
    points = square_target(0.2)
    state = {"loop": _loop(points, PandaArm())}
    renderer = TargetRenderer(Intrinsics(), points)

    def step():
        loop = state["loop"]
        if loop.k > 150:
            loop = state["loop"] = _loop(points, PandaArm())
        obs = loop.scene.observe()
        overlay = Overlay(
            obs.projection.px,
            loop.controller.desired_px,
            loop.recorder.latest("features_px", 60).reshape(-1, 4, 2),
        )
        renderer.render(obs.T_cam_target, overlay)
        loop.step()

    return _median_us(step, repeat, number)


def machine() -> dict:
    info = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "cpus": os.cpu_count(),
    }
    try:
        from threadpoolctl import threadpool_info

        info["blas"] = ", ".join(
            f"{p.get('internal_api')} {p.get('version')}" for p in threadpool_info()
        )
    except ImportError:
        config = np.show_config(mode="dicts") if hasattr(np, "show_config") else {}
        blas = config.get("Build Dependencies", {}).get("blas", {}) if config else {}
        info["blas"] = f"{blas.get('name', '?')} {blas.get('version', '')}".strip()
    info["openblas_coretype"] = os.environ.get("OPENBLAS_CORETYPE", "")
    return info


def run_all(quick: bool = False) -> dict:
    scale = 5 if quick else 1
    return {
        "ibvs_step_us_4pts": ibvs_step_us(square_target(0.2), number=2000 // scale),
        "ibvs_step_us_100pts": ibvs_step_us(_grid_target(10), number=1000 // scale),
        "loop_step_us_4pts": loop_step_us(square_target(0.2), number=1000 // scale),
        "panda_step_us": panda_step_us(number=max(8, 40 // scale)),
        "rendered_step_us": rendered_step_us(number=max(8, 40 // scale)),
    }

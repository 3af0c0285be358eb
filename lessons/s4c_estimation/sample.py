"""Lesson 4c's sample: the run's settings from the parameters, and every estimate at the
loop's current sample (:func:`app.estimation.plate_pipeline.estimate`), computed once."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from app.course.scene_loop import SceneLoop
from app.estimation.plate_pipeline import Estimates, PlateRun, estimate
from app.world.plate_scene import PlateMotion, PlatePath


def plate_run(params: Mapping[str, Any]) -> PlateRun:
    """What the measurements and the estimates depend on, from the lesson's parameters."""
    return PlateRun(
        path=PlatePath(PlateMotion(params["motion"]), params["speed"], params["distance_m"]),
        noise_px=params["noise_px"],
        focal_error=params["focal_error"],
        rotation_error_deg=params["rotation_error_deg"],
        baseline_m=params["baseline_m"],
        ekf_accel=params["ekf_accel"],
        ekf_angular_accel_deg=params["ekf_angular_accel"],
        seed=params["seed"],
    )


def frame(loop: SceneLoop) -> Estimates:
    """The estimates at the loop's sample (kept until it or a parameter changes)."""
    key = (loop.k, tuple(loop.params.items()))
    cached = loop.state.get("frame")
    if cached is None or cached[0] != key:
        e = estimate(loop.state["rig"], plate_run(loop.params), loop.k, loop.state["ekf"])
        cached = loop.state["frame"] = (key, e)
    return cached[1]

"""Lesson 2d's loop: one image and one measurement per tick, recorded."""

from __future__ import annotations

import numpy as np

from app.course.scene_loop import SceneLoop
from app.imaging.render_features import FeatureRenderer
from lessons.s2d_features.scene import (
    INTRINSICS,
    PERIOD,
    SWEEP_STEPS,
    TARGET,
    Motion,
    shot,
    texture,
)
from lessons.s2d_features.view import draw


def _run_steps(params) -> int:
    """What a headless run takes: the sweep, or one image of the still target."""
    return SWEEP_STEPS if params["motion"] == Motion.SWEEP else 1


def build(params) -> SceneLoop:
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=_run_steps(params), metrics=metrics)
    loop.state["renderer"] = FeatureRenderer(TARGET, INTRINSICS)
    loop.state["texture"] = texture()
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live parameters act at the next image."""
    loop.params = dict(params)
    loop.run_steps = _run_steps(params)


def advance(loop: SceneLoop, dt: float) -> None:
    """Measure the image at the current time and record it; then time moves on."""
    s = shot(loop)
    a = s.analytic
    values = {f"{k}_err_px": v for k, v in s.difference.items()}
    values["worst_ratio"] = s.worst_ratio()
    if a.distance is not None:
        values["d12_px"] = a.distance
    if a.area is not None:
        values["area_px2"] = a.area
    if a.ellipse is not None and a.circle_centre_image is not None:
        values["centre_shift_px"] = float(np.linalg.norm(a.ellipse.centre - a.circle_centre_image))
    values["measured"] = len(s.difference)
    values["sweep"] = float(loop.params["motion"] == Motion.SWEEP)  # 1: the target rocks
    loop.record(**values)


def metrics(loop: SceneLoop) -> dict:
    """The current image's differences [px] and how they compare with their tolerances."""
    s = shot(loop)
    out = {"measured_parameters": len(s.difference), "worst_ratio": s.worst_ratio()}
    out.update({f"{k}_err_px": v for k, v in s.difference.items()})
    if loop.rows:
        ratios = [row["worst_ratio"] for row in loop.rows]
        out["worst_ratio_over_run"] = max(ratios)
        out["images"] = len(ratios)
    return out

"""Lesson 4c's loop: the plate moves, every estimator runs at every sample, the errors are
recorded (:func:`app.estimation.plate_record.record_row`)."""

from __future__ import annotations

from app.course.scene_loop import SceneLoop
from app.estimation.plate_pipeline import PERIOD
from app.estimation.plate_record import record_row, run_metrics
from lessons.s4c_estimation.sample import frame, plate_run
from lessons.s4c_estimation.view import draw

RUN_STEPS = 250  # a headless run: 10 s


def build(params) -> SceneLoop:
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=RUN_STEPS, metrics=metrics)
    loop.state.update(ekf=None, rig=plate_run(params).rig())
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live parameters act at the next frame (a new belief of the cameras, noise, filter)."""
    loop.params = dict(params)
    loop.state["rig"] = plate_run(params).rig()


def advance(loop: SceneLoop, dt: float) -> None:
    """Record this frame's errors, keep the filter, then time moves on."""
    e = frame(loop)
    loop.state["ekf"] = e.ekf
    loop.record(**record_row(e))


def metrics(loop: SceneLoop) -> dict:
    """Mean errors over the run, per estimator; the filter's jitter and lag beside 6+ points."""
    return run_metrics(loop.rows, plate_run(loop.params))

"""Lesson 2c's loop: a scene the student changes; nothing moves by itself."""

from __future__ import annotations

from app.course.scene_loop import SceneLoop
from lessons.s2c_projection.analysis import setting_metrics
from lessons.s2c_projection.view import draw


def build(params) -> SceneLoop:
    """A scene the student changes: nothing moves by itself (no run controls)."""
    return SceneLoop(params, draw, period=0.1, measure=setting_metrics)


def configure(loop: SceneLoop, params) -> None:
    """Every parameter is live: the next view uses the new values."""
    loop.configure(params)

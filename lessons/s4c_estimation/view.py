"""What lesson 4c shows: :func:`app.course.views.estimation.estimation_view` of the current
sample, for the estimator chosen."""

from __future__ import annotations

from app.course.scene_loop import SceneLoop
from app.course.view import View
from app.course.views.estimation import estimation_view
from app.estimation.plate_pipeline import Estimator
from lessons.s4c_estimation.sample import frame, plate_run


def draw(loop: SceneLoop) -> View:
    estimator = Estimator(loop.params["estimator"])
    return estimation_view(
        frame(loop), loop.state["rig"], loop.rows, plate_run(loop.params), estimator
    )

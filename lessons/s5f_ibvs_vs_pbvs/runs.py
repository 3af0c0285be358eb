"""Lesson 5f's two runs: lesson 5d's IBVS (55) and lesson 4b's eye-in-hand PBVS (32)-(34)
(:mod:`app.course.runs.ibvs`, :mod:`app.course.runs.pbvs`): their parameters for this lesson's
values (the same start, the same goal image), and the live ones applied to both."""

from __future__ import annotations

from app.course.lesson import resolve_params
from app.course.runs import ibvs as ibvs_run
from app.course.runs import pbvs as pbvs_run
from app.course.runs.pbvs import STATIONING
from app.course.runs.tracked_image import IMAGE_PARAMS
from app.sim.pose_loop import Setup
from app.sim.side_by_side import SideBySide
from lessons.s5f_ibvs_vs_pbvs.measure import IBVS_GOAL

_SHARED = ("robot", "side", "period", "noise_px", "focal_error", "hand_eye_error_mm",
           "hand_eye_error_deg", "max_steps", "seed", *(p.name for p in IMAGE_PARAMS))  # fmt: skip


def ibvs_params(params) -> dict:
    """Lesson 5d's run's parameters (:mod:`app.course.runs.ibvs`) for this lesson's values."""
    own = ("start", "gain", "depth", "depth_value", "jacobian", "tolerance_px")
    return resolve_params(
        ibvs_run.PARAMS,
        ibvs_run.LESSON_ID,
        {**{n: params[n] for n in _SHARED + own}, "goal": IBVS_GOAL},
    )


def pbvs_params(params) -> dict:
    """Lesson 4b's run's parameters (:mod:`app.course.runs.pbvs`: eye-in-hand EOL, the same start)
    for this lesson's values."""
    return resolve_params(
        pbvs_run.PARAMS,
        pbvs_run.LESSON_ID,
        {
            **{n: params[n] for n in _SHARED},
            "setup": Setup.EYE_IN_HAND_EOL,
            "start": "custom",
            "custom_start": params["start"],
            "stationing": STATIONING,
            "k1": params["gain"],
            "k2": params["gain"],
            "tolerance_mm": params["tolerance_mm"],
        },
    )


def configure(pair: SideBySide, params) -> None:
    """The live parameters, to both loops."""
    ibvs_run.configure(pair.first, ibvs_params(params))
    pbvs_run.configure(pair.second, pbvs_params(params))

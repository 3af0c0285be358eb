"""Lesson 2e's arm and what the run recorded: the arm sways or tours the calibration's
postures (a pure function of the mode and the time), and the record says how far the board
moved in each camera's image and how far the agile head turned."""

from __future__ import annotations

import numpy as np

from app.calibration.workcell import Calibrations, CalibrationStation
from app.course.scene_loop import SceneLoop
from app.world.configurations import Workcell
from lessons.s2e_configurations.choices import ArmMode

MOVE_S, HOLD_S = 0.6, 0.8  # [s] a tour moves to a station, then holds it
SWAY_AMPLITUDE = np.radians([3.0, 2.0, 2.0, 3.0, 2.0, 3.0, 12.0])  # [rad] per joint
SWAY_PERIOD = np.array([5.0, 6.5, 7.0, 4.5, 5.5, 6.0, 4.0])  # [s]


def calibrations(loop: SceneLoop) -> Calibrations:
    """The calibrations of a running loop: ``.intrinsic.intrinsics`` is the estimated camera,
    ``.hand_eye.T_ee_cam`` the estimated mount (what a servo run would believe)."""
    return loop.state["calibrations"]


def _tour(loop: SceneLoop) -> tuple[CalibrationStation, ...]:
    cal = calibrations(loop)
    mode = loop.params["arm"]
    if mode == ArmMode.INTRINSIC_VIEWS:
        return cal.intrinsic_views
    if mode == ArmMode.HAND_EYE_STATIONS:
        return cal.stations
    return ()


def tour_position(loop: SceneLoop, t: float) -> tuple[int, float] | None:
    """(station index, blend 0..1 from the previous station) at time ``t``; None: no tour."""
    tour = _tour(loop)
    if not tour:
        return None
    s = max(0.0, t - loop.state["arm_t0"])
    cycle = MOVE_S + HOLD_S
    i = int(s // cycle) % len(tour)
    blend = min(1.0, (s % cycle) / MOVE_S)
    return i, blend


def arm_q(loop: SceneLoop, t: float) -> np.ndarray:
    """The arm's joint positions [rad] at time ``t`` [s] (a pure function of the mode and t)."""
    cell: Workcell = loop.state["cell"]
    mode = loop.params["arm"]
    if mode == ArmMode.SWAY:
        s = t - loop.state["arm_t0"]
        q = cell.q_start + SWAY_AMPLITUDE * np.sin(2 * np.pi * s / SWAY_PERIOD)
        return np.clip(q, cell.arm.lower, cell.arm.upper)
    where = tour_position(loop, t)
    if where is None:
        return cell.q_start.copy()
    tour = _tour(loop)
    i, blend = where
    if blend >= 1.0:
        return tour[i].q.copy()
    previous = tour[i - 1].q if i > 0 else cell.q_start
    smooth = blend * blend * (3.0 - 2.0 * blend)
    return previous + smooth * (tour[i].q - previous)


def place_arm(loop: SceneLoop, t: float) -> None:
    cell: Workcell = loop.state["cell"]
    cell.arm.set_q(arm_q(loop, t))


def moved_px(loop: SceneLoop, camera: str) -> float:
    """How far the board's centre has moved in ``camera``'s image during the run [px] (max)."""
    key = f"{camera.replace('-', '_')}_moved_px"
    return max((row[key] for row in loop.rows), default=0.0)


def head_turned_deg(loop: SceneLoop) -> float:
    """How far the agile camera's optical axis has turned during the run [deg] (max)."""
    return max((row["agile_turned_deg"] for row in loop.rows), default=0.0)

"""What lesson 5f measures of its two runs: where each camera ends against its goal, the hand
and camera paths, the image paths' straightness, the peak speeds."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from app.core import geometry as geo
from app.course.runs import ibvs as ibvs_run
from app.course.views.pose import PoseView
from app.sim.side_by_side import SideBySide

IBVS_GOAL = "0,0,0.75,0,0,0"  # the goal image of 5d; 4b's STATIONING shows the hand camera it
GOAL_MM = 1.0  # [mm] a camera this close to its goal "is at the goal"


def goal_T_cam_target(pair: SideBySide) -> tuple[np.ndarray, np.ndarray]:
    """The target in each camera's frame at its goal (IBVS: the taught pose; PBVS: e*)."""
    scene = pair.second.scene
    pbvs_goal = geo.inverse(scene.T_world_cam_at_goal()) @ scene.T_world_target
    return geo.parse_pose(IBVS_GOAL), pbvs_goal


def camera_errors(T_cam_targets: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """(N,2): the camera's distance [mm] and rotation [deg] from the goal camera, per sample."""
    out = np.empty((len(T_cam_targets), 2))
    for i, T in enumerate(np.asarray(T_cam_targets).reshape(-1, 4, 4)):
        D = goal @ geo.inverse(T)  # the camera in the goal camera's frame
        out[i] = 1e3 * np.linalg.norm(D[:3, 3]), np.degrees(geo.rotation_angle(D[:3, :3]))
    return out


def _samples(loop) -> np.ndarray:
    """The true target poses in the camera (N,4,4), then the current one."""
    past = loop.recorder.latest("T_cam_target").reshape(-1, 4, 4)
    now = geo.inverse(loop.scene.device.T_world_cam()) @ loop.scene.T_world_target
    return np.concatenate([past, now[None]])


def final_errors(pair: SideBySide) -> tuple[np.ndarray, np.ndarray]:
    """(mm, deg) of each camera from its goal now."""
    goals = goal_T_cam_target(pair)
    return tuple(camera_errors(_samples(loop)[-1:], g)[0]
                 for loop, g in zip(pair.loops, goals, strict=True))  # fmt: skip


def final_distances_mm(pair: SideBySide) -> tuple[float, float]:
    """How far [mm] each camera is from its goal now (IBVS, PBVS)."""
    (i_mm, _), (p_mm, _) = final_errors(pair)
    return float(i_mm), float(p_mm)


def ibvs_home_pbvs_off(pair: SideBySide) -> bool:
    """Both runs have stopped, IBVS at its goal, PBVS off it."""
    i_mm, p_mm = final_distances_mm(pair)
    return pair.stopped and i_mm < GOAL_MM and p_mm > 2 * GOAL_MM


def hand_paths(pair: SideBySide) -> tuple[np.ndarray, np.ndarray]:
    """The hand (end-effector) positions (M,3) [m] of each run so far, world frame."""
    ibvs = pair.first
    T_cams = SimpleNamespace(T_cam_target=_samples(ibvs))
    first = ibvs_run.ibvs_ee_path(T_cams, ibvs.scene.T_world_target, ibvs.scene.device.T_ee_cam)
    return first, PoseView.ee_path(pair.second)


def camera_paths(pair: SideBySide) -> tuple[np.ndarray, np.ndarray]:
    """The camera positions (M,3) [m] of each run so far, world frame."""
    return tuple(
        (loop.scene.T_world_target @ np.array([geo.inverse(T) for T in _samples(loop)]))[:, :3, 3]
        for loop in pair.loops
    )


def image_straightness(loop) -> float:
    """Chord over length of the worst image-point path of a run (1 = straight)."""
    return float(loop.trace().metrics().get("image_straightness", 1.0))


def peak_speeds(loop) -> tuple[float, float]:
    """The largest commanded camera speed so far: ‖T‖ [m/s], ‖Ω‖ [rad/s]."""
    u = loop.recorder.latest("velocity_cam").reshape(-1, 6)
    if not len(u):
        return 0.0, 0.0
    return float(np.linalg.norm(u[:, :3], axis=1).max()), float(
        np.linalg.norm(u[:, 3:], axis=1).max()
    )

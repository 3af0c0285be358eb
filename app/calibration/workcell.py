"""The workcell's calibrations (tutorial II-E): the hand camera's intrinsics and its mount.

The Panda of :class:`app.world.configurations.Workcell` shows a chessboard to its hand camera from
a set of postures; the corners found in the rendered (clean) images are measured once and
cached. One setting of the parameters (:data:`DEFAULT_SETTING` names them, with lesson
2e's defaults) adds Gaussian corner noise and gives both calibrations of
:mod:`app.calibration.calibrate`: the intrinsics of (16) (``cv2.calibrateCamera``) and ``e_x_c``
from the arm's motions, ``A X = X B`` (``cv2.calibrateHandEye``), plus the fixed camera's
``0_x_c`` from its own view of the board. Deterministic: a pure function of the setting.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from app.calibration.calibrate import (
    HandEyeCalibration,
    IntrinsicCalibration,
    board_pose,
    calibrate_hand_eye,
    calibrate_intrinsics,
    detect_corners,
    noisy_corners,
)
from app.core import geometry as geo
from app.imaging.chessboard import GridRenderer
from app.robot.devices import PandaArm
from app.world.configurations import Workcell

# One setting of the calibrations, in the order of calibrate()'s arguments: views of the
# board, their corner noise [px], the distortion model, arm motions (stations - 1), their
# corner noise [px], the motion set, the AX = XB solver, the intrinsics PnP uses, the seed.
DEFAULT_SETTING = {
    "views": 12,
    "noise_px": 0.25,
    "distortion": "k1,k2",
    "motions": 9,
    "he_noise_px": 0.25,
    "motion_set": "varied",
    "he_method": "Tsai",
    "pnp_intrinsics": "calibrated",
    "seed": 0,
}


# --- the measurements (clean, cached: the same for every run) ------------------------------


@dataclass(frozen=True)
class CalibrationStation:
    """An arm posture and what the hand camera measures there (noise-free)."""

    q: np.ndarray  # [rad]
    T_world_ee: np.ndarray  # from the arm's kinematics
    T_cam_board: np.ndarray  # the truth
    corners_px: np.ndarray | None  # found in the rendered image; None: the board was not found


@functools.cache
def workcell() -> Workcell:
    """The workcell every measurement is made in (one, shared)."""
    return Workcell()


@functools.cache
def renderers() -> tuple[GridRenderer, GridRenderer]:
    """The board's renderers for the hand camera and for the fixed camera (shared)."""
    cell = workcell()
    return GridRenderer(cell.hand_intrinsics, cell.board), GridRenderer(
        cell.fixed.intrinsics, cell.board
    )


@functools.cache
def _station(kind: str, i: int) -> CalibrationStation:
    """Station ``i`` of the ``kind`` set (the sets are prefix-stable: every n shares them)."""
    cell = workcell()
    q = cell.board_views(i + 1, kind)[i]
    arm = PandaArm(q=q, T_ee_cam=cell.T_ee_cam)  # its own arm: calls may overlap
    hand, _ = renderers()
    T_cam_board = geo.inverse(arm.T_world_cam()) @ cell.T_world_board
    corners = detect_corners(hand.render(T_cam_board), cell.board)
    return CalibrationStation(q.copy(), arm.T_world_ee().copy(), T_cam_board, corners)


def _stations(kind: str, n: int) -> tuple[CalibrationStation, ...]:
    return tuple(_station(kind, i) for i in range(n))


@functools.cache
def _fixed_corners() -> np.ndarray | None:
    cell = workcell()
    _, wide = renderers()
    T_cam_board = geo.inverse(cell.fixed.T_world_cam) @ cell.T_world_board
    return detect_corners(wide.render(T_cam_board), cell.board)


# --- the calibrations ------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Calibrations:
    """Everything one setting of the calibration parameters gives (plain data)."""

    intrinsic: IntrinsicCalibration
    hand_eye: HandEyeCalibration
    intrinsic_views: tuple[CalibrationStation, ...]  # those whose board was found
    intrinsic_corners: tuple[np.ndarray, ...]  # measured (noisy), one per view
    stations: tuple[CalibrationStation, ...]
    station_corners: tuple[np.ndarray, ...]
    T_world_board_est: np.ndarray | None  # 0_x_e e_x_c c_x_t at the first station (estimated)
    T_world_fixed_est: np.ndarray | None  # the fixed camera's 0_x_c from its view of the board


def intrinsic_calibration(
    views: int, noise_px: float, distortion: str, seed: int
) -> tuple[IntrinsicCalibration, tuple[CalibrationStation, ...], tuple[np.ndarray, ...]]:
    """The hand camera's intrinsics from the first ``views`` varied views (and the data)."""
    cell = workcell()
    used = tuple(s for s in _stations("varied", views) if s.corners_px is not None)
    rng = np.random.default_rng([seed, 1])
    corners = tuple(noisy_corners(s.corners_px, noise_px, rng) for s in used)
    cal = calibrate_intrinsics(
        corners, cell.board, cell.hand_intrinsics.resolution_px, distortion,
        cell.hand_intrinsics.pixel_size_m, truth=cell.hand_intrinsics,
    )  # fmt: skip
    return cal, used, corners


def hand_eye_calibration(
    motions: int,
    noise_px: float,
    motion_set: str,
    method: str,
    pnp: IntrinsicCalibration | None,
    seed: int,
) -> tuple[HandEyeCalibration, tuple[CalibrationStation, ...], tuple[np.ndarray, ...]]:
    """``e_x_c`` from ``motions + 1`` stations; PnP with ``pnp`` (None: the true intrinsics)."""
    cell = workcell()
    used = tuple(s for s in _stations(motion_set, motions + 1) if s.corners_px is not None)
    rng = np.random.default_rng([seed, 2])
    corners = tuple(noisy_corners(s.corners_px, noise_px, rng) for s in used)
    if pnp is not None and pnp.ok:
        K, dist = pnp.K, pnp.distortion
    else:
        K, dist = cell.hand_intrinsics.K, None
    poses = [board_pose(c, cell.board, K, dist) for c in corners]
    keep = [i for i, T in enumerate(poses) if T is not None]
    result = calibrate_hand_eye(
        [used[i].T_world_ee for i in keep], [poses[i] for i in keep], method, cell.T_ee_cam
    )
    return result, tuple(used[i] for i in keep), tuple(corners[i] for i in keep)


@functools.lru_cache(maxsize=16)
def calibrate(
    views: int, noise_px: float, distortion: str, motions: int, he_noise_px: float,
    motion_set: str, he_method: str, pnp_intrinsics: str, seed: int,
) -> Calibrations:  # fmt: skip
    """Both calibrations for one setting of the parameters (deterministic; cached)."""
    cell = workcell()
    intrinsic, views_used, corners = intrinsic_calibration(views, noise_px, distortion, seed)
    pnp = intrinsic if pnp_intrinsics == "calibrated" else None
    hand_eye, stations, station_corners = hand_eye_calibration(
        motions, he_noise_px, motion_set, he_method, pnp, seed
    )
    T_board_est = None
    if hand_eye.ok and stations:
        T_board_est = stations[0].T_world_ee @ hand_eye.T_ee_cam @ hand_eye.T_cam_board[0]
    T_fixed_est = None
    fixed = _fixed_corners()
    if fixed is not None:
        rng = np.random.default_rng([seed, 3])
        T_cb = board_pose(noisy_corners(fixed, noise_px, rng), cell.board, cell.fixed.intrinsics.K)
        if T_cb is not None:
            T_fixed_est = cell.T_world_board @ geo.inverse(T_cb)
    return Calibrations(
        intrinsic, hand_eye, views_used, corners, stations, station_corners, T_board_est,
        T_fixed_est,
    )  # fmt: skip


def calibration_key(params) -> tuple:
    """:func:`calibrate`'s arguments from a mapping with the names of :data:`DEFAULT_SETTING`."""
    return tuple(params[name] for name in DEFAULT_SETTING)

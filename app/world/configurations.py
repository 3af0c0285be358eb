"""Camera configurations (tutorial II-E, Fig. 2): eye-in-hand, fixed, and agile cameras.

* **Eye-in-hand**: the camera rides on the end-effector, ``0_x_c = 0_x_e e_x_c`` (the
  composition of eqs 7-8) with a constant mount ``e_x_c``
  (:data:`app.robot.devices.T_EE_CAM_DEFAULT` on the Panda's hand); what it sees of a still target,
  ``c_x_t``, changes whenever the arm moves.
* **Fixed**: the camera stands in the workspace, ``0_x_c`` constant
  (:class:`FixedCamera`); its image of a still target does not depend on the arm.
* **Agile**: the camera is on a second mount that moves to keep the best vantage, here a
  pan/tilt head that keeps the hand at the centre of its image (:class:`PanTiltHead`).

:class:`Workcell` places them around the Panda with a chessboard lying on the table, and plans
arm stations from which the hand camera sees the whole board (:meth:`Workcell.board_views`),
reached by inverse kinematics (:func:`reach`). Camera frames are OpenCV's (x right, y down,
z along the optical axis); world z is up; poses ``T_a_b`` as in app/core/geometry.py.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import cv2
import numpy as np
import pinocchio as pin

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.imaging.chessboard import Chessboard
from app.robot.devices import T_EE_CAM_DEFAULT, PandaArm

__all__ = [
    "CONFIGURATIONS",
    "FixedCamera",
    "PanTiltHead",
    "Workcell",
    "arm_skeleton_world",
    "draw_polyline",
    "reach",
]

CONFIGURATIONS = ("eye-in-hand", "fixed", "agile")


@dataclass(frozen=True)
class FixedCamera:
    """A camera standing in the workspace: ``0_x_c`` is constant."""

    T_world_cam: np.ndarray
    intrinsics: Intrinsics


# Camera axes of a head at pan = tilt = 0, in world axes: looking along world +x, upright.
_R_HEAD_ZERO = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class PanTiltHead:
    """An agile camera: a pan/tilt head at ``position_world`` [m] on a post from the floor.

    Pan turns about the world's vertical z (0: looking along world +x), tilt about the
    head's horizontal axis (positive: up): ``R_world_cam = Rz(pan) Ry(-tilt) R0``.
    """

    position_world: tuple[float, float, float]
    intrinsics: Intrinsics
    tilt_limit: float = np.radians(80.0)  # [rad]

    def T_world_cam(self, pan: float, tilt: float) -> np.ndarray:
        """The camera's pose for the head angles ``pan``, ``tilt`` [rad]."""
        R = geo.rotation_xyz(0.0, 0.0, pan) @ geo.rotation_xyz(0.0, -tilt, 0.0) @ _R_HEAD_ZERO
        return geo.make_pose(R, self.position_world)

    def aim(self, point_world) -> tuple[float, float]:
        """(pan, tilt) [rad] that put ``point_world`` at the principal point (tilt clipped)."""
        d = np.asarray(point_world, dtype=float) - np.asarray(self.position_world)
        pan = float(np.arctan2(d[1], d[0]))
        tilt = float(np.arctan2(d[2], np.hypot(d[0], d[1])))
        return pan, float(np.clip(tilt, -self.tilt_limit, self.tilt_limit))


def reach(
    model: pin.Model,
    frame_id: int,
    T_world_frame_goal: np.ndarray,
    q_start: np.ndarray,
    iterations: int = 60,
) -> tuple[np.ndarray, float]:
    """Joint positions that put frame ``frame_id`` at ``T_world_frame_goal``; and the residual.

    Damped Newton steps on the SE(3) logarithm of the remaining displacement (expressed in the
    frame, with its LOCAL Jacobian), each at most 0.1 long, from ``q_start``. Joints that would
    pass a limit are frozen for that step. The residual is ``|log6|`` of what is left [m, rad]
    mixed: below 1e-9 the goal is reached; a large one means it is out of reach.
    """
    data = model.createData()
    q = np.array(q_start, dtype=float)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    goal = pin.SE3(T_world_frame_goal[:3, :3], T_world_frame_goal[:3, 3])

    def residual(q):
        pin.framesForwardKinematics(model, data, q)
        return pin.log6(data.oMf[frame_id].actInv(goal)).vector

    err = residual(q)
    for _ in range(iterations):
        norm = float(np.linalg.norm(err))
        if norm < 1e-10:
            break
        step = err if norm <= 0.1 else err * (0.1 / norm)
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL)
        free = np.ones(model.nv, dtype=bool)
        for _ in range(model.nv):
            Jf = J * free
            dq = Jf.T @ np.linalg.solve(Jf @ Jf.T + 1e-9 * np.eye(6), step)
            out = free & ((q + dq < lower) | (q + dq > upper))
            if not out.any():
                break
            free &= ~out
        q = np.clip(q + dq, lower, upper)
        err = residual(q)
    return q, float(np.linalg.norm(err))


def arm_skeleton_world(arm: PandaArm) -> np.ndarray:
    """The arm as a stick figure (M,3) [m]: base, joint origins, hand, camera (current q)."""
    points = [arm.data.oMi[i].translation for i in range(arm.model.njoints)]
    points += [arm.T_world_ee()[:3, 3], arm.T_world_cam()[:3, 3]]
    return np.array(points)


def draw_polyline(
    image_bgr: np.ndarray,
    intrinsics: Intrinsics,
    T_cam_world: np.ndarray,
    points_world: np.ndarray,
    color: tuple[int, int, int],
    thickness: int = 3,
) -> None:
    """The 3D path ``points_world`` (M,3) drawn into a camera image, in place.

    Segments with an end behind the camera are left out (no clipping at the image plane).
    """
    proj = Camera(intrinsics).project(geo.transform_points(T_cam_world, points_world))
    for i in range(len(proj.px) - 1):
        if proj.behind[i] or proj.behind[i + 1]:
            continue
        a, b = proj.px[i], proj.px[i + 1]
        if np.all(np.abs(np.concatenate([a, b])) < 1e5):
            p = (int(round(a[0] * 16)), int(round(a[1] * 16)))
            r = (int(round(b[0] * 16)), int(round(b[1] * 16)))
            cv2.line(image_bgr, p, r, color, thickness, cv2.LINE_AA, 4)


# --- the workcell of lesson 2e -------------------------------------------------------------

# The board lies on the table in front of the robot: its x along world -y, its y along world
# -x (toward the robot), its z down into the table; 2 mm above z = 0 (the drawn floor grid).
R_WORLD_BOARD = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
BOARD_POSITION = (0.45, 0.0, 0.002)  # [m]
FIXED_EYE = (1.2, -0.75, 1.0)  # [m] the fixed camera ...
FIXED_LOOKS_AT = (0.3, 0.0, 0.25)  # ... looks between the hand and the board
HEAD_POSITION = (0.85, 0.6, 0.7)  # [m] the pan/tilt head of the agile camera
WIDE = Intrinsics(focal_m=0.006)  # 600 px: the fixed and agile cameras see the whole cell
START_HEIGHT = 0.52  # [m] the hand camera starts this far above the board, looking down
ONE_AXIS_STEP_DEG = 8.0  # [deg] between the "one axis" stations
# The "varied" views of the board: distance, line of sight off the normal, turn about it, aim.
VIEW_DISTANCE_M = (0.42, 0.62)  # [m]
VIEW_TILT_DEG = 40.0  # about each of the board's x and y axes
VIEW_ROLL_DEG = 45.0
VIEW_AIM_M = 0.05  # [m] off the board's centre, along x and y
# The Panda's q0 of example-robot-data (hand down over the table): the IK starts here.
Q_TABLE = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


class Workcell:
    """The Panda with its hand camera, a board on the table, a fixed and an agile camera."""

    def __init__(
        self,
        board: Chessboard | None = None,
        hand_intrinsics: Intrinsics | None = None,
        T_ee_cam: np.ndarray = T_EE_CAM_DEFAULT,
    ):
        self.board = board or Chessboard()
        self.hand_intrinsics = hand_intrinsics or Intrinsics()
        self.T_ee_cam = np.array(T_ee_cam, dtype=float)
        self.T_world_board = geo.make_pose(R_WORLD_BOARD, BOARD_POSITION)
        self.fixed = FixedCamera(geo.look_at(FIXED_EYE, FIXED_LOOKS_AT), WIDE)
        self.head = PanTiltHead(HEAD_POSITION, WIDE)
        self.q_start = self._start()
        self.arm = PandaArm(q=self.q_start, T_ee_cam=self.T_ee_cam)

    def T_world_ee_for(self, T_board_cam: np.ndarray) -> np.ndarray:
        """Where the hand must be for the hand camera to be at ``T_board_cam``."""
        return self.T_world_board @ T_board_cam @ geo.inverse(self.T_ee_cam)

    def _start(self) -> np.ndarray:
        return _start_posture(self.T_ee_cam.tobytes(), START_HEIGHT, BOARD_POSITION)

    def agile_T_world_cam(self, arm: PandaArm | None = None) -> np.ndarray:
        """The agile camera, aimed at the hand of ``arm`` (default: the workcell's)."""
        arm = arm or self.arm
        return self.head.T_world_cam(*self.head.aim(arm.T_world_ee()[:3, 3]))

    def cameras(self) -> dict[str, tuple[np.ndarray, Intrinsics]]:
        """Every camera's (``T_world_cam``, true intrinsics), by configuration name, now."""
        return {
            "eye-in-hand": (self.arm.T_world_cam(), self.hand_intrinsics),
            "fixed": (self.fixed.T_world_cam, self.fixed.intrinsics),
            "agile": (self.agile_T_world_cam(), self.head.intrinsics),
        }

    def board_views(self, n: int, kind: str = "varied") -> list[np.ndarray]:
        """``n`` arm postures from which the hand camera sees the whole board.

        "varied": the first is straight above the board; the others come from a fixed
        pseudo-random sequence (:data:`VIEW_DISTANCE_M`, the line of sight turned up to
        :data:`VIEW_TILT_DEG` about the board's x and y, the camera up to
        :data:`VIEW_ROLL_DEG` about it, aimed up to :data:`VIEW_AIM_M` off the centre): those
        the arm can reach with the sheet inside the image, 12 px from its border. The same n always
        gives the same postures, and the first n of n + 1 are the n.
        "one axis": the start posture turned about the last joint only, by 0, +8, -8, +16,
        ... deg: every motion is a rotation about the same axis (degenerate for hand/eye).
        """
        if kind == "one axis":
            out = []
            for k in range(n):  # 0, +8, -8, +16, -16, ... deg
                q = self.q_start.copy()
                q[6] += np.radians(ONE_AXIS_STEP_DEG * ((k + 1) // 2) * (1 if k % 2 else -1))
                out.append(np.clip(q, self.arm.lower, self.arm.upper))
            return out
        if kind != "varied":
            raise ValueError(f"board views: kind {kind!r} is 'varied' or 'one axis'")
        return [np.array(q) for q in _varied_views(self, n)]


@functools.lru_cache(maxsize=4)
def _start_posture(T_ee_cam_bytes: bytes, height: float, board_xyz: tuple) -> np.ndarray:
    T_ee_cam = np.frombuffer(T_ee_cam_bytes).reshape(4, 4)
    model = PandaArm(q=Q_TABLE, T_ee_cam=T_ee_cam).model
    T_world_board = geo.make_pose(R_WORLD_BOARD, board_xyz)
    T_board_cam = geo.look_at((0.0, 0.0, -height), (0.0, 0.0, 0.0), up=(0.0, -1.0, 0.0))
    goal = T_world_board @ T_board_cam @ geo.inverse(T_ee_cam)
    q, residual = reach(model, model.getFrameId(PandaArm.ee_frame), goal, Q_TABLE, 100)
    if residual > 1e-6:
        raise RuntimeError("the Panda cannot reach the board's start view")
    return q


class _ViewPlanner:
    """The "varied" views of one workcell, planned once and extended on demand."""

    def __init__(self, cell: Workcell):
        self.cell = cell
        self.views = [cell.q_start.copy()]
        self.rng = np.random.default_rng(20)  # fixed: the views are the experiment's design
        self.model = cell.arm.model
        self.data = self.model.createData()
        self.lock = threading.Lock()  # sessions may ask at the same time

    def first(self, n: int) -> list[np.ndarray]:
        with self.lock:
            return self._extend(n)

    def _extend(self, n: int) -> list[np.ndarray]:
        cell, rng, model = self.cell, self.rng, self.model
        ee = model.getFrameId(PandaArm.ee_frame)
        camera = Camera(cell.hand_intrinsics)
        size = np.array(cell.hand_intrinsics.resolution_px, dtype=float)
        attempts = 0
        while len(self.views) < n:
            attempts += 1
            if attempts > 50 * n:
                raise RuntimeError("could not plan enough views of the board")
            d = rng.uniform(*VIEW_DISTANCE_M)
            a, b = np.radians(rng.uniform(-VIEW_TILT_DEG, VIEW_TILT_DEG, 2))
            roll = np.radians(rng.uniform(-VIEW_ROLL_DEG, VIEW_ROLL_DEG))
            aim = np.array([*rng.uniform(-VIEW_AIM_M, VIEW_AIM_M, 2), 0.0])
            eye = aim + d * (geo.rotation_xyz(a, b, 0.0) @ np.array([0.0, 0.0, -1.0]))
            T_board_cam = geo.look_at(eye, aim, up=(0.0, -1.0, 0.0)) @ geo.make_pose(
                geo.rotation_xyz(0.0, 0.0, roll)
            )
            q, residual = reach(model, ee, cell.T_world_ee_for(T_board_cam), cell.q_start)
            if residual > 1e-9:
                continue  # out of the arm's reach
            pin.framesForwardKinematics(model, self.data, q)
            T_cam_board = geo.inverse(self.data.oMf[cell.arm.cam_id].homogeneous) @ (
                cell.T_world_board
            )
            sheet = camera.project(geo.transform_points(T_cam_board, cell.board.outline_board))
            if sheet.behind.any() or not np.all((sheet.px > 12) & (sheet.px < size - 12)):
                continue  # the sheet is not wholly in the image
            self.views.append(q)
        return self.views[:n]


_PLANNERS: dict[bytes, _ViewPlanner] = {}
_PLANNERS_LOCK = threading.Lock()


def _varied_views(cell: Workcell, n: int) -> list[np.ndarray]:
    key = cell.T_ee_cam.tobytes() + repr((cell.board, cell.hand_intrinsics)).encode()
    with _PLANNERS_LOCK:
        if key not in _PLANNERS:
            _PLANNERS[key] = _ViewPlanner(cell)
        planner = _PLANNERS[key]
    return planner.first(n)

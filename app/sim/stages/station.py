"""The stages of a point-feature task on the Panda, its believed model beside the true one
(tutorial IV-A, eqs 20-31).

A camera standing in the workspace, or riding on the hand, measures the stationing points S
and the tool points P exactly in its own frame (the reconstruction of IV-C is not the topic);
what the controller gets wrong is what it *believes*: the camera's pose (in the world, or on
the hand) and the robot's kinematics (:mod:`app.robot.kinematic_error`). The world is a
:class:`~app.sim.station_loop.StationScene`. The stages, in the pipeline's order:

1. sense, :class:`StationCamera`: the true camera in use measures every point; a point the
   task watches that is out of its view stops the run;
2. extract, :class:`ExactPoints`: the measured points, as they are;
3. estimate, :class:`CalibratedBelief`: the camera's calibrated pose and the hand's pose
   through the believed kinematics (:class:`StationBelief`);
4. law, :class:`PointToPointLaw` (eqs 20-28) or :class:`PointToLineLaw` (eqs 29-31), on
   :class:`StationLaw`: the task's error and screw, the sample's record, and when it ends;
5. act, :class:`BelievedFrameHold`: the arm holds the screw in the frame the controller
   believes it is in, resolved by the believed model
   (:meth:`~app.robot.kinematic_error.ArmWithBelief.apply`).
"""

from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from app.control import pbvs_point as pp
from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.choice import Choice
from app.core.errors import hand_eye_estimate
from app.core.fault import ServoFault
from app.sim.pipeline import Command, LoopSettings, Seen

__all__ = [
    "RANK_TOL",
    "BelievedFrameHold",
    "CalibratedBelief",
    "CameraMount",
    "ExactPoints",
    "LineTask",
    "PointToLineLaw",
    "PointToPointLaw",
    "Sample",
    "Screw",
    "ScrewFrame",
    "StationBelief",
    "StationCamera",
    "StationLaw",
    "StationTask",
    "frame_on_hand",
    "rank_and_singular_values",
]

RANK_TOL = 1e-9  # singular values below this times the largest count as zero


class CameraMount(Choice):
    """Where the camera is: standing in the workspace, or on the hand."""

    FIXED = "fixed"  # eqs 21, 24
    EYE_IN_HAND = "eye-in-hand"  # eqs 23, 25: it also sees the fingertip


class Screw(Choice):
    """What a point-to-point command moves: P alone, or the hand by the minimum-norm screw."""

    THREE_DOF = "3-DOF"  # P translates, the hand keeps its orientation
    FULL = "full screw"  # u = A(P)^+ u3 (eqs 27, 28)


class ScrewFrame(Choice):
    """The frame a law's screw is expressed in (tutorial II-B)."""

    BASE = "base"  # base coordinates: the rotation is about the base origin
    HAND = "hand"  # end-effector coordinates: the rotation is about the hand's origin


def frame_on_hand(frame: ScrewFrame, arm) -> np.ndarray:
    """Where the controller believes ``frame`` sits on the hand (``T_ee_frame``): the base
    frame seen from the hand through the believed kinematics, ``ê x_0`` (a base screw held in
    it is a constant screw about the base origin), or the hand frame itself."""
    if frame == ScrewFrame.BASE:
        return geo.inverse(arm.T_world_ee_believed())
    return np.eye(4)


# --- 1 and 2: the camera's measurement -------------------------------------------------------


class StationCamera:
    """Stage 1: the true camera in use (``mount``) measures the stationing points and the
    tool points of the world exactly in its own frame.

    Every stationing point and the first ``tools_watched`` tool points (those ECL sees; EOL
    locates the tool through the model) must be in its view: else :class:`ServoFault`
    "<point> is out of the <fixed|hand> camera's view".
    """

    def __init__(self, mount: CameraMount, tools_watched: int):
        self.mount = CameraMount(mount)
        self.tools_watched = int(tools_watched)

    @property
    def which(self) -> str:
        """The camera's name in a stop reason."""
        return "fixed" if self.mount == CameraMount.FIXED else "hand"

    def T_world_cam(self, world) -> np.ndarray:
        """The true pose of the camera in use."""
        if self.mount == CameraMount.FIXED:
            return world.fixed.T_world_cam
        return world.arm.T_world_cam()

    def measure(self, world) -> tuple[np.ndarray, np.ndarray]:
        """``^cS`` (N,3) and ``^cP`` (M,3) [m]: the stationing and tool points, exactly, in
        the frame of the camera in use (one transformation of both)."""
        T_cam_world = geo.inverse(self.T_world_cam(world))
        both = geo.transform_points(T_cam_world, np.vstack([world.S, world.tools_world()]))
        n = len(world.S)
        return both[:n], both[n:]

    def sense(self, world) -> Seen:
        """What the camera gives: ``T_cam_target`` the world frame in the camera (the
        stationing points are fixed in the world), the watched points' projection
        (``"watched"``), and in ``extra`` the measurement ``S_cam``, ``P_cam``, with
        ``T_world_cam`` and ``tools_world`` (M,3), the true tool points, for the record."""
        T_world_cam = self.T_world_cam(world)
        S_cam, P_cam = self.measure(world)
        names = (*world.S_names, *world.P_names[: self.tools_watched])
        proj = world.camera.project(np.vstack([S_cam, P_cam[: self.tools_watched]]))
        for i, name in enumerate(names):
            if proj.behind[i] or proj.outside[i]:
                raise ServoFault(f"{name} is out of the {self.which} camera's view")
        extra = {
            "S_cam": S_cam,
            "P_cam": P_cam,
            "T_world_cam": T_world_cam,
            "tools_world": world.tools_world(),
        }
        return Seen(geo.inverse(T_world_cam), {"watched": proj}, extra)


class ExactPoints:
    """Stage 2: the points as the camera measured them, ``{"stationing": ^cS, "tool":
    ^cP}`` [m]: the camera's reconstruction is exact here (IV-C is not the topic of IV-A)."""

    def extract(
        self, seen: Seen, rng: np.random.Generator, settings: LoopSettings
    ) -> dict[str, np.ndarray]:
        return {"stationing": seen.extra["S_cam"], "tool": seen.extra["P_cam"]}


# --- 3: what the controller believes ---------------------------------------------------------


@dataclass
class StationBelief:
    """What the controller believes at one sample (a hat: estimated)."""

    T_world_ee_hat: np.ndarray  # x_e_hat: the hand's pose through the believed kinematics
    T_world_cam_hat: np.ndarray  # 0_x_c_hat: the standing camera's calibrated pose
    T_ee_cam_hat: np.ndarray  # e_x_c_hat: the hand camera's calibrated pose
    S_cam: np.ndarray  # (N,3) ^cS [m], measured
    P_cam: np.ndarray  # (M,3) ^cP [m], measured (ECL uses the watched ones)


class CalibratedBelief:
    """Stage 3: the camera poses from an off-line calibration, off by the camera error
    (:func:`~app.core.errors.hand_eye_estimate`: ``error_mm`` along and ``error_deg`` about
    one axis of the true camera frame), and the hand's pose through the robot's believed
    kinematic model (the device's, at its encoders), with the measured points."""

    def __init__(self, world):
        self.world = world
        self.believe_camera(0.0, 0.0)

    def believe_camera(self, error_mm: float, error_deg: float) -> None:
        """Calibrate both cameras with this error [mm, deg] (the standing one in the world,
        the hand one on the hand)."""
        self.error_mm, self.error_deg = error_mm, error_deg
        self.T_world_cam_hat = hand_eye_estimate(self.world.fixed.T_world_cam, error_mm, error_deg)
        self.T_ee_cam_hat = hand_eye_estimate(self.world.arm.T_ee_cam, error_mm, error_deg)

    @property
    def camera_error(self) -> bool:
        """Whether the calibrated camera poses are off."""
        return self.error_mm > 0 or self.error_deg > 0

    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> StationBelief:
        return StationBelief(
            self.world.arm.T_world_ee_believed(),
            self.T_world_cam_hat,
            self.T_ee_cam_hat,
            features["stationing"],
            features["tool"],
        )


# --- 4: the laws -----------------------------------------------------------------------------


@dataclass
class StationTask:
    """A point-feature task's knobs; any may change between two samples."""

    gain: float = 1.5  # k [1/s] of u3 = -k E (point to line: k2 [1/(m^2 s)] on E_pl)
    tolerance_mm: float = 0.1  # done when the error the controller sees is below this [mm]
    max_time_s: float = 20.0  # the run gives up (with an added motion: ends) after this [s]

    def take(self, values) -> None:
        """Set the knobs that the mapping ``values`` names (the rest stay)."""
        for f in dataclasses.fields(self):
            if f.name in values:
                setattr(self, f.name, values[f.name])


@dataclass
class LineTask(StationTask):
    """The point-to-line task's knobs: the gains and the motions added to the law's."""

    gain: float = 10.0
    rotation_gain: float = 1.5  # k1 [1/s] of the rotation (30)
    slide_mm_s: float = 0.0  # along the line [mm/s] (free)
    spin_deg_s: float = 0.0  # about the line through the tool point(s) [deg/s] (free)
    push_mm_s: float = 0.0  # across the line, horizontally [mm/s] (constrained)


@dataclass
class Sample:
    """What the controller made of one camera sample."""

    error_mm: float  # the error it sees, ||E|| [mm] (line tasks: the largest distance)
    true_mm: float  # the same, measured on the true scene [mm]
    screw: np.ndarray  # [T; Omega] [m/s, rad/s] in the law's frame
    T_ee_frame: np.ndarray  # where that frame is on the hand, as the controller believes
    speed: float  # |velocity of the (first) tool point| [m/s]
    extra: dict = field(default_factory=dict)  # the task's own record columns
    decaying_mm: float | None = None  # what E0 exp(-rate t) follows (default: error_mm)


class StationLaw(abc.ABC):
    """Stage 4 of a point-feature task, what both tasks share: the record, the reference
    ``E0 exp(-rate t)``, and the end of the run.

    A task gives :meth:`task_sample` (pure: the view may call it to preview a command). The
    record of a sample: ``error_mm``, ``true_mm``, ``reference_mm`` (``E0 exp(-rate t)``,
    advanced with the rate in force), ``rotation_deg`` (the hand's true turn since the
    start), ``speed_mm_s``, ``limited`` (filled by the pipeline), the task's extra columns,
    and ``tool_m`` (3,) the first tool point's true position [m] (its path). The run
    converges when the task is :meth:`settled`, and stops at ``max_time_s`` otherwise.
    """

    COMMON = ("error_mm", "true_mm", "reference_mm", "rotation_deg", "speed_mm_s", "limited")
    extra_columns: tuple[str, ...] = ()

    def __init__(self, world, task: StationTask, frame: ScrewFrame):
        self.world = world
        self.task = task
        self.frame = ScrewFrame(frame)
        self.samples = 0  # commands made
        self.reference_mm: float | None = None
        self.decay = 1.0  # what the reference shrinks by until the next sample

    def columns(self) -> dict[str, tuple[int, ...]]:
        """The record's columns and their sample shapes."""
        names = (*self.COMMON, *self.extra_columns)
        return {**{name: () for name in names}, "tool_m": (3,)}

    def meta(self, settings: LoopSettings) -> dict:
        return {}

    def rate(self) -> float:
        """The rate [1/s] at which the error should decay: ``exp(-rate t)``."""
        return self.task.gain

    @property
    def moving(self) -> bool:
        """Whether a motion is added to the law's (then the run does not stop at the goal)."""
        return False

    def settled(self, sample: Sample) -> bool:
        return sample.error_mm < self.task.tolerance_mm

    @abc.abstractmethod
    def task_sample(self, seen: Seen, belief: StationBelief) -> Sample:
        """The task's error and screw at this sample (pure)."""

    def sample(self, seen: Seen, features, belief: StationBelief) -> Sample:
        """The task's sample; a law that cannot be computed (a ``ValueError`` of
        :mod:`app.control.pbvs_point`) is a :class:`ServoFault` with its message."""
        try:
            return self.task_sample(seen, belief)
        except ValueError as err:
            raise ServoFault(str(err)) from err

    def command(self, seen: Seen, features, belief, settings: LoopSettings) -> Command:
        s = self.sample(seen, features, belief)
        t = self.samples * settings.period  # [s] this sample's time
        if self.reference_mm is None:
            self.reference_mm = s.error_mm if s.decaying_mm is None else s.decaying_mm
        else:
            self.reference_mm *= self.decay
        columns = {
            "error_mm": s.error_mm,
            "true_mm": s.true_mm,
            "reference_mm": self.reference_mm,
            "rotation_deg": self.world.rotation_deg(),
            "speed_mm_s": 1e3 * s.speed,
            **s.extra,
            "tool_m": seen.extra["tools_world"][0].copy(),
        }
        converged = self.settled(s)
        stop = None
        if not converged and t >= self.task.max_time_s - 1e-9:
            limit = f"max_time_s ({self.task.max_time_s:g} s)"
            stop = f"done: the added motion ran for {limit}" if self.moving else f"{limit} reached"
        self.decay = float(np.exp(-self.rate() * settings.period))
        self.samples += 1
        return Command(s.screw, columns, converged, stop)


class PointToPointLaw(StationLaw):
    """The tool point P to the stationing point S, eqs (20)-(28): ``u3 = -k E`` with the E of
    the camera and endpoint in use, then P translated (3-DOF: the hand keeps its
    orientation) or the minimum-norm screw ``A(P)^+ u3`` (27, 28). Fixed camera: base
    coordinates; hand camera: end-effector coordinates."""

    extra_columns = ("omega_deg_s",)

    def __init__(
        self, world, task: StationTask, mount: CameraMount, endpoint: Endpoint, screw: Screw
    ):
        self.mount, self.endpoint, self.screw = CameraMount(mount), Endpoint(endpoint), Screw(screw)
        fixed = self.mount == CameraMount.FIXED
        super().__init__(world, task, ScrewFrame.BASE if fixed else ScrewFrame.HAND)

    def error(self, belief: StationBelief) -> tuple[np.ndarray, np.ndarray]:
        """``E`` [m], what the law multiplies by ``-k`` (each law at unit gain, negated), and
        ``P_hat`` [m], the tool point as the controller locates it, both in the law's frame."""
        P_ee = self.world.P_ee[0]
        S_cam, P_cam = belief.S_cam[0], belief.P_cam[0]
        ecl = self.endpoint == Endpoint.ECL
        if self.mount == CameraMount.FIXED:
            if not ecl:  # (21), P through the believed kinematics
                E = -pp.u3_fixed_eol(
                    1.0, belief.T_world_ee_hat, belief.T_world_cam_hat, S_cam, P_ee
                )
                P_hat = geo.transform_points(belief.T_world_ee_hat, P_ee[None])[0]
            else:  # (24), P seen by the camera
                E = -pp.u3_fixed_ecl(1.0, belief.T_world_cam_hat, P_cam, S_cam)
                P_hat = geo.transform_points(belief.T_world_cam_hat, P_cam[None])[0]
        elif not ecl:  # (23): no x_e_hat at all
            E = -pp.u3_hand_eol(1.0, belief.T_ee_cam_hat, S_cam, P_ee)
            P_hat = P_ee
        else:  # (25): the hand camera sees the fingertip
            E = -pp.u3_hand_ecl(1.0, belief.T_ee_cam_hat, P_cam, S_cam)
            P_hat = geo.transform_points(belief.T_ee_cam_hat, P_cam[None])[0]
        return E, P_hat

    def task_sample(self, seen: Seen, belief: StationBelief) -> Sample:
        E, P_hat = self.error(belief)
        u3 = -self.task.gain * E
        if self.screw == Screw.THREE_DOF:
            u = np.concatenate([u3, np.zeros(3)])
        else:
            u = pp.full_screw(P_hat, u3)
        P = seen.extra["tools_world"][0]
        true_mm = 1e3 * float(np.linalg.norm(P - self.world.S[0]))
        return Sample(
            1e3 * float(np.linalg.norm(E)),
            true_mm,
            u,
            frame_on_hand(self.frame, self.world.arm),
            float(np.linalg.norm(u3)),
            {"omega_deg_s": float(np.degrees(np.linalg.norm(u[3:])))},
        )


class PointToLineLaw(StationLaw):
    """The rod's point(s) to the line S1-S2 in base coordinates: one point, ``u = -k A(P)^+
    E_pl`` (29); two, the rotation (30) and translation (31); plus the motions the task
    leaves free (slide along, spin about the line) or not (a push across), from ``task``.

    ``line_direction``: the true line's unit direction (for the free travel);
    ``line_length_m``: ``|S2 - S1|`` [m], whose square (29) carries into the decay rate.
    """

    def __init__(
        self,
        world,
        task: LineTask,
        endpoint: Endpoint,
        two: bool,
        line_direction: np.ndarray,
        line_length_m: float,
    ):
        super().__init__(world, task, ScrewFrame.BASE)
        self.endpoint = Endpoint(endpoint)
        self.two = bool(two)
        self.line_direction = np.asarray(line_direction, dtype=float)
        self.line_length_m = float(line_length_m)
        self.extra_columns = ("d1_mm", "angle_deg", "d_true_mm") + (("d2_mm",) if two else ())
        self.settled_at: tuple[np.ndarray, np.ndarray] | None = None  # (P1, R) on the line

    def rate(self) -> float:
        """``k |S2 - S1|^2`` [1/s]: (29) carries the length of S2 - S1 squared."""
        return self.task.gain * self.line_length_m**2

    @property
    def moving(self) -> bool:
        t = self.task
        return any(v != 0 for v in (t.slide_mm_s, t.spin_deg_s, t.push_mm_s))

    def points(self, belief: StationBelief) -> tuple[np.ndarray, np.ndarray]:
        """What the controller uses: ``(P_hat (2,3), S_hat (2,3))`` in base coordinates [m]:
        S through the believed camera pose; P through the believed kinematics (EOL) or seen
        by the camera (ECL)."""
        S_hat = geo.transform_points(belief.T_world_cam_hat, belief.S_cam)
        if self.endpoint == Endpoint.EOL:
            P_hat = geo.transform_points(belief.T_world_ee_hat, self.world.P_ee)
        else:
            P_hat = geo.transform_points(belief.T_world_cam_hat, belief.P_cam)
        return P_hat, S_hat

    def free_screws(self, P_hat, S_hat) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit base screws: slide along the line, spin about it, push across it."""
        slide, spin = pp.free_screws_line(P_hat[0], *S_hat, P_hat[1] if self.two else None)
        d = slide[:3]
        across = np.cross(d, [0.0, 0.0, 1.0])  # horizontal, perpendicular to the line
        push = np.concatenate([across / np.linalg.norm(across), np.zeros(3)])
        return slide, spin, push

    def added(self, P_hat, S_hat) -> np.ndarray:
        """The motion added to the law's screw: the knobs times the unit screws."""
        slide, spin, push = self.free_screws(P_hat, S_hat)
        t = self.task
        return (
            1e-3 * t.slide_mm_s * slide
            + np.radians(t.spin_deg_s) * spin
            + 1e-3 * t.push_mm_s * push
        )

    def regulator(self, P_hat, S_hat) -> np.ndarray:
        """The regulator's base screw: after (29) with one point, (30)-(31) with two."""
        t = self.task
        if self.two:
            return pp.u_ppl(t.rotation_gain, t.gain, P_hat[0], P_hat[1], *S_hat)
        return pp.u_pl(t.gain, P_hat[0], *S_hat)

    def distances_mm(self, P, S) -> np.ndarray:
        """The distances [mm] of the task's point(s) of ``P`` to the line through ``S``."""
        n = 2 if self.two else 1
        return np.array([1e3 * pp.distance_to_line(P[i], *S) for i in range(n)])

    @staticmethod
    def angle_deg(P, S) -> float:
        """The angle between P2 - P1 and S2 - S1 [deg]."""
        a, b = P[1] - P[0], S[1] - S[0]
        return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b)))

    def error_jacobian(self, P_hat, S_hat) -> np.ndarray:
        """``dE/du`` at the controller's points: 3x6 (29) or 6x6 (E_ppl)."""
        if self.two:
            return pp.E_ppl_rate(P_hat[0], P_hat[1], *S_hat)
        return pp.E_pl_rate(P_hat[0], *S_hat)

    def task_sample(self, seen: Seen, belief: StationBelief) -> Sample:
        P_hat, S_hat = self.points(belief)
        u = self.regulator(P_hat, S_hat) + self.added(P_hat, S_hat)
        seen_mm = self.distances_mm(P_hat, S_hat)
        P, S = seen.extra["tools_world"], self.world.S
        true = self.distances_mm(P, S)
        velocity = u[:3] + np.cross(u[3:], P_hat[0])  # (12): of P1, as the controller sees it
        extra = {
            "d1_mm": seen_mm[0],
            "angle_deg": self.angle_deg(P, S),
            "d_true_mm": float(true.max()),
        }
        if self.two:
            extra["d2_mm"] = seen_mm[1]
        return Sample(
            float(seen_mm.max()),
            float(true.max()),
            u,
            frame_on_hand(self.frame, self.world.arm),
            float(np.linalg.norm(velocity)),
            extra,
            decaying_mm=float(seen_mm[0]),
        )

    def settled(self, sample: Sample) -> bool:
        """On the line (and, the first time, where: for the free travel); the run converges
        there unless a motion is added."""
        on = sample.error_mm < self.task.tolerance_mm
        if on and self.settled_at is None:
            arm = self.world.arm
            self.settled_at = (self.world.tool_world().copy(), arm.T_world_ee()[:3, :3].copy())
        return on and not self.moving

    def free_travel(self) -> tuple[float, float]:
        """Since the run first reached the line: P1's travel along it [mm], the hand's turn
        about it [deg] (true)."""
        if self.settled_at is None:
            return 0.0, 0.0
        P1, R = self.settled_at
        d = self.line_direction
        travel = 1e3 * float((self.world.tool_world() - P1) @ d)
        turn = geo.rotation_to_angle_axis(self.world.arm.T_world_ee()[:3, :3] @ R.T) @ d
        return travel, float(np.degrees(turn))


def rank_and_singular_values(J: np.ndarray) -> tuple[int, np.ndarray]:
    """The rank of ``J`` (singular values above :data:`RANK_TOL` times the largest) and its
    singular values."""
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > RANK_TOL * s[0])), s


# --- 5: the arm ------------------------------------------------------------------------------


class BelievedFrameHold:
    """Stage 5: the arm holds the screw in ``frame`` where the controller believes it is on
    the hand (:func:`frame_on_hand`, at the moment it acts); the believed model's resolved
    rate moves the true arm (:class:`~app.robot.kinematic_error.ArmWithBelief`).
    ``limited``: whether its latest motion hit a joint limit."""

    def __init__(self, frame: ScrewFrame):
        self.frame = ScrewFrame(frame)
        self.limited = False

    def act(self, world, screw: np.ndarray, duration: float) -> bool:
        arm = world.arm
        self.limited = arm.apply(screw, frame_on_hand(self.frame, arm), duration).limited
        return self.limited

"""The stages of servoing with two fixed cameras (tutorial V-E): the world they act on, and
sense, extract, estimate, the laws (56) and (57)-(59), and act.

* world (:class:`StereoCell`): a device (the Panda, or the ideal device) holding a rigid tool
  whose points are known in the hand frame, the rig's cameras, points fixed in the world;
* sense (:class:`RigProjections`): each camera's true projection of the tool points and of
  the fixed points; a point behind a camera or off its image stops the run;
* extract (:class:`MeasuredPixels`): those pixels plus seeded Gaussian noise;
* estimate (:class:`BelievedCameras`): what the *believed* cameras make of the measured
  pixels (:class:`Sight`): image-plane coordinates through the believed intrinsics, the tool
  points triangulated (36) through the believed poses. Calibration errors live here only;
* law: :class:`StackedPointLaw`, ``u = K J^+ (f_d - f)`` on the stacked (47) of (56)
  (V-E-1), or :class:`PointToLineLaw`, ``u = -K J^+ e`` on the triple products (57)-(59)
  (V-E-2). Both also record the state their command led to (:class:`Outcome`);
* act (:class:`ToolScrew`): the device holds the screw about the tool point, base axes.

:class:`StereoServo` is the pipeline both loops are: it completes each sample's record with
the law's outcome once the device has moved, and stops on it.

Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels at the edges. Camera
poses are ``T_world_cam`` (OpenCV axes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from app.control import stereo as sv
from app.control.pbvs_point import distance_to_line
from app.control.stereo import LineTask
from app.core import geometry as geo
from app.core.camera import Projection
from app.core.fault import ServoFault, raise_view_fault
from app.estimation.stereo import triangulate_rig
from app.robot.devices import Device, PandaArm
from app.sim.pipeline import Command, LoopSettings, Pipeline, Seen
from app.sim.stages.extract import ProjectionWithNoise
from app.sim.trace import Trace
from app.world.configurations import reach
from app.world.stereo_rig import RigCamera, StereoRig

__all__ = [
    "BelievedCameras",
    "MeasuredPixels",
    "Outcome",
    "PointToLineLaw",
    "RigProjections",
    "Sight",
    "StackedPointLaw",
    "StereoCell",
    "StereoServo",
    "ToolScrew",
    "epipolar_residual",
    "image_coordinates",
    "panda_holding",
    "point_velocity",
    "stacked_jacobian_px",
]

TOOL, FIXED = "tool", "fixed"  # the two point sets each camera sees


def set_name(cam: RigCamera, group: str) -> str:
    """The name of camera ``cam``'s point set ``group`` in :attr:`Seen.projections`."""
    return f"{cam.name}/{group}"


class StereoCell:
    """The true world of two fixed cameras watching a tool (V-E).

    ``device`` holds a rigid tool whose points ``tool_ee`` (N,3) [m] are given in its hand
    frame; ``rig``'s true cameras make the images (what is believed of them is the estimate's,
    not the world's); ``fixed_world`` (M,3) [m]: points fixed in the world that the cameras
    see too (the stationing points of V-E-2; none for a point goal).
    """

    def __init__(
        self,
        device: Device,
        rig: StereoRig,
        tool_ee: np.ndarray,
        fixed_world: np.ndarray | None = None,
    ):
        self.device = device
        self.rig = rig
        self.tool_ee = np.array(tool_ee, dtype=float).reshape(-1, 3)
        self.fixed_world = np.zeros((0, 3)) if fixed_world is None else np.array(fixed_world)

    def tool_world(self) -> np.ndarray:
        """The tool's points (N,3) [m] in the world, now."""
        return geo.transform_points(self.device.T_world_ee(), self.tool_ee)


@lru_cache(maxsize=8)
def _panda_q(tool_ee: tuple, P_world: tuple, R_world_ee: tuple) -> tuple:
    arm = PandaArm()
    R = np.array(R_world_ee)
    goal = geo.make_pose(R, np.array(P_world) - R @ np.array(tool_ee))
    q, residual = reach(arm.model, arm.ee_id, goal, arm.q, iterations=200)
    if residual > 1e-9:
        raise ValueError(f"the Panda cannot hold its tool point at {list(P_world)} m")
    return tuple(q)


def panda_holding(tool_ee, P_world, R_world_ee) -> PandaArm:
    """The Panda with tool point ``tool_ee`` [m] (hand frame) at ``P_world`` [m] and its
    hand turned ``R_world_ee``, reached from its home posture
    (:func:`app.world.configurations.reach`; cached)."""
    key = (tuple(map(float, tool_ee)), tuple(map(float, P_world)),
           tuple(tuple(map(float, row)) for row in np.asarray(R_world_ee)))  # fmt: skip
    return PandaArm(q=np.array(_panda_q(*key)))


# --- stage 1: sense ----------------------------------------------------------------------------
def _check_seen(cam: RigCamera, proj: Projection, names: Sequence[str]) -> None:
    camera = cam.name.replace("{", "{{").replace("}", "}}")  # a literal in the templates
    raise_view_fault(
        proj,
        behind="{name} is behind " + camera + ": it cannot be seen",
        outside="{name} left " + camera + "'s image at ({u:.0f}, {v:.0f}) px",
        runaway="diverged: {name} is {z:.0f} m from " + camera,
        names=names,
    )


class RigProjections:
    """Stage 1: each camera's true projection of the tool points (where the device holds them
    now), then of the fixed points, camera by camera (the order the noise is drawn in);
    :class:`ServoFault` when one is behind a camera or off its image.

    ``tool_names``, ``fixed_names``: what the stop reason calls each point ("P1", "S2").
    ``Seen.extra["cameras"]``: each point set's camera. ``Seen.T_cam_target`` is the world
    (where the goal is fixed) in camera 1.
    """

    def __init__(self, tool_names: Sequence[str], fixed_names: Sequence[str] = ()):
        self.tool_names = tuple(tool_names)
        self.fixed_names = tuple(fixed_names)

    def sense(self, world: StereoCell) -> Seen:
        P = world.tool_world()
        projections: dict[str, Projection] = {}
        cameras: dict[str, RigCamera] = {}
        for group, points, names in (
            (TOOL, P, self.tool_names),
            (FIXED, world.fixed_world, self.fixed_names),
        ):
            if not len(points):
                continue
            for cam in world.rig.cameras:
                proj = cam.project(points)
                _check_seen(cam, proj, names)
                projections[set_name(cam, group)] = proj
                cameras[set_name(cam, group)] = cam
        return Seen(world.rig[0].T_cam_world, projections, {"cameras": cameras})


# --- stage 2: extract --------------------------------------------------------------------------
class MeasuredPixels(ProjectionWithNoise):
    """Stage 2: :class:`~app.sim.stages.extract.ProjectionWithNoise`, and
    :class:`ServoFault` when a noisy pixel falls off its camera's sensor."""

    def extract(
        self, seen: Seen, rng: np.random.Generator, settings: LoopSettings
    ) -> dict[str, np.ndarray]:
        out = super().extract(seen, rng, settings)
        for name, px in out.items():
            cam = seen.extra["cameras"][name]
            if not np.all(cam.intrinsics.in_image(px)):
                raise ServoFault(f"a measured point fell off {cam.name}'s sensor")
        return out


# --- stage 3: estimate -------------------------------------------------------------------------
class Sight:
    """What the believed cameras make of measured pixels: one sample of a stereo servo.

    ``px_tool``, ``px_station``: per camera, the measured pixels (N,2) of the tool points and
    (M,2) of the stationing points (NaN where unseen); ``uv_*``: their image-plane coordinates
    [m] through the believed intrinsics; ``focals``: the believed focal lengths [m]; ``rig``:
    the believed rig.
    """

    def __init__(
        self,
        rig: StereoRig,
        px_tool: Sequence[np.ndarray],
        px_station: Sequence[np.ndarray] | None = None,
    ):
        self.rig = rig
        self.px_tool = list(px_tool)
        self.px_station = list(px_station) if px_station is not None else []
        self.seen = all(np.all(np.isfinite(p)) for p in (*self.px_tool, *self.px_station))
        self.uv_tool = [c.believed_uv(p) for c, p in zip(rig.cameras, self.px_tool, strict=True)]
        stations = zip(rig.cameras, self.px_station, strict=True) if self.px_station else ()
        self.uv_station = [c.believed_uv(p) for c, p in stations]  # none for a point goal
        self.focals = [c.intrinsics_believed.focal_m for c in rig.cameras]

    @classmethod
    def measured(
        cls,
        rig: StereoRig,
        P_tool: np.ndarray,
        S: np.ndarray,
        noise_px: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> Sight:
        """The rig measures the tool points ``P_tool`` and the stationing points ``S`` (world
        [m]) with ``noise_px`` [px] of noise (tool points first), and believes them."""
        return cls(rig, rig.measure(P_tool, noise_px, rng), rig.measure(S, noise_px, rng))

    @cached_property
    def tool_triangulated(self) -> np.ndarray:
        """The tool points (N,3) [m] triangulated (36) through the believed cameras."""
        return triangulate_rig(self.rig, self.px_tool).points_a

    def distances_px(self, tasks: Sequence[LineTask]) -> np.ndarray:
        """Each task's image distance in each camera [px, believed pixel size]: point to line."""
        out = []
        for task in tasks:
            for cam, tool, st in zip(self.rig.cameras, self.uv_tool, self.uv_station, strict=True):
                d = sv.image_line_distance(st[task.line[0]], st[task.line[1]], tool[task.point])
                out.append(d / cam.intrinsics_believed.pixel_size_m[0])
        return np.array(out)

    def jacobian(self, tasks: Sequence[LineTask]) -> tuple[np.ndarray, np.ndarray]:
        """(J, e): (59) and (58) for the tool screw about the triangulated tip, base axes."""
        P_est = self.tool_triangulated
        T_world_F = geo.make_pose(None, P_est[0])
        T_cams_F, depths = [], []
        for cam in self.rig.cameras:
            T_cam_world = cam.T_cam_world_believed
            T_cams_F.append(T_cam_world @ T_world_F)
            depths.append(geo.transform_points(T_cam_world, P_est)[:, 2])
        J = sv.line_jacobian(self.uv_tool, self.uv_station, depths, self.focals, T_cams_F, tasks)
        e = sv.line_errors(self.uv_tool, self.uv_station, self.focals, tasks)
        return J, e


class BelievedCameras:
    """Stage 3: the :class:`Sight` of the measured pixels through the believed ``rig`` (which
    may be replaced between two samples: calibration errors are live)."""

    def __init__(self, rig: StereoRig):
        self.rig = rig

    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> Sight:
        cams = self.rig.cameras
        station = [features[set_name(c, FIXED)] for c in cams if set_name(c, FIXED) in features]
        return Sight(self.rig, [features[set_name(c, TOOL)] for c in cams], station or None)


# --- stage 4: the laws -------------------------------------------------------------------------
@dataclass
class Outcome:
    """What a law's last command led to, measured once the device has moved: ``columns`` of
    the sample's record that describe the state after the move; ``converged``: the law's
    criterion is met there; ``stop``: a reason to end the run there."""

    columns: dict[str, Any]
    converged: bool = False
    stop: str | None = None


def image_coordinates(rig: StereoRig, px: Sequence[np.ndarray]) -> np.ndarray:
    """f = [u1, v1, u2, v2] [m] (56) of the first point in each camera's pixels ``px``
    (per camera (1,2) or more), through ``rig``'s believed intrinsics."""
    return np.concatenate([cam.believed_uv(q[0]) for cam, q in zip(rig.cameras, px, strict=True)])


def stacked_jacobian_px(rig: StereoRig, px: Sequence[np.ndarray]) -> np.ndarray:
    """The 4x6 Jacobian of V-E-1 at measured pixels ``px`` (per camera (1,2)): (47) stacked,
    ``f_dot = J r_dot`` with ``r_dot`` the tool's screw in the base frame
    (:func:`app.control.stereo.stacked_point_jacobian` with F the base). Everything in it is
    believed: image coordinates through the believed intrinsics, depths of the point
    triangulated (36) through the believed cameras."""
    P_est = triangulate_rig(rig, px).points_a[0]
    return sv.stacked_point_jacobian(
        [cam.believed_uv(q[0]) for cam, q in zip(rig.cameras, px, strict=True)],
        [geo.transform_points(cam.T_cam_world_believed, P_est[None])[0, 2] for cam in rig.cameras],
        [cam.intrinsics_believed.focal_m for cam in rig.cameras],
        [cam.T_cam_world_believed for cam in rig.cameras],
    )


def point_velocity(rig: StereoRig, px, f_goal, gain: float, rows: Sequence[int]) -> np.ndarray:
    """V-E: the point's velocity [m/s] ``u = K J^+ (f_d - f)`` on the rows ``rows`` of
    ``[u1, v1, u2, v2]`` of J's translation block (4x3), at measured pixels ``px``, through
    the believed ``rig``; ``gain`` K [1/s]."""
    J3 = stacked_jacobian_px(rig, px)[:, :3][rows]
    e = (f_goal - image_coordinates(rig, px))[rows]
    return gain * np.linalg.pinv(J3) @ e


def epipolar_residual(rig: StereoRig, f: np.ndarray) -> float:
    """x2^T E x1 for the pair f = [u1, v1, u2, v2] [m], x_i = [u_i/lambda, v_i/lambda, 1]
    (``rig``'s true cameras): zero exactly when the two rays meet."""
    x1 = np.append(f[:2] / rig[0].intrinsics.focal_m, 1.0)
    x2 = np.append(f[2:] / rig[1].intrinsics.focal_m, 1.0)
    return float(x2 @ rig.essential() @ x1)


class StackedPointLaw:
    """Stage 4 of V-E-1: ``u = K J^+ (f_d - f)`` (56) on ``rows`` of ``f = [u1, v1, u2, v2]``
    through the believed cameras, the screw ``[u; 0]`` (the tool point's velocity, base axes;
    the hand does not turn).

    ``goal_px``: per camera, the pixels (1,2) taught at the goal S (f_d is what the believed
    cameras make of them: the goal is seen, not predicted); ``goal`` [m]: S, for the record.
    Records, after the move: the point ``x, y, z`` [m], ``error_3d_m``, the ``epipolar``
    residual of its true image pair, ``error_image_m`` = |f_d - f|; the run has converged when
    the point is within ``tolerance_m`` of S.
    """

    COLUMNS = ("x", "y", "z", "error_3d_m", "epipolar", "error_image_m")

    def __init__(self, goal_px, goal, gain: float, rows: Sequence[int], tolerance_m: float):
        self.goal_px = [np.array(q, dtype=float) for q in goal_px]
        self.goal = np.array(goal, dtype=float)
        self.gain = gain  # K [1/s]
        self.rows = list(rows)
        self.tolerance_m = tolerance_m
        self.sight: Sight | None = None  # what the last command was computed from

    def f_goal(self, rig: StereoRig) -> np.ndarray:
        """f_d (56) [m]: the taught pixels through the believed intrinsics of ``rig``."""
        return image_coordinates(rig, self.goal_px)

    def meta(self, settings: LoopSettings) -> dict:
        return {}

    def command(self, seen: Seen, features, sight: Sight, settings: LoopSettings) -> Command:
        self.sight = sight
        u = point_velocity(sight.rig, sight.px_tool, self.f_goal(sight.rig), self.gain, self.rows)
        return Command(np.concatenate([u, np.zeros(3)]), dict.fromkeys(self.COLUMNS, np.nan))

    def outcome(self, world: StereoCell) -> Outcome:
        """The point after the last command's move, what the cameras see of it (through the
        cameras believed then), and its errors."""
        believed = self.sight.rig
        f_goal = self.f_goal(believed)
        P = world.tool_world()[0]
        px = [cam.measure(P[None]) for cam in world.rig.cameras]
        f = image_coordinates(believed, px)
        err = float(np.linalg.norm(P - self.goal))
        seen = bool(np.all(np.isfinite(f)))
        f_true = image_coordinates(world.rig, px)
        columns = dict(x=P[0], y=P[1], z=P[2], error_3d_m=err,
                       epipolar=epipolar_residual(world.rig, f_true) if seen else np.nan,
                       error_image_m=float(np.linalg.norm(f_goal - f)))  # fmt: skip
        return Outcome(columns, converged=err < self.tolerance_m)


class PointToLineLaw:
    """Stage 4 of V-E-2: ``u = -K J^+ e`` on the triple products (57) of ``tasks`` stacked as
    (58), with their Jacobian (59): a screw about the triangulated tip, base axes.

    ``lines``: the line of each tool point in the record (one task per tool point). Records
    ``rows`` (of (58): which task the sample served), ``sigma_ratio`` of J, and after the
    move: the worst image distance ``image_px`` [px], each tool point's 3D distance to its
    line ``P{i}_to_line_mm``, and ``P1_world`` [m] (the tip's path). The run has converged
    when every image point of the task is within ``tolerance_px`` of its image line.
    """

    def __init__(
        self,
        tasks: Sequence[LineTask],
        gain: float,
        tolerance_px: float,
        lines: Sequence[LineTask],
    ):
        self.tasks = tuple(tasks)
        self.gain = gain  # K [1/s]
        self.tolerance_px = tolerance_px
        self.lines = tuple(lines)
        self.sight: Sight | None = None  # what the last command was computed from
        self.served: tuple[LineTask, ...] = ()  # the tasks of the last command

    @property
    def columns(self) -> dict[str, tuple[int, ...]]:
        """The record's columns and their sample shapes."""
        to_line = {f"P{t.point + 1}_to_line_mm": () for t in self.lines}
        return {"rows": (), "image_px": (), "sigma_ratio": (), **to_line, "P1_world": (3,)}

    def meta(self, settings: LoopSettings) -> dict:
        return {}

    def command(self, seen: Seen, features, sight: Sight, settings: LoopSettings) -> Command:
        tasks = self.tasks
        self.sight, self.served = sight, tasks
        J, e = sight.jacobian(tasks)
        u = -self.gain * np.linalg.pinv(J) @ e  # screw about the tip, base axes [m/s, rad/s]
        s = np.linalg.svd(J, compute_uv=False)
        columns = {name: np.nan for name in self.columns}
        columns.update(rows=2 * len(tasks), sigma_ratio=float(s[-1] / s[0]))
        columns["P1_world"] = np.full(3, np.nan)
        return Command(u, columns)

    def outcome(self, world: StereoCell) -> Outcome:
        """The tool after the last command's move: its image distances to the lines of the
        tasks served (through the cameras believed then), its 3D distances."""
        believed, tasks = self.sight.rig, self.served
        P, S = world.tool_world(), world.fixed_world
        cams = world.rig.cameras
        after = Sight(believed, [c.measure(P) for c in cams], [c.measure(S) for c in cams])
        dist_px = after.distances_px(tasks) if after.seen else np.full(2 * len(tasks), np.nan)
        columns = {"image_px": float(np.max(dist_px))}
        for t in self.lines:
            A, B = S[t.line[0]], S[t.line[1]]
            columns[f"P{t.point + 1}_to_line_mm"] = 1e3 * distance_to_line(P[t.point], A, B)
        columns["P1_world"] = P[0]
        if not after.seen:
            return Outcome(columns, stop="a point left a camera's image")
        return Outcome(columns, converged=columns["image_px"] < self.tolerance_px)


# --- stage 5: act ------------------------------------------------------------------------------
class ToolScrew:
    """Stage 5: the device holds the screw about tool point ``point`` (where the hand's
    kinematics and the tool's model put it, now), in base axes. ``limited``: the last report
    of a joint position or velocity limit (None while none was met)."""

    def __init__(self, point: int = 0):
        self.point = point
        self.limited = None

    def act(self, world: StereoCell, screw: np.ndarray, duration: float) -> bool:
        T_world_ee = world.device.T_world_ee()
        T_ee_F = geo.inverse(T_world_ee) @ geo.make_pose(None, world.tool_world()[self.point])
        report = world.device.apply(screw, T_ee_F, duration)
        if report.limited:
            self.limited = report
        return report.limited


# --- the loop both compose ---------------------------------------------------------------------
class StereoServo(Pipeline):
    """A stereo servo: the pipeline of a :class:`StereoCell` whose law also gives the
    :class:`Outcome` of each command. ``step()`` for the UI, ``run()`` headless.

    Each sample's record holds the law's columns of the command and, completed once the
    device has moved, those of its outcome; the run stops there when the outcome says so.
    ``run_steps``: what a headless run takes at most (the browser's run goes on to
    ``settings.max_steps``); ``metrics()``: the last sample's columns (those of
    ``metric_columns``). The record's kind is ``scene``.
    """

    def __init__(
        self,
        cell: StereoCell,
        sense: RigProjections,
        believed: StereoRig,
        law,
        columns: dict[str, tuple[int, ...]],
        metric_columns: Sequence[str],
        settings: LoopSettings,
        run_steps: int,
        seed: int = 0,
        meta: dict | None = None,
        draw=None,
    ):
        super().__init__(
            world=cell,
            sense=sense,
            extract=MeasuredPixels(),
            estimate=BelievedCameras(believed),
            law=law,
            act=ToolScrew(0),
            settings=settings,
            columns={**columns, "limited": ()},
            seed=seed,
            meta=meta,
            draw=draw,
            kind="scene",
        )
        self.metric_columns = tuple(metric_columns)
        self.run_steps = run_steps

    @property
    def cell(self) -> StereoCell:
        return self.world

    @property
    def rig(self) -> StereoRig:
        """The true rig (its cameras make the images)."""
        return self.world.rig

    @property
    def believed(self) -> StereoRig:
        """The rig the controller believes (assigning one changes the belief at the next
        sample)."""
        return self.estimate.rig

    @believed.setter
    def believed(self, rig: StereoRig) -> None:
        self.estimate.rig = rig

    @property
    def limited(self):
        """The last report of a joint position or velocity limit met (None if none was)."""
        return self.act.limited

    def acted(self) -> None:
        """The sample's record completed with the state its command led to; the run stops
        there if the outcome says so."""
        after = self.law.outcome(self.world)
        for name, value in after.columns.items():
            self.recorder.rows[name][-1] = value
        if after.stop is not None:
            self._stop(after.stop)
        elif after.converged and self.settings.stop_on_convergence:
            self._stop("converged")

    def run(self) -> Trace:
        """Up to ``run_steps`` samples (fewer if the run stops); the trace."""
        for _ in range(self.run_steps):
            if not self.step() or self.stopped:
                break
        return self.trace()

    def metrics(self) -> dict:
        """What the run achieved: the time and the :attr:`metric_columns` of its last sample,
        and its stop reason ("running" while it goes on)."""
        trace = self.trace()
        out: dict = {}
        if len(trace):
            out["t"] = float(trace.t[-1])
            out.update({name: float(trace.columns[name][-1]) for name in self.metric_columns})
        out["stop_reason"] = trace.stop_reason
        return out

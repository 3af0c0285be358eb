"""The position-based servo loop with the target pose estimated from the image (Section IV-B).

One tick at sample period ``T`` (the stages of :mod:`app.sim.servo_loop`):

1. **sense**: the true camera (on the hand, or standing in the world) projects the target's
   four points and, when the end-effector is observed, the four points of a marker on the
   hand;
2. **extract**: measured pixels = true pixels + Gaussian noise (seeded);
3. **estimate**: the target pose ``c_x_t`` (and the marker's, hence ``c_x_e``) by
   ``cv2.solvePnP`` on the measured pixels with the *estimated* intrinsics (four coplanar
   points give a unique pose, Section IV-C); the believed camera mount (``e_x_c`` on the hand,
   ``0_x_c`` standing) enters the error as the setup requires;
4. **control**: the pose error ``e_x_e*`` (32) and the angle-axis law (33)-(34) in
   end-effector coordinates (:mod:`app.control.pbvs_pose`);
5. **act**: the screw passes the latency line and is held by the device as a Cartesian
   linear move holds it (:func:`straight_hold_screw`): the end-effector's origin goes along a
   straight line at the commanded velocity while it turns; no calibration is needed to apply
   a screw given in the end-effector's own frame.

A run never raises on a bad state: a feature leaving the image, a point behind the camera, a
failed pose estimate or a runaway command stop it with a readable ``stop_reason``. It is a
pure function of the scene, the settings and the seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from app.control import pbvs_pose
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics, Projection
from app.robot.devices import Device
from app.sim.servo_loop import LatencyLine, LoopSettings, RunState, command_fault, view_fault
from app.sim.trace import Trace, TraceRecorder
from app.sim.trace import metrics as image_metrics
from app.world.scene import square_target

__all__ = [
    "ECL",
    "PNP_METHODS",
    "SETUPS",
    "PoseObservation",
    "PoseScene",
    "PoseServoLoop",
    "PoseSettings",
    "PoseTrace",
    "chord_deviation",
    "estimate_square_pose",
    "straight_hold_screw",
]

SETUPS = ("eye-in-hand EOL", "fixed EOL", "fixed ECL")
ECL = "fixed ECL"
PNP_METHODS = ("ITERATIVE", "IPPE_SQUARE")  # see estimate_square_pose
# app.world.scene.square_target's order (-,-), (+,-), (+,+), (-,+) to IPPE_SQUARE's required
# (-,+), (+,+), (+,-), (-,-).
_IPPE_ORDER = [3, 2, 1, 0]


def estimate_square_pose(
    side_m: float,
    px: np.ndarray,
    intrinsics: Intrinsics,
    method: str = "IPPE_SQUARE",
    guess: np.ndarray | None = None,
) -> np.ndarray | None:
    """``T_cam_square`` from the pixels (4,2) of a square's corners, or None if it fails.

    The corners are those of :func:`app.world.scene.square_target` (side ``side_m`` [m]), in its
    order; ``intrinsics.K`` is the camera the controller believes (no lens distortion).

    * ``IPPE_SQUARE``: the planar square's closed form. Of its two solutions (which a nearly
      fronto-parallel square can hardly tell apart) OpenCV returns the one with the smaller
      reprojection error, afresh at every sample: with noise, or a wrong principal point,
      the estimate may flip between the two. Where OpenCV 5.1's IPPE_SQUARE returns NaN
      (exactly mirror-symmetric views, e.g. a square turned about one image axis only) the
      general planar IPPE is used.
    * ``ITERATIVE``: Levenberg-Marquardt on the reprojection error from ``guess`` (the
      previous estimate); without one, the IPPE_SQUARE solution.

    None when no pose is found in front of the camera.
    """
    if method not in PNP_METHODS:
        raise ValueError(f"pnp method {method!r}: expected one of {PNP_METHODS}")
    h = side_m / 2.0
    obj = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    img = np.asarray(px, dtype=float).reshape(4, 2)[_IPPE_ORDER]
    K = intrinsics.K
    if method == "ITERATIVE" and guess is not None:
        T = _solve_pnp(obj, img, K, cv2.SOLVEPNP_ITERATIVE, guess)
    else:
        T = _solve_pnp(obj, img, K, cv2.SOLVEPNP_IPPE_SQUARE)
        if T is None:
            T = _solve_pnp(obj, img, K, cv2.SOLVEPNP_IPPE)
    return T if T is not None and T[2, 3] > 0 else None


def _solve_pnp(obj, img, K, flag: int, guess: np.ndarray | None = None) -> np.ndarray | None:
    """One ``cv2.solvePnP`` (from ``guess`` if given) as a pose; None on an error or NaN."""
    try:
        if guess is not None:
            rvec0 = cv2.Rodrigues(np.asarray(guess[:3, :3], dtype=float))[0]
            tvec0 = np.asarray(guess[:3, 3], dtype=float).reshape(3, 1).copy()
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, rvec0, tvec0, True, flag)
        else:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=flag)
    except cv2.error:
        return None
    if not ok or not (np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
        return None
    return geo.make_pose(cv2.Rodrigues(rvec)[0], np.asarray(tvec, dtype=float).reshape(3))


def straight_hold_screw(screw_ee: np.ndarray, duration: float) -> np.ndarray:
    """The screw in e that, held for ``duration`` [s], moves e as ``screw_ee`` asks, sampled.

    ``screw_ee = [^eT; ^eOmega]``: the velocity of e's origin and e's angular velocity, in e
    coordinates at the sample. Held as a Cartesian linear move holds them (origin velocity
    and angular velocity fixed in the base over the period) they give the displacement
    ``D = (exp(^eOmega dt), ^eT dt)``: the origin ends on the straight line it was sent
    along. A screw held in e itself would move the origin on a helix instead (by about
    ``|T| |Omega| dt^2 / 2`` per period). The result is ``log(D) / dt``, which reaches ``D``
    exactly when held in e for ``dt``.
    """
    screw_ee = np.asarray(screw_ee, dtype=float)
    D = geo.make_pose(geo.angle_axis_to_rotation(screw_ee[3:] * duration), screw_ee[:3] * duration)
    return geo.log_pose(D) / duration


def chord_deviation(path: np.ndarray) -> float:
    """The largest distance [m] of a polyline's points (M,3) from its chord (first to last).

    0 for a straight path. If the path ends where it began, the distance from that point.
    """
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) < 2:
        return 0.0
    d = path - path[0]
    chord = path[-1] - path[0]
    length = float(np.linalg.norm(chord))
    if length < 1e-12:
        return float(np.linalg.norm(d, axis=1).max())
    along = d @ (chord / length)
    return float(np.linalg.norm(d - np.outer(along, chord / length), axis=1).max())


@dataclass
class PoseObservation:
    """What the true camera sees at one instant."""

    T_world_cam: np.ndarray
    T_cam_target: np.ndarray
    T_cam_marker: np.ndarray | None  # None when the scene has no marker
    target: Projection
    marker: Projection | None


class PoseScene:
    """The true world: a device, a target, a camera on the hand or standing, a hand marker.

    ``T_world_cam_fixed`` None: the camera rides on the end-effector (``device.T_ee_cam``);
    otherwise it stands there. ``T_ee_marker`` (or None): a square marker of side
    ``marker_side_m`` fixed to the end-effector, for a standing camera to observe it.
    """

    def __init__(
        self,
        device: Device,
        camera: Camera,
        T_world_target: np.ndarray,
        target_side_m: float,
        T_target_ee_star: np.ndarray,
        T_world_cam_fixed: np.ndarray | None = None,
        T_ee_marker: np.ndarray | None = None,
        marker_side_m: float = 0.08,
    ):
        self.device = device
        self.camera = camera
        self.T_world_target = np.array(T_world_target, dtype=float)
        self.target_side_m = float(target_side_m)
        self.points_target = square_target(target_side_m)
        self.T_target_ee_star = np.array(T_target_ee_star, dtype=float)
        self.T_world_cam_fixed = None if T_world_cam_fixed is None else np.array(T_world_cam_fixed)
        self.T_ee_marker = None if T_ee_marker is None else np.array(T_ee_marker, dtype=float)
        self.marker_side_m = float(marker_side_m)
        self.points_marker = square_target(marker_side_m)

    @property
    def eye_in_hand(self) -> bool:
        return self.T_world_cam_fixed is None

    def T_world_cam(self) -> np.ndarray:
        if self.T_world_cam_fixed is None:
            return self.device.T_world_cam()
        return self.T_world_cam_fixed

    def T_mount(self) -> np.ndarray:
        """The camera's true mount: ``e_x_c`` on the hand, ``0_x_c`` standing."""
        return self.device.T_ee_cam if self.eye_in_hand else self.T_world_cam_fixed

    def T_world_ee_star(self) -> np.ndarray:
        """The stationing pose in the world: ``x_t o t_x_e*``."""
        return self.T_world_target @ self.T_target_ee_star

    def T_world_marker(self) -> np.ndarray | None:
        if self.T_ee_marker is None:
            return None
        return self.device.T_world_ee() @ self.T_ee_marker

    def T_world_cam_at_goal(self) -> np.ndarray:
        """Where the camera is when the end-effector is at e* (a standing camera: where it is)."""
        if self.T_world_cam_fixed is None:
            return self.T_world_ee_star() @ self.device.T_ee_cam
        return self.T_world_cam_fixed

    def observe(self, T_world_ee: np.ndarray | None = None) -> PoseObservation:
        """The true projections with the end-effector at ``T_world_ee`` (default: where it is)."""
        T_world_ee = self.device.T_world_ee() if T_world_ee is None else T_world_ee
        if self.T_world_cam_fixed is None:
            T_world_cam = T_world_ee @ self.device.T_ee_cam
        else:
            T_world_cam = self.T_world_cam_fixed
        T_cam_world = geo.inverse(T_world_cam)
        T_cam_target = T_cam_world @ self.T_world_target
        target = self.camera.project(geo.transform_points(T_cam_target, self.points_target))
        T_cam_marker = marker = None
        if self.T_ee_marker is not None:
            T_cam_marker = T_cam_world @ T_world_ee @ self.T_ee_marker
            marker = self.camera.project(geo.transform_points(T_cam_marker, self.points_marker))
        return PoseObservation(T_world_cam, T_cam_target, T_cam_marker, target, marker)


@dataclass
class PoseSettings:
    """What the controller believes and its gains; any field may change between two ticks."""

    k1: float = 1.0  # rotation gain [1/s], eq (33)
    k2: float = 1.0  # translation gain [1/s], eq (34)
    pnp: str = "ITERATIVE"  # one of PNP_METHODS
    intrinsics: Intrinsics = field(default_factory=Intrinsics)  # the believed camera
    # The believed camera mount: e_x_c on the hand, 0_x_c standing (None: the true one).
    T_mount: np.ndarray | None = None
    tolerance_mm: float = 0.5  # converged when the estimated error is below both tolerances
    tolerance_deg: float = 0.05


@dataclass
class PoseTrace(Trace):
    """A PBVS run: :class:`~app.sim.trace.Trace`'s columns, plus per sample

    ``T_world_ee`` (N,4,4) the true end-effector pose; ``T_hat_cam_target`` (N,4,4) the
    target pose estimated from the image;
    ``error_estimated`` and ``error_true`` (N,6): ``[t; theta k]`` [m, rad] of the estimated
    and of the true ``e_x_e*``; ``velocity_ee`` (N,6) the commanded screw in e coordinates.
    Here ``velocity_cam`` is that screw expressed in the camera frame, ``features_px`` the
    points the estimate used (target, then marker), ``condition`` NaN (no Jacobian is
    inverted). :func:`app.sim.trace.load` reads back the common columns only.
    """

    T_world_ee: np.ndarray = field(default_factory=lambda: np.empty((0, 4, 4)))
    T_hat_cam_target: np.ndarray = field(default_factory=lambda: np.empty((0, 4, 4)))
    error_estimated: np.ndarray = field(default_factory=lambda: np.empty((0, 6)))
    error_true: np.ndarray = field(default_factory=lambda: np.empty((0, 6)))
    velocity_ee: np.ndarray = field(default_factory=lambda: np.empty((0, 6)))

    EXTRA = ("T_world_ee", "T_hat_cam_target", "error_estimated", "error_true",
             "velocity_ee")  # fmt: skip

    def _npz_dict(self) -> dict:
        out = super()._npz_dict()
        out.update({name: getattr(self, name) for name in self.EXTRA})
        return out

    def _columns(self) -> list[tuple[str, np.ndarray]]:
        cols = super()._columns()
        n = len(self)
        for name in self.EXTRA:  # widths named: an empty run has no shape to infer them from
            width = 16 if name.startswith("T_") else 6
            arr = np.asarray(getattr(self, name), dtype=float).reshape(n, width)
            cols += [(f"{name}_{i}", arr[:, i]) for i in range(arr.shape[1])]
        return cols

    def metrics(self, tolerance_px: float | None = None) -> dict:
        """What the run achieved (pose-based).

        ``converged``: the estimated error fell below the tolerances in ``meta``;
        ``final_position_error_mm`` / ``final_rotation_error_deg``: the *true* end-effector
        against e* at the last sample; ``final_estimated_*``: what the controller saw;
        ``ee_path_deviation_mm``: the largest distance of the end-effector's origin from the
        straight line between its first and last positions; ``image_straightness`` (chord /
        length of the worst image path) from :func:`app.sim.trace.metrics`.
        """
        tol_mm = float(self.meta.get("tolerance_mm", 0.5))
        tol_deg = float(self.meta.get("tolerance_deg", 0.05))
        n = len(self)
        est = self.error_estimated.reshape(n, 6)
        true = self.error_true.reshape(n, 6)
        est_mm = 1e3 * np.linalg.norm(est[:, :3], axis=1)
        est_deg = np.degrees(np.linalg.norm(est[:, 3:], axis=1))
        below = np.flatnonzero((est_mm < tol_mm) & (est_deg < tol_deg))
        out: dict = {
            "converged": bool(below.size),
            "samples_to_converge": int(below[0]) if below.size else None,
            "steps": n,
            "time_s": float(self.t[-1]) if n else 0.0,
            "stop_reason": self.stop_reason,
        }
        if n:
            out["final_position_error_mm"] = 1e3 * float(np.linalg.norm(true[-1, :3]))
            out["final_rotation_error_deg"] = float(np.degrees(np.linalg.norm(true[-1, 3:])))
            out["final_estimated_position_error_mm"] = float(est_mm[-1])
            out["final_estimated_rotation_error_deg"] = float(est_deg[-1])
            out["ee_path_deviation_mm"] = 1e3 * chord_deviation(self.T_world_ee[:, :3, 3])
        base = image_metrics(self)
        for key in ("image_straightness", "final_image_error_px", "max_depth_m"):
            if key in base:
                out[key] = base[key]
        out["joint_limits_hit"] = bool(np.any(self.limited))
        return out


class PoseServoLoop(RunState):
    """A pose-based servo loop; ``step()`` for the UI, ``run()`` headless (see the module doc).

    ``setup`` is one of :data:`SETUPS`. ``draw(loop) -> View`` makes what the browser shows.
    """

    def __init__(
        self,
        scene: PoseScene,
        setup: str,
        settings: LoopSettings,
        pose: PoseSettings,
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[PoseServoLoop], Any] | None = None,
    ):
        if setup not in SETUPS:
            raise ValueError(f"setup must be one of {SETUPS}, got {setup!r}")
        if scene.eye_in_hand != setup.startswith("eye-in-hand"):
            raise ValueError(f"setup {setup!r} does not match the scene's camera")
        if setup == ECL and scene.T_ee_marker is None:
            raise ValueError("ECL needs a marker on the end-effector")
        self.scene = scene
        self.setup = setup
        self.settings = settings
        self.pose = pose
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.latency = LatencyLine(settings.delay_frames)
        self.draw = draw
        self.k = 0
        self.stop_reason: str | None = None
        self._guess: dict[str, np.ndarray] = {}  # the previous estimates (ITERATIVE's start)
        self.desired_px = self._desired_px()
        self.recorder = TraceRecorder(dict(meta or {}), len(self.desired_px), scene.device.q.size)
        self.extra: dict[str, list] = {name: [] for name in PoseTrace.EXTRA}
        self.last_estimate: dict[str, np.ndarray] = {}  # the latest T_cam_target / T_cam_ee

    # --- state the UI binds to ---------------------------------------------------------
    @property
    def observes_ee(self) -> bool:
        return self.setup == ECL

    def T_mount_believed(self) -> np.ndarray:
        """The believed ``e_x_c`` (hand camera) or ``0_x_c`` (standing camera)."""
        if self.pose.T_mount is not None:
            return self.pose.T_mount
        return self.scene.T_mount()

    def _used(self, obs: PoseObservation) -> list[tuple[str, Projection]]:
        used = [("target", obs.target)]
        if self.observes_ee:
            used.append(("marker", obs.marker))
        return used

    def _desired_px(self) -> np.ndarray:
        """The used points' pixels with the end-effector at e* (the true camera)."""
        obs = self.scene.observe(self.scene.T_world_ee_star())
        return np.concatenate([p.px for _, p in self._used(obs)])

    # --- estimation and control (stages 3-4) -------------------------------------------
    def estimate(self, measured: dict[str, np.ndarray]) -> dict[str, np.ndarray] | str:
        """The estimated ``T_cam_target`` (and ``T_cam_ee``), or why they cannot be had."""
        s, p = self.scene, self.pose
        out = {}
        sides = {"target": s.target_side_m, "marker": s.marker_side_m}
        for name, px in measured.items():
            T = estimate_square_pose(sides[name], px, p.intrinsics, p.pnp, self._guess.get(name))
            if T is None:
                return f"the pose of the {name} could not be estimated (solvePnP {p.pnp} failed)"
            self._guess[name] = T
            out[name] = T
        result = {"T_cam_target": out["target"]}
        if "marker" in out:
            result["T_cam_ee"] = out["marker"] @ geo.inverse(s.T_ee_marker)
        return result

    def pose_error(self, est: dict[str, np.ndarray]) -> np.ndarray:
        """Eq (32) as this setup computes it from the estimates."""
        s = self.scene
        star = s.T_target_ee_star
        if self.setup == ECL:
            return pbvs_pose.pose_error_ecl(est["T_cam_ee"], est["T_cam_target"], star)
        if s.eye_in_hand:
            return pbvs_pose.pose_error_eol_eye_in_hand(
                self.T_mount_believed(), est["T_cam_target"], star
            )
        return pbvs_pose.pose_error_eol_fixed(
            s.device.T_world_ee(), self.T_mount_believed(), est["T_cam_target"], star
        )

    def true_error(self) -> np.ndarray:
        """The true ``e_x_e*`` now."""
        return geo.inverse(self.scene.device.T_world_ee()) @ self.scene.T_world_ee_star()

    # --- one tick ----------------------------------------------------------------------
    def step(self) -> bool:
        """Take one sample and act on it; False once the run has stopped."""
        if self.stopped:
            return False
        st, scene = self.settings, self.scene
        if self.k >= st.max_steps:
            return self._stop(f"max_steps ({st.max_steps}) reached without converging")
        self.latency.set_delay(st.delay_frames)
        self.recorder.meta.update(tolerance_mm=self.pose.tolerance_mm,
                                  tolerance_deg=self.pose.tolerance_deg)  # fmt: skip

        obs = scene.observe()  # 1. sense
        used = self._used(obs)
        for name, proj in used:
            what = "target" if name == "target" else "hand marker"
            fault = view_fault(proj)
            if fault is None:
                continue
            kind, i = fault
            if kind == "behind":
                return self._stop(f"{what} point {i} is behind the camera: it cannot be seen")
            if kind == "outside":
                u, v = proj.px[i]
                return self._stop(f"{what} feature {i} left the image at ({u:.0f}, {v:.0f}) px")
            return self._stop(f"diverged: the {what} is {proj.depth[i]:.0f} m away")
        measured = {}  # 2. extract
        for name, proj in used:
            px = proj.px
            if st.noise_px > 0:
                px = px + self.rng.normal(0.0, st.noise_px, px.shape)
            measured[name] = px

        est = self.estimate(measured)  # 3. estimate
        if isinstance(est, str):
            return self._stop(est)
        self.last_estimate = est
        E_hat = self.pose_error(est)
        screw = pbvs_pose.law_ee(E_hat, self.pose.k1, self.pose.k2)  # 4. control
        fault = command_fault(screw)
        if fault is not None:
            return self._stop(fault)

        device = scene.device
        T_world_ee = device.T_world_ee().copy()
        T_cam_ee = geo.inverse(obs.T_world_cam) @ T_world_ee
        features = np.concatenate(list(measured.values()))
        error = self.desired_px - features
        depth = np.concatenate([proj.depth for _, proj in used])
        self.recorder.append(
            t=self.t,
            T_cam_target=obs.T_cam_target,
            velocity_cam=geo.screw_transform(T_cam_ee, screw),
            features_px=features.reshape(-1),
            features_desired_px=self.desired_px.reshape(-1),
            error_norm=float(np.sqrt(np.sum(error * error))),
            depth=depth,
            condition=float("nan"),
            limited=False,
            q=device.q.copy(),
        )
        row = {
            "T_world_ee": T_world_ee,
            "T_hat_cam_target": est["T_cam_target"],
            "error_estimated": pbvs_pose.decompose(E_hat).vector,
            "error_true": pbvs_pose.decompose(self.true_error()).vector,
            "velocity_ee": screw,
        }
        for name, value in row.items():
            self.extra[name].append(value)
        self.k += 1
        err = pbvs_pose.decompose(E_hat)
        if (
            st.stop_on_convergence
            and 1e3 * float(np.linalg.norm(err.translation)) < self.pose.tolerance_mm
            and float(np.degrees(err.theta)) < self.pose.tolerance_deg
        ):
            return self._stop("converged")

        limited = False  # 5. act
        for piece, fraction in self.latency.push(screw):
            duration = fraction * st.period
            if duration > 0:
                held = straight_hold_screw(piece, duration)
                limited |= device.apply(held, np.eye(4), duration).limited
        self.recorder.rows["limited"][-1] = limited
        return True

    def run(self) -> PoseTrace:
        """Step until the run stops; the trace of the whole run."""
        while self.step():
            pass
        return self.trace()

    def trace(self) -> PoseTrace:
        """The record so far (``stop_reason`` is "running" until the run stops)."""
        base = self.recorder.finish(self.stop_reason or "running")
        n = len(base)
        extras = {}
        for name in PoseTrace.EXTRA:
            shape = (4, 4) if "T_" in name else (6,)
            values = self.extra[name]
            extras[name] = np.asarray(values, dtype=float).reshape(n, *shape)
        fields = {name: getattr(base, name) for name in base.__dataclass_fields__}
        return PoseTrace(**fields, **extras)

    def csv(self) -> str:
        return self.trace().to_csv()

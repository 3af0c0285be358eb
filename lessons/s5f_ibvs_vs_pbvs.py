"""Lesson 5f-ibvs-vs-pbvs: image-based and position-based servoing from the same start, side by
side (tutorial V-F, with the calibration sensitivity of IV-D).

Lesson 5d's IBVS (55) and lesson 4b's eye-in-hand PBVS (32)-(34) (the runs of
:mod:`app.course.runs.ibvs` and :mod:`app.course.runs.pbvs`) are built from the same start and the
same goal
image, stepped together (:class:`app.sim.side_by_side.SideBySide`) and drawn in one scene: the
IBVS camera (orange, with its image) and the PBVS camera (a purple ghost), both trails in one
camera image. The calibration errors and the depth choices act on both laws as in their own
lessons.
"""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np

from app.control.ibvs import ResolvedRateIbvs
from app.core import geometry as geo
from app.course.lesson import (
    Check,
    CheckResult,
    Equation,
    Lesson,
    Param,
    Step,
    borrow_param,
    resolve_params,
)
from app.course.runs import ibvs as ibvs_run
from app.course.runs import pbvs as pbvs_run
from app.course.runs.pbvs import CAL, STATIONING
from app.course.view import CameraView, ImagePanel, Plot, Polyline, View
from app.course.views.pose import GHOST_COLOR, PoseView
from app.imaging.render import SHIFT, SUB, Overlay, TargetRenderer
from app.sim.pose_loop import chord_deviation
from app.sim.side_by_side import SideBySide

ID = "5f-ibvs-vs-pbvs"
LABELS = ("IBVS", "PBVS")
IBVS_GOAL = "0,0,0.75,0,0,0"  # the goal image of 5d; 4b's STATIONING shows the hand camera it
IBVS_COLOR = (255, 140, 40)  # orange, as lesson 5d's camera and features
PBVS_COLOR = GHOST_COLOR
PBVS_BGR = PBVS_COLOR[::-1]


REFERENCES = ("goal image", "interpolated")


def _as_in(run, name: str, **changes) -> Param:
    """The parameter of that name in ``run.PARAMS`` (same range, unit, meaning), with
    ``changes``."""
    return borrow_param(run.PARAMS, name, **changes)


PARAMS = (
    Param(
        "robot",
        "choice",
        "ideal",
        "what moves the two cameras: ideal Cartesian devices (no arm drawn), or two Panda "
        "arms (the IBVS one is drawn)",
        choices=("ideal", "panda"),
        live=False,
    ),
    _as_in(ibvs_run, "start", help="pose of the target in the camera frame at the start, for both "
           "runs: x,y,z [m], rx,ry,rz [deg], R = Rx Ry Rz"),
    _as_in(ibvs_run, "side"),
    Param("gain", "float", 0.5, "K of IBVS (55) and k1 = k2 of PBVS (33)-(34)", "1/s", 0.0,
          10.0, 0.05),
    _as_in(ibvs_run, "period"),
    _as_in(ibvs_run, "depth", help="IBVS: the depths z in J: the true ones, those at the goal, or "
           "one fixed value (PBVS estimates the whole pose instead)"),
    _as_in(ibvs_run, "depth_value"),
    _as_in(ibvs_run, "jacobian"),
    Param(
        "reference",
        "choice",
        "goal image",
        "IBVS's f_d: the goal image from the start, or a feature-space trajectory (Feddema "
        "and Jang): f_d moves on straight lines from the first image to the goal image in "
        "reference_time_s",
        choices=REFERENCES,
        live=False,
    ),
    Param("reference_time_s", "float", 8.0, "how long the interpolated f_d takes to reach "
          "the goal image", "s", 0.5, 60.0, 0.5, live=False),
    _as_in(ibvs_run, "noise_px"),
    _as_in(ibvs_run, "focal_error", help="relative error of the focal length both laws believe",
           group=CAL),
    _as_in(ibvs_run, "hand_eye_error_mm", help="translation error of the believed camera mount "
           "e_x_c (both laws)", group=CAL),
    _as_in(ibvs_run, "hand_eye_error_deg", help="rotation error of the believed camera mount e_x_c "
           "(both laws)", group=CAL),
    _as_in(ibvs_run, "tolerance_px", help="IBVS has converged when ||f_d - f|| is below this"),
    _as_in(pbvs_run, "tolerance_mm", help="PBVS has converged when its estimated position error is "
           "below this (and the rotation error below 0.05 deg)"),
    _as_in(pbvs_run, "max_steps"),
    _as_in(ibvs_run, "seed"),
)  # fmt: skip

EQUATIONS = (
    Equation(
        "55", r"u = K\,J^{+}(r)\,e(f), \qquad e(f) = f_d - f", "IBVS: the error is in the image"
    ),
    Equation(
        "32, hand",
        r"{}^{e}\hat x_{e^*} = {}^{e}\hat x_c \circ {}^{c}\hat x_t \circ {}^{t}x_{e^*}",
        "PBVS: the error is a pose, computed through the believed mount and camera",
    ),
    Equation(
        "33",
        r"{}^{e}\Omega = k_1\,\theta\,k, \qquad {}^{e}T = k_2\,t",
        "PBVS: turn about k, move the hand's origin straight at e*",
    ),
    Equation(
        "IV-D",
        r"{}^{e}x_{e^*} = {}^{e}x_c \circ ({}^{e}\hat x_c)^{-1} \neq I",
        "PBVS EOL ends where its estimated error is zero: off e* by the mount error",
    ),
)  # fmt: skip


# --- build -----------------------------------------------------------------------------------

_SHARED = ("robot", "side", "period", "noise_px", "focal_error", "hand_eye_error_mm",
           "hand_eye_error_deg", "max_steps", "seed")  # fmt: skip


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
            "setup": "eye-in-hand EOL",
            "start": "custom",
            "custom_start": params["start"],
            "stationing": STATIONING,
            "k1": params["gain"],
            "k2": params["gain"],
            "tolerance_mm": params["tolerance_mm"],
        },
    )


def build(params) -> SideBySide:
    """Both loops from the same start, stepped together."""
    ibvs = ibvs_run.build(ibvs_params(params))
    if params["reference"] == "interpolated":
        ibvs.controller = InterpolatedReference(ibvs, params["reference_time_s"])
    pair = SideBySide(ibvs, pbvs_run.build(pbvs_params(params)), LABELS, PairView(ibvs.scene))
    configure(pair, params)
    return pair


def configure(pair: SideBySide, params) -> None:
    """The live parameters, to both loops."""
    ibvs_run.configure(pair.first, ibvs_params(params))
    pbvs_run.configure(pair.second, pbvs_params(params))


class InterpolatedReference(ResolvedRateIbvs):
    """Law (55) tracking a feature-space trajectory (Feddema and Jang): the reference
    ``f_d(t) = f_0 + s(t) (f* - f_0)``, ``s = min(t / duration_s, 1)``, from the first image
    ``f_0`` to the goal image ``f*`` on straight lines, instead of ``f*`` from the start. The
    run may converge only once ``f_d`` has arrived (the loop's ``stop_on_convergence``)."""

    def __init__(self, loop, duration_s: float):
        c = loop.controller
        super().__init__(c.desired_px, c.goal_depth, c.intrinsics, c.settings)
        self.loop = loop
        self.duration_s = duration_s
        self.goal_px = c.desired_px.copy()
        self.start_px = loop.scene.observe().projection.px.copy()

    def reference_px(self, t: float) -> np.ndarray:
        """f_d(t) [px] (N,2)."""
        s = min(t / self.duration_s, 1.0)
        return self.start_px + s * (self.goal_px - self.start_px)

    def command(self, features_px: np.ndarray, true_depth: np.ndarray) -> np.ndarray:
        t = self.loop.t
        self.desired_px = self.reference_px(t)
        self.set_intrinsics(self.intrinsics)  # f_d in image-plane metres, J at f_d
        self.loop.settings.stop_on_convergence = t >= self.duration_s
        return super().command(features_px, true_depth)


# --- what is measured ------------------------------------------------------------------------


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


# --- the view --------------------------------------------------------------------------------


class PairImage:
    """One camera image for both runs: the IBVS camera's view with its dots and whole trails
    (as lesson 5d draws them), the PBVS run's dots and trails over it in purple."""

    def __init__(self, scene):
        self.renderer = TargetRenderer(scene.camera.intrinsics, scene.points_target)

    def __call__(self, pair: SideBySide) -> np.ndarray:
        ibvs, pbvs = pair.loops
        rec = ibvs.recorder
        desired = ibvs.controller.desired_px
        failed = ibvs.stopped and not ibvs.converged
        if len(rec) and not failed:
            T_cam_target = rec.rows["T_cam_target"][-1]
            features = np.asarray(rec.rows["features_px"][-1]).reshape(-1, 2)
        else:
            obs = ibvs.scene.observe()
            T_cam_target, features = obs.T_cam_target, obs.projection.px
        trails = rec.latest("features_px").reshape(-1, len(desired), 2)
        overlay = Overlay(features, desired, trails, ibvs.stop_reason if failed else "")
        image = self.renderer.render(T_cam_target, overlay)
        self._draw_pbvs(image, pbvs)
        return np.ascontiguousarray(image[:, :, ::-1])

    @staticmethod
    def _draw_pbvs(image_bgr: np.ndarray, loop) -> None:
        n = len(loop.desired_px)
        trails = loop.recorder.latest("features_px").reshape(-1, n, 2)
        for i in range(n):
            path = trails[:, i]
            path = path[np.all(np.isfinite(path), axis=1) & np.all(np.abs(path) < 1e5, axis=1)]
            if len(path) > 1:
                poly = np.round(path * SUB).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(image_bgr, [poly], False, PBVS_BGR, 2, cv2.LINE_AA, SHIFT)
        for p in loop.scene.observe().target.px:
            if np.all(np.isfinite(p)) and np.all(np.abs(p) < 1e5):
                c = (int(round(p[0] * SUB)), int(round(p[1] * SUB)))
                cv2.circle(image_bgr, c, 4 * SUB, PBVS_BGR, -1, cv2.LINE_AA, SHIFT)


def _positive(values: np.ndarray) -> np.ndarray:
    return np.where(values > 0, values, np.nan)


def _plots(pair: SideBySide) -> list[Plot]:
    ibvs, pbvs = pair.loops
    goals = goal_T_cam_target(pair)
    t = [loop.recorder.latest("t").reshape(-1) for loop in pair.loops]
    err = [camera_errors(loop.recorder.latest("T_cam_target"), g)
           for loop, g in zip(pair.loops, goals, strict=True)]  # fmt: skip
    # Both on the longer run's time axis (the shorter one ends with NaN).
    n = max(len(x) for x in t)
    x = t[0] if len(t[0]) == n else t[1]

    def pad(values: np.ndarray) -> np.ndarray:
        return np.concatenate([values, np.full(n - len(values), np.nan)])

    image = [loop.recorder.latest("error_norm").reshape(-1) for loop in pair.loops]
    colors = (IBVS_COLOR, PBVS_COLOR)

    def plot(title: str, unit: str, series) -> Plot:
        return Plot(title, x, tuple((f"{label} [{unit}]", _positive(pad(v)), c)
                                    for label, v, c in zip(LABELS, series, colors, strict=True)),
                    log_y=True)  # fmt: skip

    return [
        plot("camera distance from its goal [mm] (log scale)", "mm", [e[:, 0] for e in err]),
        plot("camera rotation from its goal [deg] (log scale)", "deg", [e[:, 1] for e in err]),
        plot("image error ‖f_d − f‖ [px] (log scale)", "px", image),
    ]


def _readout(pair: SideBySide) -> str:
    (i_mm, i_deg), (p_mm, p_deg) = final_errors(pair)
    i_path, p_path = hand_paths(pair)
    rows = [
        "| | IBVS (orange) | PBVS EOL (purple) |",
        "|---|---|---|",
        f"| camera from its goal | {i_mm:.2f} mm, {i_deg:.3f}° | {p_mm:.2f} mm, {p_deg:.3f}° |",
        f"| hand path: farthest from its chord | {1e3 * chord_deviation(i_path):.2f} mm "
        f"| {1e3 * chord_deviation(p_path):.2f} mm |",
        f"| image paths: chord / length (worst) | {image_straightness(pair.first):.4f} "
        f"| {image_straightness(pair.second):.4f} |",
    ]
    speeds = [peak_speeds(loop) for loop in pair.loops]
    rows.append(
        "| peak camera speed | " + " | ".join(f"{1e3 * v:.0f} mm/s, {np.degrees(w):.1f}°/s"
                                               for v, w in speeds) + " |"
    )  # fmt: skip
    for label, loop in zip(LABELS, pair.loops, strict=True):
        if loop.stopped:
            rows.append(f"\n{label}: {loop.stop_reason}")
    return "\n".join(rows)


class PairView:
    """The IBVS scene of lesson 5d, with the PBVS camera, both paths, one image for both."""

    def __init__(self, scene):
        self.image = PairImage(scene)

    def __call__(self, pair: SideBySide) -> View:
        return draw(pair, self.image(pair))


def draw(pair: SideBySide, image: np.ndarray) -> View:
    """Lesson 5d's view of the IBVS run, with the PBVS run added and ``image`` as the panel."""
    ibvs, pbvs = pair.loops
    view = ibvs.view()
    intr = pbvs.scene.camera.intrinsics
    view.cameras.append(CameraView("PBVS camera", pbvs.scene.T_world_cam(), intr.fov_y_rad,
                                   intr.aspect, PBVS_COLOR, scale=0.14))  # fmt: skip
    (i_cam, p_cam), (i_hand, p_hand) = camera_paths(pair), hand_paths(pair)
    view.lines = [
        Polyline("camera path", i_cam, IBVS_COLOR, 0.005),
        Polyline("PBVS camera path", p_cam, PBVS_COLOR, 0.005),
        Polyline("IBVS hand path", i_hand, IBVS_COLOR, 0.002),
        Polyline("PBVS hand path", p_hand, PBVS_COLOR, 0.002),
    ]
    view.cameras[0].image_rgb = image
    view.images = [
        ImagePanel("camera image", image, "the IBVS camera's image: its dots and trails "
                   "(orange), the PBVS camera's (purple), the goal image (green rings)")
    ]  # fmt: skip
    view.plots = _plots(pair)
    view.readout = _readout(pair)
    (i_mm, _), (p_mm, _) = final_errors(pair)
    view.metric = f"from the goal: IBVS {i_mm:.2f} mm, PBVS {p_mm:.2f} mm"
    return view


# --- guided steps ----------------------------------------------------------------------------

GOAL_MM = 1.0  # [mm] a camera this close to its goal "is at the goal"


def _ends(pair: SideBySide) -> tuple[float, float]:
    (i_mm, _), (p_mm, _) = final_errors(pair)
    return float(i_mm), float(p_mm)


def _ibvs_home_pbvs_off(pair, p) -> bool:
    i_mm, p_mm = _ends(pair)
    return pair.stopped and i_mm < GOAL_MM and p_mm > 2 * GOAL_MM


STEPS = (
    Step(
        "One start, two laws",
        "Two cameras start at the same pose in front of the same target, with the same goal "
        "image. The **orange** camera runs IBVS (lesson 5d): its error is the image error "
        "f_d − f. The **purple** ghost runs PBVS (lesson 4b): it estimates the target's pose "
        "from the same four dots and drives the pose error to zero. Both are drawn in one "
        "camera image: orange dots and trails for IBVS, purple for PBVS.",
        "Press play and watch both sets of dots reach the green rings.",
        lambda pair, p: pair.k > 10,
    ),
    Step(
        "Straight in the image, or straight in space",
        "IBVS makes every dot move on a straight line to its ring; the camera's path in "
        "space curves. PBVS moves the hand's origin on a straight line to its goal; the dots "
        "curve in the image. The readout measures both: how far each hand path strays from "
        "its chord, and chord over length of the worst image path.",
        "Play to the end (both converge) and compare the two rows of the readout.",
        lambda pair, p: pair.converged,
    ),
    Step(
        "A wrong camera mount",
        "Both laws believe a mount e_x_c of the camera on the hand. IBVS only uses it to turn "
        "the camera screw into a hand motion: a wrong mount bends the path, but the run stops "
        "only when the image matches the goal image. PBVS computes its *error* through the "
        "mount (32): it stops where the believed error is zero, off the goal by the mount "
        "error.",
        "Set hand_eye_error_mm = 10 and hand_eye_error_deg = 2, and play to the end: IBVS "
        "ends at its goal, PBVS about 10 mm away.",
        lambda pair, p: p["hand_eye_error_deg"] >= 1.0 and _ibvs_home_pbvs_off(pair, p),
    ),
    Step(
        "A wrong focal length",
        "A focal length that is 20 % too long makes the pose estimate put the target 20 % "
        "farther away: PBVS stops short. IBVS compares the image with an image taken by the "
        "same camera: the focal error changes its path, not its end.",
        "Reset the mount errors to 0 and set focal_error = 0.2; play to the end.",
        lambda pair, p: abs(p["focal_error"]) >= 0.1 and _ibvs_home_pbvs_off(pair, p),
    ),
    Step(
        "What IBVS must guess: depth",
        "IBVS does not estimate a pose, but its Jacobian (47) needs the depth z of each dot. "
        "Guessing it changes IBVS's speed and path, not where it ends. PBVS gets its depths "
        "from the pose estimate and is not affected.",
        "Set depth = fixed and depth_value = 2 m, and play to the end.",
        lambda pair, p: p["depth"] == "fixed" and pair.first.converged,
    ),
    Step(
        "A feature-space trajectory",
        "IBVS's first command is its largest: the whole image error at once. Feddema and "
        "Jang instead move the reference: f_d(t) slides on straight lines from the first "
        "image to the goal image (the green rings move), and the law tracks it. The image "
        "paths stay straight, the camera starts gently, and the run may end only once f_d "
        "has arrived.",
        "Set depth = true, reference = interpolated and reference_time_s = 8, play to the "
        "end, and compare IBVS's peak camera speed in the readout with the one before.",
        lambda pair, p: p["reference"] == "interpolated" and pair.first.converged,
    ),
)


# --- checks ----------------------------------------------------------------------------------

MOUNT_ERRORS = ((0.0, 0.0), (5.0, 1.0), (10.0, 2.0))  # (mm, deg) of the believed mount
FOCAL_ERROR = 0.2


def _run(**over) -> SideBySide:
    pair = build(LESSON.resolve(over))
    pair.run()
    return pair


TIGHT = dict(tolerance_px=1e-3, tolerance_mm=1e-3, max_steps=3000)


def predicted_pbvs_miss_mm(pair: SideBySide) -> float:
    """Where PBVS EOL ends (IV-D; perfect intrinsics, no noise): the camera in the goal
    camera's frame is ``X^-1 X-hat`` (X = e_x_c true, X-hat believed); its distance [mm]."""
    scene = pair.second.scene
    D = geo.inverse(scene.device.T_ee_cam) @ pair.second.T_mount_believed()
    return 1e3 * float(np.linalg.norm(D[:3, 3]))


def check_calibration() -> CheckResult:
    ends, mismatch = [], 0.0
    for mm, deg in MOUNT_ERRORS:
        pair = _run(**TIGHT, hand_eye_error_mm=mm, hand_eye_error_deg=deg)
        ends.append(_ends(pair))
        mismatch = max(mismatch, abs(ends[-1][1] - predicted_pbvs_miss_mm(pair)))
    focal = _ends(_run(**TIGHT, focal_error=FOCAL_ERROR))
    ibvs = [e[0] for e in ends] + [focal[0]]
    pbvs = [e[1] for e in ends]
    ok = (
        max(ibvs) < 0.01
        and pbvs[0] < 0.01
        and bool(np.all(np.diff(pbvs) > 0))
        and pbvs[1] > 2 * GOAL_MM
        and mismatch < 0.01
        and focal[1] > 10 * GOAL_MM
    )
    text = ", ".join(f"({mm:g} mm, {deg:g} deg): IBVS {i:.4f} mm, PBVS {p:.3f} mm"
                     for (mm, deg), (i, p) in zip(MOUNT_ERRORS, ends, strict=True))  # fmt: skip
    return CheckResult(
        ok,
        f"final camera distance from the goal, mount error {text} (PBVS as IV-D predicts, to "
        f"{mismatch:.1e} mm); focal error {FOCAL_ERROR:g}: IBVS {focal[0]:.4f} mm, PBVS "
        f"{focal[1]:.1f} mm",
    )


def check_straightness() -> CheckResult:
    pair = _run()
    i_path, p_path = hand_paths(pair)
    i_dev, p_dev = 1e3 * chord_deviation(i_path), 1e3 * chord_deviation(p_path)
    i_img, p_img = image_straightness(pair.first), image_straightness(pair.second)
    ok = pair.converged and p_dev < i_dev and i_img > p_img
    return CheckResult(
        ok,
        f"both converged: {pair.converged}; hand path farthest from its chord: PBVS "
        f"{p_dev:.4f} mm < IBVS {i_dev:.1f} mm; worst image path chord/length: IBVS "
        f"{i_img:.4f} > PBVS {p_img:.4f}",
    )


CHECKS = (
    Check(
        "calibration-ibvs-reaches-pbvs-misses",
        "with the same mount or focal error IBVS ends at the goal and PBVS EOL does not (its "
        "miss grows with the error)",
        check_calibration,
    ),
    Check(
        "straight-3d-vs-straight-image",
        "from the same start PBVS has the straighter 3D path, IBVS the straighter image path",
        check_straightness,
    ),
)

LESSON = Lesson(
    id=ID,
    section="V-F",
    title="IBVS and PBVS side by side",
    summary="The same start run with the image-based and the position-based law, drawn "
    "together: straight image paths against a straight 3D path, and what a calibration error "
    "does to each.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.6, -1.5, 1.5), (0.8, -0.05, 0.9)),  # beside the two cameras and the target
)

"""Lesson 4d-calibration-sensitivity: which errors matter for which law (tutorial IV-D).

Pressing Play runs a sweep: for each calibration error on a grid, one headless run of PBVS
EOL (eye-in-hand, lesson 4b), PBVS ECL (a fixed camera that also sees the hand, 4b) and IBVS
(eye-in-hand, lesson 5d), on every core; the final positioning errors fill the plot as they
arrive. A second plot shows stereo reconstruction (IV-C, eq 36): a small error in one
camera's believed orientation moves the reconstructed point along the depth by z^2 d / b.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.lesson import (
    Check,
    CheckResult,
    Choice,
    Claim,
    Equation,
    Lesson,
    Param,
    Step,
    get_lesson,
)
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Plot, PointSet, View
from app.estimation.stereo import triangulate
from app.imaging.palette import IBVS, INK, PBVS_ECL, PBVS_EOL, PREDICTION, STEREO_ERROR, STEREO_PAIR
from app.robot.devices import Robot
from app.sim.sweep import Sweep, run_sweep

ID = "4d-calibration-sensitivity"
LAWS = {  # name: (lesson, the parameters that select the law), colour
    "PBVS EOL": ("4b-pose-based", {"setup": "eye-in-hand EOL"}, PBVS_EOL),
    "PBVS ECL": ("4b-pose-based", {"setup": "fixed ECL"}, PBVS_ECL),
    "IBVS": ("5d-resolved-rate", {}, IBVS),
}


class ErrorKind(Choice):
    """The calibration error a sweep varies."""

    MOUNT_TRANSLATION = "mount translation"
    MOUNT_ROTATION = "mount rotation"
    FOCAL_LENGTH = "focal length"


ERRORS = {  # error_kind: (the lessons' parameter, unit, what it is)
    ErrorKind.MOUNT_TRANSLATION: ("hand_eye_error_mm", "mm", "of the believed camera mount"),
    ErrorKind.MOUNT_ROTATION: ("hand_eye_error_deg", "deg", "of the believed camera mount"),
    ErrorKind.FOCAL_LENGTH: ("focal_error", "%", "of the focal length the estimate uses"),
}
EXACT = {  # each run converges to a tight tolerance, so what remains is the law's own bias
    "4b-pose-based": {"robot": Robot.IDEAL, "tolerance_mm": 0.01, "tolerance_deg": 0.001,
                      "max_steps": 3000},
    "5d-resolved-rate": {"robot": Robot.IDEAL, "tolerance_px": 0.01, "max_steps": 3000},
}  # fmt: skip
PRESS_PLAY = "press Play to run the sweep"
STEREO_ERRORS_DEG = np.linspace(0.0, 1.0, 11)  # orientation errors of the right camera [deg]

PARAMS = (
    Param.choice("error_kind", ErrorKind.MOUNT_TRANSLATION, live=False,
                 help="the calibration error swept: the believed camera mount (e_x_c on the "
                 "hand, 0_x_c for the fixed camera), translation or rotation, or the focal "
                 "length"),
    Param.float("max_error", 30.0, low=1.0, high=50.0, step=1.0, unit="mm | deg | %",
                live=False, help="the largest error of the sweep, in the unit of error_kind "
                "(mm, deg or %)"),
    Param.int("points", 6, low=3, high=12, live=False,
              help="errors on the grid, from 0 to max_error"),
    Param.float("stereo_distance_m", 1.5, low=0.5, high=3.0, step=0.05, unit="m",
                group="stereo rig", help="distance of the point from the stereo rig"),
    Param.float("stereo_baseline_m", 0.3, low=0.05, high=1.0, step=0.05, unit="m",
                group="stereo rig", help="distance between the two stereo cameras"),
)  # fmt: skip

EQUATIONS = (
    Equation("20", r"E_{pp}(x_e; S, {}^{e}P) = x_e({}^{e}P) - S",
             "a position-based error: it lives in 3D, so its estimate carries the calibration"),
    Equation("32", r"E_{rp} = {}^{e}x_{e^*}", "the pose error of PBVS"),
    Equation("55", r"u = K\,J^{+}(r)\,(f_d - f)",
             "IBVS: the error is measured in the image, against an image taken by the same camera"),
    Equation("36", r"A_i(p_i)\,{}^{a}P = b_i(p_i), \quad i = 1, 2",
             "stereo: a point from the stacked equations of two cameras"),
    Equation("IV-D", r"\delta z \approx \frac{z^{2}}{b}\,\delta\theta",
             "a small orientation error of one stereo camera moves the point along the depth"),
)  # fmt: skip


# --- the runs ------------------------------------------------------------------------------
def run_point(spec: tuple[str, str, str, float]) -> dict:
    """One point of the sweep: the law ``name`` with ``error`` of ``kind`` (picklable)."""
    name, kind, _, error = spec
    lesson_id, law, _ = LAWS[name]
    param, unit, _ = ERRORS[kind]
    value = error / 100.0 if unit == "%" else error
    metrics = get_lesson(lesson_id).run({**EXACT[lesson_id], **law, param: value}).metrics()
    return {
        "position_error_mm": float(metrics["final_position_error_mm"]),
        "rotation_error_deg": float(metrics["final_rotation_error_deg"]),
        "converged": bool(metrics["converged"]),
    }


def grid(params) -> np.ndarray:
    return np.linspace(0.0, params["max_error"], params["points"])


def specs(params) -> list[tuple[str, str, str, float]]:
    """Every run of the sweep, law by law."""
    return [(name, params["error_kind"], ERRORS[params["error_kind"]][1], float(e))
            for name in LAWS for e in grid(params)]  # fmt: skip


def stereo_errors(distance_m: float, baseline_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Reconstruction error [mm] of a point straight ahead when the right camera's believed
    orientation is off by each of :data:`STEREO_ERRORS_DEG` (about its y axis), and the
    first-order prediction z^2 d / b [mm]."""
    focal = Intrinsics().focal_m
    P = np.array([0.0, 0.0, distance_m])
    cams = [geo.make_pose(t=[-baseline_m / 2, 0, 0]), geo.make_pose(t=[baseline_m / 2, 0, 0])]
    uv = [focal * (geo.inverse(T)[:3, :3] @ P + geo.inverse(T)[:3, 3])[:2]
          / (geo.inverse(T)[:3, :3] @ P + geo.inverse(T)[:3, 3])[2] for T in cams]  # fmt: skip
    errors = []
    for d in np.radians(STEREO_ERRORS_DEG):
        believed = [cams[0], cams[1] @ geo.make_pose(geo.rotation_xyz(0.0, d, 0.0))]
        found = triangulate([u[None] for u in uv], [focal, focal], believed).points_a[0]
        errors.append(1e3 * np.linalg.norm(found - P))
    predicted = 1e3 * distance_m**2 * np.radians(STEREO_ERRORS_DEG) / baseline_m
    return np.array(errors), predicted


# --- the loop --------------------------------------------------------------------------------
def _advance(loop: SceneLoop, dt: float) -> None:
    sweep: Sweep | None = loop.state.get("sweep")
    if sweep is None:
        sweep = loop.state["sweep"] = Sweep(run_point, specs(loop.params))
    finished = sweep.wait(min(dt, 0.05))  # the runs go on in the workers; this paces the loop
    loop.progress = (sweep.done, sweep.total)
    if finished:
        sweep.close()
        for spec, result in zip(specs(loop.params), sweep.results(), strict=True):
            loop.record(error=spec[3], **{f"{spec[0]} [mm]": result.get("position_error_mm",
                                                                         np.nan)})  # fmt: skip
        loop.stop(f"the sweep is complete: {sweep.total} runs")


def _curves(loop: SceneLoop) -> dict[str, np.ndarray]:
    """Final position error [mm] per law on the grid (nan where not arrived)."""
    x = grid(loop.params)
    sweep: Sweep | None = loop.state.get("sweep")
    results = sweep.results() if sweep is not None else [None] * (len(x) * len(LAWS))
    out = {}
    for i, name in enumerate(LAWS):
        chunk = results[i * len(x) : (i + 1) * len(x)]
        out[name] = np.array([r.get("position_error_mm", np.nan) if r else np.nan for r in chunk])
    return out


def _draw(loop: SceneLoop) -> View:
    p = loop.params
    x = grid(p)
    curves = _curves(loop)
    _, unit, what = ERRORS[p["error_kind"]]
    done, total = loop.progress
    finite = [c[np.isfinite(c)] for c in curves.values()]
    top = max([1.0, *(float(c.max()) for c in finite if c.size)])
    stereo, predicted = stereo_errors(p["stereo_distance_m"], p["stereo_baseline_m"])
    one_ray_mm = 1e3 * p["stereo_distance_m"] * np.radians(1.0)
    rows = "\n".join(
        f"| {e:g} | " + " | ".join(f"{curves[n][i]:.3f}" if np.isfinite(curves[n][i]) else "…"
                                   for n in LAWS) + " |"
        for i, e in enumerate(x)
    )  # fmt: skip
    readout = (
        f"**Final position error [mm]** against the {p['error_kind']} error [{unit}] {what}:\n\n"
        f"| error | {' | '.join(LAWS)} |\n|---|---|---|---|\n{rows}\n\n"
        f"**Stereo** at {p['stereo_distance_m']:g} m, baseline {p['stereo_baseline_m']:g} m: "
        f"1° of orientation error moves the point by {stereo[-1]:.0f} mm "
        f"(z²δ/b = {predicted[-1]:.0f} mm), {stereo[-1] / one_ray_mm:.1f}× what the same "
        "angle does to one camera's ray at that distance."
    )  # fmt: skip
    b, D = p["stereo_baseline_m"], p["stereo_distance_m"]
    T_rig = geo.make_pose(geo.rotation_xyz(-np.pi / 2, 0.0, 0.0), [0.8, -1.0, 0.4])
    intr = Intrinsics()
    cameras = [CameraView(f"stereo {side}", T_rig @ geo.make_pose(t=[s * b / 2, 0, 0]),
                          intr.fov_y_rad, intr.aspect, STEREO_PAIR, scale=0.1)
               for side, s in (("left", -1), ("right", 1))]  # fmt: skip
    P = (T_rig @ np.array([0, 0, D, 1.0]))[:3]
    along = T_rig[:3, 2]
    found = P + np.outer(stereo / 1e3, along)  # the reconstructions lie along the depth
    return View(
        cameras=cameras,
        points=[PointSet("stereo point", P[None], INK, 0.03),
                PointSet("reconstructions", found, STEREO_ERROR, 0.02)],
        plots=[
            Plot(f"final position error [mm] vs {p['error_kind']} error [{unit}]", x,
                 tuple((n, curves[n], LAWS[n][2]) for n in LAWS), x_label=f"error [{unit}]",
                 y_range=(0.0, float(np.ceil(1.1 * top)))),
            Plot("stereo reconstruction error [mm] vs orientation error [deg]", STEREO_ERRORS_DEG,
                 (("measured, eq (36)", stereo, STEREO_ERROR),
                  ("z²δ/b", predicted, PREDICTION)), x_label="orientation error [deg]"),
        ],
        readout=readout,
        metric=f"sweep {done}/{total} runs" if "sweep" in loop.state else PRESS_PLAY,
    )  # fmt: skip


def build(params) -> SceneLoop:
    loop = SceneLoop(params, _draw, _advance, run_steps=1_000_000, metrics=_metrics)
    loop.progress = (0, len(specs(params)))
    return loop


def configure(loop: SceneLoop, params) -> None:
    loop.params.update(params)


def _metrics(loop: SceneLoop) -> dict:
    curves = _curves(loop)
    out = {f"{name} at {loop.params['max_error']:g} [mm]": float(c[-1]) for name, c in
           curves.items()}  # fmt: skip
    stereo, predicted = stereo_errors(loop.params["stereo_distance_m"],
                                      loop.params["stereo_baseline_m"])  # fmt: skip
    out["stereo error at 1 deg [mm]"] = float(stereo[-1])
    out["stereo z^2 d / b at 1 deg [mm]"] = float(predicted[-1])
    return out


# --- guided steps ----------------------------------------------------------------------------
def _complete(loop) -> bool:
    return loop.stopped and "complete" in (loop.stop_reason or "")


def _picture_as_said(loop) -> bool:
    """Steps 1 and 3: PBVS EOL's final error grows with the error; ECL and IBVS stay under
    FLAT_MM."""
    curves = _curves(loop)
    eol = np.asarray(curves["PBVS EOL"], dtype=float)
    flat = [np.asarray(curves[n], dtype=float) for n in ("PBVS ECL", "IBVS")]
    return bool(np.all(np.diff(eol) > 0) and all(np.nanmax(c) < FLAT_MM for c in flat))


def _tripled(p) -> bool:
    """Step 4's claim: at 0.1 deg the stereo error is (0.3 m / baseline) times the one with
    the default 0.3 m baseline, within 5 %."""
    distance = p["stereo_distance_m"]
    narrow, _ = stereo_errors(distance, p["stereo_baseline_m"])
    wide, _ = stereo_errors(distance, 0.3)
    want = 0.3 / p["stereo_baseline_m"]
    return abs(narrow[1] / wide[1] - want) < 0.05 * want


STEPS = (
    Step(
        "One error, three laws",
        "A sweep runs each law once per calibration error, headless and on every core: PBVS "
        "end-point open loop (the camera on the hand, its mount believed), PBVS end-point "
        "closed loop (a fixed camera that sees the hand too) and IBVS. The plot fills in as the "
        "runs arrive.",
        "Press Play and watch the three curves appear.",
        lambda loop, p: _complete(loop) and _picture_as_said(loop),
        setup={},
        tries={},
    ),
    Step(
        "PBVS EOL pays for calibration",
        "PBVS computes the end-effector's pose from the image **through** the believed mount: "
        "an error of d mm in e_x_c is an error of d mm at the goal. The red curve is the "
        "identity line.",
        "Read the table: the PBVS EOL column equals the error column.",
        None,
        setup={},
        tries={},
    ),
    Step(
        "ECL and IBVS do not",
        "ECL measures the end-effector and the target with the same camera, so the camera's "
        "pose cancels. IBVS measures its error in the image, against an image taken by the same "
        "camera at the goal: when e = 0 the camera is at the goal, whatever we believe. Both stay "
        "at zero.",
        "Set error_kind = mount rotation and press Play again: the same picture.",
        lambda loop, p: (
            p["error_kind"] != ErrorKind.MOUNT_TRANSLATION
            and _complete(loop)
            and _picture_as_said(loop)
        ),
        setup={},
        tries={"error_kind": "mount rotation"},
    ),
    Step(
        "Stereo amplifies orientation errors",
        "Two cameras find a point by crossing their rays (36). If one camera is believed turned "
        "by δ, its ray turns by δ, and where the rays cross moves along the depth by about "
        "z²δ/b: at 1.5 m with a 0.3 m baseline, five times what the same angle does to one ray.",
        "Set stereo_baseline_m = 0.1: the error triples (at small angles, as z²δ/b says; at 1° "
        "it grows 3.7 times, more than the first-order formula).",
        lambda loop, p: p["stereo_baseline_m"] <= 0.15 and _tripled(p),
        setup={},
        tries={"stereo_baseline_m": 0.1},
    ),
)


# --- checks --------------------------------------------------------------------------------
FLAT_MM = 0.1  # ECL and IBVS end closer than this to the goal, whatever the error
EOL_SHARE = 0.8  # EOL's final error at the largest mount error: at least this share of it
AMPLIFIED = 3.0  # stereo moves the point at least this many times what one ray does


def check_order() -> CheckResult:
    params = LESSON.resolve({"max_error": 20.0, "points": 3})
    results = run_sweep(run_point, specs(params))
    n = params["points"]
    curves = {name: [r["position_error_mm"] for r in results[i * n : (i + 1) * n]]
              for i, name in enumerate(LAWS)}  # fmt: skip
    eol, ecl, ibvs = curves["PBVS EOL"], curves["PBVS ECL"], curves["IBVS"]
    errors = [float(e) for e in grid(params)]
    fmt = lambda values: ", ".join(f"{v:.3f}" for v in values)  # noqa: E731
    detail = (f"mount translation errors {fmt(errors)} mm: PBVS EOL ends {fmt(eol)} mm, "
              f"PBVS ECL {fmt(ecl)} mm, IBVS {fmt(ibvs)} mm")  # fmt: skip
    return CheckResult.of(
        detail,
        Claim.above("eol-grows", min(b - a for a, b in zip(eol, eol[1:], strict=False)), 0),
        Claim.above("eol-at-largest-error-mm", eol[-1], EOL_SHARE * errors[-1]),
        Claim.below("ecl-mm", max(ecl), FLAT_MM),
        Claim.below("ibvs-mm", max(ibvs), FLAT_MM),
        Claim.equal("runs-converged", sum(r["converged"] for r in results), len(results)),
    )


def check_stereo() -> CheckResult:
    stereo, predicted = stereo_errors(1.5, 0.3)
    small = stereo[1] / predicted[1]  # 0.1 deg: the first-order formula should hold
    one_ray = 1e3 * 1.5 * np.radians(1.0)
    return CheckResult.of(
        f"1.5 m, baseline 0.3 m: error {stereo[1]:.1f} mm at 0.1 deg "
        f"(z^2 d / b = {predicted[1]:.1f}), {stereo[-1]:.0f} mm at 1 deg, "
        f"{stereo[-1] / one_ray:.1f}x one ray's {one_ray:.0f} mm",
        Claim.above("error-rises", float(np.min(np.diff(stereo))), 0),
        Claim.below("first-order-mismatch", abs(small - 1.0), 0.05),
        Claim.above("amplified-mm", float(stereo[-1]), AMPLIFIED * one_ray),
    )


CHECKS = (
    Check("eol-grows-ecl-ibvs-zero", "PBVS EOL's final error grows with the calibration error; "
          "PBVS ECL and IBVS stay near zero", check_order),
    Check("stereo-amplifies", "stereo reconstruction error grows with a camera orientation "
          "error, as z^2 d / b", check_stereo),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="IV-D",
    title="Calibration sensitivity: PBVS EOL, PBVS ECL, IBVS",
    summary="Sweeps of calibration error: which laws pay for it at the goal, and how stereo "
    "magnifies a small orientation error.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((2.2, -2.6, 1.6), (0.8, 0.0, 0.4)),
)

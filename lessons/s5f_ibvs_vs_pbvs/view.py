"""What lesson 5f shows (lesson 5d's view of the IBVS run, the PBVS camera and both paths
added, one camera image for both, the plots and the readout comparing them) and its loop: the
two runs stepped together (:class:`app.sim.side_by_side.SideBySide`)."""

from __future__ import annotations

import weakref

import numpy as np

from app.control.interpolated_reference import InterpolatedReference
from app.course.runs import ibvs as ibvs_run
from app.course.runs import pbvs as pbvs_run
from app.course.view import CameraView, ImagePanel, Plot, Polyline, View
from app.course.views.pair_image import PairImage
from app.imaging import palette
from app.sim.pose_loop import chord_deviation
from app.sim.side_by_side import SideBySide
from lessons.s5f_ibvs_vs_pbvs.content import LABELS, Reference
from lessons.s5f_ibvs_vs_pbvs.measure import (
    camera_errors,
    camera_paths,
    final_errors,
    goal_T_cam_target,
    hand_paths,
    image_straightness,
    peak_speeds,
)
from lessons.s5f_ibvs_vs_pbvs.runs import configure, ibvs_params, pbvs_params


def build(params) -> SideBySide:
    """Both loops from the same start, stepped together."""
    ibvs = ibvs_run.build(ibvs_params(params))
    if params["reference"] == Reference.INTERPOLATED:
        ibvs.controller = InterpolatedReference(ibvs, params["reference_time_s"])
    pair = SideBySide(ibvs, pbvs_run.build(pbvs_params(params)), LABELS, PairView(ibvs.scene))
    configure(pair, params)
    return pair


def _positive(values: np.ndarray) -> np.ndarray:
    return np.where(values > 0, values, np.nan)


class _RunErrors:
    """:func:`camera_errors` of a run's recorded poses, each sample's computed once: a run's
    record only grows, so a view computes its new rows (the whole run at every view cost 21 ms
    at sample 300). Starts over when the record is not the one it extended (a new run)."""

    def __init__(self) -> None:
        self._known: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # loop -> rows

    def __call__(self, loop, goal: np.ndarray) -> np.ndarray:
        poses = loop.recorder.latest("T_cam_target").reshape(-1, 4, 4)
        known = self._known.get(loop)
        if known is not None:
            goal_seen, last_pose, rows = known
            n = len(rows)
            if not (np.array_equal(goal_seen, goal) and n <= len(poses) and n
                    and np.array_equal(poses[n - 1], last_pose)):  # fmt: skip
                known = None
        if known is None:
            rows = camera_errors(poses, goal)
        elif len(rows) < len(poses):
            rows = np.concatenate([rows, camera_errors(poses[len(rows) :], goal)])
        if len(rows):
            self._known[loop] = (goal.copy(), poses[len(rows) - 1].copy(), rows)
        return rows


_RUN_ERRORS = _RunErrors()


def _plots(pair: SideBySide) -> list[Plot]:
    ibvs, pbvs = pair.loops
    goals = goal_T_cam_target(pair)
    t = [loop.recorder.latest("t").reshape(-1) for loop in pair.loops]
    err = [_RUN_ERRORS(loop, g) for loop, g in zip(pair.loops, goals, strict=True)]
    # Both on the longer run's time axis (the shorter one ends with NaN).
    n = max(len(x) for x in t)
    x = t[0] if len(t[0]) == n else t[1]

    def pad(values: np.ndarray) -> np.ndarray:
        return np.concatenate([values, np.full(n - len(values), np.nan)])

    image = [loop.recorder.latest("error_norm").reshape(-1) for loop in pair.loops]
    colors = (palette.CURRENT, palette.ESTIMATE)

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
    """The IBVS scene of lesson 5d, with the PBVS camera, both paths, one image for both
    (:class:`app.course.views.pair_image.PairImage`)."""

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
                                   intr.aspect, palette.ESTIMATE, scale=0.14))  # fmt: skip
    (i_cam, p_cam), (i_hand, p_hand) = camera_paths(pair), hand_paths(pair)
    view.lines = [
        Polyline("camera path", i_cam, palette.CURRENT, 0.005, trail=True),
        Polyline("PBVS camera path", p_cam, palette.ESTIMATE, 0.005, trail=True),
        Polyline("IBVS hand path", i_hand, palette.CURRENT, 0.002, trail=True),
        Polyline("PBVS hand path", p_hand, palette.ESTIMATE, 0.002, trail=True),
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

"""What lesson 2c shows: the three camera images, the box and camera in 3D, the readout and
two plots (the drawing itself is :mod:`app.imaging.annotate`'s)."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View
from app.imaging import annotate, palette
from app.imaging.marks import draw_message
from lessons.s2c_projection.analysis import (
    EDGES,
    INTRINSICS,
    T_WORLD_CAM,
    Analysis,
    analysis,
    axis_sweep,
    depth_sweep,
)

TITLE_NOTE = "RMS error at the corners"


def _canvas() -> np.ndarray:
    """A blank sensor with its principal point."""
    image = annotate.blank_image(INTRINSICS.resolution_px, palette.PAPER)
    annotate.draw_principal_point(image, INTRINSICS.principal_point_px, palette.PRINCIPAL_POINT)
    return image


def panel_images(a: Analysis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The perspective, scaled-orthographic and affine images (RGB, 640 x 480)."""
    images = [_canvas() for _ in range(3)]
    if not a.ok:
        for image in images:
            draw_message(image, a.problem, palette.WARNING_ON_DARK, max_lines=6)
        return tuple(images)
    to_px = INTRINSICS.image_to_px
    persp = to_px(a.uv(None))
    m = a.metrics()
    annotate.draw_edges(images[0], persp, EDGES, palette.PERSPECTIVE_MODEL, 2)
    annotate.draw_titles(images[0], [("perspective (16)", palette.PERSPECTIVE_MODEL)])
    for image, model, color, title in (
        (images[1], a.ortho, palette.ORTHOGRAPHIC_MODEL,
         f"scaled orthographic (17): {m['ortho_rms_px']:.2f} px"),
        (images[2], a.fit.model, palette.AFFINE_MODEL,
         f"affine fit (18): {m['affine_rms_px']:.2f} px"),
    ):  # fmt: skip
        if a.params["overlay"]:
            annotate.draw_edges(image, persp, EDGES, palette.PERSPECTIVE_FAINT, 2)
        px = to_px(a.uv(model))
        annotate.draw_edges(image, px, EDGES, color, 2)
        annotate.draw_segments(image, persp, px, palette.ERROR)  # model minus perspective
        annotate.draw_titles(image, [(title, color), (TITLE_NOTE, palette.CAPTION)])
    measured = a.data_model  # the calibration points as the regression saw them
    annotate.draw_dots(images[2], to_px(a.uv(measured, a.patch)), palette.AFFINE_MODEL, 2.0)
    p0 = to_px(a.uv(measured, a.P0[None]))[0]
    annotate.draw_cross(images[2], p0, palette.FIT_POINT, 16, 2)
    return tuple(images)


def _matrix_rows(A: np.ndarray, c: np.ndarray) -> list[str]:
    """Rows of [A | c] in mm/m and mm, 4 decimals (no "-0.0000")."""

    def num(v: float) -> str:
        return f"{round(1e3 * float(v), 4) + 0.0:8.4f}"

    return [" ".join(num(v) for v in A[i]) + f"  | {num(c[i])}" for i in range(2)]


def readout(a: Analysis) -> str:
    """The markdown under the images (numbers and literal text only)."""
    if not a.ok:
        return f"**Cannot compare the models:** {a.problem}."
    m = a.metrics()
    s = a.ortho.scale(INTRINSICS.focal_m)
    fit = a.fit
    rows = [
        "| model vs perspective (16) | RMS [px] | max [px] |",
        "|---|---|---|",
        f"| scaled orthographic (17), s = λ/z̄ = {1e3 * s:.3f} mm/m "
        f"| {m['ortho_rms_px']:.3f} | {m['ortho_max_px']:.3f} |",
        f"| affine (18), fitted | {m['affine_rms_px']:.3f} | {m['affine_max_px']:.3f} |",
        f"| Taylor expansion of (16) at P0 | {m['taylor_rms_px']:.3f} | {m['taylor_max_px']:.3f} |",
    ]
    rank = "" if fit.unique else f" (rank {fit.rank} < 4: A is not unique)"
    text = "\n".join(rows)
    text += (
        f"\n\ndepth spread / distance = {m['depth_ratio']:.3f}; fit point "
        f"P0 = ({a.P0[0]:.3f}, {a.P0[1]:.3f}, {a.P0[2]:.3f}) m; regression on "
        f"{len(a.patch)} {a.params['data']} correspondences{rank}: residual "
        f"{m['fit_residual_px']:.2e} px RMS; front / back face error "
        f"{m['affine_front_rms_px']:.2f} / {m['affine_back_rms_px']:.2f} px; "
        f"affine error at P0 {m['affine_at_fit_px']:.2f} px; "
        f"|A - A0| / |A0| = {m['fit_vs_taylor']:.1e}\n\n"
    )
    block = ["fitted [A | c]   (A in mm/m, c in mm)"] + _matrix_rows(fit.model.A, fit.model.c)
    block += ["Taylor [A0 | c0] at P0"] + _matrix_rows(a.taylor.A, a.taylor.c)
    return text + "```\n" + "\n".join(block) + "\n```"


def _world(points_cam: np.ndarray) -> np.ndarray:
    return geo.transform_points(T_WORLD_CAM, points_cam)


def draw(loop: SceneLoop) -> View:
    """The view: the box and camera in 3D, the three images, the readout and two plots."""
    a = analysis(loop)
    if "view" in loop.state:
        return loop.state["view"]
    images = panel_images(a)
    corners_w = _world(a.corners)
    lines = [
        Polyline(f"box edge {n}", corners_w[[i, j]], palette.WIREFRAME, 0.004)
        for n, (i, j) in enumerate(EDGES)
    ]
    z_bar = a.ortho.reference_depth_m
    dropped = np.c_[a.corners[:, :2], np.full(8, z_bar)]
    dropped_w = _world(dropped)
    lines += [
        Polyline(
            f"orthographic drop {i}",
            np.array([corners_w[i], dropped_w[i]]),
            palette.ORTHOGRAPHIC_MODEL,
        )
        for i in range(8)
    ]
    lines.append(
        Polyline("plane z = z_bar", dropped_w[[0, 1, 2, 3, 0]], palette.ORTHOGRAPHIC_MODEL, 0.002)
    )
    centre_w = T_WORLD_CAM[:3, 3]
    lines += [
        Polyline(
            f"perspective ray {i}",
            np.array([centre_w, corners_w[i]]),
            palette.PERSPECTIVE_FAINT,
            0.002,
        )
        for i in range(8)
    ]
    points = [
        PointSet("calibration cube", _world(a.patch), palette.AFFINE_MODEL, 0.012),
        PointSet("fit point P0", _world(a.P0[None]), palette.FIT_POINT, 0.03),
        PointSet(
            "centroid (depth z_bar)",
            _world(a.corners.mean(axis=0)[None]),
            palette.ORTHOGRAPHIC_MODEL,
            0.03,
        ),
    ]
    camera = CameraView(
        "camera",
        T_WORLD_CAM,
        INTRINSICS.fov_y_rad,
        INTRINSICS.aspect,
        palette.PERSPECTIVE_MODEL,
        images[0],
    )
    m = a.metrics()
    view = View(
        frames=[Frame("camera frame", T_WORLD_CAM, 0.1)],
        cameras=[camera],
        points=points,
        lines=lines,
        images=[
            ImagePanel("perspective", images[0], "perspective (16)"),
            ImagePanel("scaled orthographic", images[1], "scaled orthographic (17)"),
            ImagePanel("affine", images[2], "affine (18), fitted by regression"),
        ],
        plots=_plots(a),
        readout=readout(a),
        metric=(
            f"RMS error vs perspective: orthographic {m['ortho_rms_px']:.2f} px, "
            f"affine {m['affine_rms_px']:.2f} px"
            if a.ok
            else "the box reaches the camera: no comparison"
        ),
    )
    loop.state["view"] = view
    return view


def _plots(a: Analysis) -> list[Plot]:
    ratio, ortho, affine = depth_sweep(a.params)
    plots = []
    if len(ratio) > 1:
        plots.append(
            Plot(
                "RMS error vs perspective [px] as the depth spread grows",
                ratio,
                (("scaled orthographic (17)", ortho), ("affine fit (18)", affine)),
                x_label="depth spread / distance",
            )
        )
    if a.ok:
        z, series = axis_sweep(a)
        if len(z) > 1:
            plots.append(
                Plot(
                    "error [px] on the box's depth axis, against the distance from P0",
                    z,
                    tuple(series.items()),
                    x_label="z - z0 [m]",
                )
            )
    return plots

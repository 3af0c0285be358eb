"""What lesson 5a shows: the camera and points in 3D, the fields, the Jacobian in the readout;
and its loop, a scene the student changes (nothing moves by itself)."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.jacobian_fields import COLUMN_NAMES
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, PointSet, View
from app.imaging import jacobian_field_image, palette
from lessons.s5a_image_jacobian.model import (
    DISPLAY_S,
    GRID,
    INTRINSICS,
    T_WORLD_CAM,
    Analysis,
    Column,
    analysis,
    measure,
    sign,
)


def field_image(a: Analysis, column: int, scale: float = 1.0) -> np.ndarray:
    """Column ``column`` of the Jacobian as a velocity field (RGB, 640 x 480 times ``scale``):
    arrows are the image displacement in DISPLAY_S of a unit motion, for points at depth z."""
    return jacobian_field_image.field_image(
        INTRINSICS, a.uv, a.points[0, 2], a.in_image, a.J, sign(a.params), column,
        grid=GRID, display_s=DISPLAY_S, scale=scale,
    )  # fmt: skip


def mosaic(a: Analysis) -> np.ndarray:
    """The six fields as a 2 x 3 mosaic (translations on top, rotations below)."""
    return jacobian_field_image.field_mosaic(
        INTRINSICS, a.uv, a.points[0, 2], a.in_image, a.J, sign(a.params),
        grid=GRID, display_s=DISPLAY_S,
    )  # fmt: skip


def _num(value: float) -> str:
    return f"{round(float(value), 3) + 0.0:9.3f}"


def readout(a: Analysis) -> str:
    """The markdown under the images (numbers and literal text only)."""
    J_mm = 1e3 * a.J  # [mm/s on the image plane] per [m/s] or [rad/s]
    who = (
        "the point moves with screw (T, Ω) before a fixed camera: eq (47)"
        if sign(a.params) > 0
        else "the camera moves with screw v = (T, Ω) among static points: J = -(47)"
    )
    u, v = 1e3 * a.uv[0]
    head = (
        f"**P = ({a.points[0, 0]:.3f}, {a.points[0, 1]:.3f}, {a.points[0, 2]:.3f}) m**, "
        f"u = {u:.3f} mm, v = {v:.3f} mm (pixel ({INTRINSICS.image_to_px(a.uv[0])[0]:.1f}, "
        f"{INTRINSICS.image_to_px(a.uv[0])[1]:.1f})); {who}.\n\n"
    )
    outside = int(np.sum(~a.in_image))
    if outside:
        verb = "lies" if outside == 1 else "lie"
        head += f"{outside} of the stacked points {verb} outside the image (not drawn).\n\n"
    lines = []
    for cols, unit in ((slice(0, 3), "per m/s"), (slice(3, 6), "per rad/s")):
        names = COLUMN_NAMES[cols]
        lines.append(" " + "".join(f"{c:>9}" for c in names) + f"   [mm/s {unit}]")
        for name, row in zip(("u", "v"), J_mm[:, cols], strict=True):
            lines.append(name + "".join(_num(x) for x in row))
    lines.append(f"J[u, Tx] = ±λ/z = {1e3 * a.J[0, 0]:+.3f} mm per m")
    n = a.stacked.shape[0] // 2
    sv = ", ".join(f"{1e3 * s:.3g}" for s in a.singular_values)
    stack = (
        "\n\nThe translation columns carry 1/z, the rotation columns do not depend on z."
        f"\n\n**Stack (48)** of k/2 = {n} point{'s' if n > 1 else ''}: J is {2 * n} x 6, "
        f"rank {a.rank} (at most min(k, 6) = {min(2 * n, 6)}); singular values (mixed units, "
        f"mm/s per m/s and per rad/s): {sv}"
    )
    if a.rank < 6:
        stack += f"; {6 - a.rank} direction(s) of motion leave every image point still"
    return head + "```\n" + "\n".join(lines) + "\n```" + stack


def draw(loop: SceneLoop) -> View:
    """The camera and points in 3D, the field image(s), the Jacobian in the readout."""
    a = analysis(loop)
    if loop.state.get("drawn") is a:
        return loop.state["view"]
    column = loop.params["column"]
    if column == Column.ALL:
        image = mosaic(a)
        caption = "the six columns of J as image velocity fields (top: T, bottom: Ω)"
    else:
        j = COLUMN_NAMES.index(column)
        image = field_image(a, j)
        caption = f"column {column} of J as an image velocity field"
    caption += (
        f"; arrows: image motion in {DISPLAY_S} s of 1 m/s or 1 rad/s, points at "
        f"z = {a.points[0, 2]:.2f} m"
    )
    P_w = geo.transform_points(T_WORLD_CAM, a.points)
    points = [PointSet("point P", P_w[:1], palette.ERROR, 0.03)]
    if len(P_w) > 1:
        points.append(PointSet("stacked points", P_w[1:], palette.STACKED_POINT, 0.025))
    m = a.metrics()
    view = View(
        frames=[Frame("camera frame", T_WORLD_CAM, 0.1, "camera")],
        cameras=[
            CameraView(
                "camera", T_WORLD_CAM, INTRINSICS.fov_y_rad, INTRINSICS.aspect, palette.FIELD
            )
        ],
        points=points,
        images=[ImagePanel("jacobian fields", image, caption)],
        readout=readout(a),
        metric=f"J[u, Tx] = ±λ/z = {1e3 * m['lambda_over_z']:+.3f} mm/m; "
        f"stacked J {int(m['J_rows'])} x 6, "
        f"rank {int(m['rank'])}",
    )
    loop.state["drawn"], loop.state["view"] = a, view
    return view


def build(params) -> SceneLoop:
    """A scene the student changes: nothing moves by itself (no run controls)."""
    return SceneLoop(params, draw, period=0.1, measure=measure)


def configure(loop: SceneLoop, params) -> None:
    """Every parameter is live: the next view uses the new values."""
    loop.configure(params)

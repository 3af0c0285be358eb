"""What lesson 2d shows: the camera image with what OpenCV measured, the plate and the rays in
3D, the table of feature parameters (F(pose) against OpenCV) and two plots."""

from __future__ import annotations

import numpy as np

from app.core import feature_params as fp
from app.core import geometry as geo
from app.course.scene_loop import SceneLoop
from app.course.view import (
    CameraView,
    Frame,
    ImagePanel,
    Plot,
    PointSet,
    Polyline,
    TexturedPlane,
    View,
)
from app.imaging import palette
from app.imaging.feature_shot import Shot
from app.imaging.render_features import draw_overlay
from lessons.s2d_features.scene import INTRINSICS, T_WORLD_CAM, TARGET, shot

PLOT_ROWS = 600  # the plots show the last 60 s

ROWS = (  # key of the difference, label (pixels unless marked)
    ("p1", "P1 (x1, y1)"),
    ("p2", "P2 (x2, y2)"),
    ("distance", "d12"),
    ("orientation", "α12 [°]"),
    ("area", "area A [px²]"),
    ("centroid", "centroid (xc, yc)"),
    ("moments", "μ20, μ11, μ02 [px²]"),
    ("ellipse_centre", "ellipse centre"),
    ("ellipse_axes", "ellipse a, b"),
    ("ellipse_orientation", "ellipse φ [°]"),
    ("line", "line ρ, θ [°] (moments)"),
    ("line_hough", "line ρ, θ [°] (Hough)"),
)
NOTE_OF = {  # the notes that may explain a missing row
    "p1": ("p1",), "p2": ("p2",), "distance": ("p1", "p2"), "orientation": ("p1", "p2"),
    "area": ("polygon",), "centroid": ("polygon",), "moments": ("polygon",),
    "ellipse_centre": ("circle",), "ellipse_axes": ("circle",),
    "ellipse_orientation": ("circle",), "line": ("line",), "line_hough": ("line", "line_hough"),
}  # fmt: skip


def _value(f: fp.Features, key: str, measured: bool) -> str:
    """The parameter(s) of row ``key`` as text (the projection has one line for both rows)."""

    def pair(p):
        return f"({p[0]:.2f}, {p[1]:.2f})"

    e, line = f.ellipse, f.line_hough if key == "line_hough" and measured else f.line
    if key in ("p1", "p2", "centroid"):
        p = getattr(f, key)
        return pair(p) if p is not None else "—"
    if key == "distance":
        return f"{f.distance:.2f}" if f.distance is not None else "—"
    if key == "orientation":
        return f"{np.degrees(f.orientation):.2f}" if f.orientation is not None else "—"
    if key == "area":
        return f"{f.area:.1f}" if f.area is not None else "—"
    if key == "moments":
        return ", ".join(f"{v:.1f}" for v in f.moments) if f.moments is not None else "—"
    if key == "ellipse_centre":
        return pair(e.centre) if e is not None else "—"
    if key == "ellipse_axes":
        return f"{e.a:.2f}, {e.b:.2f}" if e is not None else "—"
    if key == "ellipse_orientation":
        return f"{np.degrees(e.phi):.2f}" if e is not None else "—"
    return f"{line.rho:.2f}, {np.degrees(line.theta):.2f}" if line is not None else "—"


def readout(s: Shot) -> str:
    """The table: per feature parameter, F(pose), OpenCV, their difference and tolerance."""
    a, m = s.analytic, s.measured
    lines = [
        "Pixels unless marked. Δ: the difference, as a displacement of the outline [px].",
        "",
        "| parameter | F(pose) | OpenCV | Δ [px] | tol [px] |",
        "|---|---|---|---|---|",
    ]
    for key, label in ROWS:
        if key in s.difference:
            ok = "✓" if s.difference[key] <= s.tolerance[key] else "✗"
            diff = f"{s.difference[key]:.3f} {ok}"
            tol = f"{s.tolerance[key]:.3f}"
        else:
            notes = [f.notes[n] for n in NOTE_OF[key] for f in (a, m) if n in f.notes]
            why = notes[0] if notes else "not measured"
            diff, tol = f"— ({why})", ""
        row = f"| {label} | {_value(a, key, False)} | {_value(m, key, True)} | {diff} | {tol} |"
        lines.append(row)
    out = "\n".join(lines)
    out += (
        f"\n\nAn angle error counts by how far it turns the shape's ends. The tolerance is "
        f"{s.edge_px:.3f} px, the most that {_samples(s)} can misplace an edge, plus the "
        f"bias of the method"
    )
    b1, b2, bl = (s.bias.get(k, np.nan) for k in ("p1", "p2", "line"))
    out += (
        f" (a dot's blob centroid is the centre of its image ellipse, {b1:.3f} and "
        f"{b2:.3f} px from the image of its centre; the bar's principal axis is "
        f"{bl:.3f} px from the image of its centre line)."
    )
    if a.ellipse is not None and a.circle_centre_image is not None:
        shift = float(np.linalg.norm(a.ellipse.centre - a.circle_centre_image))
        c = a.circle_centre_image
        out += (
            f"\n\n**Image of the circle's centre** ({c[0]:.2f}, {c[1]:.2f}) px (white ×): "
            f"**{shift:.2f} px** from the ellipse's centre (black +, see the inset)."
        )
    if s.measured.notes.get("all") or a.notes.get("all"):
        out += "\n\nThe target plane passes through the camera's centre: nothing to measure."
    return out


def y_range(*series: np.ndarray, floor: float = 0.1) -> tuple[float, float]:
    """A fixed y range for a plot of non-negative values: from 0 to a round number above the
    largest finite value (at least ``floor``). Fixed, because a parameter that is not measured
    is NaN, and uPlot (viser's client) takes a series' first non-null value as its starting
    minimum: a NaN there blanks the whole chart of an auto-ranged plot."""
    finite = [float(np.nanmax(v)) for v in series if np.isfinite(v).any()]
    top = max([floor, *finite])
    unit = 10.0 ** np.floor(np.log10(top))
    return 0.0, float(np.ceil(1.1 * top / unit) * unit)


def _samples(s: Shot) -> str:
    n = s.supersample
    return f"{n} × {n} samples per pixel" if n > 1 else "one sample per pixel"


def draw(loop: SceneLoop) -> View:
    s = shot(loop)
    p = loop.params
    image = draw_overlay(s.image_bgr, s.measured, s.analytic)[:, :, ::-1]
    T_world_target = T_WORLD_CAM @ s.T_cam_target
    dots = np.array([[*TARGET.p1_m, 0.0], [*TARGET.p2_m, 0.0], [*TARGET.circle_centre_m, 0.0]])
    dots_world = geo.transform_points(T_world_target, dots)
    centre = T_WORLD_CAM[:3, 3]
    rays = [
        Polyline(f"ray to {name}", np.array([centre, point]), palette.RAY, 0.002)
        for name, point in zip(("P1", "P2", "the circle's centre"), dots_world, strict=True)
    ]
    rows = loop.rows[-PLOT_ROWS:]
    t = np.array([r["t"] for r in rows])
    series = []
    for key, label in (("p1", "P1"), ("p2", "P2"), ("area", "area"), ("moments", "moments"),
                       ("ellipse_centre", "ellipse centre"), ("ellipse_axes", "ellipse axes"),
                       ("line", "line (moments)"), ("line_hough", "line (Hough)")):  # fmt: skip
        series.append((f"{label} [px]", np.array([r.get(f"{key}_err_px", np.nan) for r in rows])))
    ratio = np.array([r["worst_ratio"] for r in rows])
    shift = np.array([r.get("centre_shift_px", np.nan) for r in rows])
    noise = ""
    if p["noise"] > 0:
        noise = f"; noise {p['noise']:g} grey levels (the tolerance is for a clean image)"
    metric = (
        f"worst difference / tolerance = {s.worst_ratio():.2f} over "
        f"{len(s.difference)} of {len(ROWS)} parameters{noise}"
    )
    return View(
        frames=[
            Frame("camera frame", T_WORLD_CAM, 0.08),
            Frame("target frame", T_world_target, 0.06),
        ],
        cameras=[
            CameraView(
                "camera",
                T_WORLD_CAM,
                INTRINSICS.fov_y_rad,
                INTRINSICS.aspect,
                image_rgb=image,
                scale=0.15,
            )
        ],  # fmt: skip
        points=[PointSet("P1, P2 and the circle's centre", dots_world, palette.RAY, 0.008)],
        lines=rays,
        planes=[
            TexturedPlane("target", T_world_target, loop.state["texture"], TARGET.plate_side_m)
        ],
        images=[
            ImagePanel(
                "camera image",
                image,
                "black: measured by OpenCV · white ×: image of the circle's centre",
            )
        ],
        plots=[
            Plot(
                "measured − projected, as outline displacement [px]",
                t,
                tuple(series),
                y_range=y_range(*(values for _, values in series)),
            ),
            Plot(
                "worst difference / tolerance, and the circle's centre shift [px]",
                t,
                (("worst ratio", ratio), ("centre shift [px]", shift)),
                y_range=y_range(ratio, shift, floor=1.0),
            ),
        ],
        readout=readout(s),
        metric=metric,
    )

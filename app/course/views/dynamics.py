"""The view of lesson 7-dynamics (tutorial Section VII): the closed-loop poles in the z-plane.

The z-plane image (RGB): the unit circle, the root locus of the loop's delay as the gain per
sample K T rises from 0 (thin lines; dots for the joint-servo loop), the fastest gain's poles
(violet diamonds: a double pole at d / (d + 1) for whole d), the current poles (large dots,
red outside the circle). The same image stands as a screen in the 3D view. Plots: the error
norm (log) and one signed error coordinate, where overshoot and ringing show.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from app.control.discrete_loop import joint_servo_loop_matrix, root_locus
from app.course.runs.dynamics import (
    JOINT_DAMPING,
    Plant,
    joint_settings,
    latency_budget,
    loop_model,
)
from app.course.view import ImagePanel, Plot, View
from app.course.views.screen import screen
from app.imaging import palette
from app.imaging.annotate import draw_dots, draw_path, draw_text
from app.sim.architectures import ArchitectureRun
from app.sim.stability import growth_rate

__all__ = ["DynamicsView", "z_plane_image"]

SIZE_PX = 480  # the z-plane image's side
REACH = 1.5  # the image shows |Re z|, |Im z| <= REACH
LOCUS_POINTS = 160


def _px(z: np.ndarray) -> np.ndarray:
    """z-plane points -> image pixels (Re right, Im up)."""
    z = np.asarray(z, dtype=complex).reshape(-1)
    half = SIZE_PX / 2.0
    s = half / REACH
    xy = np.column_stack([half + s * z.real, half - s * z.imag])
    return np.clip(xy, 4.0, SIZE_PX - 5.0)


def z_plane_image(poles, locus, locus_as_dots: bool, fastest_poles, title: str) -> np.ndarray:
    """The z-plane: unit circle, ``locus`` (rows of poles along rising gains), the fastest
    gain's poles, the current ``poles`` (red outside the unit circle), ``title`` at the top."""
    img = np.full((SIZE_PX, SIZE_PX, 3), palette.PAPER, np.uint8)
    half = SIZE_PX // 2
    cv2.line(img, (0, half), (SIZE_PX, half), palette.LIGHT_GREY, 1)
    cv2.line(img, (half, 0), (half, SIZE_PX), palette.LIGHT_GREY, 1)
    circle = np.exp(1j * np.linspace(0.0, 2.0 * math.pi, 181))
    draw_path(img, _px(circle), palette.DARK_GREY, 1)
    locus = np.asarray(locus, dtype=complex)
    if locus_as_dots:
        draw_dots(img, _px(locus), palette.MID_GREY, 1.0)
    else:
        for branch in locus.T:
            draw_path(img, _px(branch), palette.MID_GREY, 1)
    for p in _px(fastest_poles):
        cv2.drawMarker(img, (int(p[0]), int(p[1])), palette.ESTIMATE, cv2.MARKER_DIAMOND, 14, 2)
    poles = np.asarray(poles, dtype=complex).reshape(-1)
    for z, p in zip(poles, _px(poles), strict=True):
        draw_dots(img, p[None], palette.ERROR if abs(z) > 1.0 else palette.CURRENT, 6.0)
    draw_text(img, title, (10, 22), palette.INK, 0.5, 1)
    draw_text(img, "Re z", (SIZE_PX - 44, half - 6), palette.CAPTION, 0.45, 1)
    draw_text(img, "Im z", (half + 6, 40), palette.CAPTION, 0.45, 1)
    return img


class DynamicsView:
    """``DynamicsView()(loop)``: the :class:`~app.course.view.View` of a 7-dynamics loop (the
    parameters in ``loop.recorder.meta["params"]``); the locus is kept while its gain range,
    delay and plant stay."""

    def __init__(self):
        self._key = None
        self._locus = None

    def _locus_of(self, params, model) -> np.ndarray:
        top = 1.5 * max(model.bound_per_sample, model.gain_per_sample, 1e-3)
        joint = params["plant"] == Plant.JOINT_SERVO
        key = (round(top, 6), model.delay_frames, joint, params["period"],
               params["joint_period_ms"], params["joint_bandwidth_hz"])  # fmt: skip
        if key != self._key:
            gains = np.linspace(0.0, top, LOCUS_POINTS)
            if joint:
                T, h, wn = joint_settings(params)
                self._locus = np.array([np.linalg.eigvals(joint_servo_loop_matrix(
                    g, model.delay_frames, T, h, wn, JOINT_DAMPING)) for g in gains])  # fmt: skip
            else:
                self._locus = root_locus(model.delay_frames, gains)
            self._key = key
        return self._locus

    def __call__(self, loop) -> View:
        params = loop.recorder.meta["params"]
        model = loop_model(params)
        total_ms, _ = latency_budget(params)
        joint = isinstance(loop, ArchitectureRun)
        T = params["period"]
        fastest = root_locus(model.delay_frames, np.array([model.fastest_per_sample]))[0]
        title = (f"K T = {model.gain_per_sample:.3g}   D = {model.delay_frames:.3g}   "
                 f"rho = {model.radius:.4f}")  # fmt: skip
        image = z_plane_image(model.poles, self._locus_of(params, model), joint, fastest, title)
        column = "error" if joint else "error_norm"
        rec = loop.recorder
        t = rec.latest("t").reshape(-1)
        error = rec.latest(column).reshape(-1)
        features = rec.latest("features_px")
        n = features.shape[0]
        desired = (loop.task.controller if joint else loop.controller).desired_px.reshape(-1)
        e1 = desired[0] - features.reshape(n, -1)[:, 0] if n else np.zeros(0)
        measured = float("nan")
        window = 2 * int(math.ceil(model.delay_frames)) + 1
        if error.size >= max(40, window + 2) and np.all(error > 0):
            measured = math.exp(growth_rate(error, window))
        poles = ", ".join(f"{z.real:+.3f}{z.imag:+.3f}j (|z| {abs(z):.3f})"
                          for z in model.poles[:4])  # fmt: skip
        lines = [
            f"**Latency** {total_ms:g} ms over T = {T * 1e3:g} ms: D = {model.delay_frames:.3f}"
            f" samples (d = {model.whole}, f = {model.fraction:.3f})",
            f"**Gain** K = {params['gain']:g} 1/s, K T = {model.gain_per_sample:.4f}",
            f"**Poles** {poles}",
            f"**Spectral radius** ρ = {model.radius:.4f} "
            f"({'stable' if model.stable else 'unstable'}); measured on the run: "
            + (f"{measured:.4f}" if math.isfinite(measured) else "not yet"),
        ]
        bound, fast = model.bound_per_sample, model.fastest_per_sample
        lines += [
            f"**Bound** (ideal device) K T < {bound:.4f}: K < {bound / T:.2f} 1/s",
            f"**Fastest gain** K T = {fast:.4f}: K = {fast / T:.2f} 1/s",
        ]
        if joint:
            moved = model.joint_bound_per_sample / model.bound_per_sample - 1.0
            joint_bound = model.joint_bound_per_sample
            lines.append(f"**Bound with the joint servo** K T < {joint_bound:.4f} "
                         f"({moved:+.1%} from the ideal)")  # fmt: skip
        positive = np.where(error > 0, error, np.nan)
        return View(
            planes=[screen(image, "z-plane")],
            images=[ImagePanel("z-plane", image, "closed-loop poles, root locus, unit circle")],
            plots=[
                Plot(
                    "feature error ‖f_d − f‖ [px] (log scale)",
                    t,
                    (("‖f_d − f‖ [px]", positive),),
                    log_y=True,
                ),
                Plot("error of point 1 along u [px] (signed)", t, (("e₁ᵤ [px]", e1),)),
            ],  # fmt: skip
            readout="\n\n".join(lines),
            metric=(
                f"‖e‖ = {error[-1]:.3g} px, ρ = {model.radius:.4f}"
                if error.size
                else f"ρ = {model.radius:.4f}"
            ),
        )

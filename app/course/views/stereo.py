"""What the browser shows of a :class:`~app.world.stereo_rig.StereoRig`: each camera as a
frustum at its true pose with its image, and an image panel per camera; and the view of the
point-to-point stereo servo (:class:`~app.sim.stereo_point_loop.StereoPointServo`, V-E-1)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.course.view import (
    SCREW_COLUMNS,
    CameraView,
    Frame,
    ImagePanel,
    Plot,
    PointSet,
    Polyline,
    View,
    markdown_matrix,
)
from app.course.views.stereo_images import point_goal_image
from app.estimation.stereo import triangulate_rig
from app.imaging import palette
from app.sim.stages.stereo import epipolar_residual, image_coordinates, stacked_jacobian_px
from app.world.stereo_rig import RigCamera, StereoRig

__all__ = ["PointServoView", "rig_camera_view", "rig_views"]

COORDINATES = ("u1", "v1", "u2", "v2")  # f of (56), camera by camera
TRAIL = 300  # samples of the point's trail


def rig_camera_view(
    cam: RigCamera, image_rgb: np.ndarray | None = None, scale: float = 0.08
) -> CameraView:
    """The camera's frustum at its true pose, with its image."""
    i = cam.intrinsics
    return CameraView(cam.name, cam.T_world_cam, i.fov_y_rad, i.aspect, cam.color, image_rgb, scale)


def rig_views(
    rig: StereoRig, images_rgb: Sequence[np.ndarray | None], captions: Sequence[str] | None = None
) -> tuple[list[CameraView], list[ImagePanel]]:
    """Each camera's frustum with its image, and an image panel per camera."""
    frusta = [rig_camera_view(cam, im) for cam, im in zip(rig.cameras, images_rgb, strict=True)]
    captions = captions or [cam.name for cam in rig.cameras]
    panels = [
        ImagePanel(f"{cam.name} image", im, cap)
        for cam, im, cap in zip(rig.cameras, images_rgb, captions, strict=True)
        if im is not None
    ]
    return frusta, panels


def _fmt(values) -> str:
    return ", ".join(f"{x:.3e}" for x in values)


class PointServoView:
    """Makes the :class:`~app.course.view.View` s of a point-to-point stereo servo:
    ``PointServoView()(loop)``, as a loop's ``draw``. The images show the point as the
    cameras measure it now (with the run's pixel noise, from the view's own generator) and
    the taught goal pixels; the readout, the stacked Jacobian (47) through the believed
    cameras and where they triangulate the point."""

    def __init__(self):
        self.rng = np.random.default_rng()

    def __call__(self, loop) -> View:
        rig, believed, P, goal = loop.rig, loop.believed, loop.P, loop.goal
        px = [cam.measure(P[None], loop.settings.noise_px, self.rng) for cam in rig.cameras]
        trail = loop.trail(TRAIL)
        images = [point_goal_image(rig, i, px, loop.goal_px, trail) for i in range(2)]
        captions = ["camera 1: goal (red ring), point (green)",
                    "camera 2: with camera 1's epipolar line (blue)"]  # fmt: skip
        frusta, panels = rig_views(rig, images, captions)
        err = float(np.linalg.norm(P - goal))
        rows = loop.law.rows
        f = image_coordinates(believed, px)
        if np.all(np.isfinite(f)):
            readout = self._readout(loop, px, f, err)
        else:
            readout = (
                "**the point is outside a camera's image**: the stacked Jacobian is undefined."
            )
        record = loop.recorder.rows
        t = np.array(record["t"])
        positive = lambda key, scale: np.array([max(v * scale, 1e-9) for v in record[key]])  # noqa: E731
        plots = [
            Plot("3D error [mm] (log)", t, (("|P − S|", positive("error_3d_m", 1e3)),), log_y=True),
            Plot("image error [µm] (log)", t, (("|f_d − f|", positive("error_image_m", 1e6)),),
                 log_y=True),
        ]  # fmt: skip
        device = loop.cell.device
        used = " ".join(COORDINATES[r] for r in rows)
        return View(
            frames=[Frame("base", np.eye(4), 0.2, "0")],
            cameras=frusta,
            points=[PointSet("tool point", P[None], palette.TOOL_POINTS[0], 0.02),
                    PointSet("goal point", goal[None], palette.TOOL_GOAL, 0.02)],
            lines=(
                [Polyline("trail", trail, palette.TOOL_POINTS[0], trail=True)]
                if len(trail) > 1
                else []
            ),
            arm_q=device.q.copy() if device.q.size else None,
            images=panels,
            plots=plots,
            readout=readout,
            metric=f"3D error {err * 1e3:.3f} mm · features {used}",
        )  # fmt: skip

    @staticmethod
    def _readout(loop, px, f: np.ndarray, err: float) -> str:
        rig, believed, rows = loop.rig, loop.believed, loop.law.rows
        J6 = stacked_jacobian_px(believed, px)
        s6 = np.linalg.svd(J6, compute_uv=False)
        s3 = np.linalg.svd(J6[:, :3][rows], compute_uv=False)
        seen = triangulate_rig(believed, px)
        P_hat = seen.points_a[0]
        f_true = image_coordinates(rig, px)
        rank = int(np.sum(s6 > 1e-9 * s6[0]))
        miss = (
            f" (the believed rays miss each other by {1e3 * seen.residual_m[0]:.2f} mm: the "
            "believed J is only nearly that of one point)"
            if rank > 3
            else ""
        )
        text = (
            f"**the stacked Jacobian** (47 stacked), 4x6, base frame [u, v in m]:\n\n"
            f"{markdown_matrix(J6, 4, SCREW_COLUMNS)}\n\n"
            f"singular values: {_fmt(s6)} — rank {rank}{miss}\n\n"
            f"the law's {len(rows)}x3 translation block: singular values {_fmt(s3)}\n\n"
            f"**epipolar residual** x2ᵀ E x1 of the measured pair: "
            f"{epipolar_residual(rig, f_true):+.2e}\n\n"
            f"image error |f_d − f| = {np.linalg.norm(loop.f_goal - f) * 1e6:.1f} µm, "
            f"3D error = {err * 1e3:.3f} mm\n\n"
            f"where the believed cameras triangulate the point (36): "
            f"{1e3 * np.linalg.norm(P_hat - loop.P):.2f} mm from where it is"
        )
        if loop.settings.delay_frames:
            text += f"\n\nlatency: {loop.settings.delay_frames:g} samples"
        if loop.limited is not None:
            text += "\n\nThe arm reached a joint or velocity limit on the way."
        return text

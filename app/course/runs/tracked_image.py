"""Where a point-feature servo run's features come from: the true projections, or a tracker on
the rendered camera image (tutorial VI). Lessons 5d, 4b and 5f declare :data:`IMAGE_PARAMS`;
:func:`track_in_image` swaps a loop's extract stage for the tracker, :func:`configure_image`
applies the live image parameters (light, blur, occluder, noise, window) at the next tick.
"""

from __future__ import annotations

from app.core.choice import Choice
from app.course.lesson import Param
from app.imaging.conditions import ImageConditions
from app.imaging.render import TargetRenderer
from app.sim.stages.tracked import TrackedDots
from app.tracking.blobs import DotSettings

__all__ = [
    "IMAGE_PARAMS",
    "Features",
    "configure_image",
    "target_picture",
    "track_in_image",
    "tracks_in_image",
]

GROUP = "the camera image (features = tracked in the image)"


class Features(Choice):
    """Where the measured features come from."""

    PROJECTION = "projection", "true projection"  # the true pixels (+ noise_px)
    TRACKED = "tracked", "tracked in the image"  # dots found by threshold and moments (VI-D)


IMAGE_PARAMS = (
    Param.choice(
        "features",
        Features.PROJECTION,
        help="the measured features: the true projections (+ noise_px), or dots tracked in the "
        "rendered camera image by threshold and moments in a search window (VI-D)",
        live=False,
    ),
    Param.int("track_window_px", 48, low=9, high=160, unit="px", group=GROUP,
              help="side of each dot's search window, centred on its last position"),
    Param.int("coast_samples", 0, low=0, high=100, unit="samples", group=GROUP,
              help="VI-D's observer: a dot that disappears is predicted from its observed "
              "motion (alpha-beta) for up to this many samples (0: no observer, a lost dot "
              "stops the run)"),
    Param.float("contrast", 1.0, low=0.1, high=2.0, step=0.05, unit="factor", group=GROUP,
                help="a in I' = a I + b: the scene's light"),
    Param.float("brightness", 0.0, low=-150.0, high=150.0, step=5.0, unit="grey levels",
                group=GROUP, help="b in I' = a I + b"),
    Param.float("blur_px", 0.0, low=0.0, high=6.0, step=0.1, unit="px", group=GROUP,
                help="std of a Gaussian blur (focus, motion during the exposure)"),
    Param.float("sensor_noise", 0.0, low=0.0, high=40.0, step=0.5, unit="grey levels",
                group=GROUP, help="std of the Gaussian noise on each pixel's grey level"),
    Param.float("occluder_width_px", 0.0, low=0.0, high=400.0, step=5.0, unit="px",
                group=GROUP, help="width of a vertical bar between the camera and the target "
                "(0: none)"),
    Param.float("occluder_x_px", 320.0, low=0.0, high=640.0, step=5.0, unit="px", group=GROUP,
                help="where the bar's centre is across the image"),
)  # fmt: skip


def tracks_in_image(params) -> bool:
    return params["features"] == Features.TRACKED


def target_picture(renderer: TargetRenderer):
    """``picture(seen)`` for :func:`track_in_image`: ``renderer``'s image of the target at the
    true pose the sense stage gave (None when the target is partly behind the camera)."""

    def picture(seen):
        T = seen.T_cam_target
        corners = renderer.corners_target @ T[:3, :3].T + T[:3, 3]
        return renderer.render(T) if bool((corners[:, 2] > 1e-3).all()) else None

    return picture


def track_in_image(loop, picture, params) -> None:
    """Make ``loop`` measure its features with a tracker on ``picture(seen)`` (a BGR image of
    what the true camera sees, or None), when ``params["features"]`` says so."""
    if tracks_in_image(params):
        loop.extract = TrackedDots(picture)
        configure_image(loop, params)


def configure_image(loop, params) -> None:
    """The live image parameters, to a loop that tracks in the image (else nothing)."""
    stage = loop.extract
    if not isinstance(stage, TrackedDots):
        return
    stage.settings = DotSettings(window_px=int(params["track_window_px"]))
    stage.coast_samples = int(params["coast_samples"])
    stage.conditions = ImageConditions(
        contrast=params["contrast"],
        brightness=params["brightness"],
        blur_px=params["blur_px"],
        sensor_noise=params["sensor_noise"],
        occluder_width_px=params["occluder_width_px"],
        occluder_x_px=params["occluder_x_px"],
    )

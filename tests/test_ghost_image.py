"""A previous run's trails in the next run's camera image (lesson 5d, headless): drawn in the
ghost's colour where that run's features went, under the new run's marks, and the image
without a ghost is exactly what the renderer draws."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from app.core.camera import Intrinsics
from app.course.lesson import get_lesson
from app.course.view import ImageTrail
from app.course.views.architectures_camera import draw_fixed_camera, fixed_camera_marks
from app.imaging.annotate import draw_path
from app.imaging.render import CURRENT, Overlay, TargetRenderer
from app.imaging.target_layers import LayeredTargetRenderer
from app.robot.devices import Robot
from app.ui.ghost import IMAGE_FADE, IMAGE_GREY, RunGhost, faded

LESSON = get_lesson("5d-resolved-rate")
TRAIL_RGB = np.array((200, 120, 40))  # the current run's trails
GHOST_RGB = np.array(faded(TRAIL_RGB, IMAGE_FADE, IMAGE_GREY))
SECOND_START = "0.05,0.05,0.9,0,0,-20"  # the second run starts elsewhere: the trails part


def _snap(loop, revision: int, params) -> SimpleNamespace:
    return SimpleNamespace(
        lesson_id=LESSON.id, revision=revision, k=loop.k, params=dict(params), animated=True,
        view=loop.view(), stop_reason=loop.stop_reason,
    )  # fmt: skip


def _run(samples: int, **values):
    params = LESSON.resolve({"robot": Robot.IDEAL, **values})
    loop = LESSON.start(params)
    for _ in range(samples):
        loop.step()
    return loop, params


def _near(points_px: np.ndarray, shape, radius: int) -> np.ndarray:
    """A mask of the pixels within ``radius`` of the polyline through ``points_px``."""
    mask = np.zeros(shape[:2], np.uint8)
    draw_path(mask, points_px, 255, 2 * radius + 1)
    return mask > 0


@pytest.fixture(scope="module")
def two_runs():
    first, p1 = _run(120)  # the default run, most of the way to the rings
    second, p2 = _run(5, gain=1.0, start=SECOND_START)  # elsewhere, doubled gain, just begun
    ghost = RunGhost()
    ghost.take(_snap(first, 1, p1))
    return first, ghost.show(_snap(second, 2, p2)), second


def test_the_image_shows_the_previous_runs_trails_in_the_ghost_colour(two_runs) -> None:
    first, shown, second = two_runs
    image = shown.images[0].image_rgb.astype(int)
    before = second.view().images[0].image_rgb.astype(int)  # the same run without a ghost
    world = second.world
    T_cam_target = second.recorder.rows["T_cam_target"][-1]
    target = TargetRenderer(world.camera.intrinsics, world.points_target).render(T_cam_target)
    unmarked = np.all(before == target[:, :, ::-1], axis=2)  # no mark of the second run here
    changed = np.any(image != before, axis=2)
    trails = first.recorder.latest("features_px").reshape(-1, 4, 2)
    on_trails = np.zeros(changed.shape, bool)
    for i in range(4):
        on_trails |= _near(trails[:, i], image.shape, 2)
    assert (changed & unmarked).sum() > 300  # dashed trails across the image, not a speck
    assert on_trails[changed].all()  # only where the first run's features went
    change = np.abs(image - before).sum(axis=2)
    pure = changed & unmarked
    darkest = pure & (change >= np.percentile(change[pure], 80))  # the dashes' middles
    colour = np.median(image[darkest], axis=0)
    to_ghost = np.abs(colour - GHOST_RGB).sum()
    assert to_ghost < 60 and to_ghost < np.abs(colour - TRAIL_RGB).sum() / 2


def test_the_ghost_lies_under_the_new_runs_marks(two_runs) -> None:
    """A run from the same start: its dots sit on the ghost's straight paths (e' = -K e at
    any gain), and the ghost does not cover them."""
    first, _, _ = two_runs
    ghost = RunGhost()
    ghost.take(_snap(first, 1, LESSON.resolve({"robot": Robot.IDEAL})))
    second, params = _run(8, gain=1.0)
    image = ghost.show(_snap(second, 2, params)).images[0].image_rgb
    before = second.view().images[0].image_rgb
    dots = np.all(before == np.array(CURRENT[::-1]), axis=2)  # render.CURRENT is BGR
    assert dots.sum() > 100 and np.array_equal(image[dots], before[dots])
    assert np.any(image != before)


def test_the_3d_trail_and_the_plots_carry_the_previous_run(two_runs) -> None:
    first, shown, _ = two_runs
    ghost_line = next(line for line in shown.lines if line.name.startswith("previous run"))
    assert len(ghost_line.points_world) == first.k + 1  # every sample's camera, and now
    velocity = next(p for p in shown.plots if p.name.startswith("camera velocity"))
    assert len(velocity.x) == first.k and len(velocity.ghost_series) == 6
    assert np.isfinite(velocity.ghost_series[2][1]).sum() == first.k
    assert np.isfinite(velocity.series[2][1]).sum() == 5
    error = next(p for p in shown.plots if p.name.startswith("feature error"))
    assert len(error.x) == 5 and np.isfinite(error.ghost_series[0][1]).all()  # log: up to now


@pytest.mark.parametrize(("z", "message"), [(0.8, ""), (0.8, "stopped: a reason"), (-0.5, "")])
def test_without_a_ghost_the_layers_draw_what_the_renderer_draws(z, message) -> None:
    """Also with the target behind the camera, where the renderer says so on the image."""
    intr = Intrinsics()
    points = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])
    T = np.eye(4)
    T[:3, 3] = (0.05, -0.02, z)
    features = np.array([[300.0, 200.0], [340, 200], [340, 240], [300, 240]])
    trails = np.stack([features + k for k in range(10)])
    overlay = Overlay(features, features + 20, trails, message)
    layered = LayeredTargetRenderer(intr, points)
    expected = TargetRenderer(intr, points).render(T, overlay)
    assert np.array_equal(layered.with_marks(layered.target_layer(T), overlay), expected)


def test_a_dashed_path_has_dashes_and_gaps() -> None:
    image = np.zeros((20, 200), np.uint8)
    draw_path(image, np.array([[10.0, 10.0], [190.0, 10.0]]), 255, 1, dash_px=10.0)
    row = image[10] > 100
    runs = np.flatnonzero(np.diff(row.astype(int)))
    assert 14 <= len(runs) <= 20  # about 9 dashes over 180 px: their starts and ends
    solid = np.zeros_like(image)
    draw_path(solid, np.array([[10.0, 10.0], [190.0, 10.0]]), 255)
    assert (solid[10, 12:188] > 100).all()


def test_the_fixed_camera_draws_a_ghost_under_the_tool_trail() -> None:
    lesson = get_lesson("3-architectures")
    loop = lesson.start(lesson.resolve({"task": "point"}))
    for _ in range(40):
        loop.step()
    marks = fixed_camera_marks(loop)
    ghost_path = marks.trail_px + (0.0, 40.0)  # beside the tool's path
    plain = draw_fixed_camera(marks)
    ghosted = draw_fixed_camera(marks, [(ghost_path, (0, 0, 255))])
    changed = np.any(plain != ghosted, axis=2)
    assert changed.sum() > 50 and _near(ghost_path, plain.shape, 2)[changed].all()


def test_the_ghost_layer_is_drawn_once_and_laid_on_every_image(two_runs) -> None:
    first, _, second = two_runs
    panel = second.view().images[0]
    trails = tuple(ImageTrail(t, (200, 120, 40)) for t in first.recorder.latest("features_px")
                   .reshape(-1, 4, 2).transpose(1, 0, 2))  # fmt: skip
    once, again = panel.ghosted(trails), panel.ghosted(trails)
    assert np.array_equal(once, again) and np.any(once != panel.image_rgb)
    other = tuple(ImageTrail(t.points_px + (0.0, 30.0), t.color) for t in trails)
    assert np.any(panel.ghosted(other) != once)  # other paths: drawn anew

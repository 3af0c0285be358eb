"""The 3D view follows its subject when it leaves the frame (app/ui/follow.py), never fighting
the student, and the scene applies it to the browser's camera (app/ui/scene3d.py)."""

from __future__ import annotations

import math
import time
from types import SimpleNamespace
from unittest.mock import MagicMock

import numpy as np

from app.course.view import CameraView, Frame, PointSet, Polyline, View
from app.ui.follow import (
    FOLLOW_PERIOD,
    FRAME_FILL,
    STUDENT_QUIET,
    ViewerPose,
    ViewFollower,
    follow,
    framed,
    in_view,
    subject_points,
)
from app.ui.scene3d import SceneView

VIEW = ViewerPose((0.0, -3.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), math.radians(50), 1.5)
NEAR_ORIGIN = np.array([[0.2, 0.0, 0.1], [-0.2, 0.1, -0.1]])
RETREATED = np.vstack([NEAR_ORIGIN, [[0.0, 0.0, 4.0]]])  # a camera 4 m up: out of the frame


def _direction(pose: ViewerPose) -> np.ndarray:
    d = np.subtract(pose.look_at, pose.position)
    return d / np.linalg.norm(d)


def test_in_view_is_the_frustum() -> None:
    assert in_view(VIEW, NEAR_ORIGIN)
    assert not in_view(VIEW, [[0.0, -4.0, 0.0]])  # behind the viewer
    half_height = 3.0 * math.tan(math.radians(25))  # at the look-at distance
    assert in_view(VIEW, [[0.0, 0.0, 0.99 * half_height]])
    assert not in_view(VIEW, [[0.0, 0.0, 1.01 * half_height]])
    assert in_view(VIEW, [[1.4 * half_height, 0.0, 0.0]])  # wider than high (aspect 1.5)


def test_follow_leaves_a_view_that_shows_the_subject() -> None:
    assert follow(VIEW, NEAR_ORIGIN) is None


def test_follow_frames_the_subject_looking_the_same_way_never_nearer() -> None:
    new = follow(VIEW, RETREATED)
    assert new is not None
    assert np.allclose(_direction(new), _direction(VIEW))  # the student's angle is kept
    assert in_view(new, RETREATED, FRAME_FILL + 1e-6)
    centre = np.array([0.0, 0.05, 1.95])  # of the bounding box
    assert np.allclose(new.look_at, centre)
    assert np.linalg.norm(np.subtract(new.position, new.look_at)) > 3.0
    # a small subject off-centre: re-centred at the same distance, not zoomed in
    moved = follow(VIEW, NEAR_ORIGIN + [3.0, 0.0, 0.0])
    assert np.isclose(np.linalg.norm(np.subtract(moved.position, moved.look_at)), 3.0)
    assert np.allclose(moved.look_at, [3.0, 0.05, 0.0])


def test_framed_fits_the_narrower_field_of_view() -> None:
    tall = ViewerPose(VIEW.position, VIEW.look_at, VIEW.up, VIEW.fov_y, 0.5)
    points = np.array([[-2.0, 0, 0], [2.0, 0, 0]])
    assert in_view(framed(tall, points), points, FRAME_FILL + 1e-6)


def test_the_subject_is_frames_frustums_and_points_not_trails() -> None:
    cam = np.eye(4)
    cam[:3, 3] = (1.0, 2.0, 3.0)
    view = View(
        frames=[Frame("world", np.eye(4))],
        cameras=[CameraView("camera", cam, 0.6, 4 / 3, scale=0.2)],
        points=[PointSet("target", np.array([[0.5, 0.5, 0.0], [np.nan, 0, 0], [99.0, 0, 0]]))],
        lines=[Polyline("camera path", np.array([[0, 0, 0], [30.0, 0, 0]]), trail=True)],
    )
    points = subject_points(view)
    assert len(points) == 1 + 5 + 1  # origin, apex and 4 far corners, the one sane target point
    assert np.allclose(points[1], (1, 2, 3)) and np.allclose(points[2:6, 2], 3.2)
    assert points[:, 0].max() < 2.0  # the 30 m trail and the point 99 m away are not framed


def test_the_follower_jumps_only_after_the_subject_left_the_view() -> None:
    f = ViewFollower()
    assert f.check(VIEW, NEAR_ORIGIN, now=0.0) is None
    new = f.check(VIEW, RETREATED, now=0.1)  # the camera left the frame: one jump
    assert new is not None and in_view(new, RETREATED)
    farther = np.vstack([RETREATED, [[0.0, 0.0, 9.0]]])
    assert f.check(new, farther, now=0.1 + FOLLOW_PERIOD / 2) is None  # at most one per period
    again = f.check(new, farther, now=0.2 + FOLLOW_PERIOD)
    assert again is not None and in_view(again, farther)


def test_the_follower_never_fights_the_student() -> None:
    f = ViewFollower()
    f.check(VIEW, NEAR_ORIGIN, now=0.0)
    zoomed = ViewerPose((0.0, -0.5, 0.0), (0.0, 0.0, 0.0), VIEW.up, VIEW.fov_y, VIEW.aspect)
    # the student zooms in until part of the subject is out of view: their choice
    assert not in_view(zoomed, RETREATED)
    for t in np.arange(1.0, 10.0, 0.5):
        assert f.check(zoomed, RETREATED, now=float(t)) is None
    # orbiting: while the view moves, nothing; the subject out of frame since the last move
    f = ViewFollower()
    f.check(VIEW, NEAR_ORIGIN, now=0.0)
    for i, t in enumerate(np.arange(1.0, 3.0, 0.1)):
        turned = ViewerPose((3.0 * math.sin(0.05 * i), -3.0 * math.cos(0.05 * i), 0.0),
                            (0.0, 0.0, 0.0), VIEW.up, VIEW.fov_y, VIEW.aspect)  # fmt: skip
        assert f.check(turned, NEAR_ORIGIN, now=float(t)) is None
    # ... then the camera leaves: only once the student has let go for STUDENT_QUIET
    assert f.check(turned, RETREATED, now=3.0 + STUDENT_QUIET / 2) is None
    assert f.check(turned, RETREATED, now=3.0 + STUDENT_QUIET + 0.1) is not None


def test_a_new_run_puts_back_the_view_the_follower_moved() -> None:
    f = ViewFollower()
    f.check(VIEW, NEAR_ORIGIN, now=0.0)
    new = f.check(VIEW, RETREATED, now=0.1)
    assert f.new_run(new, NEAR_ORIGIN, now=5.0) == VIEW  # the student had VIEW before the jump
    # once the student moved the view, a new run leaves it where they put it
    f = ViewFollower()
    f.check(VIEW, NEAR_ORIGIN, now=0.0)
    new = f.check(VIEW, RETREATED, now=0.1)
    theirs = ViewerPose((0.0, -9.0, 1.0), new.look_at, VIEW.up, VIEW.fov_y, VIEW.aspect)
    f.check(theirs, RETREATED, now=3.0)
    assert f.new_run(theirs, NEAR_ORIGIN, now=5.0) is None
    # nor when the student's old view would not show the new run's subject
    f = ViewFollower()
    f.check(VIEW, NEAR_ORIGIN, now=0.0)
    new = f.check(VIEW, RETREATED, now=0.1)
    assert f.new_run(new, RETREATED, now=5.0) is None


def test_a_new_lesson_frames_a_subject_its_viewpoint_misses() -> None:
    f = ViewFollower()
    assert f.check(VIEW, RETREATED, now=0.0) is not None


class _Camera:
    """The fields of viser's CameraHandle the scene reads and writes."""

    def __init__(self, pose: ViewerPose):
        self.position, self.look_at = np.array(pose.position), np.array(pose.look_at)
        self.up_direction = np.array(pose.up)
        self.fov, self.aspect = pose.fov_y, pose.aspect


def _camera_view(height: float) -> View:
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, height)
    return View(frames=[Frame("world", np.eye(4))], cameras=[CameraView("c", T, 0.6, 4 / 3)])


def test_the_scene_moves_the_browsers_camera_when_the_camera_leaves(monkeypatch) -> None:
    clock = SimpleNamespace(now=100.0)
    client = MagicMock()
    client.camera = _Camera(VIEW)
    scene = SceneView(client, arm=None)
    monkeypatch.setattr("app.ui.scene3d.time.monotonic", lambda: clock.now)
    scene.update(_camera_view(0.5), run=("5d", 1))
    assert np.allclose(client.camera.position, VIEW.position)  # in view: left alone
    clock.now += 0.1
    scene.update(_camera_view(6.0), run=("5d", 1))  # the retreat leaves the frame
    moved = ViewerPose(tuple(client.camera.position), tuple(client.camera.look_at))
    assert not np.allclose(moved.position, VIEW.position)
    assert in_view(ViewerPose(moved.position, moved.look_at, VIEW.up, VIEW.fov_y, VIEW.aspect),
                   subject_points(_camera_view(6.0)))  # fmt: skip
    clock.now += 1.0
    scene.update(_camera_view(0.5), run=("5d", 2))  # Reset: the student's view comes back
    assert np.allclose(client.camera.position, VIEW.position)
    scene.follows = False
    clock.now += 10.0
    scene.update(_camera_view(6.0), run=("5d", 2))
    assert np.allclose(client.camera.position, VIEW.position)


def test_a_held_back_jump_is_made_when_due_without_another_view(monkeypatch) -> None:
    """A run that stops out of frame within the period sends no more views: the jump comes."""
    monkeypatch.setattr("app.ui.follow.FOLLOW_PERIOD", 0.2)
    client = MagicMock()
    client.camera = _Camera(VIEW)
    scene = SceneView(client, arm=None)
    scene.update(_camera_view(0.5), run=("5d", 1))
    scene.update(_camera_view(6.0), run=("5d", 1))  # a jump
    first = np.array(client.camera.position)
    scene.update(_camera_view(40.0), run=("5d", 1))  # held back: too soon after the first
    assert np.allclose(client.camera.position, first)
    end = time.monotonic() + 5.0
    while time.monotonic() < end and np.allclose(client.camera.position, first):
        time.sleep(0.02)
    pose = ViewerPose(tuple(client.camera.position), tuple(client.camera.look_at), VIEW.up,
                      VIEW.fov_y, VIEW.aspect)  # fmt: skip
    assert in_view(pose, subject_points(_camera_view(40.0)))

"""The student's 3D view keeps what the lesson is about in frame, without fighting the student.

The subject of a view (:func:`subject_points`): its frames' origins, its cameras' frustums
(apex and far corners) and its point sets (targets, tool points); trails and geometry are
not, so a long path never zooms the view out. The rule (:func:`follow`, pure): when a subject
point is outside the viewer's frustum, the view turns into one that looks the same way at the
subject's centre from far enough for its bounding sphere to fill :data:`FRAME_FILL` of the
narrower field of view (never nearer than it was); else it stays.

When the rule may act (:class:`ViewFollower`): only after the subject *left* the view (it
was all in view at some moment since the student last moved the view), never within
:data:`STUDENT_QUIET` of a move of the student's, and at most once per :data:`FOLLOW_PERIOD`.
A new lesson frames its subject once if the lesson's viewpoint does not; a new run puts back
the view the student had before the first jump, if the student has not moved it since and
it shows the new run's subject. A
jump held back by the period is made when it is due (:meth:`ViewFollower.wait_s`), also when
no view comes any more (a run that has stopped out of frame).
No viser here: poses come in and go out as :class:`ViewerPose`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.course.view import View

__all__ = ["ViewFollower", "ViewerPose", "follow", "framed", "in_view", "subject_points"]

FRAME_FILL = 0.7  # a framed subject's bounding sphere fills this share of the half field of view
FOLLOW_PERIOD = 2.0  # [s] at most one jump of the view per this
STUDENT_QUIET = 2.0  # [s] no jump until the student has left the view alone this long
ECHO_S = 1.0  # [s] after the view is set, changes are the browser catching up, not the student
MIN_RADIUS = 0.15  # [m] the smallest subject a view frames
MAX_REACH = 50.0  # [m] subject points farther from the origin (a diverged run) are ignored
NEAR = 0.01  # [m] points nearer the viewer than this are not in view


@dataclass(frozen=True)
class ViewerPose:
    """The student's 3D view: where it is, what it looks at, its up, its vertical field of
    view [rad] and its width / height."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_y: float = math.radians(50.0)
    aspect: float = 1.5

    def close_to(self, other: ViewerPose | None, tolerance: float = 1e-3) -> bool:
        """Same place and target within ``tolerance`` of the viewing distance."""
        if other is None:
            return False
        reach = tolerance * max(1e-6, _distance(self))
        return bool(
            np.linalg.norm(np.subtract(self.position, other.position)) <= reach
            and np.linalg.norm(np.subtract(self.look_at, other.look_at)) <= reach
        )


def _distance(pose: ViewerPose) -> float:
    return float(np.linalg.norm(np.subtract(pose.look_at, pose.position)))


def _axes(pose: ViewerPose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward, right and up unit vectors of the viewer (world)."""
    forward = np.subtract(pose.look_at, pose.position).astype(float)
    forward /= max(1e-12, np.linalg.norm(forward))
    right = np.cross(forward, pose.up)
    if np.linalg.norm(right) < 1e-9:  # looking along up: any right will do
        right = np.cross(forward, (1.0, 0.0, 0.0) if abs(forward[0]) < 0.9 else (0.0, 1.0, 0.0))
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def in_view(pose: ViewerPose, points_world: np.ndarray, fill: float = 1.0) -> bool:
    """Whether every point (N,3) is in front of the viewer and inside ``fill`` of its field of
    view (1: the whole frustum)."""
    points = np.asarray(points_world, dtype=float).reshape(-1, 3)
    if not len(points):
        return True
    forward, right, up = _axes(pose)
    d = points - np.asarray(pose.position, dtype=float)
    z, x, y = d @ forward, d @ right, d @ up
    tan_y = math.tan(pose.fov_y / 2.0) * fill
    tan_x = tan_y * pose.aspect
    return bool(np.all((z > NEAR) & (np.abs(x) <= z * tan_x) & (np.abs(y) <= z * tan_y)))


def framed(pose: ViewerPose, points_world: np.ndarray, fill: float = FRAME_FILL) -> ViewerPose:
    """The view looking the way ``pose`` does at the centre of the points' bounding box, from
    far enough that their bounding sphere fills ``fill`` of the narrower half field of view,
    and never nearer than ``pose`` was."""
    points = np.asarray(points_world, dtype=float).reshape(-1, 3)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    radius = max(MIN_RADIUS, float(np.max(np.linalg.norm(points - centre, axis=1))))
    tan_half = math.tan(pose.fov_y / 2.0) * min(1.0, pose.aspect)
    half = math.atan(tan_half * fill)
    distance = max(radius / math.sin(half), _distance(pose))
    forward, _, _ = _axes(pose)
    return ViewerPose(
        tuple(float(v) for v in centre - distance * forward),
        tuple(float(v) for v in centre),
        pose.up,
        pose.fov_y,
        pose.aspect,
    )


def follow(pose: ViewerPose, points_world: np.ndarray) -> ViewerPose | None:
    """The view to move to so that the points are in frame, or None if they are in view."""
    points = np.asarray(points_world, dtype=float).reshape(-1, 3)
    if not len(points) or in_view(pose, points):
        return None
    return framed(pose, points)


def subject_points(view: View) -> np.ndarray:
    """What the view is about (M,3) [m]: frame origins, frustum apexes and far corners, point
    sets; non-finite points and points beyond :data:`MAX_REACH` are left out."""
    parts = [np.zeros((0, 3))]
    parts += [f.T_world[:3, 3][None] for f in view.frames]
    for c in view.cameras:
        h = c.scale * math.tan(c.fov_y / 2.0)
        w = h * c.aspect
        corners_cam = np.array([[0, 0, 0], [-w, -h, c.scale], [w, -h, c.scale],
                                [w, h, c.scale], [-w, h, c.scale]])  # fmt: skip
        parts.append(corners_cam @ c.T_world_cam[:3, :3].T + c.T_world_cam[:3, 3])
    parts += [np.asarray(p.points_world, dtype=float).reshape(-1, 3) for p in view.points]
    points = np.concatenate(parts)
    keep = np.all(np.isfinite(points), axis=1)
    keep[keep] = np.linalg.norm(points[keep], axis=1) <= MAX_REACH
    return points[keep]


class ViewFollower:
    """When the view follows its subject (see the module docstring); :meth:`check` with the
    viewer's pose, the subject and the time [s] returns the pose to set, or None."""

    def __init__(self) -> None:
        self.new_lesson()

    def new_lesson(self) -> None:
        """A new lesson: its subject is framed once if its viewpoint does not show it."""
        self.armed = True  # the subject was all in view since the student last moved the view
        self._seen: ViewerPose | None = None  # the viewer at the last check
        self._ours: ViewerPose | None = None  # the pose this follower set last
        self._home: ViewerPose | None = None  # the student's view before the first jump
        self._moved_at = -math.inf  # [s] the student's latest move
        self._set_at = -math.inf  # [s] the latest pose set (by us or by the lesson)
        self._jumped_at = -math.inf

    def lesson_viewpoint(self, now: float) -> None:
        """The session has just put the view at the lesson's viewpoint (not a student's move)."""
        self._set_at = now
        self._seen = None

    def new_run(self, pose: ViewerPose, points_world: np.ndarray, now: float) -> ViewerPose | None:
        """A new run: the student's view from before the first jump, if the view is still
        where this follower put it and that view shows the new run's subject; else None."""
        home, self._home = self._home, None
        self.armed = True
        if home is None or not pose.close_to(self._ours) or not in_view(home, points_world):
            return None
        self._ours = self._seen = home
        self._set_at = now
        return home

    def wait_s(self, pose: ViewerPose, points_world: np.ndarray, now: float) -> float | None:
        """How long until :meth:`check` would move a view that has lost its subject (the
        student's quiet time or the period still to run), or None if it would not."""
        if not self.armed or in_view(pose, points_world):
            return None
        return max(0.0, self._moved_at + STUDENT_QUIET - now, self._jumped_at + FOLLOW_PERIOD - now)

    def check(self, pose: ViewerPose, points_world: np.ndarray, now: float) -> ViewerPose | None:
        points = np.asarray(points_world, dtype=float).reshape(-1, 3)
        moved = self._seen is not None and not pose.close_to(self._seen)
        if moved and now - self._set_at > ECHO_S and not pose.close_to(self._ours):
            self._moved_at = now  # the student's move: what it shows is the student's choice
            self._home = None
            self._ours = None
            self.armed = in_view(pose, points)
        self._seen = pose
        if not self.armed:
            self.armed = in_view(pose, points)
            return None
        if now - self._moved_at < STUDENT_QUIET or now - self._jumped_at < FOLLOW_PERIOD:
            return None
        new = follow(pose, points)
        if new is None:
            return None
        if self._home is None:
            self._home = pose
        self._ours = self._seen = new
        self._jumped_at = self._set_at = now
        return new

"""The 3D scene of one browser tab: draws any :class:`~app.course.view.View` (no lesson code here).

Each view item has a name; an item seen again is updated in place, one that disappears is
removed. Poses move at every view; images on frustums, point sets, arrows and paths, which
cost more to send, are refreshed at most every :data:`SLOW_PERIOD`, and only when their data
changed (a previous run's ghost trail is sent once). World z is up. The student's view follows
what the view is about when it leaves the frame (:mod:`app.ui.follow`).
"""

from __future__ import annotations

import contextlib
import re
import threading
import time
import zlib

import numpy as np

from app.course.view import ArrowSet, CameraView, Frame, PointSet, Polyline, TexturedPlane, View
from app.ui.arm3d import ArmView, ArmVisual
from app.ui.convert import wxyz_position
from app.ui.follow import ViewerPose, ViewFollower, subject_points

__all__ = ["VIEWPOINT", "SceneView"]

# Where the student's viewer starts [m]: beside the arm, the target in view.
VIEWPOINT = {"position": (0.15, -1.75, 1.3), "look_at": (0.75, 0.05, 0.6), "up": (0.0, 0.0, 1.0)}
SLOW_PERIOD = 0.25  # [s] point sets, arrows and paths are re-sent at most this often
IMAGE_PERIOD = 0.1  # [s] between two images on a frustum
FRUSTUM_IMAGE_PX = 320  # images on frustums are sent at most this wide


def _fingerprint(image: np.ndarray) -> tuple:
    """What identifies an image's content, cheaply (CRC-32 of its bytes)."""
    return (image.shape, zlib.crc32(np.ascontiguousarray(image).data))


def _data_key(item) -> tuple:
    """What a point set, arrow set or path is drawn from (its arrays by content)."""
    return tuple(
        _fingerprint(np.asarray(v)) if isinstance(v, np.ndarray) else v for v in vars(item).values()
    )


def _node(kind: str, name: str) -> str:
    return f"/{kind}/" + re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


class SceneView:
    """Draws views into the scene of ``client`` (one browser tab)."""

    def __init__(self, client, arm: ArmVisual | None):
        self.client = client
        self.scene = scene = client.scene
        scene.set_up_direction("+z")
        scene.configure_default_lights(cast_shadow=False)  # shadows halve software-WebGL rates
        scene.add_grid("/grid", width=3.0, height=3.0, cell_size=0.25, position=(0.5, 0.0, 0.0))
        self.arm = ArmView(scene, arm) if arm is not None else None
        self.handles: dict[str, object] = {}
        self.keys: dict[str, tuple] = {}  # what each handle was made from (re-made if changed)
        self._next_slow = 0.0
        self._next_image = 0.0
        self.follower = ViewFollower()
        self.follows = True  # False: the student's view is never moved
        self._run: tuple | None = None  # (lesson id, revision) of the latest view
        self._following = threading.Lock()  # the runner's thread and a held-back jump's timer
        self._subject = np.zeros((0, 3))  # what the latest view is about
        self._later: threading.Timer | None = None  # a jump held back by the period

    def update(self, view: View, run: tuple | None = None) -> None:
        """Draw ``view``; ``run`` names its run, ``(lesson id, revision)``: a new lesson
        frames its subject, a new run puts back a view the follower moved."""
        now = time.monotonic()
        slow = now >= self._next_slow
        images = now >= self._next_image
        if slow:
            self._next_slow = now + SLOW_PERIOD
        if images:
            self._next_image = now + IMAGE_PERIOD
        seen: set[str] = set()
        if self.arm is not None:
            self.arm.visible = view.arm_q is not None
            if view.arm_q is not None:
                self.arm.update(view.arm_q)
        for f in view.frames:
            node = self._keep(seen, "frame", f.name, (f.axes_length, f.label), self._make_frame, f)
            self._pose(node, f.T_world)
        for c in view.cameras:
            key = (c.fov_y, c.aspect, c.color, c.scale)
            node = self._keep(seen, "camera", c.name, key, self._make_camera, c)
            self._pose(node, c.T_world_cam)
            if c.image_rgb is not None and (images or node + "#img" not in self.keys):
                step = max(1, c.image_rgb.shape[1] // FRUSTUM_IMAGE_PX)
                self.handles[node].image = np.ascontiguousarray(c.image_rgb[::step, ::step])
                self.keys[node + "#img"] = ()
        for p in view.planes:
            key = (
                _fingerprint(p.texture_rgb),
                p.side,
            )  # a texture is sent again only if it changed
            node = self._keep(seen, "plane", p.name, key, self._make_plane, p)
            self._pose(node, p.T_world)
        for item in view.points:
            self._slow(seen, slow, "points", item.name, self._make_points, item)
        for item in view.arrows:
            self._slow(seen, slow, "arrows", item.name, self._make_arrows, item)
        for item in view.lines:
            if len(item.points_world) >= 2:
                self._slow(seen, slow, "line", item.name, self._make_line, item)
        for node in [n for n in self.handles if n not in seen]:
            self.handles.pop(node).remove()
            self.keys.pop(node, None)
            self.keys.pop(node + "#img", None)
        if self.follows:
            self._follow(view, run, now)

    # --- the student's view ---------------------------------------------------------------
    def viewer(self) -> ViewerPose | None:
        """The student's view now, or None before the browser has reported it."""
        camera = self.client.camera
        try:
            vectors = [
                np.asarray(v, dtype=float)
                for v in (camera.position, camera.look_at, camera.up_direction)
            ]
            fov, aspect = float(camera.fov), float(camera.aspect)
        except (AssertionError, ZeroDivisionError, TypeError, ValueError):
            return None  # viser asserts until the browser's first report
        if any(v.shape != (3,) or not np.isfinite(v).all() for v in vectors):
            return None
        if not (0.0 < fov < np.pi and 0.0 < aspect < 100.0):
            return None
        position, look_at, up = (tuple(float(c) for c in v) for v in vectors)
        return ViewerPose(position, look_at, up, fov, aspect)

    def set_viewer(self, pose: ViewerPose) -> None:
        camera = self.client.camera
        atomic = getattr(self.client, "atomic", contextlib.nullcontext)
        with atomic():
            camera.position = pose.position  # moves look_at along: set it after
            camera.look_at = pose.look_at

    def _follow(self, view: View, run: tuple | None, now: float) -> None:
        with self._following:
            self._subject = subject_points(view)
            pose = self.viewer()
            if pose is None or np.allclose(pose.position, pose.look_at):  # no direction yet
                return
            if run is not None and run != self._run:
                new_lesson = self._run is None or run[0] != self._run[0]
                self._run = run
                if new_lesson:
                    self.follower.new_lesson()
                elif (home := self.follower.new_run(pose, self._subject, now)) is not None:
                    self.set_viewer(home)
                    return
            self._check(pose, now)

    def _check(self, pose: ViewerPose, now: float) -> None:
        """Move the view if the follower says so, or come back when a held-back jump is due."""
        new = self.follower.check(pose, self._subject, now)
        if new is not None:
            self.set_viewer(new)
            return
        wait = self.follower.wait_s(pose, self._subject, now)
        if wait is not None and (self._later is None or not self._later.is_alive()):
            self._later = threading.Timer(wait + 0.05, self._follow_later)
            self._later.daemon = True
            self._later.start()

    def _follow_later(self) -> None:
        """A held-back jump, made with the latest view's subject (no view may come again)."""
        with self._following:
            pose = self.viewer()
            if not self.follows or pose is None or np.allclose(pose.position, pose.look_at):
                return
            try:
                self._check(pose, time.monotonic())
            except Exception:  # the tab may have gone: nothing to follow
                return

    def _keep(self, seen: set[str], kind: str, name: str, key: tuple, make, item) -> str:
        """The node of a lasting item: made once, made again when ``key`` changes."""
        node = _node(kind, name)
        seen.add(node)
        if self.keys.get(node) != key:
            if node in self.handles:
                self.handles[node].remove()
            self.handles[node] = make(node, item)
            self.keys[node] = key
            self.keys.pop(node + "#img", None)
        return node

    def _slow(self, seen: set[str], slow: bool, kind: str, name: str, make, item) -> None:
        """An item sent whole, at once when new, then at most every SLOW_PERIOD and only if
        its data changed."""
        node = _node(kind, name)
        seen.add(node)
        if node in self.handles and not slow:
            return
        key = _data_key(item)
        if node not in self.handles or self.keys.get(node) != key:
            self.handles[node] = make(node, item)
            self.keys[node] = key

    # --- how each kind of item is made (viser calls) -----------------------------------
    def _make_frame(self, node: str, f: Frame):
        handle = self.scene.add_frame(
            node, axes_length=f.axes_length, axes_radius=f.axes_length / 20
        )
        if f.label:  # a child node: it moves with the frame and goes with it
            self.scene.add_label(node + "/label", f.label, position=(0.0, 0.0, -0.03))
        return handle

    def _make_camera(self, node: str, c: CameraView):
        return self.scene.add_camera_frustum(
            node, fov=c.fov_y, aspect=c.aspect, scale=c.scale, thickness=0.004, color=c.color
        )

    def _make_plane(self, node: str, p: TexturedPlane):
        return self.scene.add_image(
            node, p.texture_rgb, render_width=p.side, render_height=p.side, format="jpeg"
        )

    def _make_points(self, node: str, s: PointSet):
        points = np.asarray(s.points_world, dtype=np.float32)
        return self.scene.add_point_cloud(
            node, points, colors=s.color, point_size=s.size, point_shape="circle"
        )

    def _make_arrows(self, node: str, a: ArrowSet):
        starts = np.asarray(a.starts_world, dtype=float)
        segments = np.stack([starts, starts + a.scale * np.asarray(a.vectors_world)], axis=1)
        return self.scene.add_arrows(
            node, segments, colors=a.color, shaft_radius=0.004, head_radius=0.01, head_length=0.02
        )

    def _make_line(self, node: str, line: Polyline):
        path = np.asarray(line.points_world, dtype=float)
        segments = np.stack([path[:-1], path[1:]], axis=1)
        return self.scene.add_line_segments(
            node, segments, colors=line.color, thickness=line.thickness
        )

    def _pose(self, node: str, T: np.ndarray) -> None:
        self.handles[node].wxyz, self.handles[node].position = wxyz_position(T)

"""The 3D scene sends what changed, not everything at every frame (checked on a fake scene)."""

from __future__ import annotations

from unittest.mock import MagicMock

import numpy as np

from app.course.view import CameraView, Polyline, TexturedPlane, View
from app.ui.scene3d import SceneView


def _view(texture: np.ndarray, fov: float = 0.5) -> View:
    return View(
        cameras=[CameraView("cam", np.eye(4), fov, 4 / 3)],
        planes=[TexturedPlane("plane", np.eye(4), texture, 0.5)],
    )


def test_a_texture_is_sent_again_only_when_its_content_changes() -> None:
    client = MagicMock()
    scene = SceneView(client, arm=None)
    texture = np.full((8, 8, 3), 200, np.uint8)
    scene.update(_view(texture))
    scene.update(_view(texture.copy()))  # a new array, the same picture
    assert client.scene.add_image.call_count == 1
    changed = texture.copy()
    changed[0, 0] = 0
    scene.update(_view(changed))
    assert client.scene.add_image.call_count == 2


def test_a_camera_is_made_again_only_when_its_model_changes() -> None:
    client = MagicMock()
    scene = SceneView(client, arm=None)
    texture = np.zeros((4, 4, 3), np.uint8)
    for _ in range(3):
        scene.update(_view(texture))
    assert client.scene.add_camera_frustum.call_count == 1
    scene.update(_view(texture, fov=0.7))
    assert client.scene.add_camera_frustum.call_count == 2


def test_a_path_is_sent_again_only_when_its_points_change(monkeypatch) -> None:
    """A previous run's ghost trail does not change: it is sent once, not every SLOW_PERIOD."""
    clock = [0.0]
    monkeypatch.setattr("app.ui.scene3d.time.monotonic", lambda: clock[0])
    client = MagicMock()
    scene = SceneView(client, arm=None)
    path = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0.1, 0]])
    for _ in range(4):
        clock[0] += 1.0  # past SLOW_PERIOD every time
        scene.update(View(lines=[Polyline("ghost", path.copy())]))
    assert client.scene.add_line_segments.call_count == 1
    clock[0] += 1.0
    scene.update(View(lines=[Polyline("ghost", np.vstack([path, [[0.3, 0.1, 0]]]))]))
    assert client.scene.add_line_segments.call_count == 2

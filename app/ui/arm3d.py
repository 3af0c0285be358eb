"""The arm in 3D from pinocchio's visual model: one merged, vertex-coloured mesh per link.

The Panda's meshes come as 59 textured sub-meshes; merged per link they are 11 meshes (11 pose
updates per frame instead of one per URDF joint frame and mesh). Poses come from the same
reduced pinocchio model that drives the arm (``app.robot.devices``): what is drawn is what is
simulated.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import trimesh

from app.robot.devices import PANDA_FINGERS, load_panda_model
from app.ui.convert import wxyz_position

__all__ = ["ArmVisual", "ArmView", "panda_visual"]


def _merged_mesh(path: str, scale: np.ndarray) -> trimesh.Trimesh:
    """The mesh file's parts in one mesh, in the file's frame, colours kept per vertex."""
    loaded = trimesh.load(path)
    if isinstance(loaded, trimesh.Trimesh):
        pieces = [(np.eye(4), loaded)]
    else:
        pieces = [
            (loaded.graph[node][0], loaded.geometry[loaded.graph[node][1]])
            for node in loaded.graph.nodes_geometry
        ]
    parts = []
    for transform, geometry in pieces:
        part = trimesh.Trimesh(geometry.vertices, geometry.faces, process=False)
        part.visual = trimesh.visual.ColorVisuals(part, vertex_colors=_vertex_colors(geometry))
        part.apply_transform(transform)
        parts.append(part)
    mesh = trimesh.util.concatenate(parts)
    mesh.apply_scale(scale)
    return mesh


def _vertex_colors(geometry: trimesh.Trimesh) -> np.ndarray:
    """One RGBA colour per vertex: the material's (textures are not sampled), else grey."""
    n = len(geometry.vertices)
    try:
        colors = np.asarray(geometry.visual.to_color().vertex_colors)
        if colors.shape == (n, 4):
            return colors
        main = np.asarray(geometry.visual.material.main_color)
    except (AttributeError, IndexError, ValueError):
        main = np.array([200, 200, 200, 255])
    return np.tile(main.astype(np.uint8), (n, 1))


class ArmVisual:
    """Meshes of an arm and their world poses for joint positions ``q`` (no viser here)."""

    def __init__(self, model: pin.Model, visual: pin.GeometryModel):
        self.model = model
        self.data = model.createData()
        self.visual = visual
        self.visual_data = pin.GeometryData(visual)
        self.names = [g.name for g in visual.geometryObjects]
        self.meshes = [_merged_mesh(g.meshPath, g.meshScale) for g in visual.geometryObjects]

    def placements(self, q: np.ndarray) -> list[np.ndarray]:
        """The world pose (4x4) of each mesh at joint positions ``q`` [rad]."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(self.model, self.data, self.visual, self.visual_data)
        return [oMg.homogeneous for oMg in self.visual_data.oMg]


@functools.lru_cache(maxsize=1)
def panda_visual() -> ArmVisual:
    """The Panda's visual model, reduced like the simulated one (fingers locked open)."""
    import example_robot_data

    robot = example_robot_data.load("panda")
    q_locked = robot.q0.copy()
    fingers = [robot.model.getJointId(name) for name in PANDA_FINGERS]
    for joint_id in fingers:
        q_locked[robot.model.joints[joint_id].idx_q] = 0.04  # [m] open
    model, visual = pin.buildReducedModel(robot.model, robot.visual_model, fingers, q_locked)
    assert model.nq == load_panda_model()[0].nq
    return ArmVisual(model, visual)


class ArmView:
    """The arm's meshes in a viser scene under ``root``; :meth:`update` moves them."""

    def __init__(self, scene, arm: ArmVisual, root: str = "/arm"):
        self.arm = arm
        self.handles = [
            scene.add_mesh_trimesh(f"{root}/{name}", mesh, cast_shadow=False)
            for name, mesh in zip(arm.names, arm.meshes, strict=True)
        ]
        self._visible = True

    def update(self, q: np.ndarray) -> None:
        for handle, T in zip(self.handles, self.arm.placements(q), strict=True):
            handle.wxyz, handle.position = wxyz_position(T)

    @property
    def visible(self) -> bool:
        return self._visible

    @visible.setter
    def visible(self, visible: bool) -> None:
        if visible != self._visible:
            self._visible = visible
            for handle in self.handles:
                handle.visible = visible

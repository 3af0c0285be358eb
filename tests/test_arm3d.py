"""The arm drawn in 3D is the arm simulated: mesh poses from the same pinocchio model."""

from __future__ import annotations

import numpy as np

from app.robot.devices import PANDA_HOME_Q, PandaArm
from app.ui.arm3d import panda_visual


def test_the_hand_mesh_sits_on_the_simulated_hand_frame() -> None:
    arm = panda_visual()
    hand = arm.names.index("panda_hand_0")
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = PANDA_HOME_Q + rng.uniform(-0.5, 0.5, PANDA_HOME_Q.size)
        simulated = PandaArm(q)
        np.testing.assert_allclose(arm.placements(q)[hand], simulated.T_world_ee(), atol=1e-12)


def test_each_link_is_one_coloured_mesh() -> None:
    arm = panda_visual()
    assert len(arm.meshes) == len(arm.names) == 11  # 8 links, the hand and two fingers
    for mesh in arm.meshes:
        assert len(mesh.faces) > 100
        assert mesh.visual.vertex_colors.shape == (len(mesh.vertices), 4)
    # The Panda is white with dark joint caps: both must survive the merge.
    colours = np.concatenate([m.visual.vertex_colors[:, :3] for m in arm.meshes])
    assert colours.min() < 100 and colours.max() > 200

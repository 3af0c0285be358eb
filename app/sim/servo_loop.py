"""The eye-in-hand point-feature servo loop (tutorial V-D, eqs 54-55): the pipeline composed
of the hand camera's true projections, pixel noise, no estimate, the resolved-rate law and
the device resolving the screw with the *estimated* hand-eye pose.

Kept as one name because most of the course runs it; its parts are the stages of
:mod:`app.sim.pipeline`, and a lesson that needs another part composes another pipeline.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.sim.pipeline import LoopSettings, NoEstimate, Pipeline
from app.sim.stages.act import ResolvedRate
from app.sim.stages.extract import ProjectionWithNoise
from app.sim.stages.laws import ImageLaw
from app.sim.stages.sense import EyeInHandPoints
from app.sim.trace import servo_columns
from app.world.scene import EyeInHandScene

__all__ = ["ServoLoop"]


class ServoLoop(Pipeline):
    """An eye-in-hand point-feature servo loop; ``step()`` for the UI, ``run()`` headless.

    ``controller`` is a :class:`~app.control.ibvs.ResolvedRateIbvs`; ``T_ee_cam_estimated``
    the hand-eye pose the controller believes: the device resolves the camera screw with it,
    while the camera truly sits at ``scene.device.T_ee_cam``. ``draw(loop)`` makes what the
    browser shows (given by the course layer).
    """

    def __init__(
        self,
        scene: EyeInHandScene,
        controller,
        T_ee_cam_estimated: np.ndarray,
        settings: LoopSettings,
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[ServoLoop], Any] | None = None,
    ):
        n = scene.points_target.shape[0]
        super().__init__(
            world=scene,
            sense=EyeInHandPoints(),
            extract=ProjectionWithNoise(),
            estimate=NoEstimate(),
            law=ImageLaw(controller, n),
            act=ResolvedRate(T_ee_cam_estimated),
            settings=settings,
            columns=servo_columns(n, scene.device.q.size),
            seed=seed,
            meta=meta,
            draw=draw,
            kind="ibvs",
        )

    @property
    def scene(self) -> EyeInHandScene:
        return self.world

    @property
    def controller(self):
        """The law's controller (``command(px, depth)``, ``desired_px``, ``condition``);
        assigning one swaps the law's (e.g. a reference that moves with time)."""
        return self.law.controller

    @controller.setter
    def controller(self, controller) -> None:
        self.law.controller = controller

    @property
    def T_ee_cam_estimated(self) -> np.ndarray:
        return self.act.T_ee_frame

    @T_ee_cam_estimated.setter
    def T_ee_cam_estimated(self, T: np.ndarray) -> None:
        self.act.T_ee_frame = np.array(T, dtype=float)

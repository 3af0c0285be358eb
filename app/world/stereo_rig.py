"""Two (or more) fixed cameras that see the same scene: a stereo rig (tutorial IV-C-2).

Each camera has its own true intrinsics and pose, which make its images, and the intrinsics
and pose its user believes (from a calibration), which reconstruct what it sees: calibration
errors are the difference (as in app/core/camera.py and app/calibration/calibrate.py).
Reconstruction by the
stacked equations (36) is :func:`app.estimation.stereo.triangulate_rig`, with the believed
cameras.

Poses are ``T_world_cam`` (OpenCV axes: x right, y down, z along the optical axis); world z
is up. Measured image points are pixels, NaN where the point is behind the camera or off
its sensor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics, Projection
from app.core.errors import hand_eye_estimate

__all__ = ["RigCamera", "StereoRig"]


@dataclass(frozen=True, eq=False)
class RigCamera:
    """One camera of the rig: the truth, and what is believed of it."""

    name: str
    T_world_cam: np.ndarray  # true pose
    intrinsics: Intrinsics  # true intrinsics
    T_world_cam_believed: np.ndarray
    intrinsics_believed: Intrinsics
    color: tuple[int, int, int] = (255, 140, 40)

    @classmethod
    def exact(cls, name: str, T_world_cam, intrinsics: Intrinsics, color=(255, 140, 40)):
        """A camera whose calibration is exact."""
        T = np.array(T_world_cam, dtype=float)
        return cls(name, T, intrinsics, T.copy(), intrinsics, color)

    def with_errors(
        self,
        focal_error: float = 0.0,  # [fraction]
        principal_point_error_px: float = 0.0,
        position_error_mm: float = 0.0,
        rotation_error_deg: float = 0.0,
    ) -> RigCamera:
        """This camera believed with calibration errors (of its truth, not of its belief).

        The pose error turns the believed camera by ``rotation_error_deg`` about, and moves
        it ``position_error_mm`` along, the fixed axis (1, 1, 1)/sqrt(3) of its own frame
        (:func:`app.core.errors.hand_eye_estimate`); the intrinsic errors are those of
        :meth:`app.core.camera.Intrinsics.with_errors`.
        """
        return replace(
            self,
            T_world_cam_believed=hand_eye_estimate(
                self.T_world_cam, position_error_mm, rotation_error_deg
            ),
            intrinsics_believed=self.intrinsics.with_errors(focal_error, principal_point_error_px),
        )

    @property
    def T_cam_world(self) -> np.ndarray:
        return geo.inverse(self.T_world_cam)

    @property
    def T_cam_world_believed(self) -> np.ndarray:
        return geo.inverse(self.T_world_cam_believed)

    @property
    def centre_world(self) -> np.ndarray:
        """The true optical centre [m]."""
        return self.T_world_cam[:3, 3].copy()

    def project(self, P_world: np.ndarray) -> Projection:
        """The true projection of world points (N,3)."""
        return Camera(self.intrinsics).project(geo.transform_points(self.T_cam_world, P_world))

    def measure(
        self, P_world: np.ndarray, noise_px: float = 0.0, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Measured pixels (N,2): the true projection plus Gaussian noise of ``noise_px`` per
        coordinate (drawn for every point, seen or not: the stream does not depend on what
        is visible); NaN where the point is behind the camera or off the sensor."""
        proj = self.project(P_world)
        px = proj.px.copy()
        if noise_px > 0:
            px += (rng or np.random.default_rng()).normal(0.0, noise_px, px.shape)
        px[proj.behind | proj.outside | ~self.intrinsics.in_image(px)] = np.nan
        return px

    def believed_uv(self, px: np.ndarray) -> np.ndarray:
        """Image-plane coordinates [m] of measured pixels, through the believed intrinsics."""
        return self.intrinsics_believed.px_to_image(np.asarray(px, dtype=float))


@dataclass(frozen=True, eq=False)
class StereoRig:
    """Cameras fixed in the world that see the same points (two for a stereo pair)."""

    cameras: tuple[RigCamera, ...]

    @classmethod
    def verging(
        cls,
        centre_world: Sequence[float],
        looks_at_world: Sequence[float],
        baseline_m: float,
        intrinsics: tuple[Intrinsics, Intrinsics] = (Intrinsics(), Intrinsics()),
        names: tuple[str, str] = ("camera 1", "camera 2"),
        colors: tuple[tuple[int, int, int], ...] = ((255, 140, 40), (40, 120, 220)),
    ) -> StereoRig:
        """Two cameras ``baseline_m`` apart, level, their centres on the horizontal line
        through ``centre_world`` across the line of sight, both aimed at ``looks_at_world``.
        Camera 1 is on the left (seen from behind the rig)."""
        if not baseline_m > 0:
            raise ValueError(f"the baseline must be positive, got {baseline_m} m")
        c = np.asarray(centre_world, dtype=float)
        sight = np.asarray(looks_at_world, dtype=float) - c
        across = np.cross([0.0, 0.0, 1.0], sight)  # to the left of the line of sight
        if not np.linalg.norm(across) > 1e-9:
            raise ValueError("a verging rig cannot look straight up or down")
        across /= np.linalg.norm(across)
        eyes = (c + across * baseline_m / 2.0, c - across * baseline_m / 2.0)
        cams = tuple(
            RigCamera.exact(name, geo.look_at(eye, looks_at_world), intr, color)
            for name, eye, intr, color in zip(names, eyes, intrinsics, colors, strict=True)
        )
        return cls(cams)

    def __getitem__(self, i: int) -> RigCamera:
        return self.cameras[i]

    def replace_camera(self, i: int, camera: RigCamera) -> StereoRig:
        cams = list(self.cameras)
        cams[i] = camera
        return StereoRig(tuple(cams))

    @property
    def baseline_m(self) -> float:
        """Distance between the first two cameras' true centres [m]."""
        return float(np.linalg.norm(self[0].T_world_cam[:3, 3] - self[1].T_world_cam[:3, 3]))

    def measure(
        self, P_world: np.ndarray, noise_px: float = 0.0, rng: np.random.Generator | None = None
    ) -> list[np.ndarray]:
        """Every camera's measured pixels (N,2) of the world points (see RigCamera.measure)."""
        rng = rng or np.random.default_rng()
        return [cam.measure(P_world, noise_px, rng) for cam in self.cameras]

    def essential(self, i: int = 0, j: int = 1) -> np.ndarray:
        """E = sk(t) R with (R, t) = T_cam_j_cam_i (true poses): ``x_j^T E x_i = 0`` for the
        normalised images ``x = [u / lambda, v / lambda, 1]`` of one point (epipolar)."""
        T_ji = self[j].T_cam_world @ self[i].T_world_cam
        return geo.skew(T_ji[:3, 3]) @ T_ji[:3, :3]

    def fundamental(self, i: int = 0, j: int = 1) -> np.ndarray:
        """F = K_j^-T E K_i^-1 (true cameras): ``q_j^T F q_i = 0`` for pixels ``q = [x, y, 1]``
        of one point; ``F q_i`` is camera j's epipolar line of pixel ``q_i`` of camera i."""
        K_i, K_j = self[i].intrinsics.K, self[j].intrinsics.K
        return np.linalg.inv(K_j).T @ self.essential(i, j) @ np.linalg.inv(K_i)

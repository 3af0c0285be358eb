"""Position and plane orientation of a circle of known diameter from its image ellipse.

Tutorial IV-C-1a: "in the case of a circular opening with known diameter d the image will be
an ellipse. The ellipse can be described by five image feature parameters from which can be
derived distance to the opening, and orientation of the plane containing the hole."

The rays through the ellipse's points form a cone with its apex at the centre of projection.
If the ellipse is the pixel conic ``C`` (``x^T C x = 0`` for ``x = (px, py, 1)``) and
``x ~ K X``, the cone is ``X^T Q X = 0`` with ``Q = K^T C K`` in the camera frame. With its
eigenvalues ordered ``l1 >= l2 > 0 > l3`` (``Q`` scaled so that two are positive) and unit
eigenvectors ``e1, e2, e3``, the planes that cut the cone in a circle are those whose normal
is perpendicular to ``e2`` (there ``Q - l2 I`` factors into two planes). For radius ``r``
the two solutions ``s = +1, -1`` are (Shiu and Ahmad 1989; Safaee-Rad et al. 1992)::

    n = s g e1 + h e3,            g = sqrt((l1 - l2) / (l1 - l3)),  h = sqrt((l2 - l3) / (l1 - l3))
    c = (d / l2) (s l3 g e1 + l1 h e3),      d = r l2 / sqrt(-l1 l3)

``c`` is the circle's centre, ``n`` the plane's unit normal (pointing away from the camera,
``n . c = d``) and ``d`` the distance of the plane from the centre of projection; both
solutions have the same ``d`` and the same image. They coincide when the circle faces the
camera (``l1 = l2``). A rotation about ``n`` is not observable: a circle has no marked point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core.camera import Intrinsics
from app.core.feature_params import Ellipse

__all__ = ["CirclePose", "circle_poses", "cone_of_ellipse"]


@dataclass(frozen=True)
class CirclePose:
    """One solution: the circle's centre and its plane's normal, in the camera frame."""

    centre_cam: np.ndarray  # (3,) [m]
    normal_cam: np.ndarray  # (3,) unit, pointing away from the camera
    plane_distance_m: float  # d = n . c, the distance of the plane from the camera centre

    @property
    def depth_m(self) -> float:
        """The centre's depth z along the optical axis [m]."""
        return float(self.centre_cam[2])

    @property
    def range_m(self) -> float:
        """The centre's distance from the centre of projection [m]."""
        return float(np.linalg.norm(self.centre_cam))

    def frame(self, x_hint=(1.0, 0.0, 0.0)) -> np.ndarray:
        """A pose ``T_cam_circle`` with z along the normal, x toward ``x_hint`` made
        orthogonal to it (the turn about the normal is not observable)."""
        z = self.normal_cam
        x = np.asarray(x_hint, dtype=float) - z * (z @ x_hint)
        if np.linalg.norm(x) < 1e-9:
            x = np.array([0.0, 1.0, 0.0]) - z * z[1]
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = self.centre_cam
        return T


def cone_of_ellipse(conic_px: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """The cone ``Q = K^T C K`` (3x3, symmetric, largest entry 1) of the rays through the
    pixel conic ``C``, in the camera frame."""
    K = intrinsics.K
    Q = K.T @ np.asarray(conic_px, dtype=float) @ K
    Q = (Q + Q.T) / 2.0
    return Q / np.abs(Q).max()


def circle_poses(
    ellipse: Ellipse | np.ndarray, intrinsics: Intrinsics, radius_m: float
) -> tuple[CirclePose, ...]:
    """The two circles of radius ``radius_m`` whose image is ``ellipse`` (pixels).

    ``ellipse`` is an :class:`~app.core.feature_params.Ellipse` or its 3x3 conic; ``intrinsics``
    the camera believed to have made the image. Returns the two solutions (see the module),
    or ``()`` if the conic is not the image of a circle in front of the camera.
    """
    if not radius_m > 0:
        raise ValueError(f"the circle's radius must be positive, got {radius_m} m")
    conic = ellipse.conic() if isinstance(ellipse, Ellipse) else np.asarray(ellipse, float)
    if not np.all(np.isfinite(conic)) or np.linalg.det(conic[:2, :2]) <= 0:
        return ()  # not an ellipse: the circle would cross the camera's plane z = 0
    Q = cone_of_ellipse(conic, intrinsics)
    w, V = np.linalg.eigh(Q)  # ascending
    if np.sum(w > 0) == 1:  # one positive eigenvalue: take -Q, whose two are positive
        w, V = -w[::-1], V[:, ::-1]
    l3, l2, l1 = w  # ascending: l3 < 0 < l2 <= l1
    if not (l3 < 0.0 < l2 <= l1):
        return ()
    e1, e3 = V[:, 2], V[:, 0]
    g = np.sqrt((l1 - l2) / (l1 - l3))
    h = np.sqrt((l2 - l3) / (l1 - l3))
    d = radius_m * l2 / np.sqrt(-l1 * l3)
    out = []
    for s in (1.0, -1.0):
        n = s * g * e1 + h * e3
        c = (d / l2) * (s * l3 * g * e1 + l1 * h * e3)
        if c[2] < 0:  # the eigenvector's sign: the circle is in front of the camera
            n, c = -n, -c
        n /= np.linalg.norm(n)
        if c[2] - radius_m * np.hypot(n[0], n[1]) <= 0:  # its nearest point is not in front
            return ()
        out.append(CirclePose(c, n, float(d)))
    return tuple(out)

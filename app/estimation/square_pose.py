"""The pose of a square target from the pixels of its four corners (tutorial IV-C, PnP).

Four coplanar points give a unique pose (up to the planar ambiguity that IPPE resolves by
the reprojection error): the estimate position-based servoing (IV-B) acts on.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.choice import Choice

__all__ = ["PNP_METHODS", "PnpMethod", "estimate_square_pose"]


class PnpMethod(Choice):
    """How the square's pose is found (see :func:`estimate_square_pose`)."""

    ITERATIVE = "ITERATIVE"  # Levenberg-Marquardt from the previous estimate
    IPPE_SQUARE = "IPPE_SQUARE"  # the planar square's closed form, afresh each sample


PNP_METHODS = tuple(m.value for m in PnpMethod)
# app.world.scene.square_target's order (-,-), (+,-), (+,+), (-,+) to IPPE_SQUARE's required
# (-,+), (+,+), (+,-), (-,-).
_IPPE_ORDER = [3, 2, 1, 0]


def estimate_square_pose(
    side_m: float,
    px: np.ndarray,
    intrinsics: Intrinsics,
    method: str = PnpMethod.IPPE_SQUARE,
    guess: np.ndarray | None = None,
) -> np.ndarray | None:
    """``T_cam_square`` from the pixels (4,2) of a square's corners, or None if it fails.

    The corners are those of :func:`app.world.scene.square_target` (side ``side_m`` [m]), in its
    order; ``intrinsics.K`` is the camera the controller believes (no lens distortion).

    * ``IPPE_SQUARE``: the planar square's closed form. Of its two solutions (which a nearly
      fronto-parallel square can hardly tell apart) OpenCV returns the one with the smaller
      reprojection error, afresh at every sample: with noise, or a wrong principal point,
      the estimate may flip between the two. Where OpenCV 5.1's IPPE_SQUARE returns NaN
      (exactly mirror-symmetric views, e.g. a square turned about one image axis only) the
      general planar IPPE is used.
    * ``ITERATIVE``: Levenberg-Marquardt on the reprojection error from ``guess`` (the
      previous estimate); without one, the IPPE_SQUARE solution.

    None when no pose is found in front of the camera.
    """
    if method not in PNP_METHODS:
        raise ValueError(f"pnp method {method!r}: expected one of {PNP_METHODS}")
    h = side_m / 2.0
    obj = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    img = np.asarray(px, dtype=float).reshape(4, 2)[_IPPE_ORDER]
    K = intrinsics.K
    if method == PnpMethod.ITERATIVE and guess is not None:
        T = _solve_pnp(obj, img, K, cv2.SOLVEPNP_ITERATIVE, guess)
    else:
        T = _solve_pnp(obj, img, K, cv2.SOLVEPNP_IPPE_SQUARE)
        if T is None:
            T = _solve_pnp(obj, img, K, cv2.SOLVEPNP_IPPE)
    return T if T is not None and T[2, 3] > 0 else None


def _solve_pnp(obj, img, K, flag: int, guess: np.ndarray | None = None) -> np.ndarray | None:
    """One ``cv2.solvePnP`` (from ``guess`` if given) as a pose; None on an error or NaN."""
    try:
        if guess is not None:
            rvec0 = cv2.Rodrigues(np.asarray(guess[:3, :3], dtype=float))[0]
            tvec0 = np.asarray(guess[:3, 3], dtype=float).reshape(3, 1).copy()
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, rvec0, tvec0, True, flag)
        else:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=flag)
    except cv2.error:
        return None
    if not ok or not (np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
        return None
    return geo.make_pose(cv2.Rodrigues(rvec)[0], np.asarray(tvec, dtype=float).reshape(3))

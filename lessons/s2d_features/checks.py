"""Lesson 2d's checks: what OpenCV measures in the rendered image agrees with the projection
F(pose) within the stated tolerance; the ellipse's centre is not the image of the circle's
centre; the tolerance follows the anti-aliasing."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.course.lesson import Check, CheckResult, Claim
from app.imaging.feature_shot import Shot
from app.imaging.render_features import FeatureRenderer
from lessons.s2d_features.scene import INTRINSICS, TARGET, take
from lessons.s2d_features.view import ROWS

CHECK_POSES = (  # x, y, z [m], rx, ry, rz [deg]: facing, near, far, tilted, rolled
    (0.0, 0.0, 0.6, 20.0, -25.0, 10.0),
    (0.02, -0.02, 0.5, 0.0, 0.0, 0.0),
    (0.0, 0.0, 1.2, 40.0, 10.0, -60.0),
    (0.0, 0.0, 0.8, 55.0, -50.0, 170.0),
    (-0.03, 0.02, 0.55, -35.0, 30.0, 95.0),
    (0.0, 0.02, 1.6, -50.0, -45.0, -140.0),
)


def _tilt_deg(T_cam_target: np.ndarray) -> float:
    """Angle [deg] between the plate's normal and the optical axis."""
    return float(np.degrees(np.arccos(abs(T_cam_target[2, 2]))))


def _shots(supersample: int) -> list[Shot]:
    renderer = FeatureRenderer(TARGET, INTRINSICS)
    return [take(geo.pose_from_xyz_deg(p), supersample, renderer=renderer) for p in CHECK_POSES]


def check_agreement() -> CheckResult:
    shots = _shots(4)
    keys = [k for k, _ in ROWS]
    counts = sum(len(s.difference) for s in shots)
    worst = {k: max(s.difference[k] / s.tolerance[k] for s in shots if k in s.difference)
             for k in keys if any(k in s.difference for s in shots)}  # fmt: skip
    err = {k: max(s.difference.get(k, 0.0) for s in shots) for k in keys}
    top = sorted(worst, key=worst.get, reverse=True)[:4]
    tilt = max(_tilt_deg(s.T_cam_target) for s in shots)
    depth = [s.T_cam_target[2, 3] for s in shots]
    detail = (
        f"{len(shots)} poses (z {min(depth):.1f}-{max(depth):.1f} m, tilt up to {tilt:.0f}°), "
        f"S = 4, tolerance {shots[0].edge_px:.3f} px + method bias; "
        f"{counts}/{len(keys) * len(shots)} parameters measured; worst difference/tolerance: "
        + ", ".join(f"{k} {worst[k]:.2f} ({err[k]:.3f} px)" for k in top)
        + f"; points {max(err['p1'], err['p2']):.3f} px, ellipse centre "
        f"{err['ellipse_centre']:.3f} px, area {err['area']:.4f} px, Hough line "
        f"{err['line_hough']:.2f} px"
    )
    return CheckResult.of(
        detail,
        Claim.equal("all-measured", counts, len(keys) * len(shots)),
        *(Claim.at_most(k, worst[k], 1.0) for k in worst),  # difference / tolerance
    )


def check_centre_shift() -> CheckResult:
    """Contrast: taking the image of the circle's centre for the ellipse's centre fails."""
    s = take(geo.pose_from_xyz_deg((0.0, 0.0, 0.4, 50.0, 0.0, 0.0)))
    e, c = s.measured.ellipse, s.analytic.circle_centre_image
    if e is None or c is None:
        return CheckResult.of(
            f"the ellipse was not measured: {s.measured.notes}",
            Claim.holds("ellipse-measured", False),
        )
    wrong = float(np.linalg.norm(e.centre - c))
    right = s.difference["ellipse_centre"]
    tol = s.tolerance["ellipse_centre"]
    return CheckResult.of(
        f"z 0.4 m, tilt 50°: fitted ellipse centre is {right:.3f} px from the conic's centre "
        f"(tolerance {tol:.3f}) and {wrong:.2f} px from the image of the circle's centre",
        Claim.at_most("fitted-is-conic-centre", right, tol),
        Claim.above("centre-image-is-off", wrong, 10 * tol),
    )


def check_antialiasing() -> CheckResult:
    """The tolerance scales with the anti-aliasing: errors grow without it, within its bound."""
    fine, coarse = _shots(4), _shots(1)

    def worst_minus_bias(shots):  # the rendering's part: centroid, area, ellipse
        keys = ("centroid", "area", "moments", "ellipse_centre", "ellipse_axes")
        return max(s.difference[k] for s in shots for k in keys if k in s.difference)

    e4, e1 = worst_minus_bias(fine), worst_minus_bias(coarse)
    within = all(s.difference[k] <= s.tolerance[k] for s in coarse for k in s.difference)
    return CheckResult.of(
        f"largest centroid/area/moment/ellipse difference: {e4:.3f} px with 4 x 4 samples, "
        f"{e1:.3f} px with 1 (x{e1 / e4:.1f}); with 1 sample all within their tolerance "
        f"({coarse[0].edge_px:.3f} px + bias): {within}",
        Claim.above("grows-without-anti-aliasing", e1, 2.0 * e4),
        Claim.holds("coarse-within-tolerance", within),
    )


CHECKS = (
    Check(
        "image-agrees-with-projection",
        "Feature values extracted from the rendered image (moments, ellipse fit, Hough) agree "
        "with the analytic projection within the stated pixel tolerance, over six poses",
        check_agreement,
    ),
    Check(
        "ellipse-centre-is-not-the-centre-image",
        "The measured ellipse centre is the conic's centre, not the image of the circle's "
        "centre (the two differ by far more than the tolerance)",
        check_centre_shift,
    ),
    Check(
        "anti-aliasing-sets-the-tolerance",
        "Without anti-aliasing the differences grow, and stay within the larger bound",
        check_antialiasing,
    ),
)

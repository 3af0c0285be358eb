"""Lesson 5c's checks: the null space (53), the pseudo-inverses (50) and (52) with (49), the
image kept still by a null-space motion, and Feddema's condition number."""

from __future__ import annotations

import numpy as np

from app.control.null_space import general_solution, null_space_vectors, printed_fourth_vector
from app.core.features import jacobian_point_motion
from app.course.lesson import Check, CheckResult, Claim, resolve_params
from lessons.s5c_inverse_and_null_space.content import PARAMS
from lessons.s5c_inverse_and_null_space.model import (
    CAMERA,
    ID,
    M_DOF,
    Vector,
    free_vector,
    predicted_drift_px,
    solve,
)
from lessons.s5c_inverse_and_null_space.view import build


def _resolve(**values) -> dict:
    """The lesson's parameter values: its defaults, overridden by ``values``."""
    return resolve_params(PARAMS, ID, values)


def check_null_vectors() -> CheckResult:
    """J n = 0 for the four vectors (53) at 1000 random points; the printed n4 fails."""
    rng = np.random.default_rng(53)
    worst, printed_best = 0.0, np.inf
    for _ in range(1000):
        u, v = rng.uniform(-0.0032, 0.0032), rng.uniform(-0.0024, 0.0024)
        z = rng.uniform(0.3, 3.0)
        J = jacobian_point_motion(np.array([[u, v]]), [z], CAMERA.focal_m)
        for n in null_space_vectors(u, v, z, CAMERA.focal_m):
            worst = max(worst, np.abs(J @ n).max() / (np.abs(J).max() * np.abs(n).max()))
        n = printed_fourth_vector(u, v, z, CAMERA.focal_m)
        printed_best = min(printed_best, np.abs(J @ n).max() / (np.abs(J).max() * np.abs(n).max()))
    return CheckResult.of(
        f"1000 points: max |J n| / (|J| |n|) = {worst:.1e} (n1-n4); the printed n4 gives at "
        f"least {printed_best:.1e}",
        Claim.below("n1-n4-in-null-space", worst, 1e-12),
        Claim.above("printed-n4-is-not", printed_best, 1e-6),
    )


def check_least_squares() -> CheckResult:
    """(50): the normal equations J^T (J r - f) = 0 and b has no effect; (52): J r = f and r is
    the smallest solution (orthogonal to the null space); on the lesson's own numbers."""
    base = _resolve(fdot_noise_px=10.0, fdot_v_px=-15.0, b1=0.4, b5=-0.3)
    details, claims = [], []
    for n in (1, 2, 3, 4):
        p = {**base, "n_points": n}
        sol = solve(p)
        J, f, r = sol["J"], sol["f_dot"], sol["r_dot"]
        r0 = general_solution(J, f, np.zeros(M_DOF))
        k = J.shape[0]
        if k >= M_DOF:
            normal = np.abs(J.T @ (J @ r - f)).max() / (np.abs(J).max() ** 2 * np.abs(r).max())
            # J+ J comes from the Gram matrix J^T J: its rounding is ~ cond(J)^2 eps
            b_effect = np.linalg.norm(r - r0) / np.linalg.norm(free_vector(p))
            bound = 10 * sol["cond"] ** 2 * np.finfo(float).eps
            claims += [
                Claim.below(f"k{k}-normal-equations", normal, 1e-12),
                Claim.below(f"k{k}-b-has-no-effect", b_effect, bound),
            ]
            details.append(
                f"k={k}: normal eqs {normal:.1e}, |(I-J+J) b| / |b| "
                f"{b_effect:.1e} (rounding bound 10 cond^2 eps = {bound:.1e})"
            )
        else:
            exact = np.abs(J @ r0 - f).max() / np.abs(f).max()
            ortho = max(abs(x @ r0) / (np.linalg.norm(x) * np.linalg.norm(r0))
                        for x in (np.eye(M_DOF) - sol["J_plus"] @ J))  # fmt: skip
            claims += [
                Claim.below(f"k{k}-exact", exact, 1e-12),
                Claim.below(f"k{k}-minimum-norm", ortho, 1e-9),
                Claim.above(f"k{k}-b-grows-r", np.linalg.norm(r), np.linalg.norm(r0)),
            ]
            details.append(
                f"k={k}: |Jr-f| {exact:.1e}, r.null {ortho:.1e}, |r(b)| "
                f"{np.linalg.norm(r):.3g} > |r(0)| {np.linalg.norm(r0):.3g}"
            )
    return CheckResult.of("; ".join(details), *claims)


def _max_drift(**over) -> float:
    loop = build(_resolve(**over)).run()
    return loop.state["drift_px"]


def check_image_still() -> CheckResult:
    """The lesson's exact camera motion along n1-n4 leaves the first point's pixel still to
    1e-9 px; a mix (n1 + n3) drifts at second order, as predicted; the printed n4 does not
    stay still."""
    still = max(_max_drift(vector=v) for v in (Vector.N1, Vector.N2, Vector.N3, Vector.N4))
    amounts = (0.02, 0.01)
    mix = [_max_drift(vector=Vector.N1_PLUS_N3, amount=a) for a in amounts]
    pred = [predicted_drift_px(_resolve(vector=Vector.N1_PLUS_N3, amount=a)) for a in amounts]
    ratio = mix[0] / mix[1]
    rel = abs(mix[1] - pred[1]) / pred[1]
    printed = _max_drift(vector=Vector.N4_PRINTED, amount=0.02)
    return CheckResult.of(
        f"n1-n4 over a full swing of 0.5 rad: max drift {still:.1e} px; "
        f"n1 + n3: {mix[0]:.3g} px at 0.02 rad, {mix[1]:.3g} px at 0.01 "
        f"(ratio {ratio:.2f}, second-order prediction {pred[1]:.3g} px, "
        f"{rel:.1%} off); printed n4 at 0.02 rad: {printed:.3g} px",
        Claim.below("n1-n4-still", still, 1e-9),
        Claim.below("ratio-off-4", abs(ratio - 4.0), 0.1),
        Claim.below("second-order-prediction", rel, 0.05),
        Claim.above("printed-n4-drifts", printed, 100 * mix[0]),
    )


def check_feddema() -> CheckResult:
    """For three points the condition number falls as they spread out over the image."""
    spreads = (0.05, 0.1, 0.2, 0.3)
    conds = [solve(_resolve(n_points=3, spread=s))["cond"] for s in spreads]
    falls = all(a > b for a, b in zip(conds, conds[1:], strict=False))
    return CheckResult.of(
        "cond(J), 3 points, spread "
        + ", ".join(f"{s:g}: {c:.4g}" for s, c in zip(spreads, conds, strict=True)),
        Claim.holds("falls-with-spread", falls),
        Claim.above("narrowest-over-4-widest", conds[0], 4 * conds[-1]),
    )


CHECKS = (
    Check("null-space-53", "J n = 0 for the vectors (53) (n4 corrected; the printed n4 fails)",
          check_null_vectors),
    Check("least-squares-50-52", "(50) solves the normal equations, (52) is the minimum-norm "
          "exact solution, b acts only when k < m", check_least_squares),
    Check("image-still-in-null-space", "moving the camera along the null space leaves the "
          "image still (a mix drifts at second order)", check_image_still),
    Check("feddema-condition", "spreading the features lowers the condition number",
          check_feddema),
)  # fmt: skip

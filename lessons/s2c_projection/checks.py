"""Lesson 2c's checks: where scaled orthography (17) holds, that the regression reproduces an
affine camera (18) exactly, and that on perspective data it tends to the Taylor expansion of
(16) at the fit point."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Check, CheckResult, Claim, resolve_params
from lessons.s2c_projection.analysis import (
    DEPTH_MAX_M,
    INTRINSICS,
    Analysis,
    DataCamera,
    axis_sweep,
    box_corners,
)
from lessons.s2c_projection.content import ID, PARAMS
from lessons.s2c_projection.loop import build


def _params(**over) -> dict:
    return resolve_params(PARAMS, ID, over)


def _metrics(**over) -> dict:
    """The headless run's metrics at the defaults changed by ``over``."""
    return build(_params(**over)).run().metrics()


def _strictly_increasing(values) -> bool:
    return bool(np.all(np.diff(np.asarray(values)) > 0))


def _near_two(orders: np.ndarray) -> bool:
    """Every order of convergence strictly between 1.8 and 2.2 (second order)."""
    return bool(np.all((orders > 1.8) & (orders < 2.2)))


def _farthest_from_two(orders: np.ndarray) -> float:
    return float(orders[np.argmax(np.abs(orders - 2.0))])


def _closed_form_ortho_px(params) -> np.ndarray:
    """Per corner error of (17) against (16), written out: lambda |(x, y)| |1/z - 1/z_bar|."""
    P = box_corners(params)
    z_bar = params["distance_m"]
    err_m = INTRINSICS.focal_m * np.linalg.norm(P[:, :2], axis=1) * np.abs(1 / P[:, 2] - 1 / z_bar)
    return err_m / INTRINSICS.pixel_size_m[0]


def check_ortho_monotone() -> CheckResult:
    base = _params()
    distances = np.linspace(0.8, 5.0, 15)
    by_distance = [_metrics(distance_m=float(z)) for z in distances]
    depths = np.linspace(0.0, DEPTH_MAX_M, 11)
    by_depth = [_metrics(depth_m=float(d)) for d in depths]
    far_rms = [m["ortho_rms_px"] for m in by_distance]
    deep_rms = [m["ortho_rms_px"] for m in by_depth]
    deep_max = [m["ortho_max_px"] for m in by_depth]
    closed = max(
        abs(float(_closed_form_ortho_px({**base, "depth_m": float(d)}).max()) - m["ortho_max_px"])
        for d, m in zip(depths, by_depth, strict=True)
    )
    return CheckResult.of(
        f"RMS error of (17) at depth 0.4 m: {far_rms[0]:.2f} px at 0.8 m -> {far_rms[-1]:.3f} "
        f"px at 5 m, strictly decreasing over {len(distances)} distances; at 1 m over depths "
        f"0..1 m: {deep_rms[0]:.1e} -> {deep_rms[-1]:.2f} px, strictly increasing (ratio "
        f"0 -> 1); max error vs the closed form lambda|(x,y)||1/z - 1/z_bar|: {closed:.1e} px",
        Claim.holds("decreasing-with-distance", _strictly_increasing(far_rms[::-1])),
        Claim.holds("rms-increasing-with-depth", _strictly_increasing(deep_rms)),
        Claim.holds("max-increasing-with-depth", _strictly_increasing(deep_max)),
        Claim.below("flat-box-exact", deep_max[0], 1e-9),
        Claim.below("closed-form", closed, 1e-9),
    )


def check_affine_exact() -> CheckResult:
    settings = (
        {},
        {"offset_x_m": -0.4, "fit_at": -1.0},
        {"patch_m": 0.8, "distance_m": 2.5, "depth_m": 1.0},
    )
    worst_residual, worst_A, worst_image, ranks = 0.0, 0.0, 0.0, []
    for over in settings:
        params = _params(**over, data=DataCamera.ORTHOGRAPHIC)
        a = Analysis(params)
        m = a.metrics()
        expected = a.ortho.as_affine(INTRINSICS.focal_m)
        worst_residual = max(worst_residual, m["fit_residual_px"])
        scale = np.abs(expected.A).max()
        dA = np.abs(a.fit.model.A - expected.A).max() / scale
        dc = np.abs(a.fit.model.c - expected.c).max() / INTRINSICS.focal_m
        worst_A = max(worst_A, dA, dc)
        worst_image = max(worst_image, abs(m["affine_max_px"] - m["ortho_max_px"]))
        ranks.append(m["fit_rank"])
    perspective = _metrics()
    return CheckResult.of(
        f"on scaled-orthographic (affine) data in {len(settings)} settings: residual "
        f"<= {worst_residual:.1e} px, fitted [A | c] = [s I | 0] to {worst_A:.1e} relative, "
        f"image = (17) to {worst_image:.1e} px, rank {ranks}; on perspective data the "
        f"residual is {perspective['fit_residual_px']:.2e} px (not affine)",
        Claim.below("residual", worst_residual, 1e-10),
        Claim.below("fit-is-s-I", worst_A, 1e-12),
        Claim.below("image-is-17", worst_image, 1e-9),
        Claim.equal("rank", ranks, [4] * len(settings)),
        Claim.above("perspective-not-affine", perspective["fit_residual_px"], 1e-4),
    )


def check_affine_local() -> CheckResult:
    patches = (0.16, 0.08, 0.04, 0.02, 0.01)  # [m]
    runs = [_metrics(patch_m=h) for h in patches]
    gaps = np.array([m["fit_vs_taylor"] for m in runs])
    at_p0 = np.array([m["affine_at_fit_px"] for m in runs])
    gap_order = np.log2(gaps[:-1] / gaps[1:])
    p0_order = np.log2(at_p0[:-1] / at_p0[1:])
    a = Analysis(_params())
    taylor_at_p0 = float(a.errors_px(a.taylor, a.P0[None])[0])
    z, series = axis_sweep(a)
    affine = series["affine fit (18)"]
    ortho = series["scaled orthographic (17)"]
    tangent = series["Taylor at P0"]
    i0 = int(np.argmin(np.abs(z)))
    after, before = z >= a.params["patch_m"] / 2, z <= -a.params["patch_m"] / 2  # off the cube
    tangent_grows = _strictly_increasing(tangent[i0:]) and _strictly_increasing(
        tangent[: i0 + 1][::-1]
    )
    fit_grows = _strictly_increasing(affine[after]) and _strictly_increasing(affine[before][::-1])
    inside = float(affine[~after & ~before].max())
    near = (np.abs(z) <= 0.011) & (np.abs(z) > 1e-9)  # within 1 cm of P0, P0 itself excluded
    ratio = float(affine[near].max() / ortho[near].min())
    return CheckResult.of(
        f"cubes of {patches[0]} -> {patches[-1]} m: |A - A0| / |A0| {gaps[0]:.1e} -> "
        f"{gaps[-1]:.1e} and error at P0 {at_p0[0]:.1e} -> {at_p0[-1]:.1e} px, both of order "
        f"{min(gap_order.min(), p0_order.min()):.2f}-{max(gap_order.max(), p0_order.max()):.2f} "
        f"(2: the fit tends to the Taylor expansion, whose error at P0 is {taylor_at_p0:.0e} "
        f"px); on the depth axis the Taylor error grows monotonically from 0 at P0, the 5 cm "
        f"fit's stays <= {inside:.3f} px inside its cube and grows monotonically outside it to "
        f"{affine[0]:.2f} / {affine[-1]:.2f} px; within 1 cm of P0 it is at most "
        f"{100 * ratio:.1f} % of the orthographic error",
        Claim.holds("fit-order-2", _near_two(gap_order), _farthest_from_two(gap_order)),
        Claim.holds("p0-order-2", _near_two(p0_order), _farthest_from_two(p0_order)),
        Claim.below("fit-tends-to-taylor", float(gaps[-1]), 1e-4),
        Claim.below("taylor-exact-at-p0", taylor_at_p0, 1e-9),
        Claim.holds("taylor-grows-off-p0", tangent_grows),
        Claim.holds("fit-grows-off-cube", fit_grows),
        Claim.below("near-p0-vs-orthographic", ratio, 0.1),
    )


CHECKS = (
    Check(
        "orthographic-error-monotone",
        "the scaled-orthographic error shrinks monotonically as depth spread / distance "
        "shrinks, to zero for a flat box, and equals its closed form",
        check_ortho_monotone,
    ),
    Check(
        "affine-fit-exact-on-affine-data",
        "the least-squares affine fit reproduces an affine camera exactly (residual ~1e-13 px, "
        "A = s [I | 0])",
        check_affine_exact,
    ),
    Check(
        "affine-fit-best-near-fit-point",
        "the affine fit is the best linear approximation near the fit point: it tends to the "
        "first-order Taylor expansion of (16) there and its error grows away from it",
        check_affine_local,
    ),
)

"""The batch engine (app/sim/batch.py) against the single loop it batches: lesson 5d's
ServoLoop on the ideal device, built by app.course.runs.ibvs.build.

Every run of a batch must give, sample by sample, the single loop's T_cam_target,
velocity_cam, features_px and error_norm to 1e-12 (and its depth and condition), and stop at
the same sample with the same sentence. 50 random runs (starts, gains, periods, whole and
fractional delays, noise with seeds, calibration errors of the intrinsics and the hand-eye
pose, every Jacobian and depth choice), then runs chosen to stop badly.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.errors import hand_eye_estimate
from app.course.lesson import resolve_params
from app.course.runs import ibvs
from app.robot.devices import T_EE_CAM_DEFAULT, panda_home_T_world_ee
from app.sim.batch import STOP_KINDS, BatchIbvs, exp6_batch, inverse_batch
from app.world.scene import square_target

TOL = 1e-12
COMPARED = ("T_cam_target", "velocity_cam", "features_px", "error_norm", "depth", "condition")


def params_of(values: dict) -> dict:
    """Lesson 5d's parameters with ``values``, on the ideal device."""
    return resolve_params(ibvs.PARAMS, ibvs.LESSON_ID, {"robot": "ideal", **values})


def single_run(values: dict, delay_frames: float):
    """The single loop of 5d (ideal device) with ``values``; ``delay_frames`` may be
    fractional (5d's slider is whole: the loop's setting is set after the build)."""
    loop = ibvs.build(params_of(values))
    loop.settings.delay_frames = delay_frames
    return loop.run()


def batch_of(param_sets: list[dict], delays, **options) -> BatchIbvs:
    """The batch of 5d runs (ideal device, estimated camera from the error sliders) that
    ``param_sets`` (resolved parameters) and ``delays`` [samples] describe."""
    ps = param_sets
    return BatchIbvs(
        np.array([geo.parse_pose(p["start"]) for p in ps]),
        np.array([geo.parse_pose(p["goal"]) for p in ps]),
        square_target(ps[0]["side"]),
        gain=[p["gain"] for p in ps],
        period=[p["period"] for p in ps],
        delay_frames=list(delays),
        noise_px=[p["noise_px"] for p in ps],
        seed=[p["seed"] for p in ps],
        jacobian=[p["jacobian"] for p in ps],
        depth=[p["depth"] for p in ps],
        depth_value=[p["depth_value"] for p in ps],
        intrinsics_estimated=[
            Intrinsics().with_errors(p["focal_error"], p["principal_point_error_px"]) for p in ps
        ],
        T_ee_cam_estimated=np.array(
            [
                hand_eye_estimate(T_EE_CAM_DEFAULT, p["hand_eye_error_mm"], p["hand_eye_error_deg"])
                for p in ps
            ]
        ),
        tolerance_px=[p["tolerance_px"] for p in ps],
        max_steps=[p["max_steps"] for p in ps],
        **options,
    )


def random_values(rng: np.random.Generator) -> tuple[dict, float]:
    """One random run of 5d's parameters and its delay [samples] (0-5, whole or not)."""
    start = [
        rng.uniform(-0.15, 0.15),
        rng.uniform(-0.12, 0.12),
        rng.uniform(0.7, 1.3),
        rng.uniform(-15, 15),
        rng.uniform(-15, 15),
        rng.uniform(-70, 70),
    ]
    values = {
        "start": ",".join(f"{v:.4f}" for v in start),
        "gain": float(rng.uniform(0.5, 3.0)),
        "period": float(rng.choice([0.02, 0.04, 0.05, 0.08])),
        "jacobian": str(rng.choice(["current", "desired", "mean"])),
        "depth": str(rng.choice(["true", "goal", "fixed"])),
        "depth_value": float(rng.uniform(0.6, 1.3)),
        "noise_px": float(rng.choice([0.0, rng.uniform(0.1, 1.0)])),
        "seed": int(rng.integers(0, 2**31 - 1)),
        "focal_error": float(rng.uniform(-0.2, 0.2)),
        "principal_point_error_px": float(rng.uniform(-15, 15)),
        "hand_eye_error_mm": float(rng.uniform(0, 20)),
        "hand_eye_error_deg": float(rng.uniform(0, 5)),
        "max_steps": int(rng.integers(120, 220)),
    }
    whole = int(rng.integers(0, 6))
    delay = float(whole if rng.random() < 0.5 else min(5.0, whole + rng.uniform(0.05, 0.95)))
    return values, delay


def largest_differences(batch: BatchIbvs, i: int, trace) -> dict:
    """Per column, the largest |batch - single| over run ``i``'s samples."""
    mine = batch.trace(i)
    assert len(mine) == len(trace)
    out = {}
    for name in COMPARED:
        a, b = mine.columns[name], trace.columns[name]
        assert a.shape == b.shape, name
        out[name] = float(np.max(np.abs(a - b), initial=0.0))
    assert np.array_equal(mine.t, trace.t)
    assert np.array_equal(mine.features_desired_px, trace.features_desired_px)
    return out


def assert_same_runs(batch: BatchIbvs, runs: list[tuple[dict, float]], traces) -> float:
    worst = 0.0
    for i, trace in enumerate(traces):
        assert int(batch.samples[i]) == len(trace), (i, runs[i], trace.stop_reason)
        assert batch.stop_reason[i] == trace.stop_reason, (i, runs[i])
        diffs = largest_differences(batch, i, trace)
        assert max(diffs.values()) <= TOL, (i, runs[i], diffs)
        worst = max(worst, *diffs.values())
    return worst


@pytest.fixture(scope="module")
def random_runs():
    rng = np.random.default_rng(20140)
    runs = [random_values(rng) for _ in range(50)]
    traces = [single_run(values, delay) for values, delay in runs]
    return runs, traces


def test_fifty_random_runs_match_the_single_loop_per_step(random_runs):
    runs, traces = random_runs
    batch = batch_of([params_of(v) for v, _ in runs], [d for _, d in runs]).run()
    assert not batch.active.any()
    assert_same_runs(batch, runs, traces)
    # The draw covers what it claims: fractional delays, noise, every choice, several ends.
    delays = np.array([d for _, d in runs])
    assert (delays % 1 > 0).sum() >= 10 and (delays % 1 == 0).sum() >= 10
    assert sum(v["noise_px"] > 0 for v, _ in runs) >= 10
    for key, choices in (("jacobian", ibvs.JacobianAt), ("depth", ibvs.DepthIn)):
        assert {v[key] for v, _ in runs} == {c.value for c in choices}
    kinds = {STOP_KINDS[k] for k in batch.stop_kind}
    assert {"converged", "max_steps"} <= kinds
    assert batch.converged.sum() >= 20


def test_stopped_runs_are_masked_not_moved(random_runs):
    """A run alone gives what it gives among the others (its neighbours' stops change
    nothing), and a run that stopped keeps its state."""
    runs, traces = random_runs
    picked = [3, 17, 41]
    alone = batch_of([params_of(runs[i][0]) for i in picked], [runs[i][1] for i in picked]).run()
    assert_same_runs(alone, [runs[i] for i in picked], [traces[i] for i in picked])
    for j, i in enumerate(picked):
        if alone.stop_reason[j] == "converged":  # stopped before acting: the last pose stays
            assert np.array_equal(alone.T_cam_target()[j], traces[i].T_cam_target[-1])


def test_the_solve_solver_gives_the_same_stops(random_runs):
    """``solver="solve"`` (one batched inverse, no eigendecomposition): the same stops, the
    same numbers to rounding of the normal equations (eps cond(G)), no condition column."""
    runs, traces = random_runs
    batch = batch_of([params_of(v) for v, _ in runs], [d for _, d in runs], solver="solve")
    batch.run()
    for i, trace in enumerate(traces):
        assert int(batch.samples[i]) == len(trace) and batch.stop_reason[i] == trace.stop_reason
        mine = batch.trace(i)
        for name in ("T_cam_target", "velocity_cam", "features_px", "error_norm"):
            scale = max(1.0, float(np.max(np.abs(trace.columns[name]), initial=0.0)))
            assert (
                np.max(np.abs(mine.columns[name] - trace.columns[name]), initial=0) < 1e-9 * scale
            )


BAD_ENDS = {
    # an oscillation that grows (lambda T = 0.4 above the bound 0.28 of 5 samples of delay)
    "diverges": (
        {"start": "0,0,0.75,0,0,2", "gain": 10.0, "delay_frames": 5},
        5.0,
        "command_runaway",
    ),
    # the goal's Jacobian on a half turn: the points swing out of the image on the way
    "leaves the image": (
        {"start": "0,0,1,0,0,179", "jacobian": "desired", "noise_px": 0.3},
        0.5,
        "outside",
    ),
    # the fixed depth (2 m) overshoots: the camera passes the target in one sample
    "behind the camera": (
        {
            "start": "0,0,1.5,0,0,0",
            "gain": 5.0,
            "period": 0.2,
            "depth": "fixed",
            "depth_value": 2.0,
        },
        1.0,
        "behind",
    ),
    # the mean Jacobian on a half turn about the optical axis dives through the target
    "behind, mean Jacobian": (
        {"start": "0,0,1,0,0,180", "gain": 2.0, "jacobian": "mean"},
        0.0,
        "behind",
    ),
    # the current Jacobian on a half turn: the camera retreats until J is singular
    "singular": ({"start": "0,0,1,0,0,180", "gain": 2.0}, 0.0, "singular"),
    "far away": ({"start": "0,0,101,0,0,0"}, 0.0, "runaway"),
    "max_steps": ({"gain": 0.3, "max_steps": 40, "noise_px": 0.5, "seed": 9}, 2.5, "max_steps"),
}


def test_runs_that_end_badly_end_as_the_single_loop_does():
    names = list(BAD_ENDS)
    runs = [(BAD_ENDS[n][0], BAD_ENDS[n][1]) for n in names]
    traces = [single_run(values, delay) for values, delay in runs]
    batch = batch_of([params_of(v) for v, _ in runs], [d for _, d in runs]).run()
    assert_same_runs(batch, runs, traces)
    for i, name in enumerate(names):
        assert STOP_KINDS[batch.stop_kind[i]] == BAD_ENDS[name][2], (name, batch.stop_reason[i])
    diverged = names.index("diverges")
    assert batch.error_norm_max[diverged] > 2 * batch.error_norm_first[diverged]
    assert batch.samples[names.index("behind the camera")] >= 1  # it happens on the way


def test_a_batch_without_records_keeps_its_summaries(random_runs):
    runs, traces = random_runs
    picked = list(range(8))
    batch = batch_of(
        [params_of(runs[i][0]) for i in picked], [runs[i][1] for i in picked], record=()
    ).run()
    for j, i in enumerate(picked):
        trace = traces[i]
        assert batch.samples[j] == len(trace) and batch.stop_reason[j] == trace.stop_reason
        assert abs(batch.error_norm_last[j] - trace.error_norm[-1]) <= TOL
        assert abs(batch.error_norm_max[j] - trace.error_norm.max()) <= TOL
    with pytest.raises(KeyError):
        batch.column("features_px")


def test_exp6_and_inverse_match_pinocchio_and_geometry():
    rng = np.random.default_rng(1)
    xi = rng.normal(size=(200, 6)) * rng.choice([1e-9, 1e-5, 1e-3, 0.3, 3.0], size=(200, 1))
    xi[:5] = 0.0
    E = exp6_batch(xi)
    worst = max(float(np.abs(T - geo.exp_screw(x, 1.0)).max()) for x, T in zip(xi, E, strict=True))
    assert worst <= 1e-15  # pinocchio's formula term by term: equal to the last bit here
    Ts = np.array([geo.make_pose(geo.angle_axis_to_rotation(r[3:]), r[:3]) for r in xi])
    for T, Ti in zip(Ts, inverse_batch(Ts), strict=True):
        assert np.array_equal(Ti, geo.inverse(T))


def test_bad_inputs_are_refused():
    start = geo.parse_pose("0.1,0,1,0,0,10")
    goal = geo.parse_pose("0,0,0.75,0,0,0")
    P = square_target(0.2)
    with pytest.raises(ValueError, match="jacobian"):
        BatchIbvs(start, goal, P, jacobian="broyden")
    with pytest.raises(ValueError, match="not fully in view"):
        BatchIbvs(start, geo.parse_pose("0,0,0.05,0,0,0"), P)
    with pytest.raises(ValueError, match="gain"):
        BatchIbvs(np.stack([start, start]), goal, P, gain=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="delay"):
        BatchIbvs(start, goal, P, delay_frames=-1)
    batch = BatchIbvs(start, goal, P, T_world_ee=panda_home_T_world_ee(), max_steps=3)
    assert batch.run().stop_reason == ["max_steps (3) reached without converging"]

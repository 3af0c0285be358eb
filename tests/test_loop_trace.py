"""The servo loop (latency, stop reasons, determinism) and the trace (files, metrics)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from app.core import geometry as geo
from app.course.lesson import get_lesson
from app.sim.latency import LatencyLine
from app.sim.trace import SERVO_COLUMNS, Trace, load
from app.world.scene import square_target


@pytest.fixture(scope="module")
def lesson():
    return get_lesson("5d-resolved-rate")


def build(lesson, **values):
    params = lesson.resolve({"robot": "ideal", **values})
    return lesson.build(params)


def run(lesson, **values) -> tuple:
    loop = build(lesson, **values)
    trace = loop.run()  # never raises: a bad state is a stop_reason
    assert isinstance(trace, Trace)
    return loop, trace


def assert_traces_equal(a: Trace, b: Trace) -> None:
    assert list(a.columns) == list(b.columns) and a.kind == b.kind
    assert_array_equal(a.t, b.t)
    for name in a.columns:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert x.dtype == y.dtype, name
        assert_array_equal(x, y, err_msg=name)
    assert a.stop_reason == b.stop_reason
    assert a.meta == b.meta


# --- latency -----------------------------------------------------------------------------


def cmd(k):
    return np.full(6, float(k))


def pieces(line, k):
    return [(float(s[0]), f) for s, f in line.push(cmd(k))]


def test_latency_zero_passes_the_command_through():
    line = LatencyLine(0)
    for k in range(1, 5):
        out = line.push(cmd(k))
        assert len(out) == 1
        assert_array_equal(out[0][0], cmd(k))
        assert out[0][1] == 1.0


def test_latency_of_two_samples():
    line = LatencyLine(2)
    # before any command has been issued, the device is at rest (zero screw)
    assert [pieces(line, k) for k in range(1, 6)] == [
        [(0.0, 1.0)],
        [(0.0, 1.0)],
        [(1.0, 1.0)],
        [(2.0, 1.0)],
        [(3.0, 1.0)],
    ]
    assert_array_equal(line.push(cmd(6))[0][0], cmd(4))


def test_latency_of_one_and_a_half_samples():
    """Delay 1.5: command k acts from (k + 1.5) T, i.e. half-way through period k + 1."""
    line = LatencyLine(1.5)
    assert [pieces(line, k) for k in range(1, 6)] == [
        [(0.0, 0.5), (0.0, 0.5)],
        [(0.0, 0.5), (1.0, 0.5)],
        [(1.0, 0.5), (2.0, 0.5)],
        [(2.0, 0.5), (3.0, 0.5)],
        [(3.0, 0.5), (4.0, 0.5)],
    ]


def test_latency_fractions_sum_to_one_and_bad_delay():
    line = LatencyLine(0.25)
    out = line.push(cmd(1))
    assert [f for _, f in out] == [0.25, 0.75]
    assert_array_equal(out[1][0], cmd(1))  # 3/4 of the period already sees the new command
    with pytest.raises(ValueError):
        LatencyLine(-1)


# --- stop reasons ------------------------------------------------------------------------


def test_stops_when_the_target_is_behind_the_camera(lesson):
    loop, trace = run(lesson, start="0,0,-1,0,0,0")
    assert "behind" in loop.stop_reason and "point 0" in loop.stop_reason
    assert trace.stop_reason == loop.stop_reason
    assert len(trace) == 0 and loop.stopped and not loop.converged
    assert loop.step() is False  # a stopped loop stays stopped


def test_stops_when_one_point_is_behind_the_camera(lesson):
    # a plane tilted by 80 deg about y at 5 cm: the corners with x = +h are behind
    loop, _ = run(lesson, start="0,0,0.05,0,80,0")
    h = 0.1
    z = 0.05 - np.sin(np.radians(80)) * h
    assert z < 0
    assert loop.stop_reason.startswith("point 1 is behind the camera")
    assert f"z = {z:.3f} m" in loop.stop_reason


def test_stops_when_a_feature_is_outside_at_the_start(lesson):
    # corner 1 at x = 0.45 m, z = 1 m: px = 320 + 800 * 0.45 = 680 > 640
    loop, trace = run(lesson, start="0.35,0,1,0,0,0")
    assert loop.stop_reason == "feature 1 left the image at (680.0, 160.0) px"
    assert len(trace) == 0


def test_stops_when_a_feature_leaves_the_image_during_the_run(lesson):
    # K T = 0.4 with 5 samples of delay: the loop is unstable and the error grows
    loop, trace = run(lesson, gain=10.0, delay_frames=5)
    assert "left the image" in loop.stop_reason
    assert len(trace) > 5
    assert trace.error_norm[-1] > 1.5 * trace.error_norm[0]
    # the first 5 samples act on nothing: the device is at rest for the latency
    assert_array_equal(trace.T_cam_target[5], trace.T_cam_target[0])
    assert not np.allclose(trace.T_cam_target[6], trace.T_cam_target[0])


def test_stops_on_a_singular_jacobian(lesson):
    # a half turn about the optical axis: current features = - desired, and the mean of the
    # two Jacobians loses its Tz and wz columns
    loop, trace = run(lesson, jacobian="mean", start="0,0,0.75,0,0,180")
    assert "singular" in loop.stop_reason
    assert len(trace) == 0
    # with the current Jacobian the same start is not singular (it retreats instead)
    loop, trace = run(lesson, start="0,0,0.75,0,0,180", max_steps=20)
    assert loop.stop_reason.startswith("max_steps")
    assert trace.depth[-1].mean() > trace.depth[0].mean()


def test_stops_at_max_steps(lesson):
    loop, trace = run(lesson, max_steps=5)
    assert loop.stop_reason == "max_steps (5) reached without converging"
    assert len(trace) == 5
    assert_array_equal(trace.t, np.arange(5) * 0.04)
    m = trace.metrics()
    assert m["converged"] is False and m["samples_to_converge"] is None


def test_the_law_makes_the_error_decay_geometrically(lesson):
    """With the exact device and the true Jacobian, e_{k+1} ~ (1 - K T) e_k at first order."""
    _, trace = run(lesson, gain=0.5, max_steps=30)
    ratio = trace.error_norm[1:] / trace.error_norm[:-1]
    assert np.all(ratio < 1.0)
    assert np.median(ratio) == pytest.approx(1.0 - 0.5 * 0.04, abs=2e-3)


# --- determinism -------------------------------------------------------------------------


def test_same_parameters_and_seed_give_identical_traces(lesson):
    a = run(lesson, noise_px=1.0, seed=11, max_steps=40)[1]
    b = run(lesson, noise_px=1.0, seed=11, max_steps=40)[1]
    assert_traces_equal(a, b)
    c = run(lesson, noise_px=1.0, seed=12, max_steps=40)[1]
    assert not np.array_equal(a.features_px, c.features_px)
    assert np.abs(a.features_px[0] - c.features_px[0]).max() > 0.01
    # the seed only drives the noise: without noise, two seeds give the same run
    d = run(lesson, seed=11, max_steps=40)[1]
    e = run(lesson, seed=12, max_steps=40)[1]
    for name in SERVO_COLUMNS:
        assert_array_equal(getattr(d, name), getattr(e, name), err_msg=name)


def test_panda_runs_are_deterministic(lesson):
    a = run(lesson, robot="panda", noise_px=0.5, seed=3, max_steps=8)[1]
    b = run(lesson, robot="panda", noise_px=0.5, seed=3, max_steps=8)[1]
    assert a.q.shape == (8, 7)
    assert_traces_equal(a, b)


# --- trace files ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def traces(lesson):
    panda = run(lesson, robot="panda", max_steps=4)[1]
    noisy = run(lesson, noise_px=0.7, seed=5, max_steps=25, focal_error=0.1)[1]
    return {"panda": panda, "ideal": noisy}


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
@pytest.mark.parametrize("which", ["panda", "ideal"])
def test_trace_file_round_trip(traces, tmp_path, suffix, which):
    trace = traces[which]
    path = trace.save(tmp_path / f"run{suffix}")
    assert path.exists()
    back = load(path)
    assert_traces_equal(trace, back)
    assert back.meta["params"]["robot"] == which


def test_trace_csv_is_readable_text(traces, tmp_path):
    text = traces["panda"].to_csv()
    lines = text.splitlines()
    assert lines[0].startswith("# stop_reason: ") and lines[1].startswith("# meta: ")
    assert lines[2] == '# kind: "ibvs"' and lines[3].startswith("# columns: ")
    header = lines[4].split(",")
    assert header[0] == "t" and "velocity_cam_wz" in header and "q_6" in header
    assert len(lines) == 5 + len(traces["panda"])


@pytest.mark.parametrize("name", ["run.txt", "run", "run.npz.bak"])
def test_trace_bad_suffix_raises(traces, tmp_path, name):
    with pytest.raises(ValueError, match="npz or .csv"):
        traces["ideal"].save(tmp_path / name)
    (tmp_path / name).write_text("x")
    with pytest.raises(ValueError, match="npz or .csv"):
        load(tmp_path / name)


def test_empty_trace_npz_round_trip(lesson, tmp_path):
    trace = run(lesson, start="0,0,-1,0,0,0")[1]
    back = load(trace.save(tmp_path / "empty.npz"))
    assert_traces_equal(trace, back)
    assert back.metrics()["converged"] is False


def test_empty_trace_csv_round_trip(lesson, tmp_path):
    trace = run(lesson, start="0,0,-1,0,0,0")[1]
    back = load(trace.save(tmp_path / "empty.csv"))
    assert len(back) == 0 and back.stop_reason == trace.stop_reason and back.meta == trace.meta


# --- metrics -------------------------------------------------------------------------------


def test_metrics_of_a_converged_ideal_run(lesson):
    loop, trace = run(lesson, gain=1.0, tolerance_px=1e-3)
    m = trace.metrics()
    assert loop.converged and m["converged"] is True and m["stop_reason"] == "converged"
    assert m["samples_to_converge"] == len(trace) - 1 == m["steps"] - 1
    assert m["final_image_error_px"] < 1e-3
    assert m["final_position_error_mm"] < 0.01
    assert m["final_rotation_error_deg"] < 1e-3
    assert m["joint_limits_hit"] is False
    # the pose error, computed here from the trace and the goal
    goal = geo.parse_pose("0,0,0.75,0,0,0")
    D = goal @ geo.inverse(trace.T_cam_target[-1])
    assert 1e3 * np.linalg.norm(D[:3, 3]) == pytest.approx(m["final_position_error_mm"])
    # the error norm, computed here from the features
    diff = trace.features_desired_px[-1] - trace.features_px[-1]
    assert np.sqrt(diff @ diff) == pytest.approx(m["final_image_error_px"], rel=1e-12)
    # the final image: the target's corners projected at the goal
    corners = geo.transform_points(goal, square_target(0.2))
    px = np.array([320.0, 240.0]) + 800.0 * corners[:, :2] / corners[:, 2:3]
    assert np.abs(trace.features_px[-1].reshape(4, 2) - px).max() < 1e-3
    # the current Jacobian with true depths: image points travel (almost) straight lines
    assert m["image_straightness"] > 0.99
    assert m["max_depth_m"] == pytest.approx(trace.depth.max())
    # a looser tolerance converges earlier in the same trace
    loose = trace.metrics(tolerance_px=1.0)
    assert loose["samples_to_converge"] < m["samples_to_converge"]


def test_csv_columns_that_only_share_a_prefix_do_not_join_a_field(tmp_path) -> None:
    """A lesson may add columns (e.g. T_cam_target_estimated_00): loading ignores them."""
    from app.course.lesson import get_lesson
    from app.sim.trace import load

    trace = get_lesson("5d-resolved-rate").run(robot="ideal", max_steps=5)
    text = trace.to_csv().replace("\nt,", "\nT_cam_target_estimated_00,t,", 1)
    lines = text.splitlines()
    head = [i for i, line in enumerate(lines) if line.startswith("T_cam_target_estimated")][0]
    lines[head + 1 :] = ["9.9," + line for line in lines[head + 1 :]]
    path = tmp_path / "extra.csv"
    path.write_text("\n".join(lines) + "\n")
    back = load(path)
    np.testing.assert_allclose(back.T_cam_target, trace.T_cam_target)

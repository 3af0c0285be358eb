"""Lessons 4a-point-to-point and 4a-point-to-line beyond their checks: parameters, live
changes, bad states shown (not raised), and the guided steps followed as a student would."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.endpoint import Endpoint
from app.course.lesson import ParamError, get_lesson
from app.course.runs.point_to_line import Points
from app.course.runs.point_to_point import CameraMount, Screw
from app.sim.pipeline import Pipeline
from app.sim.stages import station as stages

P2P = get_lesson("4a-point-to-point")
P2L = get_lesson("4a-point-to-line")


def play(lesson, params, until=None):
    """Build with ``params`` and step until the run stops (or ``until(loop)`` holds)."""
    loop = lesson.build(lesson.resolve(params))
    while loop.step():
        if until is not None and until(loop):
            break
    return loop


def test_parameters_are_declared_and_checked() -> None:
    for lesson in (P2P, P2L):
        names = {p.name for p in lesson.params}
        assert {
            "gain",
            "camera_error_mm",
            "camera_error_deg",
            "link_error_mm",
            "joint_offset_deg",
            "endpoint",
        } <= names
        assert lesson.param("gain").live and lesson.param("link_error_mm").live
        assert not lesson.param("endpoint").live
    assert not P2P.param("camera").live and not P2P.param("screw").live
    assert P2L.param("slide_mm_s").live and not P2L.param("points").live
    with pytest.raises(ParamError, match="out of range"):
        P2P.resolve({"camera_error_mm": -1.0})
    with pytest.raises(ParamError, match="expected one of"):
        P2P.resolve(texts={"camera": "stereo"})


def test_choices_are_enums_with_the_keys_the_cli_takes() -> None:
    assert P2P.param("camera").choice_values == ("fixed", "eye-in-hand")
    assert P2P.param("screw").choice_values == ("3-DOF", "full screw")
    for lesson in (P2P, P2L):
        assert lesson.param("endpoint").choice_values == ("EOL", "ECL")
    params = P2P.resolve(texts={"camera": "eye-in-hand", "screw": "full screw"})
    assert params["camera"] is CameraMount.EYE_IN_HAND and params["screw"] is Screw.FULL
    # The points are chosen by a short key; the browser shows the label with the equations.
    points = P2L.param("points")
    assert points.choice_values == ("one", "two")
    assert [points.choice_label(v) for v in points.choice_values] == [
        "one point (29)",
        "two points (30)-(31)",
    ]
    assert P2L.resolve(texts={"points": "two"})["points"] is Points.TWO
    assert points.choice_from_label("two points (30)-(31)") is Points.TWO
    assert P2L.resolve(texts={"points": "one point (29)"})["points"] is Points.ONE  # its label
    with pytest.raises(ParamError, match=r"expected one of one \| two"):
        P2L.resolve(texts={"points": "three points"})


def test_a_live_gain_change_acts_on_the_running_loop() -> None:
    params = P2P.resolve({})
    a, b = P2P.build(params), P2P.build(params)
    a.step()
    b.step()
    P2P.configure(b, {**params, "gain": 3.0})
    a.step()
    b.step()
    assert b.last("speed_mm_s") == pytest.approx(2.0 * a.last("speed_mm_s"), rel=1e-3)


def test_a_live_kinematic_error_moves_the_believed_tool_point() -> None:
    params = P2P.resolve({})
    loop = P2P.build(params)
    assert loop.kinematic_offset_mm() < 1e-9
    P2P.configure(loop, {**params, "link_error_mm": 10.0, "joint_offset_deg": 0.5})
    assert loop.kinematic_offset_mm() > 5.0
    assert "the arm the controller believes" in [line.name for line in loop.view().lines]


@pytest.mark.parametrize("camera", CameraMount)
@pytest.mark.parametrize("endpoint", Endpoint)
def test_every_configuration_draws(camera, endpoint) -> None:
    loop = P2P.build(
        P2P.resolve(
            {
                "camera": camera,
                "endpoint": endpoint,
                "camera_error_mm": 10.0,
                "link_error_mm": 5.0,
                "screw": "full screw",
            }
        )
    )
    for _ in range(3):
        loop.step()
    view = loop.view()
    assert view.images[0].image_rgb.shape == (480, 640, 3)
    assert {"believed camera"} <= {c.name for c in view.cameras}
    assert len(view.plots[0].x) == 3 and "‖P − S‖" in view.metric


def test_a_lost_stationing_point_stops_the_run_and_is_shown() -> None:
    loop = P2P.build(P2P.resolve({"camera": "eye-in-hand"}))
    loop.scene.S[0] = [0.0, 0.8, 0.2]  # behind the hand camera
    assert not loop.step()
    assert "out of the hand camera's view" in loop.stop_reason
    view = loop.view()
    assert view.images[0].image_rgb.shape == (480, 640, 3)
    line = P2L.build(P2L.resolve({}))
    line.scene.S[0] = [2.0, -2.0, 1.2]  # behind the fixed camera
    assert not line.step()
    assert "S1 is out of the fixed camera's view" in line.stop_reason
    assert "S1 is out" in line.view().readout


def test_point_to_point_steps_followed_as_written() -> None:
    steps = P2P.steps
    p = {}
    loop = play(P2P, p)
    assert steps[0].done(loop, P2P.resolve(p))
    assert not steps[1].done(loop, P2P.resolve(p))
    p["gain"] = 4.0
    loop = play(P2P, p)
    assert steps[1].done(loop, P2P.resolve(p))
    p["camera_error_mm"] = 20.0
    loop = play(P2P, p)
    assert steps[2].done(loop, P2P.resolve(p))
    assert 15.0 < loop.last("true_mm") < 25.0  # "about 20 mm"
    p.update(camera_error_mm=0.0, link_error_mm=10.0)
    loop = play(P2P, p)
    assert steps[3].done(loop, P2P.resolve(p))
    p["camera"] = "eye-in-hand"
    loop = play(P2P, p)
    assert steps[4].done(loop, P2P.resolve(p))
    p["camera_error_mm"] = 10.0
    loop = play(P2P, p)
    assert steps[5].done(loop, P2P.resolve(p))
    p["endpoint"] = "ECL"
    for camera in CameraMount:
        p["camera"] = camera
        loop = play(P2P, p)
        assert steps[6].done(loop, P2P.resolve(p)), camera
    p.update(screw="full screw", camera="fixed")
    loop = play(P2P, p)
    assert steps[7].done(loop, P2P.resolve(p))
    assert not steps[7].done(play(P2P, {**p, "screw": "3-DOF"}), P2P.resolve(p))


def test_point_to_line_steps_followed_as_written() -> None:
    steps = P2L.steps
    p = {}
    loop = play(P2L, p)
    assert steps[0].done(loop, P2L.resolve(p))
    p["slide_mm_s"] = 20.0

    def until(step):
        return lambda loop: step.done(loop, P2L.resolve(p))

    loop = play(P2L, p, until(steps[1]))
    assert steps[1].done(loop, P2L.resolve(p))
    p.update(slide_mm_s=0.0, points=Points.TWO)
    loop = play(P2L, p)
    assert steps[2].done(loop, P2L.resolve(p))
    p["spin_deg_s"] = 30.0
    loop = play(P2L, p, until(steps[3]))
    assert steps[3].done(loop, P2L.resolve(p))
    p.update(spin_deg_s=0.0, push_mm_s=10.0)
    loop = play(P2L, p, until(steps[4]))
    assert steps[4].done(loop, P2L.resolve(p))
    assert loop.last("d1_mm") == pytest.approx(6.25, rel=0.05)  # "near 6 mm"
    p.update(push_mm_s=0.0, camera_error_mm=20.0)
    loop = play(P2L, p)
    assert loop.converged and loop.last("true_mm") > 5.0
    assert not steps[5].done(loop, P2L.resolve(p))
    p["endpoint"] = "ECL"
    loop = play(P2L, p)
    assert steps[5].done(loop, P2L.resolve(p))


def test_the_readout_shows_the_rank_of_the_constraint() -> None:
    for points, rank in zip(Points, (2, 4), strict=True):
        loop = P2L.build(P2L.resolve({"points": points}))
        loop.step()
        assert f"rank {rank}" in loop.view().readout
        names = {a.name for a in loop.view().arrows}
        assert {"free: slide along the line", "free: turn about the line"} <= names


def test_before_play_no_nan_is_shown() -> None:
    for lesson in (P2P, get_lesson("4a-point-to-line")):
        view = lesson.build(lesson.defaults()).view()
        assert "nan" not in view.metric and "nan" not in view.readout, lesson.id


def test_both_runs_are_the_pipeline_of_the_station_stages() -> None:
    """Each lesson's loop is the one pipeline composed of the station's stages, and records
    into one Trace: the common columns, the task's, and the tool's true path."""
    for lesson, extra in ((P2P, ["omega_deg_s"]), (P2L, ["d1_mm", "angle_deg", "d_true_mm"])):
        loop = lesson.start(lesson.defaults())
        assert isinstance(loop, Pipeline)
        assert isinstance(loop.sense, stages.StationCamera)
        assert isinstance(loop.extract, stages.ExactPoints)
        assert isinstance(loop.estimate, stages.CalibratedBelief)
        assert isinstance(loop.law, stages.StationLaw)
        assert isinstance(loop.act, stages.BelievedFrameHold)
        start = loop.scene.tool_world().copy()
        for _ in range(5):
            assert loop.step()
        trace = loop.trace()
        assert (trace.kind, trace.meta["lesson"], len(trace)) == ("scene", lesson.id, 5)
        assert list(trace.columns) == [*stages.StationLaw.COMMON, *extra, "tool_m"]
        np.testing.assert_array_equal(trace.tool_m[0], start)
        assert np.linalg.norm(trace.tool_m[-1] - start) > 1e-3  # it moved


def test_the_tool_path_is_what_the_true_error_measures() -> None:
    loop = P2P.start(P2P.resolve({"camera_error_mm": 20.0}))
    trace = loop.run()
    true_mm = 1e3 * np.linalg.norm(trace.tool_m - loop.scene.S[0], axis=1)
    np.testing.assert_allclose(true_mm, trace.true_mm, rtol=1e-12)
    assert loop.tool_path().shape == (len(trace), 3)


@pytest.mark.parametrize("delay", [1.0, 0.5])
def test_a_delay_holds_the_screw_back(delay) -> None:
    """The screw passes the pipeline's latency line before the arm holds it: the first
    ``delay`` of the run is at rest, then the error follows the delayed sampled law
    ``E_{n+1} = E_n - kT ((delay) E_{n-1} + (1 - delay) E_n)`` instead of ``(1 - kT) E_n``."""
    k = 2.0
    loop = P2P.start(P2P.resolve({"gain": k}))
    loop.settings.delay_frames = delay
    for _ in range(40):
        assert loop.step()
    e = loop.column("error_mm")
    kT = k * loop.settings.period
    assert e[1] == pytest.approx(e[0] * (1.0 - (1.0 - delay) * kT), rel=1e-4)
    lagged = delay * e[:-2] + (1.0 - delay) * e[1:-1]
    np.testing.assert_allclose(e[2:], e[1:-1] - kT * lagged, rtol=1e-4)
    assert np.max(np.abs(e[2:] / e[1:-1] - (1.0 - kT))) > 1e-3  # not the undelayed law (1e-5)


def test_limited_marks_the_motion_after_its_sample() -> None:
    """A high gain drives a joint to its limit: ``limited`` of a sample is whether the arm's
    motion after it hit one (the pipeline's convention); the last sample is not acted on."""
    p = P2P.resolve({"camera_error_mm": 40.0, "camera_error_deg": 2.0, "link_error_mm": 20.0})
    loop = P2P.start({**p, "gain": 6.0})
    while loop.step():
        assert loop.last("limited") == loop.limited
    limited = loop.trace().limited
    assert limited.dtype == bool and limited.any() and not limited[-1]
    assert loop.converged

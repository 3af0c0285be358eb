"""Lessons 4a-point-to-point and 4a-point-to-line beyond their checks: parameters, live
changes, bad states shown (not raised), and the guided steps followed as a student would."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.endpoint import Endpoint
from app.course.lesson import ParamError, get_lesson
from app.course.runs.point_to_line import Points
from app.course.runs.point_to_point import CameraMount, Screw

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
    with pytest.raises(ParamError, match=r"expected one of one \| two"):
        P2L.resolve(texts={"points": "one point (29)"})


def test_a_live_gain_change_acts_on_the_running_loop() -> None:
    params = P2P.resolve({})
    a, b = P2P.build(params), P2P.build(params)
    a.step()
    b.step()
    P2P.configure(b, {**params, "gain": 3.0})
    a.step()
    b.step()
    ra, rb = a.state["run"], b.state["run"]
    assert rb.rows[-1]["speed_mm_s"] == pytest.approx(2.0 * ra.rows[-1]["speed_mm_s"], rel=1e-3)


def test_a_live_kinematic_error_moves_the_believed_tool_point() -> None:
    params = P2P.resolve({})
    loop = P2P.build(params)
    run = loop.state["run"]
    assert run.kinematic_offset_mm() < 1e-9
    P2P.configure(loop, {**params, "link_error_mm": 10.0, "joint_offset_deg": 0.5})
    assert run.kinematic_offset_mm() > 5.0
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
    loop.state["run"].S = np.array([0.0, 0.8, 0.2])  # behind the hand camera
    assert not loop.step()
    assert "out of the hand camera's view" in loop.stop_reason
    view = loop.view()
    assert view.images[0].image_rgb.shape == (480, 640, 3)
    line = P2L.build(P2L.resolve({}))
    line.state["run"].S[0] = [2.0, -2.0, 1.2]  # behind the fixed camera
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
    assert 15.0 < loop.state["run"].rows[-1]["true_mm"] < 25.0  # "about 20 mm"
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
    assert loop.state["run"].rows[-1]["d1_mm"] == pytest.approx(6.25, rel=0.05)  # "near 6 mm"
    p.update(push_mm_s=0.0, camera_error_mm=20.0)
    loop = play(P2L, p)
    assert loop.converged and loop.state["run"].rows[-1]["true_mm"] > 5.0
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

"""Lesson 5e-stereo-line: each guided step can be done, and the triple-product task is what
(57)-(59) say, in the images and in 3D."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import stereo as sv
from app.sim.stereo_line_loop import Sight, to_line_m
from lessons.s5e2_stereo_line import LESSON
from lessons.s5e2_stereo_line.checks import _goal_points
from lessons.s5e2_stereo_line.scene import TASKS, line_direction, make_rig

TWO, FOUR, SIX = TASKS


def test_the_triple_product_is_the_signed_area_of_the_image_triangle() -> None:
    """(57) = lambda * (twice the signed area of the image triangle S1 S2 P) for image points
    at the same lambda: zero exactly for colinear images, linear in P's distance to the line."""
    rng = np.random.default_rng(1)
    lam = 0.008
    for _ in range(20):
        a, b, p = rng.uniform(-2e-3, 2e-3, (3, 2))
        area2 = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        assert sv.triple_product_error(a, b, p, lam) == pytest.approx(lam * area2, rel=1e-9)
        d = sv.image_line_distance(a, b, p)
        assert d == pytest.approx(abs(area2) / np.linalg.norm(b - a), rel=1e-9)


def test_59_is_the_gradient_of_57_through_the_point_jacobian() -> None:
    """(59) = n^T [J_p; 0]: for any image velocity J_p u, the triple product moves by n . p_dot."""
    rng = np.random.default_rng(2)
    lam, h = 0.008, 1e-9
    a, b, p = rng.uniform(-2e-3, 2e-3, (3, 2))
    J_p = rng.normal(size=(2, 6)) * 1e-3
    u = rng.normal(size=6)
    J = sv.triple_product_jacobian(a, b, J_p, lam)
    fd = (sv.triple_product_error(a, b, p + h * J_p @ u, lam)
          - sv.triple_product_error(a, b, p - h * J_p @ u, lam)) / (2 * h)  # fmt: skip
    assert J.shape == (1, 6)
    assert (J @ u)[0] == pytest.approx(fd, rel=1e-6)


def test_the_planes_angle_is_zero_exactly_at_the_singular_tilt() -> None:
    rig = make_rig()
    C1, C2 = rig[0].centre_world, rig[1].centre_world
    angles = []
    for tilt in (0.0, 1.0, 10.0, 35.0):
        _, S = _goal_points(rig, tilt)
        angles.append(sv.plane_angle(C1, C2, S[0], S[1]))
    assert angles[0] < 1e-12
    assert all(a < b for a, b in zip(angles[:-1], angles[1:], strict=True))


def test_at_the_singular_tilt_l_is_the_other_cameras_epipolar_line() -> None:
    """Step 5's picture: in each image, L's image is the epipolar line of P1's other image."""
    rig = make_rig()
    P, S = _goal_points(rig, 0.0)
    sight = Sight.measured(rig, P, S)
    for i in range(2):
        epi = rig.fundamental(1 - i, i) @ np.append(sight.px_tool[1 - i][0], 1.0)
        st = sight.px_station[i]
        line = np.cross(np.append(st[0], 1.0), np.append(st[1], 1.0))
        cos = abs(epi @ line) / np.linalg.norm(epi) / np.linalg.norm(line)
        assert cos == pytest.approx(1.0, abs=1e-12)
    _, S35 = _goal_points(rig, 35.0)
    assert np.degrees(np.arccos(abs(line_direction(rig, 35.0) @ line_direction(rig, 0.0)))) == (
        pytest.approx(35.0)
    )
    assert not np.allclose(S35, S)


def _noisy_rms_mm(noise_px: float, tilt_deg: float) -> float:
    loop = LESSON.build(
        LESSON.resolve({"noise_px": noise_px, "seed": 3, "line_tilt_deg": tilt_deg})
    )
    for _ in range(250):
        assert loop.step(), loop.stop_reason  # noise never stops the run: no blow-up
    assert not loop.converged
    tail = np.array(loop.recorder.rows["P1_to_line_mm"][-150:])
    return float(np.sqrt(np.mean(tail**2)))


def test_pixel_noise_moves_p1_off_l_in_proportion_and_less_when_the_planes_open() -> None:
    """L is where the two cameras' planes meet: the closer their angle, the more a pixel of
    noise moves the meeting line. P1's RMS distance from L is linear in the noise, and
    falls as L tilts away from the singular configuration (planes at 12 deg, then 18)."""
    low, high = _noisy_rms_mm(0.25, 35.0), _noisy_rms_mm(0.5, 35.0)
    assert 1.6 < high / low < 2.4
    assert _noisy_rms_mm(0.5, 60.0) < 0.85 * high


@pytest.mark.parametrize(
    "extreme",
    [
        {"line_tilt_deg": 60.0, "task": SIX},
        {"gain": 5.0, "task": SIX},
        {
            "focal_error_pct": -20.0,
            "principal_point_error_px": 30.0,
            "camera_rotation_error_deg": 5.0,
            "camera_position_error_mm": 50.0,
            "task": SIX,
        },
    ],  # fmt: skip
)
def test_the_sliders_extremes_still_servo_onto_the_lines(extreme) -> None:
    trace = LESSON.build(LESSON.resolve(extreme)).run()
    assert trace.stop_reason == "converged"
    assert max(trace.columns[f"P{i}_to_line_mm"][-1] for i in (1, 2, 3)) < 0.01


def test_a_point_outside_an_image_stops_the_run_and_is_shown() -> None:
    loop = LESSON.build(LESSON.defaults())
    loop.cell.fixed_world = loop.S + [0.0, -3.0, 0.0]  # behind the rig: out of both images
    assert not loop.step()
    assert loop.stop_reason == "S1 is behind camera 1: it cannot be seen"
    assert "outside a camera's image" in loop.view().readout
    loop = LESSON.build(LESSON.defaults())
    loop.cell.fixed_world = loop.S + [0.0, 0.0, 0.5]  # above the images
    assert not loop.step()
    assert loop.stop_reason.startswith("S1 left camera 1's image at (")


def test_the_view_shows_the_singular_configuration() -> None:
    loop = LESSON.build(LESSON.resolve({"line_tilt_deg": 0.0}))
    loop.run()
    view = loop.view()
    assert "singular configuration" in view.readout
    assert "**rank 1** of 2" in view.readout
    assert len(view.images) == 2 and {p.name for p in view.plots} >= {
        "3D distance to the line [mm] (log)"
    }
    assert loop.stop_reason == "converged"


def test_a_new_task_is_not_done_by_the_old_tasks_convergence() -> None:
    """Converged on 2-DOF, then task = 6-DOF: the run is no longer converged, step 4 waits for
    play, and the status line reports the worst of the task's points."""
    params = LESSON.defaults()
    loop = LESSON.build(params)
    loop.run()
    assert loop.converged
    six = LESSON.resolve({**params, "task": SIX})
    LESSON.configure(loop, six)
    assert not loop.converged and not LESSON.steps[3].done(loop, six)
    assert "worst of P1, P2, P3" in loop.view().metric
    loop.run()
    assert loop.converged and LESSON.steps[3].done(loop, six)


def test_each_sample_records_the_state_its_command_led_to() -> None:
    """The record's columns of the outcome are those of the tool after the sample's move."""
    loop = LESSON.build(LESSON.resolve({"task": SIX}))
    for _ in range(5):
        assert loop.step()
        P, rows = loop.tool_world(), loop.recorder.rows
        np.testing.assert_array_equal(rows["P1_world"][-1], P[0])
        for i in range(3):
            assert rows[f"P{i + 1}_to_line_mm"][-1] == 1e3 * to_line_m(loop.S, P, i)
    assert loop.recorder.rows["rows"][-1] == 6


def test_a_noisy_run_is_a_pure_function_of_its_seed() -> None:
    def trace(seed):
        loop = LESSON.build(LESSON.resolve({"noise_px": 0.5, "seed": seed}))
        for _ in range(40):
            loop.step()
        return loop.trace()

    a, b, c = trace(3), trace(3), trace(4)
    for name in a.columns:
        np.testing.assert_array_equal(a.columns[name], b.columns[name], err_msg=name)
    assert not np.array_equal(a.P1_world, c.P1_world)

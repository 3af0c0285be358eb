"""Lesson 4b-pose-based beyond its checks: parameters, live changes, the view, guided steps."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.course.lesson import ParamError, get_lesson
from app.course.runs.pbvs import STARTS
from app.robot.devices import T_EE_CAM_DEFAULT
from app.sim.pose_loop import STALL_PROGRESS, STALL_SAMPLES

LESSON = get_lesson("4b-pose-based")


def test_default_stationing_pose_puts_the_camera_at_5ds_goal() -> None:
    """t_x_e* = (e_x_c o c*_x_t)^-1 with 5d's goal c*_x_t = 0,0,0.75,0,0,0."""
    star = geo.parse_pose(LESSON.defaults()["stationing"])
    goal_5d = geo.parse_pose(get_lesson("5d-resolved-rate").defaults()["goal"])
    np.testing.assert_allclose(geo.inverse(T_EE_CAM_DEFAULT @ goal_5d), star, atol=1e-12)
    assert STARTS["image path curves"] == get_lesson("5d-resolved-rate").defaults()["start"]


@pytest.mark.parametrize("robot", ["panda", "ideal"])
def test_target_sits_at_start_from_the_home_camera(robot) -> None:
    loop = LESSON.build(LESSON.resolve({"robot": robot}))
    T_cam_target = geo.inverse(loop.scene.T_world_cam()) @ loop.scene.T_world_target
    np.testing.assert_allclose(T_cam_target, geo.parse_pose(STARTS["image path curves"]),
                               atol=1e-12)  # fmt: skip


def test_live_gains_act_on_the_running_loop() -> None:
    params = LESSON.resolve({"robot": "ideal"})
    loop = LESSON.build(params)
    loop.step()
    LESSON.configure(loop, {**params, "k2": 2.0, "k1": 0.5})
    loop.step()
    twin = LESSON.build(params)
    twin.step()
    twin.step()
    fast = loop.recorder.latest("velocity_ee")[-1]
    slow = twin.recorder.latest("velocity_ee")[-1]
    np.testing.assert_allclose(fast[:3], 2.0 * slow[:3], rtol=1e-9)
    np.testing.assert_allclose(fast[3:], 0.5 * slow[3:], rtol=1e-9)


def test_eol_residual_grows_with_focal_error_and_ecl_keeps_less_of_it() -> None:
    """Intrinsics are not cancelled by ECL (the step 'What ECL does not remove')."""
    eol = [LESSON.run(robot="ideal", focal_error=e).metrics() for e in (0.05, 0.1)]
    assert all(m["converged"] for m in eol)
    assert eol[0]["final_position_error_mm"] < eol[1]["final_position_error_mm"]
    fixed = LESSON.run(robot="ideal", setup="fixed EOL", focal_error=0.1).metrics()
    ecl = LESSON.run(robot="ideal", setup="fixed ECL", focal_error=0.1).metrics()
    assert ecl["final_position_error_mm"] > 5.0  # not zero ...
    assert ecl["final_position_error_mm"] < 0.5 * fixed["final_position_error_mm"]  # ... less


def test_pixel_noise_shakes_ippe_square_more_than_iterative() -> None:
    """IPPE_SQUARE picks the better of two poses afresh at each sample (they swap near a
    fronto-parallel view); Levenberg-Marquardt from the previous estimate does not."""
    spread = {}
    for pnp in ("IPPE_SQUARE", "ITERATIVE"):
        trace = LESSON.run(robot="ideal", noise_px=0.5, pnp=pnp, max_steps=300)
        spread[pnp] = float(np.std(trace.error_true[-100:, :3], axis=0).max())
    assert spread["IPPE_SQUARE"] > 2.0 * spread["ITERATIVE"] > 0


def test_views_show_the_ghost_the_goal_and_the_marker() -> None:
    loop = LESSON.build(LESSON.resolve({"hand_eye_error_deg": 2.0}))
    view = loop.view()  # before the first sample
    assert view.images[0].image_rgb.shape == (480, 640, 3)
    for _ in range(3):
        loop.step()
    view = loop.view()
    names = {f.name for f in view.frames} | {c.name for c in view.cameras}
    assert {"estimated target", "stationing pose", "believed stationing pose", "camera at e*",
            "believed camera"} <= names  # fmt: skip
    assert "estimated target outline" in {line.name for line in view.lines}
    assert "‖t‖" in view.metric and "(32)" in view.readout
    fixed = LESSON.build(LESSON.resolve({"setup": "fixed ECL", "robot": "ideal"}))
    fixed.step()
    view = fixed.view()
    assert "hand marker" in {p.name for p in view.planes}
    assert view.arm_q is None and len(fixed.desired_px) == 8


def test_bad_values_are_refused_with_clear_messages() -> None:
    with pytest.raises(ParamError, match="0 to 10 1/s"):
        LESSON.resolve(texts={"k1": "11"})
    with pytest.raises(ParamError, match="one of image path curves"):
        LESSON.resolve({"start": "somewhere"})
    with pytest.raises(ParamError, match="does not see the whole target"):
        LESSON.build(LESSON.resolve({"stationing": "0,0.06,0.5,0,0,-90"}))  # behind the target
    loop = LESSON.build(LESSON.resolve({"start": "custom", "custom_start": "0,0,-1,0,0,0"}))
    assert not loop.step() and "behind the camera" in loop.stop_reason  # shown, not raised
    assert loop.view().images[0].image_rgb.shape == (480, 640, 3)


def test_the_csv_of_a_run_without_samples_can_be_downloaded() -> None:
    """The browser's Download before the first step (it used to fail on empty extra columns)."""
    loop = LESSON.build(LESSON.defaults())
    header = [line for line in loop.csv().splitlines() if not line.startswith("#")][0]
    assert header.startswith("t,") and "T_world_ee_33" in header and "velocity_ee_wz" in header


def test_a_stalled_run_stops_and_says_why() -> None:
    """Issue 12: fixed EOL at a 10 % focal error ran to max_steps with no reason while its
    estimated error stood still. The biased goal takes the Panda near a singular posture; once
    the arm has been held for STALL_SAMPLES samples while the error fell by less than
    STALL_PROGRESS, the run stops and names the stall, what holds the arm and the bias."""
    loop = LESSON.build(LESSON.resolve({"setup": "fixed EOL", "focal_error": 0.1}))
    loop.run()
    reason = loop.stop_reason
    assert reason.startswith("stalled: for 25 samples the estimated error stayed at"), reason
    assert "near a singular posture" in reason and "is 190 mm from e*" in reason
    assert "the believed camera biases the pose estimate" in reason and "IV-B" in reason
    assert loop.k < 300, "stopped on the rule, not at max_steps (1500)"
    rows = loop.recorder.rows
    assert all(rows["limited"][-STALL_SAMPLES:])
    est = np.linalg.norm(np.asarray(rows["error_estimated"][-STALL_SAMPLES:])[:, :3], axis=1)
    assert est[-1] >= (1 - STALL_PROGRESS) * est[0] and 1e3 * est[-1] > 10.0
    assert "the goal the law drives to, ê\\*, is 189.8 mm from e\\*" in loop.view().readout


def test_the_stall_rule_leaves_runs_that_progress_alone() -> None:
    """A run that converges, one whose arm is free (ideal robot, the same biased goal) and a
    noisy one that cannot meet its tolerance never stall."""
    free_arm = {"setup": "fixed EOL", "focal_error": 0.1, "robot": "ideal"}
    noisy = {"noise_px": 0.5, "max_steps": 300}
    for over, end in (({}, "converged"), (free_arm, "converged"), (noisy, "max_steps (300)")):
        loop = LESSON.build(LESSON.resolve(over))
        loop.run()
        assert loop.stop_reason.startswith(end), (over, loop.stop_reason)

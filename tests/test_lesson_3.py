"""Lesson 3-architectures beyond its checks: the architectures' pieces, parameters, live
changes, the diagrams, and the guided steps followed as a student would."""

from __future__ import annotations

import cv2
import numpy as np
import pinocchio as pin
import pytest

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.course.lesson import ParamError
from app.course.runs import architectures as runs
from app.course.runs.architectures import Task
from app.course.views import architectures as views
from app.course.views.architectures import Diagram
from app.robot.joint_servo import panda_joint_plant
from app.sim.architectures import (
    ArchitectureRun,
    DynamicPanda,
    PointTask,
    RunSettings,
    Structure,
    architecture_metrics,
    resolve_min_norm,
)
from app.sim.stages.joint_dynamics import JointArm
from app.sim.trace import load
from lessons.s3_architectures import LESSON
from lessons.s3_architectures.loop import run_headless
from tools import diagrams


def test_the_tool_point_is_the_panda_tcp() -> None:
    arm = DynamicPanda()
    np.testing.assert_allclose(arm.P_ee, [0.0, 0.0, 0.1034], atol=1e-12)
    np.testing.assert_allclose(arm.P_world(), arm.data.oMf[arm.tool_id].translation, atol=1e-12)
    q = arm.q + 0.1
    arm.set_q(q)
    np.testing.assert_array_equal(arm.q, q)
    pin.framesForwardKinematics(arm.model, arm.data, q)
    np.testing.assert_allclose(arm.P_world(), arm.data.oMf[arm.tool_id].translation, atol=1e-12)


def test_min_norm_resolution_realises_the_screw() -> None:
    arm = DynamicPanda()
    T_ee_frame = geo.make_pose(arm.T_world_ee()[:3, :3].T, arm.P_ee)
    screw = np.array([0.02, -0.01, 0.03, 0.1, -0.05, 0.02])
    dq = resolve_min_norm(arm, screw, T_ee_frame)
    J_ee = pin.computeFrameJacobian(arm.model, arm.data, arm.q, arm.ee_id, pin.LOCAL)
    J = geo.adjoint(geo.inverse(T_ee_frame)) @ J_ee
    np.testing.assert_allclose(J @ dq, screw, atol=1e-6)  # damping 1e-3: a tiny bias
    # Minimum norm: no component in the null space of J.
    null = np.linalg.svd(J)[2][-1]
    assert abs(null @ dq) < 1e-9
    # The world-aligned frame at P: a pure translation moves P, in world axes, that fast.
    dt = 1e-6
    p0 = arm.P_world()
    v = resolve_min_norm(arm, np.r_[0.01, 0.02, -0.03, 0, 0, 0], T_ee_frame)
    arm.set_q(arm.q + v * dt)
    np.testing.assert_allclose((arm.P_world() - p0) / dt, [0.01, 0.02, -0.03], atol=1e-6)


def test_look_at_points_the_optical_axis() -> None:
    T = geo.look_at((1.0, -0.5, 1.0), (0.5, 0.0, 0.7))
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)
    z = np.array([0.5, 0.0, 0.7]) - [1.0, -0.5, 1.0]
    np.testing.assert_allclose(R[:, 2], z / np.linalg.norm(z), atol=1e-15)
    assert abs(R[2, 0]) < 1e-15 and R[2, 1] < 0  # x level, y (image down) toward world down


def test_image_rate_estimate_is_the_camera_velocity() -> None:
    """J^+ (f_k - f_k-1) / T recovers the camera screw that moved the image (to O(T))."""
    run = LESSON.build(LESSON.resolve({"task": "ibvs"}))
    task, arm = run.task, run.arm
    before = run.measure_now()
    dq = np.array([0.05, -0.03, 0.02, 0.04, -0.02, 0.03, 0.01])  # [rad/s]
    J_ee = pin.computeFrameJacobian(arm.model, arm.data, arm.q, arm.ee_id, pin.LOCAL)
    v_true = geo.adjoint(geo.inverse(arm.T_ee_cam)) @ J_ee @ dq  # the camera's own screw
    dt = 1e-5
    arm.set_q(arm.q + dq * dt)
    after = run.measure_now()
    v_hat = task.rate_screw(after, before, dt)
    np.testing.assert_allclose(v_hat, v_true, atol=1e-5 * np.abs(v_true).max() + 1e-9)


def test_ecl_sees_the_true_distance_and_eol_the_calibrated_one() -> None:
    arm = DynamicPanda()
    world = JointArm(arm, panda_joint_plant(arm.model, arm.q), 1e-3)
    T = geo.look_at(runs.FIXED_CAMERA_EYE, runs.FIXED_CAMERA_LOOK_AT)
    wrong = geo.make_pose(geo.rotation_xyz(0.01, -0.02, 0.015), [0.01, 0.02, -0.005]) @ T
    cam = Camera(Intrinsics())

    def measured(endpoint: str):
        task = PointTask(runs.S_WORLD, cam, T, wrong, endpoint)
        return task.estimate(task.sense(world), {})

    ecl, eol = measured("ECL"), measured("EOL")
    true = 1e3 * np.linalg.norm(arm.P_world() - runs.S_WORLD)
    assert ecl.norm == pytest.approx(true, rel=1e-12) and ecl.true_error_mm == pytest.approx(true)
    S_hat = wrong @ geo.inverse(T) @ np.r_[runs.S_WORLD, 1.0]
    assert eol.norm == pytest.approx(1e3 * np.linalg.norm(arm.P_world() - S_hat[:3]), rel=1e-12)


def test_run_settings_refuse_nonsense() -> None:
    run = LESSON.build(LESSON.defaults())
    with pytest.raises(ValueError, match="hybrid"):
        run.structure = "hybrid"
    assert run.structure is Structure.LOOK_AND_MOVE
    with pytest.raises(ValueError, match="camera period"):
        RunSettings(period=0.4e-3, joint_period=1e-3)
    with pytest.raises(ValueError, match="camera period"):
        run.settings.camera_steps = 0
    run.settings.camera_steps = 33
    assert run.settings.period == 33 * run.settings.joint_period


def test_parameters_and_their_effects() -> None:
    names = {p.name for p in LESSON.params}
    assert {"task", "structure", "endpoint", "gain", "camera_rate_hz", "hand_eye_error_mm",
            "hand_eye_error_deg", "joint_bandwidth_hz", "joint_damping"} <= names  # fmt: skip
    assert not LESSON.param("structure").live and LESSON.param("gain").live
    assert LESSON.param("camera_rate_hz").live and LESSON.param("hand_eye_error_mm").live
    with pytest.raises(ParamError, match="2 to 500 Hz"):
        LESSON.resolve(texts={"camera_rate_hz": "1000"})
    with pytest.raises(ParamError, match="friction"):  # joint 7's friction damps more
        LESSON.build(LESSON.resolve({"joint_bandwidth_hz": 0.5, "joint_damping": 0.05}))


def test_camera_rate_is_a_whole_number_of_joint_periods_and_live() -> None:
    params = LESSON.resolve({"camera_rate_hz": 30.0})
    loop = LESSON.build(params)
    assert loop.settings.camera_steps == 33 and loop.settings.period == pytest.approx(0.033)
    loop.step()
    LESSON.configure(loop, {**params, "camera_rate_hz": 100.0})
    loop.step()
    assert loop.t == pytest.approx(0.033 + 0.010)
    assert "100.0 Hz" in loop.view().readout


def test_live_hand_eye_error_reaches_the_point_task() -> None:
    params = LESSON.resolve({"task": "point"})
    loop = LESSON.build(params)
    task = loop.task
    assert task.eol_offset_mm < 1e-9
    LESSON.configure(loop, {**params, "hand_eye_error_mm": 20.0})
    assert task.eol_offset_mm == pytest.approx(20.0, rel=1e-12)  # pure translation
    assert loop.metrics()["eol_offset_mm"] == task.eol_offset_mm  # at once, before a sample


def test_direct_and_look_and_move_start_with_the_same_torque() -> None:
    """Same gains: at rest, the direct law's first torque is Kd times the first joint
    velocity the joint servo is asked for (posture pull aside: the arm starts at home)."""
    lam = LESSON.build(LESSON.resolve({"task": "point"}))
    direct = LESSON.build(LESSON.resolve({"task": "point", "structure": "direct"}))
    lam.step()
    direct.step()
    tau_lam = lam.joint_history().tau[0]
    tau_dir = direct.joint_history().tau[0]
    np.testing.assert_allclose(tau_dir, tau_lam, rtol=1e-5, atol=1e-6)


def test_a_diverging_run_is_shown_not_raised() -> None:
    loop = run_headless(task="ibvs", structure="direct", gain=5.0)
    assert loop.stopped and not loop.converged
    view = loop.view()
    assert view.images[1].image_rgb.shape == (480, 640, 3)
    assert "direct" in view.readout and loop.csv().count("\n") > 2
    assert not loop.step()  # a stopped run takes no more steps


def test_every_view_is_consistent() -> None:
    for task in ("ibvs", "point", "joint-step"):
        loop = LESSON.build(LESSON.resolve({"task": task}))
        for _ in range(3):
            loop.step()
        view = loop.view()
        assert [p.name for p in view.images] == ["structure", "camera"]
        for plot in view.plots:
            assert all(len(values) == len(plot.x) for _, values in plot.series), plot.name
        assert view.arm_q is not None and view.metric


def test_diagram_follows_the_two_questions() -> None:
    expect = {
        (Task.IBVS, Structure.LOOK_AND_MOVE): Diagram.FIG4,
        (Task.IBVS, Structure.DIRECT): Diagram.FIG6,
        (Task.POINT, Structure.LOOK_AND_MOVE): Diagram.FIG3,
        (Task.POINT, Structure.DIRECT): Diagram.FIG5,
    }
    for (task, structure), fig in expect.items():
        params = LESSON.resolve({"task": task, "structure": structure})
        assert views.current_diagram(params) is fig
    assert views.current_diagram(LESSON.resolve({"diagram": "fig5"})) is Diagram.FIG5
    assert views.current_diagram(LESSON.resolve({"task": "joint-step"})) is Diagram.JOINT_LOOP


def test_choices_are_enums_with_the_keys_the_cli_takes() -> None:
    keys = {
        "task": ("ibvs", "point", "joint-step"),
        "structure": ("look-and-move", "direct"),
        "endpoint": ("EOL", "ECL"),
        "diagram": ("current", "fig3", "fig4", "fig5", "fig6", "joint-loop"),
    }
    for name, values in keys.items():
        param = LESSON.param(name)
        assert param.choice_type is not None and param.choice_values == values, name
    params = LESSON.resolve(texts={"task": "point", "structure": "direct", "endpoint": "ECL"})
    assert params["task"] is Task.POINT and params["structure"] is Structure.DIRECT


def test_committed_diagrams_are_what_the_script_draws(tmp_path) -> None:
    written = diagrams.draw_all(tmp_path)
    assert {p.name for p in written} == set(views.DIAGRAM_FILES.values())
    for key, name in views.DIAGRAM_FILES.items():
        committed = cv2.imread(str(views.ASSETS / name))
        fresh = cv2.imread(str(tmp_path / name))
        assert committed is not None, f"assets/{name} is missing: run python -m tools.diagrams"
        np.testing.assert_array_equal(committed, fresh, err_msg=name)
        rgb = views.diagram_rgb(key)
        np.testing.assert_array_equal(rgb, committed[:, :, ::-1])


def test_headless_run_metrics() -> None:
    loop = LESSON.build(LESSON.resolve({"task": "point", "hand_eye_error_mm": 10.0}))
    loop.run()
    m = loop.metrics()
    assert m["converged"] and m["error_unit"] == "mm"
    assert abs(m["final_true_error_mm"] - m["eol_offset_mm"]) <= m["final_error"]


def test_a_run_is_deterministic() -> None:
    a = run_headless(task="ibvs", max_time_s=1.0)
    b = run_headless(task="ibvs", max_time_s=1.0)
    assert a.csv() == b.csv()
    assert isinstance(a, ArchitectureRun)
    plant = panda_joint_plant(a.arm.model, a.arm.home)
    np.testing.assert_array_equal(plant.inertia, a.plant.inertia)


def test_the_record_is_one_trace_and_its_metrics_come_back_from_a_file(tmp_path) -> None:
    """One camera sample per row (t, the errors, q, the applied command, the features, the
    tool and camera paths); the metrics of the trace read back equal the run's."""
    for over in ({"task": "point", "hand_eye_error_mm": 10.0},
                 {"task": "ibvs", "structure": "direct"}):  # fmt: skip
        loop = run_headless(**over)
        trace = loop.trace()
        assert trace.kind == "architecture" and len(trace) == loop.k
        assert trace.q.shape == trace.command.shape == (len(trace), 7)
        np.testing.assert_array_equal(trace.q[0], loop.arm.home)
        np.testing.assert_array_equal(np.diff(trace.t) > 0, True)
        for suffix in (".npz", ".csv"):
            back = load(trace.save(tmp_path / f"run{suffix}"))
            assert architecture_metrics(back) == loop.metrics(), suffix


def test_the_command_column_is_what_the_act_stage_applied() -> None:
    """Look-and-move records the joint servo's reference dq_ref (its first joint-rate
    torque is Kd dq_ref from rest); direct the torques it held; a stopping sample 0."""
    lam = LESSON.build(LESSON.resolve({"task": "point"}))
    direct = LESSON.build(LESSON.resolve({"task": "point", "structure": "direct"}))
    for loop in (lam, direct):
        loop.step()
        loop.step()
    kd = lam.gains.kd
    np.testing.assert_allclose(lam.joint_history().tau[0], kd * lam.rows["command"][0])
    held = direct.joint_history().tau
    np.testing.assert_array_equal(held[direct.settings.camera_steps], direct.rows["command"][1])
    assert lam.rows["direct"] == [0.0, 0.0] and direct.rows["direct"] == [1.0, 1.0]
    done = run_headless(task="point")
    assert done.converged and not np.any(done.rows["command"][-1])


def test_the_structure_swaps_between_two_samples_and_the_state_stays() -> None:
    """Direct after look-and-move differentiates the last look-and-move sample (v_hat is not
    0 at its first sample); look-and-move after direct starts its servo where the arm is."""
    run = LESSON.build(LESSON.resolve({"task": "ibvs", "camera_rate_hz": 100.0}))
    for _ in range(10):
        run.step()
    previous = run.task_law.previous
    run.structure = Structure.DIRECT
    assert run.task_law.previous is previous  # kept
    s, task = run.settings, run.task
    now = run.measure_now()
    v_hat = task.rate_screw(now, previous, s.period)
    assert np.linalg.norm(v_hat) > 1e-3
    tau = (
        s.direct_gain_scale
        * run.gains.kd
        * resolve_min_norm(run.arm, task.screw(now, s.gain) - v_hat, task.frame(run.arm))
    )
    t = run.t
    run.step()
    limit = run.plant.torque_limit
    np.testing.assert_allclose(run.rows["command"][-1], np.clip(tau, -limit, limit), rtol=1e-12)
    assert run.rows["t"][-1] == t and run.rows["direct"][-2:] == [0.0, 1.0]
    run.structure = Structure.LOOK_AND_MOVE
    np.testing.assert_array_equal(run.world.q_ref, run.sim.q)
    assert run.step() and run.rows["direct"][-1] == 0.0
    assert run.run().kind == "architecture" and run.converged


def test_the_latency_line_delays_the_command_by_whole_samples() -> None:
    """delay_frames = 1: the arm, at rest at home, holds still for the first period; then it
    does what the undelayed run did in its first (the command of sample 0, at the same q)."""
    now = LESSON.build(LESSON.defaults())
    late = LESSON.build(LESSON.defaults())
    late.settings.delay_frames = 1.0
    for _ in range(3):
        now.step()
        late.step()
    q_now, q_late = np.array(now.rows["q"]), np.array(late.rows["q"])
    np.testing.assert_array_equal(q_late[1], q_late[0])
    np.testing.assert_array_equal(late.rows["command"][0], np.zeros(7))
    np.testing.assert_array_equal(late.rows["command"][1], now.rows["command"][0])
    np.testing.assert_array_equal(q_late[2], q_now[1])
    assert late.rows["error"][2] == now.rows["error"][1] > now.rows["error"][2]
    assert late.run().stop_reason == "converged"

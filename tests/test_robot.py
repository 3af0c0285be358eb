"""The motion devices: the Panda's resolved-rate joint loop and the ideal Cartesian device."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.core import geometry as geo
from app.robot.devices import (
    T_EE_CAM_DEFAULT,
    ActReport,
    IdealDevice,
    PandaArm,
    panda_home_T_world_ee,
)

V_SMALL = np.array([0.01, -0.02, 0.015, 0.05, -0.03, 0.04])  # [m/s, rad/s]
Q_OFF_HOME = np.array([0.1, -0.9, 0.2, -2.2, -0.2, 3.2, 1.1])


@pytest.fixture(scope="module")
def home_arm() -> PandaArm:
    """A Panda at home; tests that only read from it share it (loads the model once)."""
    return PandaArm()


def camera_jacobian_fd(q, h=1e-6, **kwargs) -> np.ndarray:
    """The camera's body Jacobian (6,7) by central differences of ``T_world_cam`` over q.

    Column j: log(T(q)^-1 T(q + h e_j)) - log(T(q)^-1 T(q - h e_j)), over 2h.
    """
    T0_inv = geo.inverse(PandaArm(q=q, **kwargs).T_world_cam())
    J = np.empty((6, len(q)))
    for j in range(len(q)):
        e = np.zeros(len(q))
        e[j] = h
        plus = geo.log_pose(T0_inv @ PandaArm(q=q + e, **kwargs).T_world_cam())
        minus = geo.log_pose(T0_inv @ PandaArm(q=q - e, **kwargs).T_world_cam())
        J[:, j] = (plus - minus) / (2 * h)
    return J


def pose_gap(T_a, T_b) -> tuple[float, float]:
    """Translation [m] and rotation [rad] between two poses."""
    D = geo.inverse(T_a) @ T_b
    return float(np.linalg.norm(D[:3, 3])), geo.rotation_angle(D[:3, :3])


def test_panda_has_seven_joints(home_arm):
    assert home_arm.model.nq == 7 and home_arm.model.nv == 7
    assert home_arm.q.shape == (7,)
    assert home_arm.lower.shape == home_arm.upper.shape == home_arm.velocity_limit.shape == (7,)
    assert np.all(home_arm.lower < home_arm.upper) and np.all(home_arm.velocity_limit > 0)
    with pytest.raises(ValueError, match="7 joints"):
        PandaArm(q=np.zeros(9))


@pytest.mark.parametrize("q", [None, Q_OFF_HOME])
def test_camera_pose_is_hand_pose_times_mount(q):
    arm = PandaArm(q=q)
    assert_allclose(arm.T_world_cam(), arm.T_world_ee() @ T_EE_CAM_DEFAULT, atol=1e-14)
    mount = geo.make_pose(geo.rotation_xyz(0.1, -0.2, 0.3), [0.01, 0.02, 0.05])
    other = PandaArm(q=q, T_ee_cam=mount)
    assert_allclose(other.T_world_ee(), arm.T_world_ee(), atol=0)
    assert_allclose(other.T_world_cam(), other.T_world_ee() @ mount, atol=1e-14)


def test_home_posture_looks_ahead(home_arm):
    # the documented home: the camera at about (0.35, 0, 0.85) m, optical axis along world +x
    T = home_arm.T_world_cam()
    assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-6)
    assert_allclose(T[:3, 0], [0.0, -1.0, 0.0], atol=1e-6)
    assert_allclose(T[:3, 3], [0.35, 0.0, 0.85], atol=0.05)
    assert_allclose(panda_home_T_world_ee(), home_arm.T_world_ee(), atol=0)


@pytest.mark.parametrize("q", [None, Q_OFF_HOME])
def test_joint_velocities_realise_the_camera_screw(q):
    arm = PandaArm(q=q)
    J = camera_jacobian_fd(arm.q)
    dq, report = arm.joint_velocities(V_SMALL, T_EE_CAM_DEFAULT)
    assert not report.velocity_limited
    # damped least squares (d = 1e-3) is off by ~ d^2 / sigma^2 |v|: a few 1e-7 here
    assert_allclose(J @ dq, V_SMALL, rtol=0, atol=1e-6)
    assert report.manipulability == pytest.approx(np.linalg.svd(J)[1][-1], rel=1e-6)
    # without damping the resolution is exact up to the finite difference
    exact = PandaArm(q=q, damping=0.0)
    dq0, _ = exact.joint_velocities(V_SMALL, T_EE_CAM_DEFAULT)
    assert_allclose(J @ dq0, V_SMALL, rtol=0, atol=1e-8)


def test_joint_velocities_in_another_frame(home_arm):
    """A screw in the hand frame (T_ee_frame = I) is the camera screw Ad(T_cam_ee) v."""
    J_cam = camera_jacobian_fd(home_arm.q)
    dq, _ = home_arm.joint_velocities(V_SMALL, np.eye(4))
    v_cam = geo.adjoint(geo.inverse(T_EE_CAM_DEFAULT)) @ V_SMALL
    assert_allclose(J_cam @ dq, v_cam, atol=1e-6)


def test_posture_pull_stays_in_the_null_space():
    arm = PandaArm(q=Q_OFF_HOME)  # away from home, the posture pull is active
    still = PandaArm(q=Q_OFF_HOME, posture_gain=0.0)
    dq, _ = arm.joint_velocities(V_SMALL, T_EE_CAM_DEFAULT)
    dq_still, _ = still.joint_velocities(V_SMALL, T_EE_CAM_DEFAULT)
    assert np.linalg.norm(dq - dq_still) > 1e-2  # the pull is there...
    J = camera_jacobian_fd(arm.q)
    assert_allclose(J @ (dq - dq_still), 0.0, atol=1e-8)  # ...and invisible to the camera


@pytest.mark.parametrize("q", [None, Q_OFF_HOME])
def test_velocity_limits_scale_uniformly(q):
    big = 200.0 * V_SMALL
    arm = PandaArm(q=q)
    free = PandaArm(q=q)
    free.velocity_limit = np.full(7, 1e9)  # the same arm without limits
    dq_free, rep_free = free.joint_velocities(big, T_EE_CAM_DEFAULT)
    dq, report = arm.joint_velocities(big, T_EE_CAM_DEFAULT)
    ratio = np.max(np.abs(dq_free) / arm.velocity_limit)
    assert ratio > 1.0 and not rep_free.velocity_limited
    assert report.velocity_limited and report.limited
    assert_allclose(dq, dq_free / ratio, rtol=1e-12)  # one scale for all joints
    assert np.max(np.abs(dq) / arm.velocity_limit) == pytest.approx(1.0, abs=1e-12)
    cos = dq @ dq_free / (np.linalg.norm(dq) * np.linalg.norm(dq_free))
    assert cos == pytest.approx(1.0, abs=1e-12)


def test_velocity_limited_camera_screw_keeps_its_direction(home_arm):
    # at home the posture pull is zero, so the realised screw is the commanded one, scaled
    J = camera_jacobian_fd(home_arm.q)
    dq, report = home_arm.joint_velocities(200.0 * V_SMALL, T_EE_CAM_DEFAULT)
    assert report.velocity_limited
    realised = J @ dq
    scale = realised @ V_SMALL / (V_SMALL @ V_SMALL)
    assert 0 < scale < 200.0
    assert_allclose(realised, scale * V_SMALL, atol=1e-5 * np.linalg.norm(realised))


@pytest.mark.parametrize("joint, side", [(0, "upper"), (3, "lower"), (5, "upper")])
def test_position_limits_clip_and_report_the_joint(joint, side):
    q = PandaArm().q.copy()
    lim = PandaArm().upper if side == "upper" else PandaArm().lower
    sign = 1.0 if side == "upper" else -1.0
    q[joint] = lim[joint] - sign * 1e-4
    arm = PandaArm(q=q, posture_gain=0.0)
    J = camera_jacobian_fd(q, posture_gain=0.0)
    screw = sign * 0.5 * J[:, joint]  # what joint `joint` alone would do at 0.5 rad/s
    dq, _ = arm.joint_velocities(screw, T_EE_CAM_DEFAULT)
    assert sign * dq[joint] > 0.05  # it pushes the joint toward its limit
    report = arm.apply(screw, T_EE_CAM_DEFAULT, 0.04)
    assert report.position_limited == [joint]
    assert report.limited and not report.velocity_limited
    assert arm.q[joint] == lim[joint]  # clipped exactly at the limit
    others = np.delete(np.arange(7), joint)
    assert np.all(arm.q[others] > arm.lower[others]) and np.all(arm.q[others] < arm.upper[others])
    # the pose reported is that of the clipped joints
    assert_allclose(arm.T_world_cam(), PandaArm(q=arm.q).T_world_cam(), atol=1e-14)


def test_act_report_merge():
    a = ActReport(position_limited=[3], manipulability=0.5)
    a.merge(ActReport(velocity_limited=True, position_limited=[1, 3], manipulability=0.2))
    assert a.velocity_limited and a.position_limited == [1, 3] and a.manipulability == 0.2
    assert not ActReport().limited


def test_ideal_device_moves_the_camera_by_exp_screw():
    rng = np.random.default_rng(3)
    T_world_ee = geo.make_pose(geo.rotation_xyz(0.3, -0.5, 1.2), [0.4, -0.1, 0.9])
    for _ in range(5):
        dev = IdealDevice(T_world_ee)
        v = rng.normal(size=6) * 0.3
        before = dev.T_world_cam().copy()
        assert_allclose(before, T_world_ee @ T_EE_CAM_DEFAULT, atol=1e-15)
        report = dev.apply(v, T_EE_CAM_DEFAULT, 0.04)
        assert not report.limited and dev.q.shape == (0,)
        assert_allclose(dev.T_world_cam(), before @ geo.exp_screw(v, 0.04), atol=1e-14)
    # a screw in the hand frame moves the hand by exp_screw
    dev = IdealDevice(T_world_ee)
    dev.apply(V_SMALL, np.eye(4), 0.5)
    assert_allclose(dev.T_world_ee(), T_world_ee @ geo.exp_screw(V_SMALL, 0.5), atol=1e-14)
    # zero duration does not move
    dev.apply(V_SMALL, np.eye(4), 0.0)
    assert_allclose(dev.T_world_ee(), T_world_ee @ geo.exp_screw(V_SMALL, 0.5), atol=0)


def test_ideal_device_with_a_wrong_hand_eye_estimate():
    """The screw acts on the believed frame f: the true camera moves by T_cam_f exp T_f_cam."""
    T_world_ee = geo.make_pose(geo.rotation_xyz(0.1, 0.2, 0.3), [0.3, 0.0, 0.8])
    T_ee_f = T_EE_CAM_DEFAULT @ geo.make_pose(geo.rotation_xyz(0.05, 0.0, -0.05), [0.01, 0, 0])
    dev = IdealDevice(T_world_ee)
    before = dev.T_world_cam().copy()
    dev.apply(V_SMALL, T_ee_f, 1.0)
    T_cam_f = geo.inverse(T_EE_CAM_DEFAULT) @ T_ee_f
    expected = before @ T_cam_f @ geo.exp_screw(V_SMALL, 1.0) @ geo.inverse(T_cam_f)
    assert_allclose(dev.T_world_cam(), expected, atol=1e-14)
    assert pose_gap(dev.T_world_cam(), before @ geo.exp_screw(V_SMALL, 1.0))[0] > 1e-4


@pytest.mark.parametrize("q", [None, Q_OFF_HOME])
def test_panda_apply_matches_the_ideal_device(q):
    arm = PandaArm(q=q)
    ideal = IdealDevice(arm.T_world_ee())
    assert_allclose(arm.T_world_cam(), ideal.T_world_cam(), atol=1e-14)
    report = arm.apply(V_SMALL, T_EE_CAM_DEFAULT, 0.04)
    ideal.apply(V_SMALL, T_EE_CAM_DEFAULT, 0.04)
    assert not report.limited
    dt, dr = pose_gap(ideal.T_world_cam(), arm.T_world_cam())
    assert dt < 1e-4 and dr < 1e-4, (dt, dr)
    moved_t, moved_r = pose_gap(PandaArm(q=q).T_world_cam(), arm.T_world_cam())
    assert moved_t > 5e-4 and moved_r > 1e-3  # it did move (by ~1 mm and ~3 mrad)


def test_apply_is_joint_velocities_integrated_substep_by_substep() -> None:
    """apply() computes the frame's adjoint once; the motion is bit for bit that of resolving
    the screw with joint_velocities() at every 2 ms substep."""
    a, b = PandaArm(), PandaArm()
    screw = np.array([0.02, -0.01, 0.03, 0.2, -0.1, 0.3])
    T_ee_frame = geo.make_pose(geo.rotation_xyz(0.3, -0.2, 0.1), [0.01, 0.02, 0.1])
    for _ in range(5):
        a.apply(screw, T_ee_frame, 0.04)
        for _ in range(20):
            dq, _ = b.joint_velocities(screw, T_ee_frame)
            b.set_q(np.clip(b.q + dq * 0.002, b.lower, b.upper))
    assert np.array_equal(a.q, b.q)

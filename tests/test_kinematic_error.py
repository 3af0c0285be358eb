"""The believed kinematic model (app/robot/kinematic_error.py): each error does what it says, the
device moves the true arm by the believed arm's resolved rate, and the station loops' act stage
holds a screw in the frame the controller believes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from app.core import geometry as geo
from app.robot.devices import PANDA_HOME_Q, PandaArm
from app.robot.kinematic_error import ArmWithBelief, BelievedPanda, KinematicError, believed_model
from app.sim.stages.station import BelievedFrameHold, ScrewFrame, frame_on_hand


def random_q(rng, arm: PandaArm) -> np.ndarray:
    return rng.uniform(0.8 * arm.lower + 0.2 * arm.upper, 0.2 * arm.lower + 0.8 * arm.upper)


def joint_origins(arm: PandaArm) -> np.ndarray:
    return np.array([arm.data.oMi[j].translation for j in range(arm.model.njoints)])


def test_no_error_believes_the_truth() -> None:
    rng = np.random.default_rng(0)
    true, believed = PandaArm(), BelievedPanda(KinematicError())
    for _ in range(5):
        q = random_q(rng, true)
        true.set_q(q)
        believed.set_q(q)
        assert_allclose(believed.T_world_ee(), true.T_world_ee(), atol=1e-15)


def test_a_link_error_lengthens_that_link_by_exactly_its_amount() -> None:
    rng = np.random.default_rng(1)
    true = PandaArm()
    for joint, mm in ((3, 10.0), (5, -7.0)):
        believed = BelievedPanda(KinematicError(link_mm={joint: mm}))
        for _ in range(3):
            q = random_q(rng, true)
            true.set_q(q)
            believed.set_q(q)
            a, b = joint_origins(true), joint_origins(believed)
            length = np.linalg.norm(a[joint] - a[joint - 1])
            assert np.linalg.norm(b[joint] - b[joint - 1]) == pytest.approx(length + 1e-3 * mm)
            assert_allclose(b[:joint], a[:joint], atol=1e-15)  # the links before are intact
            assert not np.allclose(believed.T_world_ee(), true.T_world_ee(), atol=1e-4)


def test_a_joint_offset_is_the_true_arm_at_q_plus_the_offset() -> None:
    rng = np.random.default_rng(2)
    true = PandaArm()
    believed = BelievedPanda(KinematicError(offset_deg={2: 0.7, 6: -1.2}))
    for _ in range(5):
        q = random_q(rng, true)
        believed.set_q(q)
        shifted = q.copy()
        shifted[1] += np.radians(0.7)  # pinocchio joint 2 is q[1]
        shifted[5] -= np.radians(1.2)
        pin.framesForwardKinematics(true.model, true.data, shifted)
        assert_allclose(believed.T_world_ee(), true.data.oMf[true.ee_id].homogeneous, atol=1e-14)


def test_bad_errors_are_refused_with_a_reason() -> None:
    model = PandaArm().model
    with pytest.raises(ValueError, match="joint 8 does not exist"):
        believed_model(model, KinematicError(link_mm={8: 1.0}))
    with pytest.raises(ValueError, match="no length"):
        believed_model(model, KinematicError(link_mm={2: 1.0}))  # joint 2 sits on joint 1
    slider = pin.Model()
    slider.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    with pytest.raises(ValueError, match="revolute"):
        believed_model(slider, KinematicError(offset_deg={1: 1.0}))


def test_the_true_arm_moves_by_the_believed_resolved_rate() -> None:
    """Same encoders; the believed hand realises the commanded screw (first order), the true
    hand does not quite, and both make exactly the joint motion the believed arm computes."""
    error = KinematicError(link_mm={3: 20.0, 5: 20.0}, offset_deg={2: 2.0})
    arm = ArmWithBelief(error)
    reference = BelievedPanda(error)  # the same model, driven alone
    screw = np.array([0.02, -0.01, 0.015, 0.1, 0.0, -0.05])  # in the hand frame
    before_b, before_t = arm.T_world_ee_believed(), arm.T_world_ee()
    dt = 0.01
    arm.apply(screw, np.eye(4), dt)
    reference.apply(screw, np.eye(4), dt)
    assert_allclose(arm.q, arm.believed.q, atol=0)
    assert_allclose(arm.q, reference.q, atol=0)
    moved_b = pin.log6(pin.SE3(np.linalg.inv(before_b) @ arm.T_world_ee_believed())).vector
    moved_t = pin.log6(pin.SE3(np.linalg.inv(before_t) @ arm.T_world_ee())).vector
    assert_allclose(moved_b / dt, screw, atol=2e-4)  # damping and first-order sub-steps
    assert np.linalg.norm(moved_t / dt - screw) > 1e-3  # the model error is in the Jacobian


def test_set_error_keeps_the_joints_and_changes_the_belief() -> None:
    arm = ArmWithBelief()
    arm.apply(np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0]), np.eye(4), 0.1)
    q = arm.q.copy()
    truth = arm.T_world_ee().copy()
    assert_allclose(arm.T_world_ee_believed(), truth, atol=1e-15)
    arm.set_error(KinematicError(link_mm={5: 10.0}))
    assert_allclose(arm.q, q, atol=0)
    assert_allclose(arm.T_world_ee(), truth, atol=0)
    assert np.linalg.norm(arm.T_world_ee_believed()[:3, 3] - truth[:3, 3]) > 5e-3
    assert not np.allclose(q, PANDA_HOME_Q)


def test_the_station_holds_a_base_screw_in_the_base_frame_it_believes() -> None:
    """Stage 5 of the station loops holds a base screw at ``ê x_0 = x_e_hat^-1``: the believed
    hand then moves as the base screw says (about the base origin), the true one does not
    quite; a hand screw is held in the hand frame itself."""
    error = KinematicError(link_mm={3: 20.0}, offset_deg={2: 1.0})
    screw = np.array([0.01, 0.0, -0.02, 0.0, 0.1, 0.0])  # base coordinates
    dt = 0.01
    arm, reference = ArmWithBelief(error), ArmWithBelief(error)
    before_b, before_t = arm.T_world_ee_believed(), arm.T_world_ee()
    assert not BelievedFrameHold(ScrewFrame.BASE).act(SimpleNamespace(arm=arm), screw, dt)
    reference.apply(screw, geo.inverse(reference.T_world_ee_believed()), dt)  # ê x_0
    assert_allclose(arm.q, reference.q, atol=0)
    moved_b = pin.log6(pin.SE3(arm.T_world_ee_believed() @ np.linalg.inv(before_b))).vector
    moved_t = pin.log6(pin.SE3(arm.T_world_ee() @ np.linalg.inv(before_t))).vector
    assert_allclose(moved_b / dt, screw, atol=2e-4)
    assert np.linalg.norm(moved_t / dt - screw) > 1e-3
    hand, reference = ArmWithBelief(error), ArmWithBelief(error)
    BelievedFrameHold(ScrewFrame.HAND).act(SimpleNamespace(arm=hand), screw, dt)
    reference.apply(screw, np.eye(4), dt)
    assert_allclose(hand.q, reference.q, atol=0)
    assert_allclose(frame_on_hand(ScrewFrame.HAND, hand), np.eye(4), atol=0)

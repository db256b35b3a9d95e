"""solve_ik: reaches reachable poses to 1e-6 m / 1e-6 rad within the limits, reports the rest."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dvc_pin import solve_ik
from dvc_pin.errors import BadParameterError, ConfigurationError, DvcPinError, IKError, UnknownFrameError
from dvc_pin.kinematics import IKResult


def _pose_error(robot, q, frame, target):
    """Independent check of the residual: FK of the returned q against the target."""
    pose = robot.fk(q, frame)
    position = np.linalg.norm(pose.translation - target.translation)
    rotation = np.linalg.norm(pin.log3(pose.rotation.T @ target.rotation))
    return position, rotation


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_reaches_random_reachable_poses(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(7)
    for _ in range(15):
        q_true = robot.random_configuration(rng)
        target = robot.fk(q_true, "tool0")
        q_init = np.clip(q_true + rng.normal(0.0, 0.4, robot.nq), robot.lower, robot.upper)
        result = solve_ik(robot, "tool0", target, q_init, restarts=5, seed=3)
        assert isinstance(result, IKResult)
        position, rotation = _pose_error(robot, result.q, "tool0", target)
        assert position <= 1e-6 and rotation <= 1e-6
        assert result.position_error <= 1e-6 and result.rotation_error <= 1e-6
        assert np.all(result.q >= robot.lower) and np.all(result.q <= robot.upper)


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_restarts_find_a_pose_far_from_the_initial_guess(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(11)
    q_true = robot.random_configuration(rng)
    target = robot.fk(q_true, "tool0")
    result = solve_ik(robot, "tool0", target, robot.random_configuration(rng), restarts=20, seed=0)
    position, rotation = _pose_error(robot, result.q, "tool0", target)
    assert position <= 1e-6 and rotation <= 1e-6


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_unreachable_pose_raises_with_the_residual(name, request):
    robot = request.getfixturevalue(name)
    far = pin.SE3(np.eye(3), np.array([6.0, 0.0, 1.0]))  # beyond either arm's reach
    with pytest.raises(IKError) as info:
        solve_ik(robot, "tool0", far, np.zeros(robot.nq), restarts=3)
    err = info.value
    assert isinstance(err, DvcPinError)
    assert err.position_error > 1.0
    assert err.attempts == 4
    assert "residual" in str(err) and "m" in str(err)


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_pose_reachable_only_outside_the_limits_is_refused(name, request):
    # Joint limits narrowed to +-0.1 rad around q0; the pose of q0 with joint 1 (the base
    # axis) turned by 0.5 rad needs the tool's azimuth to change by 0.5 rad, which no
    # configuration in the box gives. The solver must raise, not return q outside the box.
    robot = request.getfixturevalue(name).copy()
    q0 = np.array([0.0, 0.2, 0.4, 0.3, 0.5, 0.1])
    robot.model.lowerPositionLimit[:] = q0 - 0.1
    robot.model.upperPositionLimit[:] = q0 + 0.1
    q_far = q0.copy()
    q_far[0] += 0.5
    target = robot.fk(q_far, "tool0")  # fk does not clip to the limits
    with pytest.raises(IKError) as info:
        solve_ik(robot, "tool0", target, q0, restarts=5)
    assert info.value.position_error > 1e-3
    # and inside the box the same solver reaches what is reachable
    inside = robot.fk(q0 + 0.05, "tool0")
    result = solve_ik(robot, "tool0", inside, q0, restarts=5)
    assert np.all(result.q >= robot.lower - 1e-12) and np.all(result.q <= robot.upper + 1e-12)
    assert max(_pose_error(robot, result.q, "tool0", inside)) <= 1e-6


def test_bad_input(irb6600):
    pose = irb6600.fk(np.zeros(6), "tool0")
    with pytest.raises(UnknownFrameError):
        solve_ik(irb6600, "no_such_frame", pose, np.zeros(6))
    with pytest.raises(ConfigurationError):
        solve_ik(irb6600, "tool0", pose, np.zeros(5))
    with pytest.raises(BadParameterError):
        solve_ik(irb6600, "tool0", np.eye(4), np.zeros(6))
    with pytest.raises(BadParameterError):
        solve_ik(irb6600, "tool0", pose, np.zeros(6), position_tolerance=0.0)
    with pytest.raises(BadParameterError):
        solve_ik(irb6600, "tool0", pose, np.zeros(6), restarts=-1)


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_batched_jacobians_are_pinocchios(name, request):
    from dvc_pin.kinematics import camera_chain

    robot = request.getfixturevalue(name)
    qs = np.random.default_rng(3).uniform(robot.lower, robot.upper, size=(12, robot.nq))
    chain = camera_chain(robot, "tool0")
    R, t, J = chain.poses_and_jacobians(qs)
    frame_id = robot.frame_id("tool0")
    for q, R_i, t_i, J_i in zip(qs, R, t, J, strict=True):
        pin.computeJointJacobians(robot.model, robot.data, q)
        pin.updateFramePlacements(robot.model, robot.data)
        expected = pin.getFrameJacobian(robot.model, robot.data, frame_id, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(J_i, expected[:, chain.q_index], atol=1e-12)
        np.testing.assert_allclose(t_i, robot.data.oMf[frame_id].translation, atol=1e-12)
        np.testing.assert_allclose(R_i, robot.data.oMf[frame_id].rotation, atol=1e-12)
    R_fk, t_fk = chain.poses(qs)  # the same products in the same order: the same bits
    assert np.array_equal(R, R_fk) and np.array_equal(t, t_fk)


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_batched_ik_converges_within_tolerance_and_limits(name, request):
    from dvc_pin.kinematics.ik import solve_ik_batch

    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(11)
    q_true = rng.uniform(robot.lower, robot.upper, size=(30, robot.nq))
    poses = [robot.fk(q, "tool0") for q in q_true]
    R = np.array([p.rotation for p in poses])
    t = np.array([p.translation for p in poses])
    q_init = q_true + rng.normal(0.0, 0.3, size=q_true.shape)
    q, ok = solve_ik_batch(robot, "tool0", R, t, q_init, position_tolerance=1e-5,
                           rotation_tolerance=1e-4, max_iterations=60)
    assert ok.mean() >= 0.8
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    for i in np.flatnonzero(ok):
        position, rotation = _pose_error(robot, q[i], "tool0", poses[i])
        assert position <= 1e-5 + 1e-12 and rotation <= 1e-4 + 1e-12
    unreachable = t + np.array([100.0, 0.0, 0.0])  # far out of reach: never reported converged
    _, ok_far = solve_ik_batch(robot, "tool0", R, unreachable, q_init, max_iterations=20)
    assert not ok_far.any()

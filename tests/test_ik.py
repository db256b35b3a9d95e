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

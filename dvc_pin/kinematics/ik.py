"""Inverse kinematics: damped least squares on Pinocchio frame Jacobians, within joint limits.

The residual of a configuration ``q`` for a desired pose ``T_base_target`` is the twist

    e(q) = log6(T_base_frame(q)⁻¹ · T_base_target)        (in the frame's LOCAL coordinates),

zero exactly when the frame is at the target. Its Jacobian is ``J_e = −Jlog6(T⁻¹T*) · J(q)``
with ``J`` the frame Jacobian in ``LOCAL`` coordinates (``pin.computeFrameJacobian``) and
``Jlog6`` the derivative of ``log6``, so the Gauss-Newton step is exact to first order
(quadratic convergence near the solution, which is what brings the residual to 1e-6 m /
1e-6 rad in a handful of iterations). Each step is the damped least-squares (Levenberg-
Marquardt) solution

    Δq = −J_eᵀ (J_e J_eᵀ + λ I)⁻¹ e,     λ = λ₀ + |e|²,

(the damping shrinks with the residual, so it keeps steps bounded near singularities far
from the target and vanishes near it), its size capped, and the new configuration is
*projected* on the joint box ``[lower, upper]`` (clipped). A projected step that stalls
against a limit, or an iteration budget exhausted, ends that attempt; with ``restarts > 0``
further attempts start from seeded random configurations. If no attempt reaches both
tolerances, :class:`~dvc_pin.errors.IKError` is raised naming the best residual reached:
a pose is never silently returned wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin._checks import as_count, as_number
from dvc_pin.errors import BadParameterError, IKError
from dvc_pin.kinematics.robot import Robot
from dvc_pin.shapes import check_placement

__all__ = ["MAX_POSE_DISTANCE", "IKResult", "solve_ik"]

MAX_POSE_DISTANCE = 100.0  # [m] farther poses are refused as a likely unit mistake


@dataclass(frozen=True)
class IKResult:
    """A configuration that reaches the requested pose.

    Attributes:
        q: the joint configuration, within the joint limits.
        position_error: distance between the frame's origin and the target's [m].
        rotation_error: angle of the rotation between the frame and the target [rad].
        iterations: damped least-squares iterations of the successful attempt.
        attempts: initial configurations tried (1 + the restarts used).
    """

    q: np.ndarray
    position_error: float
    rotation_error: float
    iterations: int
    attempts: int


def _residual(robot: Robot, frame_id: int, q: np.ndarray, target: pin.SE3):
    """Pose error twist (LOCAL), its position and rotation norms, and the current pose."""
    pin.forwardKinematics(robot.model, robot.data, q)
    oMf = pin.updateFramePlacement(robot.model, robot.data, frame_id)
    fMt = oMf.actInv(target)
    err = pin.log6(fMt).vector
    position_error = float(np.linalg.norm(target.translation - oMf.translation))
    rotation_error = float(np.linalg.norm(pin.log3(oMf.rotation.T @ target.rotation)))
    return err, position_error, rotation_error, fMt


def _attempt(
    robot, frame_id, target, q0, lower, upper, tol_p, tol_r, max_iterations, damping, max_step
):
    q = np.clip(q0, lower, upper)
    err, ep, er, fMt = _residual(robot, frame_id, q, target)
    for it in range(max_iterations):
        if ep <= tol_p and er <= tol_r:
            return q, ep, er, it, True
        J = np.asarray(pin.computeFrameJacobian(robot.model, robot.data, q, frame_id, pin.LOCAL))
        J = J.reshape(6, -1)  # 1-D for a one-joint robot
        J_e = -pin.Jlog6(fMt) @ J
        lam = damping + float(err @ err)
        dq = -J_e.T @ np.linalg.solve(J_e @ J_e.T + lam * np.eye(6), err)
        norm = float(np.linalg.norm(dq))
        if norm > max_step:
            dq *= max_step / norm
        q_new = np.clip(q + dq, lower, upper)
        err_new, ep_new, er_new, fMt_new = _residual(robot, frame_id, q_new, target)
        if np.linalg.norm(q_new - q) < 1e-14:
            break  # stalled against a joint limit
        q, err, ep, er, fMt = q_new, err_new, ep_new, er_new, fMt_new
    return q, ep, er, max_iterations, ep <= tol_p and er <= tol_r


def solve_ik(
    robot: Robot,
    frame: str,
    target_pose: pin.SE3,
    q_init: Any,
    *,
    position_tolerance: float = 1e-6,
    rotation_tolerance: float = 1e-6,
    max_iterations: int = 200,
    damping: float = 1e-10,
    max_step: float = 0.5,
    restarts: int = 0,
    seed: int | None = 0,
) -> IKResult:
    """Find joints putting ``frame`` at ``target_pose``, within the joint limits.

    Args:
        robot: the robot.
        frame: the frame to place (e.g. ``"tool0"`` or a tool frame added to the robot).
        target_pose: ``T_base_frame`` wanted, a ``pinocchio.SE3``.
        q_init: first initial configuration (shape ``(nq,)``; clipped to the limits).
        position_tolerance: largest accepted position residual [m].
        rotation_tolerance: largest accepted rotation residual [rad].
        max_iterations: iterations per attempt.
        damping: the floor ``λ₀`` of the Levenberg-Marquardt damping.
        max_step: largest joint step per iteration (Euclidean norm) [rad].
        restarts: further attempts from random configurations drawn with ``seed``.
        seed: seed of ``numpy.random.default_rng`` for the restarts.

    Returns:
        An :class:`IKResult` within both tolerances.

    Raises:
        IKError: no attempt converged; the message names the best residual reached.
        BadParameterError: a tolerance, budget, seed or pose that is not usable.
        GeometryError: a ``target_pose`` that is not finite or whose rotation is not one.
        ConfigurationError: ``q_init`` of the wrong shape or not finite.
        UnknownFrameError: ``frame`` is not in the model.
    """
    if not isinstance(target_pose, pin.SE3):
        raise BadParameterError(
            f"target_pose must be a pinocchio.SE3 (T_base_frame), not {type(target_pose).__name__}"
        )
    check_placement(target_pose, "target_pose")  # finite, and a rotation (GeometryError)
    distance = float(np.linalg.norm(np.clip(target_pose.translation, -1e100, 1e100)))
    if distance > MAX_POSE_DISTANCE:
        raise BadParameterError(
            f"target_pose is {distance:.4g} m from the base (more than {MAX_POSE_DISTANCE:g} m): "
            "millimetres? dvc_pin works in metres"
        )
    position_tolerance = as_number(position_tolerance, "position_tolerance", positive=True, unit="m")
    rotation_tolerance = as_number(rotation_tolerance, "rotation_tolerance", positive=True, unit="rad")
    max_step = as_number(max_step, "max_step", positive=True, unit="rad")
    damping = as_number(damping, "damping", nonnegative=True)
    max_iterations = as_count(max_iterations, "max_iterations", minimum=1, maximum=10**7)
    restarts = as_count(restarts, "restarts", minimum=0, maximum=10**6)
    if seed is not None:
        seed = as_count(seed, "seed (None or an integer >= 0)", minimum=0)
    if not isinstance(robot, Robot):
        raise BadParameterError(f"robot must be a dvc_pin Robot, not {type(robot).__name__}")
    frame_id = robot.frame_id(frame)
    q0 = robot.check_q(q_init, name="q_init")
    lower, upper = robot.lower, robot.upper
    rng = np.random.default_rng(seed)
    best = (np.inf, np.inf)
    attempts = 0
    for attempt in range(int(restarts) + 1):
        start = q0 if attempt == 0 else robot.random_configuration(rng)
        attempts += 1
        q, ep, er, iterations, ok = _attempt(
            robot, frame_id, target_pose, start, lower, upper,
            position_tolerance, rotation_tolerance, int(max_iterations), damping, max_step,
        )
        if ok:
            return IKResult(
                q=q, position_error=ep, rotation_error=er, iterations=iterations, attempts=attempts
            )
        if ep + er < best[0] + best[1]:
            best = (ep, er)
    raise IKError(
        f"inverse kinematics for frame {frame!r} did not converge after {attempts} attempt(s): "
        f"best residual {best[0]:.3g} m and {best[1]:.3g} rad, wanted <= {position_tolerance:g} m "
        f"and {rotation_tolerance:g} rad (pose unreachable within the joint limits?)",
        position_error=best[0],
        rotation_error=best[1],
        attempts=attempts,
    )

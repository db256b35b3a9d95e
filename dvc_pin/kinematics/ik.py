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

__all__ = ["MAX_POSE_DISTANCE", "IKResult", "solve_ik", "solve_ik_batch"]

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


def _log3_batch(R: np.ndarray) -> np.ndarray:
    """``(N, 3)`` rotation vectors ``log(R)`` of ``(N, 3, 3)`` rotations (Pinocchio's ``log3`` per row).

    ``θ = arccos((tr R − 1) / 2)`` and ``ω = θ / (2 sin θ) · vee(R − Rᵀ)``; the factor is
    ``1/2 + θ²/12`` for small ``θ``, and rows within 1e-3 rad of a half turn (where
    ``vee`` vanishes) go through ``pin.log3``.
    """
    cos = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    vee = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    small = theta < 1e-4
    factor = np.where(small, 0.5 + theta**2 / 12.0, theta / (2.0 * np.sin(np.where(small, 1.0, theta))))
    omega = factor[:, None] * vee
    for i in np.flatnonzero(theta > np.pi - 1e-3):
        omega[i] = pin.log3(R[i])
    return omega


def solve_ik_batch(
    robot: Robot,
    frame: str,
    rotations: np.ndarray,
    translations: np.ndarray,
    q_inits: np.ndarray,
    *,
    position_tolerance: float = 1e-6,
    rotation_tolerance: float = 1e-6,
    max_iterations: int = 200,
    damping: float = 1e-10,
    max_step: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Many IK problems at once: ``frame`` at ``(rotations[i], translations[i])`` from ``q_inits[i]``.

    The same damped least squares as :func:`solve_ik`, vectorised over the rows with the
    frame's batched FK and geometric Jacobians
    (:meth:`~dvc_pin.kinematics.CameraChain.poses_and_jacobians`), on the world-frame
    error ``e = (t* − t, R log3(Rᵀ R*))``: the step ``Δq = Jᵀ (J Jᵀ + λ I)⁻¹ e`` with
    ``λ = λ₀ + |e|²``, its norm capped at ``max_step``, projected on the joint box. (The
    rotation part uses the angular-velocity Jacobian for the derivative of ``log3``, exact
    at the solution, so convergence is linear rather than quadratic far from it; enough
    for the loose tolerances of sampling.) A row stops when both residuals are within
    tolerance (converged), when its step stalls against a limit, or after
    ``max_iterations``. Joints that do not move ``frame`` keep their initial values.
    Nothing is checked here beyond shapes: the caller passes rotations and in-limit starts.

    Returns:
        ``(q (N, nq), converged (N,) bool)``; rows not converged hold where they stopped.
    """
    from dvc_pin.kinematics.chain import camera_chain

    chain = camera_chain(robot, frame)
    idx = chain.q_index
    R_goal = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    t_goal = np.asarray(translations, dtype=float).reshape(-1, 3)
    q = np.clip(np.array(q_inits, dtype=float).reshape(len(t_goal), robot.nq), robot.lower, robot.upper)
    lower, upper = robot.lower[idx], robot.upper[idx]
    converged = np.zeros(len(q), dtype=bool)
    active = np.arange(len(q))
    for it in range(int(max_iterations) + 1):
        if len(active) == 0:
            break
        R, t, J = chain.poses_and_jacobians(q[active])
        e_p = t_goal[active] - t
        e_r = np.einsum("nij,nj->ni", R, _log3_batch(np.transpose(R, (0, 2, 1)) @ R_goal[active]))
        done = ((np.linalg.norm(e_p, axis=1) <= position_tolerance)
                & (np.linalg.norm(e_r, axis=1) <= rotation_tolerance))
        converged[active[done]] = True
        if it == max_iterations:
            break
        keep = ~done
        active, J = active[keep], J[keep]
        e = np.concatenate([e_p[keep], e_r[keep]], axis=1)
        lam = damping + np.einsum("ni,ni->n", e, e)
        A = J @ np.transpose(J, (0, 2, 1)) + lam[:, None, None] * np.eye(6)
        dq = np.einsum("nij,ni->nj", J, np.linalg.solve(A, e[:, :, None])[:, :, 0])
        norm = np.linalg.norm(dq, axis=1)
        dq *= np.minimum(1.0, max_step / np.maximum(norm, 1e-300))[:, None]
        q_old = q[active][:, idx]
        q_new = np.clip(q_old + dq, lower, upper)
        moved = np.linalg.norm(q_new - q_old, axis=1) >= 1e-14
        rows = active[moved]
        q[np.ix_(rows, idx)] = q_new[moved]
        active = rows
    return q, converged

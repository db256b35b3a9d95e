"""Dynamic visibility checking (paper §III): does a 3D target stay in the camera's view?

The target ``P`` is fixed in the robot's base frame; the camera rides on a frame of the
robot. Along the linear joint motion ``q(s) = q_a + s (q_b - q_a)`` the target's
position in the camera frame ``p(s)`` traces a curve; the target stays in view iff the
curve never leaves the frustum. :class:`VisibilityChecker` is a *provider* for the one
bisection engine :func:`dvc_pin.certifier.certify` with a single channel:

- clearance ``d(q) = min_k (n̂_k · p - c_k)``, the distance from ``p`` to the frustum's
  boundary (:class:`~dvc_pin.camera.Frustum`; ``<= 0`` outside);
- bound ``ℓ(q_a, q_b)`` on the arc length of ``p`` (:mod:`dvc_pin.bounds`).

So the certificate's ``evaluations`` is the paper's count of Eq. (1) tests and its
``samples`` the number of kinematics calls (one Pinocchio FK, or FK + frame Jacobian
for the tight bound, per sample).

The guarantee: ``visible=True`` only if Eq. (1) held on every piece of a partition of
the segment, hence no configuration on it puts the target outside. Near the border a
sample with clearance ``<= tolerance`` counts as leaving (``reason`` says it grazes)
and an evaluation cap ends the check as inconclusive, never as visible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from dvc_pin.bounds import (
    BOUNDS,
    bound_tight_and_accel,
    camera_chain,
    clearance_stays_positive,
    end_acceleration,
    paper_radii,
)
from dvc_pin.camera import PinholeCamera
from dvc_pin.certifier import Certificate, Outcome, Witness, certify
from dvc_pin.errors import BadParameterError, BadTargetError, ConfigurationError
from dvc_pin.robot import Robot

__all__ = ["PathVisibilityResult", "VisibilityChecker", "VisibilityResult"]

_ONE = np.zeros(1, dtype=np.intp)

_REASONS = {
    Outcome.CERTIFIED: "stays in view",
    Outcome.ENDPOINT: "outside at an endpoint",
    Outcome.VIOLATION: "left the view",
    Outcome.MARGIN: "left the view",
    Outcome.GRAZING: "grazes the border within tolerance",
    Outcome.CAP: "evaluation cap reached (inconclusive)",
}


@dataclass(frozen=True, eq=False)
class VisibilityResult:
    """The answer of :meth:`VisibilityChecker.check` for one segment.

    Attributes:
        visible: True only if the target provably stays strictly inside the frustum
            (more than ``tolerance`` from its boundary at every sample, Eq. (1) on
            every piece).
        evaluations: tests of Eq. (1) (the paper's measure).
        kinematics_calls: FK (+ Jacobian) evaluations (the real cost).
        min_clearance: smallest clearance ``d`` seen at a sample [m] (negative: outside).
        witness: when not visible, where: ``s`` in [0, 1], the configuration ``q``,
            the clearance there; None when visible.
        face: the frustum face nearest the target at the witness (e.g. ``"x_min (-320 px)"``).
        reason: "stays in view", "left the view", "grazes the border within
            tolerance", "evaluation cap reached (inconclusive)", or "outside at an
            endpoint" (with "behind the camera" when it is).
        certificate: the engine's :class:`~dvc_pin.certifier.Certificate` (``tree``
            filled when ``record=True``).
        derivative_tests: tests of the optional derivative test (0 when it is off).
    """

    visible: bool
    evaluations: int
    kinematics_calls: int
    min_clearance: float
    witness: Witness | None
    face: str | None
    reason: str
    certificate: Certificate
    derivative_tests: int = 0

    @property
    def outcome(self) -> Outcome:
        """The engine's :class:`~dvc_pin.certifier.Outcome`."""
        return self.certificate.outcome


@dataclass(frozen=True, eq=False)
class PathVisibilityResult:
    """The answer of :meth:`VisibilityChecker.check_path` for a piecewise-linear path.

    Attributes:
        visible: True only if every segment is visible.
        failed_segment: index of the first segment that is not (waypoints
            ``failed_segment`` → ``failed_segment + 1``), None when visible.
        segments: the results of the segments checked, in order (the check stops at
            the first failure).
        evaluations, kinematics_calls: totals over the checked segments.
        min_clearance: smallest clearance seen [m].
        reason: the failing segment's reason, or "stays in view".
    """

    visible: bool
    failed_segment: int | None
    segments: tuple[VisibilityResult, ...]
    evaluations: int
    kinematics_calls: int
    min_clearance: float
    reason: str

    @property
    def witness(self) -> Witness | None:
        """The failing segment's witness (its ``s`` is local to that segment)."""
        if self.failed_segment is None:
            return None
        return self.segments[self.failed_segment].witness


class _Provider:
    """One check's clearance/bound model for :func:`certify` (one channel: the frustum)."""

    n_channels = 1

    def __init__(self, checker: VisibilityChecker, target: np.ndarray):
        chain = checker.chain
        self.model = checker.robot.model
        self.data = checker._data
        self.frame_id = chain.frame_id
        cols = chain.q_index
        m = len(cols)
        contiguous = m and np.array_equal(cols, np.arange(cols[0], cols[0] + m))
        self.cols = slice(int(cols[0]), int(cols[0]) + m) if contiguous else cols
        self.revolute = tuple(bool(x) for x in chain.revolute)
        self.target = target
        self.normals = checker.camera.frustum.normals
        self.offsets = checker.camera.frustum.offsets
        self.zero_offsets = not self.offsets.any()
        r, D = paper_radii(chain, target)
        self.paper_r = r
        self.paper_r_list = r.tolist()
        self.chain_bound = D.tolist()
        self.tight = checker.bound == "tight" or checker.derivative_test
        self.paper = checker.bound == "paper"
        self.faces = checker.derivative_test
        self.calls = 0
        self._accel = (None, None, 0.0)
        self.direction = None

    def set_direction(self, dq: np.ndarray) -> None:
        """Set the whole segment's joint displacement.

        Each sample then also computes the exact ``|dv/ds|`` along it; the bisection's
        pieces are parallel to it, so theirs is that times h², h their share.
        """
        dq = np.asarray(dq, dtype=float)[self.cols]
        k = int(np.argmax(np.abs(dq))) if dq.size else 0
        if dq.size == 0 or dq[k] == 0.0:
            self.direction = None
            return
        self.direction = dq
        self._pivot = k
        self._pivot_inv = 1.0 / float(dq[k])

    def channel_name(self, channel: int) -> str:
        return "frustum"

    def evaluate(self, q: np.ndarray, channels: np.ndarray):
        self.calls += 1
        if self.tight:
            J = pin.computeFrameJacobian(
                self.model, self.data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            pose = self.data.oMf[self.frame_id]
        else:
            pin.forwardKinematics(self.model, self.data, q)
            pose = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        rel = self.target - pose.translation
        R = pose.rotation
        p = rel @ R  # Rᵀ (P - c), the target in the camera frame
        if self.faces:
            face_d = self.normals @ p - self.offsets
            d = float(face_d.min())
        elif self.zero_offsets:
            d = float((self.normals @ p).min())
        else:
            d = float((self.normals @ p - self.offsets).min())
        if not self.tight:
            return (d,), None
        # X = J_v + J_ω × (P - c) = J_v - [P - c]_× J_ω, columns of the supporting joints.
        x, y, z = rel.tolist()
        skew = np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))
        Jc = J[:, self.cols]
        X = Jc[:3] - skew @ Jc[3:]
        rho = np.sqrt((X * X).sum(axis=0)).tolist()
        acc = None if self.direction is None else end_acceleration(X, Jc[3:], self.direction)
        if self.faces:
            # d/ds of face distances = n̂ · v with v = -Rᵀ X Δq: keep -N Rᵀ.
            return (d,), (X, rho, acc, face_d, -(self.normals @ R.T))
        return (d,), (X, rho, acc)

    def bound(self, q_a, payload_a, q_b, payload_b, channels):
        dq = (q_b - q_a)[self.cols]
        if self.paper:
            ell = float(np.abs(dq) @ self.paper_r)
            if not self.faces:
                return (ell,)
        X_a, rho_a, acc_a = payload_a[0], payload_a[1], payload_a[2]
        X_b, rho_b, acc_b = payload_b[0], payload_b[1], payload_b[2]
        if acc_a is not None and acc_b is not None:
            h = float(dq[self._pivot]) * self._pivot_inv  # this piece's share of the segment
            acc_a, acc_b = acc_a * h * h, acc_b * h * h
        else:
            acc_a = acc_b = None
        tight, accel = bound_tight_and_accel(
            dq, self.revolute, self.paper_r_list, self.chain_bound, X_a, rho_a, X_b, rho_b,
            acc_a, acc_b,
        )
        if self.faces:
            self._accel = (payload_a, payload_b, accel)
        return (ell if self.paper else tight,)

    def second_test(self, q_a, payload_a, q_b, payload_b, channels, threshold):
        """The derivative test (:func:`~dvc_pin.bounds.clearance_stays_positive`) per face."""
        pa, pb, accel = self._accel
        if pa is not payload_a or pb is not payload_b:  # not right after bound(): redo A
            self.bound(q_a, payload_a, q_b, payload_b, channels)
            accel = self._accel[2]
        dq = (q_b - q_a)[self.cols]
        slope_a = payload_a[4] @ (payload_a[0] @ dq)
        slope_b = payload_b[4] @ (payload_b[0] @ dq)
        ok = clearance_stays_positive(
            payload_a[3] - threshold, slope_a, payload_b[3] - threshold, slope_b, accel
        )
        return (bool(ok.all()),)


class VisibilityChecker:
    """Certifies that a base-fixed target stays in a robot-mounted camera's view.

    Args:
        robot: the :class:`~dvc_pin.robot.Robot`.
        camera: the :class:`~dvc_pin.camera.PinholeCamera` (its frame's +z is the
            optical axis).
        frame: the robot frame the camera sits at (``"tool0"``; the paper: the camera
            frame coincides with the end-effector's). Mount a camera elsewhere with
            ``robot.add_frame`` first.
        bound: ``"tight"`` (default) or ``"paper"`` (Eq. (4) with compounded radii);
            see :mod:`dvc_pin.bounds`.
        tolerance: a sample closer than this to the frustum's boundary counts as
            leaving [m], > 0; it is what makes a grazing check end.
        max_evaluations: cap on Eq. (1) tests per segment; reaching it returns not
            visible (inconclusive).
        derivative_test: off by default. When on, a piece Eq. (1) cannot close is also
            tried with a second-order test on each face's clearance
            (:func:`~dvc_pin.bounds.clearance_stays_positive`) before it is split; the
            result's ``derivative_tests`` counts those tests, ``evaluations`` still
            counts Eq. (1) tests only.

    Raises:
        UnknownFrameError: ``frame`` is not a frame of the robot.
        BadParameterError: a bad ``bound``, ``tolerance`` or ``max_evaluations``.
    """

    def __init__(
        self,
        robot: Robot,
        camera: PinholeCamera,
        frame: str = "tool0",
        bound: str = "tight",
        tolerance: float = 1e-6,
        max_evaluations: int = 100_000,
        derivative_test: bool = False,
    ):
        if not isinstance(robot, Robot):
            raise BadParameterError(f"robot must be a dvc_pin Robot, not {type(robot).__name__}")
        if not isinstance(camera, PinholeCamera):
            raise BadParameterError(
                f"camera must be a PinholeCamera, not {type(camera).__name__}"
            )
        if bound not in BOUNDS:
            raise BadParameterError(f"bound must be one of {', '.join(BOUNDS)}, got {bound!r}")
        if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
            raise BadParameterError(f"tolerance must be a positive number [m], got {tolerance!r}")
        if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, (int, np.integer)) \
                or max_evaluations < 1:
            raise BadParameterError(
                f"max_evaluations must be a positive integer, got {max_evaluations!r}"
            )
        self.robot = robot
        self.camera = camera
        self.frame = frame
        self.chain = camera_chain(robot, frame)  # raises UnknownFrameError
        self.bound = bound
        self.tolerance = float(tolerance)
        self.max_evaluations = int(max_evaluations)
        self.derivative_test = bool(derivative_test)
        self._data = robot.model.createData()
        self._batch = None

    # ------------------------------------------------------------ pickling
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_data"] = None
        state["_batch"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._data = self.robot.model.createData()

    def __repr__(self) -> str:
        return (
            f"VisibilityChecker({self.robot.name!r}, frame={self.frame!r}, bound={self.bound!r}, "
            f"tolerance={self.tolerance:g})"
        )

    # ---------------------------------------------------------- validation
    @staticmethod
    def _check_target(target) -> np.ndarray:
        try:
            P = np.asarray(target, dtype=float)
        except (TypeError, ValueError):
            raise BadTargetError(f"target must be 3 numbers (x, y, z) [m], got {target!r}") from None
        if P.shape != (3,):
            raise BadTargetError(
                f"target must have shape (3,) (x, y, z in the base frame [m]), got shape {P.shape}"
            )
        if not np.all(np.isfinite(P)):
            raise BadTargetError(f"target must be finite, got {P}")
        return P

    # ------------------------------------------------------- single poses
    def target_in_camera(self, q, target) -> np.ndarray:
        """The target's coordinates in the camera frame at ``q`` [m]."""
        q = self.robot.check_q(q)
        P = self._check_target(target)
        pin.forwardKinematics(self.robot.model, self._data, q)
        pose = pin.updateFramePlacement(self.robot.model, self._data, self.chain.frame_id)
        return (P - pose.translation) @ pose.rotation

    def clearance(self, q, target) -> float:
        """``d``: distance from the target to the frustum's boundary at ``q`` (<= 0 outside) [m]."""
        return float(self.camera.frustum.clearance(self.target_in_camera(q, target)))

    def is_visible(self, q, target) -> bool:
        """True when the target is strictly inside the frustum at ``q``."""
        return self.clearance(q, target) > 0.0

    def image_point(self, q, target) -> np.ndarray:
        """``(x_i, y_i)`` [px] of the target at ``q`` (NaN when behind the camera)."""
        return self.camera.project(self.target_in_camera(q, target))

    # ---------------------------------------------------------- batches
    def target_in_camera_batch(self, qs, target) -> np.ndarray:
        """``(N, 3)`` the target in the camera frame at each row of ``qs`` ``(N, nq)``.

        A product of exponentials over the supporting joints, vectorised with numpy
        (one pass over the joints for all rows); it agrees with Pinocchio's FK to
        rounding and is what dense sampling uses.
        """
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != self.robot.nq:
            raise ConfigurationError(f"qs must have shape (N, {self.robot.nq}), got {qs.shape}")
        P = self._check_target(target)
        R, t = self._batch_pose(qs)
        return np.einsum("nji,nj->ni", R, P - t)

    def _batch_pose(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._batch is None:
            model = self.robot.model
            data = model.createData()
            pin.forwardKinematics(model, data, np.clip(np.zeros(self.robot.nq), self.robot.lower,
                                                       self.robot.upper))
            joints = []
            for k, j in enumerate(self.chain.joint_ids):
                placement = model.jointPlacements[j]
                subspace = np.asarray(data.joints[j].S).reshape(6)
                rev = bool(self.chain.revolute[k])
                axis = subspace[3:] if rev else subspace[:3]
                axis = axis / np.linalg.norm(axis)
                K = np.array(
                    [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
                )
                joints.append((placement.rotation.copy(), placement.translation.copy(), rev, axis,
                               K, K @ K, int(self.chain.q_index[k])))
            frame = model.frames[self.chain.frame_id].placement
            self._batch = (joints, frame.rotation.copy(), frame.translation.copy())
        joints, fR, ft = self._batch
        n = qs.shape[0]
        R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        t = np.zeros((n, 3))
        for pR, pt, rev, axis, K, K2, col in joints:
            t = t + R @ pt
            R = R @ pR
            qk = qs[:, col]
            if rev:
                rot = (np.eye(3) + np.sin(qk)[:, None, None] * K
                       + (1.0 - np.cos(qk))[:, None, None] * K2)
                R = R @ rot
            else:
                t = t + (R @ axis) * qk[:, None]
        t = t + R @ ft
        R = R @ fR
        return R, t

    def image_trajectory(self, q_a, q_b, target, n: int = 200) -> np.ndarray:
        """``(n, 2)`` image points [px] at ``n`` evenly spaced ``s`` in [0, 1] (NaN behind)."""
        q_a = self.robot.check_q(q_a, name="q_a")
        q_b = self.robot.check_q(q_b, name="q_b")
        if int(n) < 2:
            raise BadParameterError(f"n must be at least 2, got {n!r}")
        s = np.linspace(0.0, 1.0, int(n))
        qs = q_a + s[:, None] * (q_b - q_a)
        return self.camera.project(self.target_in_camera_batch(qs, target))

    # ------------------------------------------------------------ checks
    def _provider(self, target: np.ndarray) -> _Provider:
        return _Provider(self, target)

    def motion_bound(self, q_a, q_b, target) -> float:
        """The bound ℓ(q_a, q_b) this checker uses for a whole segment [m].

        An upper bound on the target's arc length in the camera frame along the
        segment (see :mod:`dvc_pin.bounds`).
        """
        q_a = self.robot.check_q(q_a, within_limits=True, name="q_a")
        q_b = self.robot.check_q(q_b, within_limits=True, name="q_b")
        provider = self._provider(self._check_target(target))
        provider.set_direction(q_b - q_a)
        _, pa = provider.evaluate(q_a, _ONE)
        _, pb = provider.evaluate(q_b, _ONE)
        return float(provider.bound(q_a, pa, q_b, pb, _ONE)[0])

    def check(self, q_start, q_end, target, *, record: bool = False) -> VisibilityResult:
        """Certify that ``target`` stays in view along ``q_start → q_end`` (Eq. (1), bisection).

        Args:
            q_start: the segment's start, within the joint limits.
            q_end: its end.
            target: the target in the robot's base frame [m].
            record: keep the bisection tree in ``result.certificate.tree``.

        Raises:
            ConfigurationError: a configuration of the wrong shape, not finite, or
                outside the joint limits.
            BadTargetError: a target that is not 3 finite numbers.
        """
        q_a = self.robot.check_q(q_start, within_limits=True, name="q_start")
        q_b = self.robot.check_q(q_end, within_limits=True, name="q_end")
        P = self._check_target(target)
        return self._check(q_a, q_b, P, record)

    def _check(self, q_a, q_b, P, record) -> VisibilityResult:
        provider = self._provider(P)
        provider.set_direction(q_b - q_a)
        cert = certify(
            provider,
            q_a,
            q_b,
            tolerance=self.tolerance,
            max_evaluations=self.max_evaluations,
            record=record,
            second_test=self.derivative_test,
        )
        face = None
        reason = _REASONS[cert.outcome]
        if cert.witness is not None:
            p = self.target_in_camera(cert.witness.q, P)
            frustum = self.camera.frustum
            face = frustum.names[int(np.argmin(frustum.face_distances(p)))]
            if cert.outcome is Outcome.ENDPOINT:
                where = "start" if cert.witness.s == 0.0 else "end"
                if p[2] <= 0.0:
                    reason = f"outside at an endpoint ({where}: behind the camera)"
                elif cert.witness.clearance > 0.0:
                    reason = f"outside at an endpoint ({where}: within tolerance of {face})"
                else:
                    reason = f"outside at an endpoint ({where}: beyond {face})"
        return VisibilityResult(
            visible=cert.certified,
            evaluations=cert.evaluations,
            kinematics_calls=provider.calls,
            min_clearance=cert.min_clearance,
            witness=cert.witness,
            face=face,
            reason=reason,
            certificate=cert,
            derivative_tests=cert.second_tests,
        )

    def check_path(self, waypoints, target, *, record: bool = False) -> PathVisibilityResult:
        """Check a piecewise-linear path segment by segment, stopping at the first failure.

        Args:
            waypoints: ``(M, nq)`` configurations, ``M >= 2``, within the limits.
            target: the target in the base frame [m].
            record: keep each segment's bisection tree.
        """
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[0] < 2 or wp.shape[1] != self.robot.nq:
            raise ConfigurationError(
                f"waypoints must have shape (M, {self.robot.nq}) with M >= 2, got {wp.shape}"
            )
        qs = [self.robot.check_q(q, within_limits=True, name=f"waypoints[{i}]")
              for i, q in enumerate(wp)]
        P = self._check_target(target)
        results = []
        for i in range(len(qs) - 1):
            result = self._check(qs[i], qs[i + 1], P, record)
            results.append(result)
            if not result.visible:
                break
        failed = None if results[-1].visible else len(results) - 1
        return PathVisibilityResult(
            visible=failed is None,
            failed_segment=failed,
            segments=tuple(results),
            evaluations=sum(r.evaluations for r in results),
            kinematics_calls=sum(r.kinematics_calls for r in results),
            min_clearance=min(r.min_clearance for r in results),
            reason=results[-1].reason if failed is not None else _REASONS[Outcome.CERTIFIED],
        )

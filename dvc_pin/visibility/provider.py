"""The visibility check's provider for the engine: the frustum's clearance and ℓ."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from dvc_pin.certifier import Provider
from dvc_pin.travel.target import clearance_stays_positive, paper_radii
from dvc_pin.travel.target_fast import bound_tight_and_accel, end_acceleration

if TYPE_CHECKING:
    from dvc_pin.visibility.checker import VisibilityChecker

__all__ = ["FrustumProvider"]


class FrustumProvider(Provider):
    """One check's clearance and bound model (one channel: the frustum).

    Made by :meth:`VisibilityChecker.provider` for one target; it holds the state of one
    check (the segment's direction, the last bound's ``A``) and a Pinocchio ``Data`` of
    the calling thread, so two checks never share either.
    """

    n_channels = 1

    def __init__(self, checker: VisibilityChecker, target: np.ndarray, data: pin.Data):
        chain = checker.chain
        self.model = checker.robot.model
        self.data = data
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
        self.has_second_test = checker.derivative_test
        self.calls = 0
        self._accel: tuple[Any, Any, float] = (None, None, 0.0)
        self.direction: np.ndarray | None = None
        self._pivot = 0
        self._pivot_inv = 0.0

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
        """The one channel's name."""
        return "frustum"

    @property
    def last_accel(self) -> float:
        """``A >= |dv/ds|`` of the last piece :meth:`bound` was called on (0 before)."""
        return float(self._accel[2])

    def evaluate(self, q: np.ndarray, channels: np.ndarray, s: float = 0.0):
        """Clearance ``d(q)`` of the frustum, and the payload the tight bound needs.

        ``d = min_k (n̂_k · p - c_k)`` with ``p = Rᵀ (P - c)`` the target in the camera
        frame (:class:`~dvc_pin.camera.Frustum`). The payload: the joint fields ``X`` at
        the target, their norms ``ρ`` and the exact ``|dv/ds|`` along the segment.
        """
        self.calls += 1
        if self.tight:
            J = pin.computeFrameJacobian(
                self.model, self.data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            if J.ndim == 1:  # Pinocchio returns a 1-D array for a one-joint robot
                J = J.reshape(6, 1)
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
        """ℓ on ``[q_a, q_b]``: Eq. (4) (``bound="paper"``) or the tight bound (:mod:`dvc_pin.travel`)."""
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
        """The derivative test (:func:`~dvc_pin.travel.target.clearance_stays_positive`) per face."""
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

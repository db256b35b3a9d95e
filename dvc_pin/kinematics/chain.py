"""The chain of joints that moves a frame, its constant geometry, and batched FK.

Only the joints that *support* a frame move it (Pinocchio's ``model.supports`` of the
frame's parent joint; e.g. the Panda's two finger joints do not move its hand). A
:class:`CameraChain` lists them base to tip with what every bound of the package needs
of them: their configuration indices, their kind, the invariant hops between their
origins, and their axes (read through :func:`~dvc_pin.kinematics.axes.local_axis`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from dvc_pin._blas import thin_matmul
from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics.axes import local_axis
from dvc_pin.kinematics.robot import Robot

__all__ = ["CameraChain", "camera_chain"]


class _Link(NamedTuple):
    """One supporting joint for batched FK: placement in its parent, kind, axis, K, K²."""

    rotation: np.ndarray
    translation: np.ndarray
    revolute: bool
    axis: np.ndarray
    K: np.ndarray
    K2: np.ndarray
    q_index: int


@dataclass(frozen=True, eq=False)
class CameraChain:
    """The joints that move a frame, base to tip, and their constant geometry.

    Attributes:
        frame: the frame's name; ``frame_id`` its Pinocchio index.
        joint_ids: Pinocchio joint indices of the supporting joints (base first).
        q_index: ``(m,)`` their indices in the configuration vector (and in ``v``).
        revolute: ``(m,)`` True for revolute, False for prismatic.
        hops: ``(m,)`` ``|jMi[k].translation|``: the distance from joint ``k-1``'s
            origin to joint ``k``'s origin at ``q_k = 0``, fixed in link ``k-1`` (hops[0]
            is unused).
        reach: ``(m,)`` ``max(|lower|, |upper|)`` for a prismatic joint (how far its
            origin can slide from the ``q = 0`` position), 0 for a revolute one.
        origins: ``(m, 3)`` joint origins with their own ``q_k = 0``, base frame, at the
            configuration ``q = 0`` clipped to the limits (axis 1's is valid always).
        axes: ``(m, 3)`` unit joint axes at that configuration.
    """

    frame: str
    frame_id: int
    joint_ids: tuple[int, ...]
    q_index: np.ndarray
    revolute: np.ndarray
    hops: np.ndarray
    reach: np.ndarray
    origins: np.ndarray
    axes: np.ndarray
    links: tuple[_Link, ...] = field(default=(), repr=False)
    tip_rotation: np.ndarray = field(default_factory=lambda: np.eye(3), repr=False)
    tip_translation: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)

    @property
    def m(self) -> int:
        """Number of supporting joints."""
        return len(self.joint_ids)

    def poses(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poses ``(R, t)`` of the frame, ``(N, 3, 3)`` and ``(N, 3)``, at each row of ``qs``.

        Batched forward kinematics: a product of exponentials over the supporting joints,
        ``T = Π_k (M_k exp(q_k ŝ_k)) · T_tip`` with ``M_k`` the joint placement in its
        parent and ``exp`` Rodrigues' formula ``I + sin q K + (1 - cos q) K²`` for a
        revolute joint (a translation ``q z`` for a prismatic one), vectorised with numpy
        over the rows. It agrees with Pinocchio's FK to rounding (tested) and is what
        dense sampling uses. Every product by a constant matrix is one matrix product over
        all rows (the ``(N, 3, 3)`` rotations stacked as ``(3N, 3)``), and a revolute
        joint's ``R exp(q K) = R + sin q (R K) + (1 − cos q) (R K²)``, so no per-row 3×3
        product is made. The products run on one BLAS thread (:func:`~dvc_pin._blas.thin_matmul`).
        """
        qs = np.asarray(qs, dtype=float)
        n = qs.shape[0]
        R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        t = np.zeros((n, 3))

        for link in self.links:
            t = t + _times(R, link.translation[:, None])[..., 0]
            R = _times(R, link.rotation)
            qk = qs[:, link.q_index]
            if link.revolute:
                R = (R + np.sin(qk)[:, None, None] * _times(R, link.K)
                     + (1.0 - np.cos(qk))[:, None, None] * _times(R, link.K2))
            else:
                t = t + _times(R, link.axis[:, None])[..., 0] * qk[:, None]
        t = t + _times(R, self.tip_translation[:, None])[..., 0]
        R = _times(R, self.tip_rotation)
        return R, t

    def point_in_frame(self, qs: np.ndarray, point: np.ndarray) -> np.ndarray:
        """``(N, 3)``: the world ``point`` in the frame's coordinates, ``Rᵀ (point − t)``, per row of ``qs``.

        What :meth:`poses` gives, computed on the point instead of the pose: the inverse
        of ``T = Π_k (M_k exp(q_k ŝ_k)) · T_tip`` applied to the point, factor by factor
        from the base, ``x ← R_kᵀ (x − t_k)`` for a placement ``M_k = (R_k, t_k)`` and
        ``x ← exp(−q_k K) x = x − sin q_k K x + (1 − cos q_k) K² x`` for a revolute joint
        (``x − q_k a_k`` for a prismatic one along ``a_k``). A revolute joint costs one
        ``(N, 3) × (3, 9)`` product (rows ``x`` times ``[R_k, R_k K, R_k K²]``, as ``Kᵀ = −K``
        and ``K²`` is symmetric), not the ``(3N, 3)`` products of the rotation: a third
        of the arithmetic. It agrees with ``poses`` to rounding (tested).
        """
        qs = np.asarray(qs, dtype=float)
        x = np.broadcast_to(np.asarray(point, dtype=float), (qs.shape[0], 3))
        for link, stacked in zip(self.links, self._point_factors(), strict=True):
            y = thin_matmul(x - link.translation, stacked)  # (N, 9): x R_k, x R_k K, x R_k K²
            qk = qs[:, link.q_index]
            if link.revolute:
                x = y[:, :3] + np.sin(qk)[:, None] * y[:, 3:6] + (1.0 - np.cos(qk))[:, None] * y[:, 6:]
            else:
                x = y[:, :3] - qk[:, None] * link.axis
        return thin_matmul(x - self.tip_translation, self.tip_rotation)

    def _point_factors(self) -> tuple[np.ndarray, ...]:
        """Per link ``[R_k, R_k K, R_k K²]`` as one ``(3, 9)`` matrix (made once)."""
        have = self.__dict__.get("_factors")
        if have is None:
            have = tuple(np.hstack([link.rotation, link.rotation @ link.K, link.rotation @ link.K2])
                         for link in self.links)
            object.__setattr__(self, "_factors", have)
        return have

    def poses_and_jacobians(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`poses` and the frame's geometric Jacobians, ``(N, 6, m)``, world-aligned.

        Column ``k`` is the twist of the frame (linear velocity of its origin, then angular
        velocity, both in world axes) per unit rate of supporting joint ``k`` (the
        configuration index ``q_index[k]``): ``(z_k × (t − o_k), z_k)`` for a revolute joint
        with world axis ``z_k`` through ``o_k``, ``(z_k, 0)`` for a prismatic one: Pinocchio's
        ``LOCAL_WORLD_ALIGNED`` frame Jacobian restricted to these columns (tested).
        """
        qs = np.asarray(qs, dtype=float)
        n = qs.shape[0]
        R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        t = np.zeros((n, 3))
        axes = np.empty((self.m, n, 3))
        origins = np.empty((self.m, n, 3))

        for k, link in enumerate(self.links):  # the products of :meth:`poses`, in its order
            t = t + _times(R, link.translation[:, None])[..., 0]
            R = _times(R, link.rotation)
            axes[k] = _times(R, link.axis[:, None])[..., 0]  # exp(q K) keeps the joint's axis
            origins[k] = t
            qk = qs[:, link.q_index]
            if link.revolute:
                R = (R + np.sin(qk)[:, None, None] * _times(R, link.K)
                     + (1.0 - np.cos(qk))[:, None, None] * _times(R, link.K2))
            else:
                t = t + axes[k] * qk[:, None]
        t = t + _times(R, self.tip_translation[:, None])[..., 0]
        R = _times(R, self.tip_rotation)
        J = np.zeros((n, 6, self.m))
        rev = np.array([bool(link.revolute) for link in self.links], dtype=bool)
        z, r = axes[rev], t - origins[rev]  # (revolute links, n, 3): one cross product for all
        linear = np.stack([z[..., 1] * r[..., 2] - z[..., 2] * r[..., 1],
                           z[..., 2] * r[..., 0] - z[..., 0] * r[..., 2],
                           z[..., 0] * r[..., 1] - z[..., 1] * r[..., 0]], axis=-1)
        J[:, :3, rev] = np.transpose(linear, (1, 2, 0))
        J[:, 3:, rev] = np.transpose(z, (1, 2, 0))
        J[:, :3, ~rev] = np.transpose(axes[~rev], (1, 2, 0))
        return R, t, J


def _times(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``R @ M`` for stacked rotations ``R`` (``(N, 3, 3)``) and one constant ``M``, on one BLAS thread."""
    return thin_matmul(R.reshape(-1, 3), M).reshape(R.shape[:-1] + M.shape[1:])


def camera_chain(robot: Robot, frame: str) -> CameraChain:
    """The :class:`CameraChain` of ``frame`` on ``robot`` (raises ``UnknownFrameError``)."""
    model = robot.model
    frame_id = robot.frame_id(frame)
    parent = model.frames[frame_id].parentJoint
    joint_ids = tuple(int(j) for j in model.supports[parent] if j > 0)
    if not joint_ids:
        raise BadParameterError(f"frame {frame!r} is fixed to the base: no joint moves it")
    q_index = np.array([model.idx_qs[j] for j in joint_ids], dtype=np.intp)
    revolute = np.array([robot.revolute[j - 1] for j in joint_ids])
    hops = np.array([np.linalg.norm(model.jointPlacements[j].translation) for j in joint_ids])
    lower, upper = robot.lower[q_index], robot.upper[q_index]
    reach = np.where(revolute, 0.0, np.maximum(np.abs(lower), np.abs(upper)))
    data = model.createData()
    q0 = np.clip(np.zeros(robot.nq), robot.lower, robot.upper)
    pin.forwardKinematics(model, data, q0)
    origins = np.empty((len(joint_ids), 3))
    axes = np.empty((len(joint_ids), 3))
    local = [local_axis(model, j) for j in joint_ids]
    for k, j in enumerate(joint_ids):
        oMi = data.oMi[j]
        z = oMi.rotation @ local[k]
        z /= np.linalg.norm(z)
        origins[k] = oMi.translation - (0.0 if revolute[k] else q0[q_index[k]]) * z
        axes[k] = z
    for arr in (q_index, revolute, hops, reach, origins, axes):
        arr.setflags(write=False)
    links = []
    for k, j in enumerate(joint_ids):
        placement = model.jointPlacements[j]
        z = local[k]
        K = np.array([[0.0, -z[2], z[1]], [z[2], 0.0, -z[0]], [-z[1], z[0], 0.0]])
        links.append(_Link(placement.rotation.copy(), placement.translation.copy(),
                           bool(revolute[k]), z, K, K @ K, int(q_index[k])))
    tip = model.frames[frame_id].placement
    return CameraChain(frame, frame_id, joint_ids, q_index, revolute, hops, reach, origins, axes,
                       tuple(links), tip.rotation.copy(), tip.translation.copy())

"""Every pair's travel bound ℓ, the configuration-independent part (built once per checker).

A pair's ℓ is assembled from *directions* of :class:`~dvc_pin.travel.body.MotionBounds`
(a robot geometry's points, and the body they travel relative to):

- an obstacle pair ``(a, obstacle)`` has one: ``a``'s points in the world;
- a self pair ``(a, b)`` has two: ``b``'s points seen from ``a``'s body, and ``a``'s
  seen from ``b``'s. Eq. (1) holds in either body's frame, where the other body is
  still, so the smaller of the two is a valid ℓ.

:class:`PairTravel` holds, per pair, the two directions (the same one twice for an
obstacle pair), the rows of the config-independent radii they select, and the masks
that fold a segment's joint steps into the segment bound. The per-check providers
(:mod:`dvc_pin.collision.bounds`) read them and never write.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from dvc_pin.travel.body import MotionBounds, SupportPoints, support_points

__all__ = ["PairTravel"]


class PairTravel:
    """Per-pair data of the travel bounds ℓ of a checker's channels.

    Args:
        model: the robot's Pinocchio model.
        geometry_model: the checker's geometry model (robot geometries first).
        n_robot: how many of its geometries are the robot's.
        pairs: the channels' pairs ``(a, b)`` (``b >= n_robot``: an obstacle).

    Attributes:
        bounds: the :class:`~dvc_pin.travel.body.MotionBounds` of the directions.
        directions: ``(pairs, 2)`` each pair's two direction indices into ``bounds``
            (equal for an obstacle pair).
        has_self: True when some pair has two different directions (a self pair).
        independent_1: ``(pairs, n)`` the config-independent radii ``r_j`` of each pair's
            first direction, masked to its joints (so ``ℓ = independent_1 @ |Δq|``).
        independent_2: the same for the second direction.
        flat_mask_1: ``(G n, pairs)``: column ``c`` is pair ``c``'s first direction's
            joint mask, placed at its geometry's ``n`` radii of a raveled ``(G, n)`` ``D``.
        flat_mask_2: the same for the second direction.
        flat_mask_12: ``(G n, 2 pairs)`` both side by side when ``has_self`` (one product
            gives both directions' sums), else ``flat_mask_1``.
        flat_joint: ``(G n,)`` the joint column of each raveled entry.
        prismatic: ``(n,)`` True for a prismatic joint (its radius column is 1).
        any_prismatic: ``prismatic.any()``.
    """

    def __init__(
        self,
        model: pin.Model,
        geometry_model: pin.GeometryModel,
        n_robot: int,
        pairs: Sequence[tuple[int, int]],
    ):
        robot = list(geometry_model.geometryObjects)[:n_robot]
        supports = []
        for g in robot:
            points, radius = support_points(g.geometry, g.placement)
            supports.append(SupportPoints(int(g.parentJoint), points, radius))
        joints = [int(g.parentJoint) for g in robot]
        directions: list[tuple[int, int]] = []
        index: dict[tuple[int, int], int] = {}

        def direction(g: int, ref_joint: int) -> int:
            key = (g, ref_joint)
            if key not in index:
                index[key] = len(directions)
                directions.append(key)
            return index[key]

        dir1, dir2 = [], []
        for a, b in pairs:
            if b >= n_robot:  # obstacle pair: a's travel in the world
                d = direction(a, 0)
                dir1.append(d)
                dir2.append(d)
            else:  # self pair: b seen from a's body, and a seen from b's
                dir1.append(direction(b, joints[a]))
                dir2.append(direction(a, joints[b]))
        self._dir1 = np.array(dir1, dtype=np.intp)
        self._dir2 = np.array(dir2, dtype=np.intp)
        self.directions = np.stack([self._dir1, self._dir2], axis=1)
        self.directions.flags.writeable = False
        self.bounds = bounds = MotionBounds(model, supports, directions)
        self.has_self = bool(np.any(self._dir1 != self._dir2))
        self.independent_1 = bounds.dir_independent[self._dir1]
        self.independent_2 = bounds.dir_independent[self._dir2]
        G, n = bounds.r_independent.shape
        flat = np.zeros((len(directions), G * n))
        for i, g in enumerate(bounds.dir_geom):
            flat[i, g * n:(g + 1) * n] = bounds.dir_mask[i]
        self.flat_directions = np.ascontiguousarray(flat.T)  # (G n, directions): each one's joints
        self.flat_mask_1 = np.ascontiguousarray(flat[self._dir1].T)
        self.flat_mask_2 = np.ascontiguousarray(flat[self._dir2].T)
        self.flat_mask_12 = (
            np.ascontiguousarray(np.concatenate([self.flat_mask_1, self.flat_mask_2], axis=1))
            if self.has_self else self.flat_mask_1
        )
        self.flat_joint = np.tile(np.arange(n), G)
        self.prismatic = ~bounds.revolute
        self.any_prismatic = bool(self.prismatic.any())

    def independent_bound(self, steps: np.ndarray, channels: np.ndarray) -> np.ndarray:
        """Config-independent ℓ of ``channels`` for joint steps ``|Δq_j|``: ``Σ_j |Δq_j| r_j``.

        For a self pair, the smaller of its two directions'.
        """
        ell = self.independent_1[channels] @ steps
        if self.has_self:
            ell = np.minimum(ell, self.independent_2[channels] @ steps)
        return ell

    def segment_bound(
        self, D_a: np.ndarray, D_b: np.ndarray, steps: np.ndarray, channels: np.ndarray
    ) -> np.ndarray:
        """Segment ℓ of ``channels`` from (upper bounds on) the radii ``D`` at a piece's ends.

        ``Σ_j |Δq_j| min(r_j, tent(D_a, D_b, T_j))`` per direction
        (:meth:`~dvc_pin.travel.body.MotionBounds.segment_radii`); for a self pair, the
        smaller of its two directions'.
        """
        b = self.bounds
        radius = b.segment_radii(D_a, D_b, steps)
        per_direction = (b.dir_mask * radius[b.dir_geom]) @ steps
        tight = per_direction[self._dir1[channels]]
        if self.has_self:
            tight = np.minimum(tight, per_direction[self._dir2[channels]])
        return tight

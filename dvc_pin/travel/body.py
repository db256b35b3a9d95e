r"""How far any point of a robot geometry can travel along a joint-space segment.

These are the ℓ of Schwarzer et al.'s Eq. (1) for the collision check
(:mod:`dvc_pin.collision`). Notation: the segment is ``q(s) = q_a + s Δq``, ``s`` in
[0, 1]; joint ``j`` has unit axis ``z_j`` through the origin ``o_j`` of its Pinocchio
joint frame; ``S(b)`` is the set of joints that support body ``b`` (Pinocchio's
``model.supports``, the universe excluded).

**Velocity of a point.** A point ``x`` fixed on body ``b`` moves, relative to another
body ``a`` (the world for an obstacle pair), with

    dx/ds = Σ_{j ∈ S(a) Δ S(b)} ± Δq_j X_j(x),   X_j(x) = z_j × (x − o_j) (revolute), z_j (prismatic),

(the joints above both bodies move them rigidly together and drop out; only the joints
on the tree path between them, the symmetric difference, remain). Hence
``|dx/ds| ≤ Σ_j |Δq_j| dist(x, axis_j)`` (1 for a prismatic joint), and the travel is

    ℓ = max_x ∫₀¹ |dx/ds| ds ≤ Σ_j |Δq_j| ∫₀¹ R_j(s) ds,   R_j(s) = max_{x ∈ g} dist(x(s), axis_j(s)).

Both the bounds below bound ``∫ R_j``; the checker takes, per joint, the smaller.

**Geometry support.** Every geometry ``g`` is enclosed in ``conv(P) ⊕ B(ρ)`` for a
point set ``P`` fixed in its joint frame: a box's 8 vertices (ρ = 0); a convex hull's
vertices (ρ = 0; beyond 16 vertices, the 8 corners of their bounding box in the
geometry's frame); a sphere's centre (ρ = r); a capsule's segment ends (ρ = r); a
cylinder's circumscribed octagonal prism (16 points, ρ = 0). Distances to a line or to
a point are convex in ``x``, so their maximum over ``g`` is at most their maximum over
``P`` plus ρ: the radii below are computed on ``P``.

**Config-independent radius** ``r_j`` (:func:`hop_lengths`, :class:`MotionBounds`).
For the geometry's own joint ``k`` (revolute), ``dist(x, axis_k)`` never changes (both
are fixed in link ``k``): ``r_k = max_P dist(p, axis_k) + ρ``. For another joint ``j``,
``dist(x, axis_j) ≤ |x − o_j| ≤ |x − o_k| + |o_k − o_j|``; ``|x − o_k| ≤ ρ_k =
max_P |p| + ρ`` is constant, and ``|o_k − o_j|`` is at most the sum of the *hops*
``|o_m − o_parent(m)|`` along the tree path from ``k`` to ``j``. Each hop is
invariant: ``o_m`` (on axis ``m``) and ``o_parent(m)`` are both fixed in link
``parent(m)`` — for a prismatic ``m`` its origin slides, and the hop is the largest
over its joint limits (the distance is convex in ``q_m``, so an end of the range).
Any other point of each axis works as well (every point of axis ``m`` is fixed in
links ``parent(m)`` and ``m``); a second chain takes each axis's point nearest its
parent's (shorter hops where joint origins sit offset along their axes, as on the UR
arms), and ``r_j`` is the smaller of the two chains' values.

**Segment radius** (tighter on short segments). ``R_j(s)`` changes only through the
joints between axis ``j`` and the body (the path ``P(j, b) = (S(j) Δ S(b)) \ {j}``:
turning joint ``j`` itself keeps the distance to its own axis), and
``|d dist(x, axis_j)/ds| ≤ Σ_{m ∈ P(j, b)} |Δq_m| r_m =: T_j``. So ``R_j`` is
``T_j``-Lipschitz with exact values ``D_a = R_j(0)``, ``D_b = R_j(1)`` computed at the
segment's ends, and ``R_j(s) ≤ min(D_a + T_j s, D_b + T_j (1 − s))``, whose integral
(the "tent" :func:`tent_integral`) bounds ``∫ R_j``. The smaller of this and ``r_j``
is used for each joint.

**Radii inside a checked segment.** ``R_j`` is ``T_j``-Lipschitz on the whole checked
segment too (``T_j`` from its ``Δq``), so ``D`` computed at its two ends bounds ``R_j``
at every inner sample by ``min(D(0) + T_j s, D(1) + T_j (1 − s))``; the tent integral
stays a bound when fed such upper bounds (it increases with ``D_a`` and ``D_b``). The
checker's ``bound="tight"`` does this (two radii computations per check);
``bound="exact"`` recomputes ``D`` at every sample.

**Self pairs.** For two robot geometries the relative motion is bounded twice — the
points of ``g_2`` seen from ``g_1``'s body and those of ``g_1`` seen from ``g_2``'s —
with the joints of ``S(g_1) Δ S(g_2)`` only; the smaller is a valid ℓ (Eq. (1) holds
in either body's frame, where the other body is still).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics.axes import is_prismatic, local_axis
from dvc_pin.travel.tent import tent_integral

__all__ = [
    "MotionBounds",
    "SupportPoints",
    "hop_lengths",
    "path_joints",
    "support_points",
]


@dataclass(frozen=True)
class SupportPoints:
    """A geometry enclosed in ``conv(points) ⊕ B(radius)``, points in its joint's frame."""

    joint: int
    points: np.ndarray
    radius: float


def _octagon_prism(radius: float, half_length: float) -> np.ndarray:
    # A regular octagon circumscribing the circle: vertices at radius / cos(pi / 8).
    angles = np.arange(8) * (np.pi / 4)
    rc = radius / np.cos(np.pi / 8)
    ring = np.stack([rc * np.cos(angles), rc * np.sin(angles)], axis=1)
    return np.concatenate([np.c_[ring, np.full(8, -half_length)], np.c_[ring, np.full(8, half_length)]])


def support_points(geometry, placement: pin.SE3, max_vertices: int = 16) -> tuple[np.ndarray, float]:
    """Points ``P`` and radius ρ with ``geometry ⊂ conv(P) ⊕ B(ρ)``, in the parent frame.

    ``placement`` is the geometry's pose in its parent (joint) frame. A convex or mesh
    geometry with more than ``max_vertices`` vertices is represented by the 8 corners of
    its vertices' bounding box in its own frame (it encloses the hull, hence the shape):
    the radii cost grows with the points, and a hull of 170 vertices would dominate a
    check's time for little gain.

    Raises:
        BadParameterError: a coal geometry type without a known enclosure.
    """
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, dtype=float)
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        radius = 0.0
    elif isinstance(geometry, coal.Sphere):
        local, radius = np.zeros((1, 3)), float(geometry.radius)
    elif isinstance(geometry, coal.Capsule):
        half = float(geometry.halfLength)
        local, radius = np.array([[0, 0, -half], [0, 0, half]], dtype=float), float(geometry.radius)
    elif isinstance(geometry, coal.Cylinder):
        local, radius = _octagon_prism(float(geometry.radius), float(geometry.halfLength)), 0.0
    elif isinstance(geometry, (coal.ConvexBase, coal.BVHModelBase)):
        if isinstance(geometry, coal.ConvexBase):
            vertices = np.array(geometry.points(), dtype=float).reshape(-1, 3)
        else:
            vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
        if len(vertices) > max_vertices:  # the vertices' bounding box in the geometry frame
            lo, hi = vertices.min(0), vertices.max(0)
            corners = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
            vertices = np.array([[(lo, hi)[c][i] for i, c in enumerate(k)] for k in corners])
        local, radius = vertices, 0.0
    else:
        raise BadParameterError(
            f"no motion bound for a {type(geometry).__name__} robot geometry; use a box, "
            "sphere, capsule, cylinder, convex or mesh"
        )
    points = local @ placement.rotation.T + placement.translation
    return points, radius


def hop_lengths(model: pin.Model) -> np.ndarray:
    """``hop[m]`` bounds ``|o_m − o_parent(m)|`` in every configuration (``hop[0] = 0``).

    For a revolute joint, its origin sits in the parent's frame at the joint placement,
    so the hop is the placement's length. For a prismatic joint the origin slides by
    ``q_m`` along the axis; the hop is the larger of its values at the two limits (the
    distance is convex in ``q_m``).
    """
    hops = np.zeros(model.njoints)
    for m in range(1, model.njoints):
        t = np.asarray(model.jointPlacements[m].translation, dtype=float)
        joint = model.joints[m]
        if is_prismatic(joint):
            axis = local_axis(model, m)
            rotation = model.jointPlacements[m].rotation
            lo = model.lowerPositionLimit[joint.idx_q]
            hi = model.upperPositionLimit[joint.idx_q]
            hops[m] = max(np.linalg.norm(t + rotation @ axis * v) for v in (lo, hi))
        else:
            hops[m] = np.linalg.norm(t)
    return hops


def _ancestors(model: pin.Model, j: int) -> list[int]:
    """``[j, parent(j), …, 0]``."""
    chain = [j]
    while chain[-1] != 0:
        chain.append(int(model.parents[chain[-1]]))
    return chain


def path_joints(model: pin.Model, body_a: int, body_b: int) -> list[int]:
    """Joints on the tree path between the bodies moved by joints ``body_a``, ``body_b``.

    That is ``S(a) Δ S(b)``, the universe excluded: the joints whose motion changes the
    relative pose of the two bodies.
    """
    sa, sb = set(_ancestors(model, body_a)), set(_ancestors(model, body_b))
    return sorted((sa ^ sb) - {0})


def _feet_chain(model: pin.Model, revolute: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A second chain of axis points: each revolute axis's foot of its parent's point.

    ``p_0`` is the world origin; for a revolute joint ``m``, ``p_m`` is the point of
    axis ``m`` nearest ``p_parent(m)`` (any point of the axis is fixed in both link
    ``parent(m)`` and link ``m``, so ``|p_m − p_parent(m)|`` is the same in every
    configuration, and is computed at one); a prismatic joint keeps its origin and the
    origin hop over its limits. Returns the hops and, per joint, ``p_m`` in joint
    ``m``'s own frame (0 for the origin).
    """
    data = model.createData()
    q0 = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    pin.forwardKinematics(model, data, q0)
    origin_hops = hop_lengths(model)
    points = [np.zeros(3)]  # world positions of p_m at q0
    hops = np.zeros(model.njoints)
    offsets = np.zeros((model.njoints, 3))
    for m in range(1, model.njoints):
        oMi = data.oMi[m]
        parent_point = points[model.parents[m]]
        if revolute[m - 1]:
            z = oMi.rotation @ local_axis(model, m)
            o = oMi.translation
            foot = o + ((parent_point - o) @ z) * z
            hops[m] = float(np.linalg.norm(foot - parent_point))
            offsets[m] = oMi.actInv(foot)
            points.append(foot)
        else:
            # the origin hop bound holds from the parent's origin; from another point of
            # the parent add the distance between the two (both fixed in the parent)
            parent_origin = data.oMi[model.parents[m]].translation if model.parents[m] else np.zeros(3)
            hops[m] = origin_hops[m] + float(np.linalg.norm(parent_point - parent_origin))
            points.append(np.asarray(oMi.translation, dtype=float).copy())
    return hops, offsets


def _tree_hops(model: pin.Model, hops: np.ndarray, k: int, j: int) -> float:
    """Sum of hops along the tree path between joint origins ``o_k`` and ``o_j``."""
    ak, aj = _ancestors(model, k), _ancestors(model, j)
    common = next(m for m in ak if m in set(aj))
    total = 0.0
    for chain in (ak, aj):
        for m in chain:
            if m == common:
                break
            total += hops[m]
    return total


class MotionBounds:
    """Travel bounds ℓ for a list of (moving body, reference body) *directions*.

    Args:
        model: the Pinocchio model (1-dof joints only).
        supports: one :class:`SupportPoints` per robot geometry.
        directions: ``(points_index, reference_joint)`` pairs: the travel of the points of
            ``supports[points_index]`` relative to the body moved by ``reference_joint``
            (0 = the world, for obstacles).

    Per sample, :meth:`radii` turns Pinocchio's joint placements into ``D`` (geometry ×
    joint: the largest distance of the geometry to each joint axis); :meth:`bound` maps
    ``D`` at both ends and ``|Δq|`` to ℓ for chosen directions.
    """

    def __init__(self, model: pin.Model, supports: list[SupportPoints], directions: list[tuple[int, int]]):
        n = model.njoints - 1
        self.n = n
        self.idx_q = np.array([model.joints[j].idx_q for j in range(1, model.njoints)])
        revolute = np.array([not is_prismatic(model.joints[j]) for j in range(1, model.njoints)])
        self.revolute = revolute
        self.local_axes = np.array([local_axis(model, j) for j in range(1, model.njoints)])
        hops = hop_lengths(model)
        self.hops = hops
        G = len(supports)
        # points stacked, per geometry contiguous (none at all for a robot without geometry)
        counts = [len(s.points) for s in supports]
        self.starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)[:G]
        self.points_local = np.concatenate([s.points for s in supports]) if G else np.zeros((0, 3))
        self.point_joint = np.concatenate([np.full(len(s.points), s.joint) for s in supports]) if G \
            else np.zeros(0, dtype=int)
        self.rho = np.array([s.radius for s in supports], dtype=float)
        self._n_points = len(self.points_local)
        self._points_h = np.c_[self.points_local, np.ones(self._n_points)].T  # (4, Np)
        self._point_range = np.arange(self._n_points)
        self._prismatic = ~revolute
        # Config-independent radii r[g, j] (joint j = 1..n at column j-1), the smaller
        # over two chains of axis points: the joint origins, and the feet chain.
        feet_hops, feet_offset = _feet_chain(model, revolute)
        r = np.zeros((G, n))
        for g, sup in enumerate(supports):
            k = sup.joint
            rho_k = float(np.max(np.linalg.norm(sup.points, axis=1))) + sup.radius
            rho_feet = float(np.max(np.linalg.norm(sup.points - feet_offset[k], axis=1))) + sup.radius
            for j in range(1, n + 1):
                if not revolute[j - 1]:
                    r[g, j - 1] = 1.0
                elif j == k:
                    a = self.local_axes[j - 1]
                    p = sup.points
                    d = np.linalg.norm(p - np.outer(p @ a, a), axis=1)
                    r[g, j - 1] = float(d.max()) + sup.radius
                else:
                    r[g, j - 1] = min(
                        rho_k + _tree_hops(model, hops, k, j),
                        rho_feet + _tree_hops(model, feet_hops, k, j),
                    )
        self.r_independent = r
        # Slopes of the segment radii: T[g, j] = Σ_m pm[g, j, m] |Δq_m|.
        pm = np.zeros((G, n, n))
        for g, sup in enumerate(supports):
            for j in range(1, n + 1):
                for m in path_joints(model, j, sup.joint):
                    if m != j:
                        pm[g, j - 1, m - 1] = r[g, m - 1]
        self.slope_matrix = pm
        # Directions: geometry index and a joint mask.
        self.dir_geom = np.array([d[0] for d in directions], dtype=np.intp)
        mask = np.zeros((len(directions), n))
        for i, (g, ref) in enumerate(directions):
            for j in path_joints(model, supports[g].joint, ref):
                mask[i, j - 1] = 1.0
        self.dir_mask = mask
        self.dir_independent = mask * r[self.dir_geom]

    def radii(self, data: pin.Data) -> np.ndarray:
        """``D[g, j]``: largest distance of geometry ``g`` to joint ``j``'s axis, at ``data``'s FK.

        Exact on the support points (plus ρ); prismatic columns are 1 (their unit field).
        With the axis through ``o`` along unit ``z``, ``dist(x)² = |x − o|² − ((x − o)·z)²``.
        """
        return self.radii_of(np.array([[M.homogeneous for M in data.oMi]]))[0]

    def radii_of(self, H: np.ndarray) -> np.ndarray:
        """:meth:`radii` for ``(c, njoints, 4, 4)`` joint placements of ``c`` configurations."""
        c = H.shape[0]
        if self._n_points == 0:  # no geometry: no radii
            return np.zeros((c, 0, self.n))
        # every point in every joint's frame, then each point's own joint: (c, Np, 3)
        W = (H[:, :, :3, :].reshape(-1, 4) @ self._points_h).reshape(c, -1, 3, self._n_points)
        W = W[:, self.point_joint, :, self._point_range].transpose(1, 0, 2)
        origins = H[:, 1:, :3, 3]  # (c, n, 3)
        axes = (H[:, 1:, :3, :3] @ self.local_axes[:, :, None])[..., 0]
        along = W @ axes.transpose(0, 2, 1) - (origins * axes).sum(2)[:, None, :]
        rel_sq = (
            (W * W).sum(2)[:, :, None]
            - 2.0 * (W @ origins.transpose(0, 2, 1))
            + (origins * origins).sum(2)[:, None, :]
        )
        dist_sq = rel_sq - along * along
        D = np.sqrt(np.maximum(np.maximum.reduceat(dist_sq, self.starts, axis=1), 0.0))
        D += self.rho[:, None]
        if self._prismatic.any():
            D[:, :, self._prismatic] = 1.0
        return D

    def joint_steps(self, dq: np.ndarray) -> np.ndarray:
        """``|Δq_j|`` per joint (column order of ``D``) from a configuration difference."""
        return np.abs(np.asarray(dq, dtype=float))[self.idx_q]

    def independent(self, steps: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Config-independent ℓ of ``directions``: ``Σ_j |Δq_j| r_j`` (``steps`` = |Δq_j|)."""
        return self.dir_independent[directions] @ steps

    def segment_radii(self, D_a: np.ndarray, D_b: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """``(G, n)`` bounds on ``∫ R_j ds``: ``min(r_j, tent(D_a, D_b, T_j))``."""
        slope = self.slope_matrix @ steps  # (G, n)
        # + 1e-12: a function Lipschitz with ``slope`` is Lipschitz with the larger value
        # too, and the tent is then never the L = 0 case (the engine path does the same).
        radius = np.minimum(self.r_independent, tent_integral(D_a, D_b, slope + 1e-12))
        if self._prismatic.any():
            radius[:, self._prismatic] = 1.0
        return radius

    def segment(
        self, D_a: np.ndarray, D_b: np.ndarray, steps: np.ndarray, directions: np.ndarray
    ) -> np.ndarray:
        """ℓ of ``directions`` from the segment's ends: ``Σ_j |Δq_j| min(r_j, tent_j)``."""
        radius = self.segment_radii(D_a, D_b, steps)
        return (self.dir_mask[directions] * radius[self.dir_geom[directions]]) @ steps

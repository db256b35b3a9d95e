r"""Cheap lower bounds on the distances of primitive pairs, for many configurations at once.

At a bisection midpoint, :func:`~dvc_pin.collision.batch.check_batch` needs a lower
bound of each open pair's distance, not the distance itself. A bound computed in a
few array operations over all midpoints of a level serves where it is clear of the
failure level, and saves a coal query (~3 µs from Python); this module gives it for
pairs of convex primitives (boxes, cylinders, spheres, capsules, and a half-space with
any of them); every other pair gets ``−inf`` (coal is asked).

**The separating-axis bound.** A box, cylinder, sphere or capsule is a Minkowski sum,
centred at ``c`` with rotation ``R``, of a box of half-extents ``e`` (the box), a
segment of half-length ``L`` along ``R z`` (cylinder, capsule), a disc of radius
``ρ`` normal to ``R z`` (cylinder) and a ball of radius ``r`` (sphere, capsule; plus
coal's swept-sphere radius of any of them). It is centrally symmetric, and its support
function ``h(u) = max_{x ∈ A} u·(x − c)`` is the sum of its parts':

    h(u) = Σ_i e_i |u·R_i| + L |u·R_z| + ρ √max(0, |u|² − (u·R_z)²) + r |u|.

For convex ``A``, ``B`` and every unit ``u``, with ``x ∈ A``, ``y ∈ B``:
``|y − x| ≥ ±u·(y − x) ≥ |u·(c_B − c_A)| − h_A(u) − h_B(u)`` (``h`` is even), so

    dist(A, B) ≥ max_u  |u·(c_B − c_A)| − h_A(u) − h_B(u)

over any set of axes; here the centre-to-centre direction and the three axes of each
shape's frame (its box's face normals, its cylinder's or capsule's axis). A value
``≤ 0`` proves nothing (the bound is then also ≤ coal's signed distance, which is
negative only in penetration, where the bound is negative too).

**Half-spaces.** For ``H = {x : n·x ≤ o}`` (world normal ``n = R_H n_loc``, offset
``o = d_loc + n·t_H``) and a convex ``A`` above it, ``dist(A, H) = (n·c_A − o) −
h_A(n)``: the lowest point of ``A`` along ``n`` is ``c_A − h_A(n)`` in that coordinate.
This is exact (signed in penetration, like coal's).

**The same quantity as the checker's clearance.** A clearance of
:class:`~dvc_pin.collision.distances.PairDistances` is ``f(d) − rounding`` with coal's
distance ``d`` and ``f(d) = d − gap / max(d, √GJK_GAP)`` (``gap`` 0 for a closed-form
pair). The bound ``b`` is turned into the same quantity: ``f(b) − rounding − ε`` with
``ε = 1e-9 + 1e-12 · scale`` [m] (``scale`` the size of the numbers involved) covering
the floating-point error of the few operations above. Since ``b ≤ d*`` (the true
distance) and coal's ``d ≥ d*`` (GJK's point of the Minkowski difference is no closer
than the nearest one; a closed-form distance is exact to rounding, which ``ε``
covers), and ``f`` increases, ``f(b) − rounding − ε ≤ f(d) − rounding``: the cheap
clearance is at most the checker's, hence a lower bound of the true distance.

**In place of coal queries in the batch** (:func:`~dvc_pin.collision.batch.check_batch`,
``skip=True``). At the midpoint of a piece where a pair is still open (a piece fewer
than the batch's ``CHEAP_DEPTH`` halvings deep), the batch uses the cheap clearance
``c`` in place of coal's whenever ``c > padding + tolerance`` (then coal's ``d ≥ c``
is above the failure level too), and asks coal otherwise. Since ``c`` is a lower bound
of the distance, every Eq. (1) test made with it is sound; since ``c ≤ d`` and a test
passes only if it passes with the larger ``d``, the batch's bisection tree holds the
engine's: the batch's module says what that keeps (the verdicts) and what it changes
(more Eq. (1) tests, far fewer queries, another certified clearance lower bound).
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from dvc_pin.collision.distances import SQRT_GJK_GAP, PairDistances
from dvc_pin.kinematics.axes import is_prismatic, is_revolute, local_axis

__all__ = ["PrimitiveBounds", "primitive_bounds"]

_SOLID, _HALFSPACE, _OTHER = 0, 1, 2


def _shape(geometry) -> tuple[int, np.ndarray]:
    """Kind and parameters ``(e_x, e_y, e_z, L, ρ, r)`` or ``(n_x, n_y, n_z, d)`` of a shape."""
    swept = float(geometry.getSweptSphereRadius())
    if isinstance(geometry, coal.Box):
        return _SOLID, np.array([*geometry.halfSide, 0.0, 0.0, swept])
    if isinstance(geometry, coal.Cylinder):
        return _SOLID, np.array([0.0, 0.0, 0.0, geometry.halfLength, geometry.radius, swept])
    if isinstance(geometry, coal.Capsule):
        return _SOLID, np.array([0.0, 0.0, 0.0, geometry.halfLength, 0.0, geometry.radius + swept])
    if isinstance(geometry, coal.Sphere):
        return _SOLID, np.array([0.0, 0.0, 0.0, 0.0, 0.0, geometry.radius + swept])
    if isinstance(geometry, coal.Halfspace) and swept == 0.0:  # {n·x ≤ d}, n made unit
        n = np.linalg.norm(geometry.n)
        return _HALFSPACE, np.array([*(geometry.n / n), geometry.d / n, 0.0, 0.0])
    return _OTHER, np.zeros(6)


class PrimitiveBounds:
    """Cheap clearance lower bounds of a checker's pairs (see the module).

    Args:
        model: the robot's Pinocchio model (1-dof revolute or prismatic joints).
        geometry_model: the checker's geometry model (robot geometries and obstacles).
        pairs: the pairs ``(a, b)`` in channel order.
        distances: the checker's :class:`PairDistances` (its per-pair ``gjk_gap`` and
            ``rounding``).
    """

    def __init__(self, model: pin.Model, geometry_model: pin.GeometryModel,
                 pairs: tuple[tuple[int, int], ...], distances: PairDistances):
        objects = geometry_model.geometryObjects
        shapes = [_shape(g.geometry) for g in objects]
        self.kind = np.array([k for k, _ in shapes], dtype=np.int8)
        self.params = np.array([p for _, p in shapes]).reshape(-1, 6)
        e, L, rho, r = self.params[:, :3], self.params[:, 3], self.params[:, 4], self.params[:, 5]
        self.own = e + (r + rho)[:, None]  # h of a solid's own axes x, y, z
        self.own[:, 2] += L - rho
        self.params_t, self.own_t = self.params.T.copy(), self.own.T.copy()
        self.parent = np.array([g.parentJoint for g in objects], dtype=np.intp)
        self.local = np.array([g.placement.homogeneous for g in objects]).reshape(-1, 4, 4)
        a, b = (np.array([p[i] for p in pairs], dtype=np.intp) for i in (0, 1))
        ka, kb = self.kind[a], self.kind[b]
        self.usable = ((ka == _SOLID) & (kb != _OTHER)) | ((kb == _SOLID) & (ka != _OTHER))
        # the half-space (if any) second: pairs (solid, solid) or (solid, half-space)
        swap = ka == _HALFSPACE
        self.first, self.second = np.where(swap, b, a), np.where(swap, a, b)
        self.half = self.kind[self.second] == _HALFSPACE
        self.gap, self.rounding = distances.gjk_gap, distances.rounding
        size = np.abs(self.params).sum(axis=1) + np.abs(self.local[:, :3, 3]).sum(axis=1)
        self.scale = size[a] + size[b] + 10.0  # [m] the numbers' size (10 m: the centres)
        moving = self.parent > 0
        self.moving, self.fixed = np.flatnonzero(moving), np.flatnonzero(~moving)
        affine = self.local[:, :3].transpose(1, 2, 0)  # (3, 4, G) [R | t] in the parent joint
        self.fixed_pose = affine[:, :, self.fixed].copy()  # in the world
        self.moving_pose = affine[:, :, self.moving].copy()
        self.moving_parent = self.parent[self.moving].tolist()
        self.is_moving = moving
        self.slot = np.empty(moving.size, dtype=np.intp)  # a geometry's rank among the moving or the fixed
        self.slot[self.moving] = np.arange(self.moving.size)
        self.slot[self.fixed] = np.arange(self.fixed.size)
        self.joints = []
        revolute = np.zeros(model.nq, dtype=bool)
        for j in range(1, model.njoints):
            joint, M = model.joints[j], model.jointPlacements[j]
            axis, R, t = local_axis(model, j), M.rotation, M.translation
            K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
            # [R | t] exp(q ŝ) = [R + sin q R K + (1 − cos q) R K² | t] (revolute),
            # [R | t + q R z] (prismatic): terms times (1, sin q, 1 − cos q) or (1, q, 0)
            terms = np.zeros((3, 4, 3))  # row, column, coefficient
            terms[:, :3, 0], terms[:, 3, 0] = R, t
            if is_revolute(joint):
                terms[:, :3, 1], terms[:, :3, 2] = R @ K, R @ K @ K
                revolute[joint.idx_q] = True
            else:
                terms[:, 3, 1] = R @ axis
            self.joints.append((int(model.parents[j]), terms.reshape(12, 3), joint.idx_q))
        self.revolute_q = revolute

    def placements(self, qs: np.ndarray) -> np.ndarray:
        """World poses ``[R | t]``, ``(3, 4, N, G)``, of every geometry at each row of ``qs``."""
        flat = self._flat_poses(qs)
        N, G = len(qs), self.kind.size
        return np.take(flat, self._index(np.repeat(np.arange(N), G), np.tile(np.arange(G), N), N),
                       axis=2).reshape(3, 4, N, G)

    def _flat_poses(self, qs: np.ndarray) -> np.ndarray:
        """Poses ``(3, 4, N M + F)``: the ``M`` moving geometries' at each sample, the ``F`` fixed.

        Batched forward kinematics over the joint tree: ``oMi = oMi_parent · M_j ·
        exp(q_j ŝ_j)``, with Rodrigues ``exp = I + sin q K + (1 − cos q) K²`` for a
        revolute joint (``M_j exp`` is then constant matrices weighted by ``1, sin q,
        1 − cos q``: one matrix product over all samples), a slide ``q z`` for a prismatic
        one; then ``oMg = oMi · placement``. Component axes come first, so that each
        product is a few elementwise operations over all samples; a pose is then picked
        by one index (:meth:`_index`), which keeps the picked arrays contiguous.
        """
        N = len(qs)
        rev = self.revolute_q
        coefficients = np.stack([np.ones_like(qs), np.where(rev, np.sin(qs), qs),
                                 np.where(rev, 1.0 - np.cos(qs), 0.0)])  # (3, N, nq)
        poses: list = [None]
        for parent, terms, iq in self.joints:
            M = (terms @ coefficients[:, :, iq]).reshape(3, 4, N)
            poses.append(M if parent == 0 else _compose(poses[parent], M))
        if not self.moving.size:
            return self.fixed_pose
        parents = np.stack([poses[j] for j in self.moving_parent], axis=3)  # (3, 4, N, M)
        moving = _compose(parents, self.moving_pose[:, :, None]).reshape(3, 4, -1)
        return np.concatenate([moving, self.fixed_pose], axis=2)

    def _index(self, sample: np.ndarray, geometry: np.ndarray, N: int) -> np.ndarray:
        """Where :meth:`_flat_poses` holds geometry ``geometry`` at sample ``sample``."""
        slot, M = self.slot[geometry], self.moving.size
        return np.where(self.is_moving[geometry], sample * M + slot, N * M + slot)

    def at(self, qs: np.ndarray, sample: np.ndarray, channels: np.ndarray) -> np.ndarray:
        """Clearance lower bounds [m] of pairs ``channels`` at configurations ``qs[sample]``.

        Each at most the checker's clearance of that pair there (see the module); ``−inf``
        for a pair without a cheap bound.
        """
        out = np.full(len(channels), -np.inf)
        use = np.flatnonzero(self.usable[channels])
        if not use.size:
            return out
        X, N = self._flat_poses(qs), len(qs)
        k, c = sample[use], channels[use]
        a, b, half = self.first[c], self.second[c], self.half[c]
        at_a, at_b = self._index(k, a, N), self._index(k, b, N)
        raw = np.empty(c.size)
        for part, bound in ((np.flatnonzero(half), self._to_halfspace),
                            (np.flatnonzero(~half), self._solids)):
            if part.size:
                X_a, X_b = np.take(X, at_a[part], axis=2), np.take(X, at_b[part], axis=2)
                raw[part] = bound(X_a[:, :3], X_a[:, 3], X_b[:, :3], X_b[:, 3], a[part], b[part])
        raw -= 1e-9 + 1e-12 * self.scale[c]
        out[use] = raw - (self.gap[c] / np.maximum(raw, SQRT_GJK_GAP) + self.rounding[c])
        return out

    def _to_halfspace(self, R_a, t_a, R_h, t_h, a, b) -> np.ndarray:
        """``(n·c_A − o) − h_A(n)`` of shapes ``a`` above half-spaces ``b`` (exact)."""
        p_h = self.params_t[:, b]
        n = _dot(R_h.transpose(1, 0, 2), p_h[:3, None])  # world normals R_h n_loc, (3, K)
        o = p_h[3] + _dot(n, t_h)
        W = _dot(R_a, n[:, None])  # n in A's frame
        return _dot(n, t_a) - o - _support(W[:, None], self.params_t[:, a])[0]

    def _solids(self, R_a, t_a, R_b, t_b, a, b) -> np.ndarray:
        """The best of the seven separating axes (centres, A's frame, B's frame) of two solids.

        With ``C = R_Aᵀ R_B``, ``δ`` the centres' offset, ``δ_A = R_Aᵀ δ``, ``δ_B = R_Bᵀ
        δ``: along A's axis ``i``, ``|δ_A,i| − h_A(A_i) − h_B(C_i,:)``; along B's axis
        ``j``, ``|δ_B,j| − h_A(C_:,j) − h_B(B_j)``; along ``δ/|δ|``, ``|δ| − h_A(δ_A/|δ|)
        − h_B(δ_B/|δ|)`` (``h`` of a shape's own axes is ``own``). Arrays are component
        first, samples last.
        """
        delta = t_b - t_a
        C = _dot(R_a[:, :, None], R_b[:, None, :])  # (3, 3, K)
        d_a = _dot(R_a, delta[:, None])
        d_b = _dot(R_b, delta[:, None])
        norm = np.sqrt(_dot(delta, delta))
        inv = 1.0 / np.where(norm > 0.0, norm, 1.0)
        # h_A at B's axes and the centre direction, h_B at A's axes and the centre direction
        h_a = _support(np.concatenate([C, (d_a * inv)[:, None]], axis=1), self.params_t[:, a])
        h_b = _support(np.concatenate([C.transpose(1, 0, 2), (d_b * inv)[:, None]], axis=1),
                       self.params_t[:, b])
        best = np.abs(d_a) - self.own_t[:, a] - h_b[:3]
        np.maximum(best, np.abs(d_b) - self.own_t[:, b] - h_a[:3], out=best)
        return np.maximum(best.max(axis=0), norm - h_a[3] - h_b[3])

def _support(W: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``h(u)``, ``(A, K)``, of shapes ``p`` (``(6, K)``) at ``W`` (``(3, A, K)``, each shape's frame).

    For unit ``u``; at ``u = 0`` it is ``ρ + r ≥ h(0) = 0``, so the bound only drops.
    Components come first (contiguous), so each operation runs over all axes and shapes.
    """
    z = W[2]
    h = _dot(np.abs(W), p[:3, None])
    h += p[3] * np.abs(z)
    h += p[4] * np.sqrt(np.maximum(0.0, 1.0 - z * z))
    h += p[5]
    return h


def _compose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A B`` of poses ``[R | t]`` (``(3, 4, ...)``, components first, broadcasting the rest)."""
    out = A[:, 0, None] * B[0] + A[:, 1, None] * B[1] + A[:, 2, None] * B[2]
    out[:, 3] += A[:, 3]
    return out


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Σ_i x[i] y[i]`` over the first axis (of size 3), broadcasting the others."""
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def primitive_bounds(checker) -> PrimitiveBounds | None:
    """The checker's :class:`PrimitiveBounds` (made once), or None where they never help.

    None unless the checker's clearances are :class:`PairDistances` (not the mesh
    cascade), every joint is 1-dof revolute or prismatic, and at least half of the pairs
    are primitive (fewer save too few queries to pay for the bounds).
    """
    found = checker.__dict__.get("_primitive_bounds", False)
    if found is False:
        model, found = checker.model, None
        plain = type(checker.pair_distances) is PairDistances
        if plain and all(is_revolute(j) or is_prismatic(j) for j in list(model.joints)[1:]):
            bounds = PrimitiveBounds(model, checker.geometry_model, checker.pairs, checker.pair_distances)
            found = bounds if 2 * bounds.usable.sum() >= bounds.usable.size else None
        checker.__dict__["_primitive_bounds"] = found
    return found

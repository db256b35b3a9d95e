r"""Cheap lower bounds on the distances of primitive pairs, for many configurations at once.

:func:`~dvc_pin.collision.batch.check_batch` asks coal for a pair's distance at a
bisection midpoint only to learn whether the two halves pass Eq. (1). Where a bound
computed in a few array operations over all midpoints of a level already makes both
halves pass, the coal query is not needed; this module gives that bound for pairs of
convex primitives (boxes, cylinders, spheres, capsules, and a half-space with any of
them); every other pair gets ``−inf`` (never skipped).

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
    if isinstance(geometry, coal.Halfspace) and swept == 0.0:
        return _HALFSPACE, np.array([*geometry.n, geometry.d, 0.0, 0.0])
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
        self.local_R = self.local[:, :3, :3].transpose(1, 2, 0).copy()
        self.local_t = self.local[:, :3, 3].T.copy()
        self.joints = []
        for j in range(1, model.njoints):
            axis = local_axis(model, j)
            K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
            M = model.jointPlacements[j]
            self.joints.append((int(model.parents[j]), M.rotation.copy(), M.translation.copy(), axis, K,
                                K @ K, is_revolute(model.joints[j]), model.joints[j].idx_q))

    @property
    def any(self) -> bool:
        """True when some pair has a cheap bound (else :meth:`at` is all ``−inf``)."""
        return bool(self.usable.any())

    def placements(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations ``(3, 3, N, G)`` and centres ``(3, N, G)`` of every geometry at ``qs``.

        Batched forward kinematics over the joint tree: ``oMi = oMi_parent · M_j ·
        exp(q_j ŝ_j)``, with Rodrigues ``exp = I + sin q K + (1 − cos q) K²`` for a
        revolute joint (so ``R M exp = R M + sin q (R M K) + (1 − cos q) (R M K²)``: products
        with constant matrices, one matrix product over all samples each), a slide along
        the axis for a prismatic one; then ``oMg = oMi · placement``. Component axes come
        first, so that the bounds are elementwise operations over samples.
        """
        N = len(qs)
        R = [np.broadcast_to(np.eye(3), (N, 3, 3))]
        t = [np.zeros((N, 3))]
        for parent, M_R, M_t, axis, K, K2, revolute, iq in self.joints:
            Rp = R[parent].reshape(-1, 3)
            tj = t[parent] + (Rp @ M_t).reshape(N, 3)
            RM = Rp @ M_R
            if revolute:
                q = qs[:, iq, None, None]
                Rj = RM.reshape(N, 3, 3) + np.sin(q) * (RM @ K).reshape(N, 3, 3)
                Rj += (1.0 - np.cos(q)) * (RM @ K2).reshape(N, 3, 3)
            else:
                Rj = RM.reshape(N, 3, 3)
                tj = tj + (RM @ axis).reshape(N, 3) * qs[:, iq, None]
            R.append(Rj)
            t.append(tj)
        Ri = np.stack(R, axis=3)[..., self.parent]  # (N, 3, 3, G) each geometry's joint
        ti = np.stack(t, axis=2)[..., self.parent]  # (N, 3, G)
        L_R, L_t = self.local_R, self.local_t  # (3, 3, G), (3, G)
        Rg = Ri[:, :, 0, None] * L_R[0] + Ri[:, :, 1, None] * L_R[1] + Ri[:, :, 2, None] * L_R[2]
        tg = ti + Ri[:, :, 0] * L_t[0] + Ri[:, :, 1] * L_t[1] + Ri[:, :, 2] * L_t[2]
        return np.ascontiguousarray(Rg.transpose(1, 2, 0, 3)), np.ascontiguousarray(tg.transpose(1, 0, 2))

    def at(self, qs: np.ndarray, sample: np.ndarray, channels: np.ndarray,
           wanted: np.ndarray | None = None) -> np.ndarray:
        """Clearance lower bounds [m] of pairs ``channels`` at configurations ``qs[sample]``.

        Each at most the checker's clearance of that pair there (see the module); ``−inf``
        for a pair without a cheap bound, and, with ``wanted``, for the two solids whose
        centres are at most ``wanted`` apart (every axis gives at most ``|c_B − c_A|``).
        """
        out = np.full(len(channels), -np.inf)
        use = self.usable[channels]
        if not use.any():
            return out
        R, t = self.placements(qs)
        if wanted is not None:
            c = channels
            delta = t[:, sample, self.second[c]] - t[:, sample, self.first[c]]
            use &= self.half[c] | (_dot(delta, delta) > np.maximum(wanted, 0.0) ** 2)
        use = np.flatnonzero(use)
        k, c = sample[use], channels[use]
        a, b, half = self.first[c], self.second[c], self.half[c]
        raw = np.empty(c.size)
        h = np.flatnonzero(half)
        if h.size:
            kh, ah, bh = k[h], a[h], b[h]
            raw[h] = self._to_halfspace(R[:, :, kh, ah], t[:, kh, ah], R[:, :, kh, bh], t[:, kh, bh], ah, bh)
        s = np.flatnonzero(~half)
        if s.size:
            ks, as_, bs = k[s], a[s], b[s]
            raw[s] = self._solids(R[:, :, ks, as_], t[:, ks, as_], R[:, :, ks, bs], t[:, ks, bs], as_, bs)
        raw -= 1e-9 + 1e-12 * self.scale[c]
        out[use] = raw - (self.gap[c] / np.maximum(raw, SQRT_GJK_GAP) + self.rounding[c])
        return out

    def _to_halfspace(self, R_a, t_a, R_h, t_h, a, b) -> np.ndarray:
        """``(n·c_A − o) − h_A(n)`` of shapes ``a`` above half-spaces ``b`` (exact)."""
        p_h = self.params_t[:, b]
        n = _dot(R_h.transpose(1, 0, 2), p_h[:3, None])  # world normals R_h n_loc, (3, K)
        o = p_h[3] + _dot(n, t_h)
        W = _dot(R_a, n[:, None])  # n in A's frame
        return _dot(n, t_a) - o - _support(W[None], self.params_t[:, a])[0]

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
        p_a, p_b = self.params_t[:, a], self.params_t[:, b]
        best = np.abs(d_a) - self.own_t[:, a] - _support(C, p_b)
        np.maximum(best, np.abs(d_b) - self.own_t[:, b] - _support(C.transpose(1, 0, 2), p_a), out=best)
        norm = np.sqrt(_dot(delta, delta))
        inv = 1.0 / np.where(norm > 0.0, norm, 1.0)
        centre = norm - _support((d_a * inv)[None], p_a)[0] - _support((d_b * inv)[None], p_b)[0]
        return np.maximum(best.max(axis=0), centre)


def _support(W: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``h(u)``, ``(A, K)``, of shapes ``p`` (``(6, K)``) at ``W`` (``(A, 3, K)``, each shape's frame)."""
    W = W.transpose(1, 0, 2)  # (3, A, K)
    z = W[2]
    norm2 = _dot(W, W)
    h = _dot(np.abs(W), p[:3, None])
    h += p[3] * np.abs(z)
    h += p[4] * np.sqrt(np.maximum(0.0, norm2 - z * z))
    h += p[5] * np.sqrt(norm2)
    return h


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Σ_i x[i] y[i]`` over the first axis (of size 3), broadcasting the others."""
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def primitive_bounds(checker) -> PrimitiveBounds | None:
    """The checker's :class:`PrimitiveBounds` (made once), or None where they never help.

    None unless the checker's clearances are :class:`PairDistances` (not the mesh
    cascade), every joint is 1-dof revolute or prismatic, and some pair is primitive.
    """
    found = checker.__dict__.get("_primitive_bounds", False)
    if found is False:
        model, found = checker.model, None
        plain = type(checker.pair_distances) is PairDistances
        if plain and all(is_revolute(j) or is_prismatic(j) for j in list(model.joints)[1:]):
            bounds = PrimitiveBounds(model, checker.geometry_model, checker.pairs, checker.pair_distances)
            found = bounds if bounds.any else None
        checker.__dict__["_primitive_bounds"] = found
    return found

"""Bounds ℓ(q_a, q_b) on how far a base-fixed target travels in the camera frame.

Notation (held side by side with the paper §III-B): the joints move
linearly, ``q(s) = q_a + s Δq``, ``s`` in [0, 1]. Only the joints that *support* the
camera frame matter (Pinocchio's ``model.supports`` of the frame's parent joint; e.g.
the Panda's two finger joints do not move its hand), numbered ``i = 1 … m`` from the
base. Joint ``i`` has unit axis ``z_i`` through a point ``o_i`` (the joint frame's
origin), both in the base frame and both carried by the joints before ``i``. ``P`` is
the target in the base frame, ``(R(s), c(s))`` the camera pose and
``p(s) = R(s)ᵀ (P - c(s))`` the target in the camera frame.

**The velocity field.** The camera body moves with the spatial velocity field
``X(s, x) = Σ_i Δq_i X_i(x)``, ``X_i(x) = z_i × (x - o_i)`` (revolute) or ``z_i``
(prismatic), so ``v(s) = dp/ds = -R(s)ᵀ X(s, P)`` and ``|v| = |X(s, P)|``. From the
frame Jacobian ``J = [J_v; J_ω]`` (``LOCAL_WORLD_ALIGNED``, columns of the supporting
joints) the columns ``X_i(P) = J_v,i + J_ω,i × (P - c)`` come at the cost of one
Jacobian call, and ``ρ_i = |X_i(P)|`` is the distance from ``P`` to axis ``i``
(1 for a prismatic joint). The arc length is ``ℓ = ∫₀¹ |v(s)| ds``; every bound here
is an upper bound on it, derived in the docstring of the function that computes it.

Two variants, as ``VisibilityChecker(bound=...)`` names them:

- ``"paper"``: :func:`bound_paper`, Eq. (4) with radii compounded along the chain,
  valid in every configuration (depends on the target only);
- ``"tight"``: :func:`bound_tight`, the smallest of Eq. (4), Eq. (4) with radii
  bounded on the segment, and a second-order bound from the end velocities.

References and fast path: :func:`bound_paper`, :func:`segment_radii` and
:func:`second_order` are the references, one bound each with its derivation, and
:func:`bound_tight` combines them. The fast path the checker runs is
:mod:`dvc_pin.travel.target_fast` (the same arithmetic in one loop, plus a third-order
refinement of ``A`` from the exact end accelerations); the tests hold it to the
references.
"""

from __future__ import annotations

import numpy as np

from dvc_pin.kinematics.chain import CameraChain
from dvc_pin.travel.tent import tent_integral

__all__ = [
    "BOUNDS",
    "bound_paper",
    "bound_tight",
    "clearance_stays_positive",
    "paper_radii",
    "second_order",
    "velocity_columns",
]

BOUNDS = ("paper", "tight")


def paper_radii(chain: CameraChain, target) -> tuple[np.ndarray, np.ndarray]:
    """The compounded radii of Eq. (4): bounds on ``dist(P, axis_i)`` in *every* configuration.

    Derivation. Axis 1 never moves, so ``r_1 = dist(P, axis_1)`` exactly; call ``f_1``
    the foot of ``P`` on it. Then chain points, each fixed in one link so that the hop
    between consecutive ones is the same in every configuration: ``f_1`` is on axis 1
    and so fixed in link 1 (a rotation about an axis fixes its points); joint 2's origin
    ``o_2`` at ``q_2 = 0`` is fixed in link 1 too, so ``|o_2 - f_1|`` is a constant,
    computed once at any configuration; ``o_k - o_{k-1} = R_{k-1} (t_k + q_k a_k)``
    with ``t_k`` = ``jMi[k].translation``, so ``|o_k - o_{k-1}| <= |t_k| + reach_k``
    (``reach_k`` = 0 for a revolute joint, the largest ``|q_k|`` allowed by the limits
    for a prismatic one). By the triangle inequality

        dist(P, axis_i) <= |P - o_i| <= D_i = r_1 + |o_2 - f_1| + Σ_{2<k<=i} (|t_k| + reach_k)

    (the paper's "compound radius": each link extends the radius by its length). When
    joint 1 is prismatic, ``D_1 = |P - o_1(0)| + reach_1`` instead.

    Returns:
        ``(r, D)``, both ``(m,)``: ``r_i = D_i`` for a revolute joint and 1 for a
        prismatic one (its field ``z_i`` has unit length), so Eq. (4) reads
        ``ℓ <= Σ r_i |Δq_i|``; ``D`` bounds ``dist(P, axis_i)`` and, for ``i > 1``,
        ``|P - o_i|``.
    """
    P = np.asarray(target, dtype=float)
    m = chain.m
    D = np.empty(m)
    origin, axes = chain.origins, chain.axes
    if chain.revolute[0]:
        rel = P - origin[0]
        foot = origin[0] + (rel @ axes[0]) * axes[0]  # P's foot on axis 1
        D[0] = float(np.linalg.norm(rel - (rel @ axes[0]) * axes[0]))
    else:
        D[0] = float(np.linalg.norm(P - origin[0]) + chain.reach[0])
    for k in range(1, m):
        if k == 1 and chain.revolute[0]:
            hop = float(np.linalg.norm(origin[1] - foot)) + chain.reach[1]
        else:
            hop = chain.hops[k] + chain.reach[k]
        D[k] = D[k - 1] + hop
    r = np.where(chain.revolute, D, 1.0)
    return r, D


def bound_paper(radii: np.ndarray, dq: np.ndarray) -> float:
    """Eq. (4) for a linear joint motion: ``ℓ <= Σ_i r_i |Δq_i|``.

    Derivation: ``|v(s)| = |Σ_i Δq_i X_i(P)| <= Σ_i |Δq_i| |X_i(P)|`` and ``|X_i(P)| =
    dist(P, axis_i(s)) <= r_i`` in every configuration (:func:`paper_radii`; 1 for a
    prismatic joint), so ``ℓ = ∫₀¹ |v| ds <= Σ_i r_i |Δq_i|``.

    Args:
        radii: ``(m,)`` from :func:`paper_radii`.
        dq: ``(m,)`` joint displacement of the supporting joints over the segment.
    """
    return float(np.abs(dq) @ radii)


def velocity_columns(J: np.ndarray, c: np.ndarray, target: np.ndarray, cols) -> np.ndarray:
    """``(3, m)`` columns ``X_i(P) = J_v,i + J_ω,i × (P - c)``: the field of each joint at ``P``.

    ``J`` is the camera frame's ``LOCAL_WORLD_ALIGNED`` Jacobian (6, nv), ``c`` the
    frame's origin; for a revolute joint ``J_v,i = z_i × (c - o_i)``, ``J_ω,i = z_i``, so
    the sum is ``z_i × (P - o_i)``; for a prismatic one it is ``z_i``.
    """
    Jc = J[:, cols]
    return Jc[:3] + np.cross(Jc[3:].T, target - c).T


def second_order(
    dq_abs: list[float],
    revolute: tuple[bool, ...],
    sup_radii: list[float],
    speed_a: float,
    speed_b: float,
) -> tuple[float, float]:
    """The second-order bound: ``(ℓ_2, A)`` with ``A >= |dv/ds|`` on the whole segment.

    Derivation. Differentiate ``v = -Rᵀ X(P)``: with ``dR/ds = [ω]R``,
    ``ω = Σ_rev Δq_i z_i``,

        dv/ds = Rᵀ (ω × X(P)) - Rᵀ ∂X/∂s(P),     |dv/ds| <= |ω| |X| + |∂X/∂s|.

    Each axis moves rigidly with the joints before it; for revolute ``i`` (the Jacobi
    identity turns the derivative of ``z_i × (P - o_i)`` into a Lie bracket)

        ∂X_i/∂s(P) = Σ_{j<i} Δq_j (z_j × X_i(P) - z_i × X_j(P)),

    whose norm is at most ``Σ_{j<i, rev} |Δq_j| R_i + Σ_{j<i} |Δq_j| R_j`` with ``R``
    bounds on ``|X_k(P)|`` over the segment (``sup_radii``; 1 for prismatic). For a
    prismatic ``i``, ``∂X_i/∂s = ω_{<i} × z_i``: only the first sum. Collecting terms,

        |∂X/∂s| <= B = Σ_i |Δq_i| R_i (Ω - [i revolute] |Δq_i|),   Ω = Σ_rev |Δq_i|.

    For ``|X|`` take ``M = sup_s |v(s)|``: ``M <= S = Σ |Δq_i| R_i``, and since ``|v|``
    is ``(ΩM + B)``-Lipschitz with ends ``a = |v(0)|``, ``b = |v(1)|``, ``M <= (a + b +
    ΩM + B) / 2``, i.e. ``M <= (a + b + B) / (2 - Ω)`` when ``Ω < 2``. So
    ``A = Ω min(S, …) + B`` bounds ``|dv/ds|``, hence ``|v(s)| <= min(a + A s, b +
    A (1 - s))`` and ``ℓ <= ∫ min(...) ds`` (:func:`tent_integral`).
    """
    omega = 0.0
    for dqa, rev in zip(dq_abs, revolute, strict=True):
        if rev:
            omega += dqa
    big_s = 0.0
    big_b = 0.0
    for dqa, rev, rad in zip(dq_abs, revolute, sup_radii, strict=True):
        w = dqa * rad
        big_s += w
        big_b += w * (omega - dqa if rev else omega)
    sup_speed = big_s
    if omega < 2.0:
        alt = (speed_a + speed_b + big_b) / (2.0 - omega)
        if alt < sup_speed:
            sup_speed = alt
    accel = omega * sup_speed + big_b
    return tent_integral(speed_a, speed_b, accel), accel


def segment_radii(
    dq_abs: list[float],
    revolute: tuple[bool, ...],
    rho_a: list[float],
    rho_b: list[float],
    chain_bound: list[float],
) -> tuple[float, list[float]]:
    """Eq. (4) with radii bounded on the segment: ``(ℓ_1, R)``.

    Derivation. ``ρ_i(s) = dist(P, axis_i(s))``. Axis ``i`` is fixed in link ``i-1``;
    relative to that link ``P`` moves with velocity ``-Σ_{j<i} Δq_j X_j(P)``, whose norm
    is at most ``L_i = Σ_{j<i} |Δq_j| R_j``, so ``|dρ_i/ds| <= L_i``. With the values
    ``ρ_i(0)``, ``ρ_i(1)`` at both ends (from the Jacobians the bisection computes
    anyway) ``ρ_i(s) <= min(ρ_i(0) + L_i s, ρ_i(1) + L_i (1 - s))``, whose maximum
    ``R_i = (ρ_i(0) + ρ_i(1) + L_i) / 2`` bounds ``ρ_i`` on the segment (and feeds
    ``L_{i+1}``; axis 1 never moves: ``L_1 = 0``). Capping with the all-configurations
    chain bound ``D_i`` keeps both valid. Then

        ℓ <= ∫₀¹ Σ_i |Δq_i| ρ_i(s) ds <= Σ_i |Δq_i| min(D_i, tent_i)

    with ``tent_i`` the integral of the two lines (:func:`tent_integral`); a prismatic
    joint contributes ``|Δq_i|`` (``R_i = 1``).
    """
    lip = 0.0
    ell = 0.0
    sup = []
    for dqa, rev, ra, rb, cap in zip(
        dq_abs, revolute, rho_a, rho_b, chain_bound, strict=True
    ):
        if rev:
            peak = 0.5 * (ra + rb + lip)
            rad = peak if peak < cap else cap
            mean = tent_integral(ra, rb, lip)
            ell += dqa * (mean if mean < cap else cap)
        else:
            rad = 1.0
            ell += dqa
        sup.append(rad)
        lip += dqa * rad
    return ell, sup


def bound_tight(
    dq: np.ndarray,
    revolute: tuple[bool, ...],
    paper_r: list[float],
    chain_bound: list[float],
    X_a: np.ndarray,
    rho_a: list[float],
    X_b: np.ndarray,
    rho_b: list[float],
) -> float:
    """The ``"tight"`` bound, reference implementation: the smallest of three upper bounds on ℓ.

    1. Eq. (4) with all-configurations radii (:func:`bound_paper`);
    2. Eq. (4) with radii bounded on this segment (:func:`segment_radii`);
    3. the second-order bound from the end speeds (:func:`second_order`).

    Each is an upper bound on the arc length, so their minimum is. The first wins on
    long segments, the last on short ones, where it approaches the exact length.

    Args:
        dq: ``(m,)`` displacement of the supporting joints.
        revolute: which of them are revolute.
        paper_r: the radii ``r_i`` of Eq. (4).
        chain_bound: the chain bounds ``D_i`` (:func:`paper_radii`).
        X_a: ``(3, m)`` fields at ``P`` at the start, one column per joint
            (:func:`velocity_columns`).
        rho_a: its column norms (distances to the axes).
        X_b: the same at the end.
        rho_b: its column norms.
    """
    dq_abs = np.abs(np.asarray(dq, dtype=float)).tolist()
    ell_p = bound_paper(np.asarray(paper_r, dtype=float), np.asarray(dq, dtype=float))
    ell_1, sup = segment_radii(dq_abs, revolute, list(rho_a), list(rho_b), list(chain_bound))
    speed_a = float(np.linalg.norm(X_a @ dq))
    speed_b = float(np.linalg.norm(X_b @ dq))
    ell_2, _ = second_order(dq_abs, revolute, sup, speed_a, speed_b)
    return min(ell_p, ell_1, ell_2)


def clearance_stays_positive(
    d_a: np.ndarray, slope_a: np.ndarray, d_b: np.ndarray, slope_b: np.ndarray, accel: float
) -> np.ndarray:
    """A second sufficient test (beyond Eq. (1)): does each face's clearance stay > 0?

    Along face ``k`` the clearance ``d_k(s) = n̂_k · p(s) - c_k`` has ``d_k' = n̂_k · v``
    and ``|d_k''| = |n̂_k · dv/ds| <= A`` (:func:`second_order`). Taylor with that bound
    from each end gives two concave parabolas below ``d_k``:

        L_a(s) = d_a + d_a' s - A s²/2,     L_b(s) = d_b - d_b' (1 - s) - A (1 - s)²/2,

    so ``d_k >= max(L_a, L_b)`` on [0, 1]. Their difference is *linear* in ``s`` (the
    ``s²`` terms cancel to ``A (1 - 2s)/2``), so they cross at most once, at ``s_c``.
    Where ``L_a >= L_b`` the maximum is the concave ``L_a``, whose minimum on that
    interval is at its ends; at 0 it is ``d_a > 0`` and at 1 it is ``>= L_b(1) = d_b >
    0``, and symmetrically for ``L_b``. So ``min max(L_a, L_b) > 0`` unless the crossing
    ``s_c`` lies in (0, 1) with ``L_a(s_c) <= 0`` — the only value to check. A target
    sliding *along* a face (``d'`` small) passes this where Eq. (1), which spends the
    whole arc length as if the target ran straight at the face, must split.

    Args:
        d_a: ``(K,)`` face clearances at the start (shift by a threshold first to
            keep one).
        slope_a: ``(K,)`` their derivatives ``d/ds`` at the start.
        d_b: the clearances at the end.
        slope_b: their derivatives at the end.
        accel: ``A``.

    Returns:
        ``(K,)`` True where the face provably keeps ``d_k > 0`` on the whole segment.
    """
    half = 0.5 * accel
    alpha = d_a - d_b + slope_b + half  # L_a - L_b = alpha + beta s
    beta = slope_a - slope_b - accel
    with np.errstate(divide="ignore", invalid="ignore"):
        s_c = np.where(beta != 0.0, -alpha / np.where(beta != 0.0, beta, 1.0), -1.0)
    inside = (s_c > 0.0) & (s_c < 1.0)
    low = d_a + slope_a * s_c - half * s_c * s_c
    return (d_a > 0.0) & (d_b > 0.0) & (~inside | (low > 0.0))

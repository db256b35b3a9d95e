"""The fast path of the ``"tight"`` visibility bound, and the exact end accelerations.

What :class:`~dvc_pin.visibility.FrustumProvider` runs on every piece: the arithmetic of
the references of :mod:`dvc_pin.travel.target` (:func:`~dvc_pin.travel.target.bound_paper`,
:func:`~dvc_pin.travel.target.segment_radii`, :func:`~dvc_pin.travel.target.second_order`)
fused into one pass over the joints, plus a third-order refinement of ``A`` from the exact
``|dv/ds|`` at the piece's ends (:func:`end_acceleration`). ``tests/test_bounds.py`` holds
it to the references and both to the measured arc length.
"""

from __future__ import annotations

import math

import numpy as np

from dvc_pin.travel.tent import tent_integral

__all__ = ["bound_tight_and_accel", "end_acceleration"]


def bound_tight_and_accel(
    dq: np.ndarray,
    revolute: tuple[bool, ...],
    paper_r: list[float],
    chain_bound: list[float],
    X_a: np.ndarray,
    rho_a: list[float],
    X_b: np.ndarray,
    rho_b: list[float],
    accel_a: float | None = None,
    accel_b: float | None = None,
) -> tuple[float, float]:
    """The fast path of the tight bound, and a constant ``A >= |dv/ds|`` on the whole segment.

    This is what the checker runs: the arithmetic of the three references
    (:func:`~dvc_pin.travel.target.bound_paper`, :func:`~dvc_pin.travel.target.segment_radii`,
    :func:`~dvc_pin.travel.target.second_order`) fused into one pass
    over the joints, without their calls. ``tests/test_bounds.py`` checks it against
    :func:`~dvc_pin.travel.target.bound_tight` (the reference) on random segments.

    Without ``accel_a``/``accel_b``, ``A`` is :func:`~dvc_pin.travel.target.second_order`'s. With the exact
    ``|dv/ds|`` at both ends (:func:`end_acceleration`) it is refined one order up:

    Write ``u(s) = X(s, P)`` (world frame) so ``v = -Rᵀ u``; then ``dv/ds = -Rᵀ w`` with
    ``w = u' - ω × u``, and ``d²v/ds² = -Rᵀ (w' - ω × w)`` with ``w' = u'' - ω' × u -
    ω × u'``. Since ``|dv/ds| = |w|`` (``R`` is a rotation), ``|dv/ds|`` changes at
    most at the rate ``|w'| <= C = U2 + Ω₂ M + Ω B`` where ``M >= |u|``, ``B >= |u'|``
    (:func:`second_order`), ``Ω₂ = Σ_rev |Δq_i| Ω_{<i} >= |ω'|`` (``z_i' = ω_{<i} ×
    z_i``) and ``U2 >= |u''|`` from differentiating
    ``X_i' = ω_{<i} × X_i - z_i × V_{<i}`` once more (``V_{<i} = Σ_{j<i} Δq_j X_j``):

        |X_i''| <= Ω₂_{<i} R_i + Ω_{<i} b_i + [i revolute] (Ω_{<i} S_{<i} + B_{<i}),

    with ``b_i = R_i Ω_{<i} + [i revolute] S_{<i} >= |X_i'|``, ``S_{<i} = Σ_{j<i}
    |Δq_j| R_j``, ``B_{<i} = Σ_{j<i} |Δq_j| b_j``, and ``U2 = Σ_i |Δq_i| |X_i''|``.
    So ``|dv/ds| <= (|w(0)| + |w(1)| + C) / 2`` on the whole segment (the peak of the
    two lines through its end values), and ``A = min(A_2, that)`` is a bound on
    ``|dv/ds|`` whose excess over the true value shrinks like the segment cubed.
    """
    # One fused pass over the joints computing the three candidates (the same
    # arithmetic as bound_paper, segment_radii and second_order, without the calls)
    # and the third-order sums.
    ell_p = ell_1 = lip = omega = big_s = rev_sq = 0.0
    omega2 = big_b_run = u2 = 0.0
    for dqi, rev, r, cap, ra, rb in zip(
        dq.tolist(), revolute, paper_r, chain_bound, rho_a, rho_b, strict=True
    ):
        dqa = dqi if dqi >= 0.0 else -dqi
        ell_p += dqa * r
        omega_lt, omega2_lt, s_lt, b_lt = omega, omega2, lip, big_b_run
        if rev:
            rad = 0.5 * (ra + rb + lip)
            if rad > cap:
                rad = cap
            if lip > 0.0:
                h = rb - ra
                if h > lip:
                    h = lip
                elif h < -lip:
                    h = -lip
                mean = 0.5 * (ra + rb) + (lip * lip - h * h) / (4.0 * lip)  # tent_integral
            else:
                mean = ra if ra > rb else rb
            ell_1 += dqa * (mean if mean < cap else cap)
            omega += dqa
            omega2 += dqa * omega_lt
            rev_sq += dqa * dqa * rad
            b_i = rad * omega_lt + s_lt
            x2 = omega2_lt * rad + omega_lt * b_i + omega_lt * s_lt + b_lt
        else:
            rad = 1.0
            ell_1 += dqa
            b_i = omega_lt
            x2 = omega2_lt + omega_lt * b_i
        big_s += dqa * rad
        lip += dqa * rad
        big_b_run += dqa * b_i
        u2 += dqa * x2
    big_b = omega * big_s - rev_sq
    va = X_a @ dq
    vb = X_b @ dq
    speed_a = math.sqrt(va @ va)
    speed_b = math.sqrt(vb @ vb)
    sup_speed = big_s
    if omega < 2.0:
        alt = (speed_a + speed_b + big_b) / (2.0 - omega)
        if alt < sup_speed:
            sup_speed = alt
    accel = omega * sup_speed + big_b
    if accel_a is not None and accel_b is not None:
        third = 0.5 * (accel_a + accel_b + u2 + omega2 * sup_speed + omega * big_b)
        if third < accel:
            accel = third
    ell_2 = tent_integral(speed_a, speed_b, accel)
    return min(ell_p, ell_1, ell_2), accel


def end_acceleration(X: np.ndarray, Z: np.ndarray, dq: np.ndarray) -> float:
    """``|dv/ds|`` at one configuration, exactly, for the joint displacement ``dq``.

    ``dv/ds = -Rᵀ w`` with ``w = u' - ω × u`` (see :func:`bound_tight_and_accel`),
    ``u = Σ Δq_i X_i``, ``ω = Σ Δq_i z_i`` and ``u' = Σ_i Δq_i (ω_{<i} × X_i - z_i ×
    V_{<i}) = Σ_i (ω_{<i} × Δq_i X_i + V_{<i} × Δq_i z_i)`` (:func:`~dvc_pin.travel.target.second_order`), all
    from the Jacobian's columns (it agrees with Pinocchio's frame acceleration at
    ``q̈ = 0``, ``q̇ = Δq``).

    Args:
        X: ``(3, m)`` fields of the supporting joints at ``P`` (:func:`velocity_columns`).
        Z: ``(3, m)`` their angular columns ``J_ω`` (``z_i``; zero for a prismatic joint).
        dq: ``(m,)`` the displacement. ``|dv/ds|`` scales with its square.
    """
    Zd = Z * dq
    Xd = X * dq
    oc = np.cumsum(Zd, axis=1)
    vc = np.cumsum(Xd, axis=1)
    w0, w1, w2 = oc[:, -1].tolist()
    u0, u1, u2 = vc[:, -1].tolist()
    oc -= Zd  # ω_{<i}
    vc -= Xd  # V_{<i}
    a = np.concatenate((oc, vc), axis=1)
    b = np.concatenate((Xd, Zd), axis=1)
    x = float(a[1] @ b[2] - a[2] @ b[1]) - (w1 * u2 - w2 * u1)
    y = float(a[2] @ b[0] - a[0] @ b[2]) - (w2 * u0 - w0 * u2)
    z = float(a[0] @ b[1] - a[1] @ b[0]) - (w0 * u1 - w1 * u0)
    return math.sqrt(x * x + y * y + z * z)

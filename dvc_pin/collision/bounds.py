"""The three bound choices of the collision check, one provider class each.

A checker's ``bound`` option picks the class (:data:`PROVIDERS`, the one place that
dispatches on it); every check makes a new provider of it. All three are sound: each
ℓ bounds the travel of the moving geometry's points relative to the other geometry
(:mod:`dvc_pin.travel.body`).

- ``"independent"`` (:class:`IndependentProvider`): the config-independent bound
  ``Σ_j |Δq_j| r_j`` only.
- ``"exact"`` (:class:`ExactProvider`): that, lowered for the pairs it does not clear
  to the segment bound from the radii ``D`` computed at both ends of every piece.
- ``"tight"`` (:class:`TightProvider`, the default): the same, with ``D`` computed
  at the two ends of the checked segment only and carried inside by its Lipschitz
  envelope — two radii computations per check instead of one per sample.

**Engine path.** On a piece ``[s_a, s_b]`` whose ends' parameters the engine gave
(``begin_segment``, then ``evaluate(q, channels, s)``), the joint steps are
``w |Δq|`` with ``w = s_b − s_a``: the config-independent ℓ is ``w`` times the
segment's (computed once in ``begin_segment``), and so are the envelope's slopes.
Otherwise (a piece not placed by the engine) the steps are ``|q_b − q_a|`` and both
bounds are computed from the configurations.

The segment bound is computed only for the pairs that need it: those whose
config-independent ℓ fails Eq. (1) on the piece (and, with ``try_tight > 0``,
nearly passes: ``room > try_tight · ℓ``). ℓ is the smaller of the two bounds there.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dvc_pin.collision.provider import CollisionProvider, Sample

if TYPE_CHECKING:
    from dvc_pin.collision.checker import CollisionChecker

__all__ = ["PROVIDERS", "ExactProvider", "IndependentProvider", "TightProvider"]

# looked up once: the hot path runs them per piece
_count_nonzero = np.count_nonzero
_maximum, _minimum, _subtract = np.maximum, np.minimum, np.subtract


class IndependentProvider(CollisionProvider):
    """``bound="independent"``: ℓ is the config-independent bound ``Σ_j |Δq_j| r_j``."""

    def bound(self, q_a, payload_a: Sample, q_b, payload_b: Sample, channels: np.ndarray) -> np.ndarray:
        """ℓ of each of ``channels`` on ``[q_a, q_b]`` (see the module)."""
        if payload_a is not None and payload_a.exact_s and payload_b.exact_s:
            return self._root_ell[channels] * (payload_b.s - payload_a.s)
        steps = np.abs(q_b - q_a)[self._idx_q]
        return self.travel.independent_bound(steps, channels)


class ExactProvider(CollisionProvider):
    """``bound="exact"``: the segment bound from ``D`` computed at every piece's ends.

    The fewest Eq. (1) tests of the three, and the most time in Python.
    """

    def bound(self, q_a, payload_a: Sample, q_b, payload_b: Sample, channels: np.ndarray) -> np.ndarray:
        """ℓ of each of ``channels`` on ``[q_a, q_b]`` (see the module)."""
        if payload_a is not None and payload_a.exact_s and payload_b.exact_s:
            w = payload_b.s - payload_a.s
            ell = self._root_ell[channels] * w
            need = self._in_need(ell, payload_a, payload_b, channels)
            if not np.count_nonzero(need):
                return ell
            D_a, D_b = self.radii(payload_a), self.radii(payload_b)
            return self._tighten(ell, need, channels, D_a, D_b, self._root_steps * w)
        return self._bound_from_configurations(q_a, payload_a, q_b, payload_b, channels)


class TightProvider(CollisionProvider):
    """``bound="tight"``: the segment bound from the Lipschitz envelope of ``D``.

    ``R_j`` is ``T_j``-Lipschitz in ``s`` on the checked segment (``T`` its slopes,
    :mod:`dvc_pin.travel.body`), so ``D`` computed at the segment's two ends bounds it
    at every inner sample: ``R_j(s) ≤ min(D(0) + T s, D(1) + T (1 − s))``. The tent
    integral stays a bound when fed such upper bounds.
    """

    def __init__(self, checker: CollisionChecker, data: pin.Data, geometry_data: pin.GeometryData):
        super().__init__(checker, data, geometry_data)
        travel = self.travel
        self._r_independent = travel.bounds.r_independent
        self._flat_mask12 = travel.flat_mask_12
        self._flat_joint = travel.flat_joint
        self._prismatic, self._any_prismatic = travel.prismatic, travel.any_prismatic
        self._root_slope = np.zeros(0)
        self._root_flat: np.ndarray | None = None  # the segment's masks times |Δq|, when needed
        self._ends: tuple[np.ndarray, np.ndarray] | None = None  # D at the segment's ends
        self._lines: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._slopes: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def begin_segment(self, q_a: np.ndarray, q_b: np.ndarray) -> None:
        """The base's constants, and the envelope's slopes ``T`` and folded masks."""
        super().begin_segment(q_a, q_b)
        self._ends = None
        self._lines = None  # the envelope's two lines, set with the end radii
        self._slopes = {}  # per piece share w: T w + 1e-12, ...
        if self.n_channels:
            steps = self._root_steps
            self._root_slope = self.bounds.slope_matrix @ steps
        self._root_flat = None  # made by the first piece that needs the segment bound

    def bound(self, q_a, payload_a: Sample, q_b, payload_b: Sample, channels: np.ndarray) -> np.ndarray:
        """ℓ of each of ``channels`` on ``[q_a, q_b]`` (see the module)."""
        if payload_a is not None and payload_a.exact_s and payload_b.exact_s:
            w = payload_b.s - payload_a.s
            ell = self._root_ell[channels] * w
            need = self._in_need(ell, payload_a, payload_b, channels)
            if not _count_nonzero(need):
                return ell
            return self._tight_on_piece(payload_a, payload_b, w, channels, need, ell)
        return self._bound_from_configurations(q_a, payload_a, q_b, payload_b, channels)

    def _tight_on_piece(
        self, pa: Sample, pb: Sample, w: float, channels: np.ndarray, need: np.ndarray, ell: np.ndarray
    ) -> np.ndarray:
        """The segment bound on a piece of share ``w`` of the checked segment (engine path).

        The same ℓ as :meth:`~dvc_pin.collision.pair_travel.PairTravel.segment_bound` with
        steps ``w |Δq|``: per joint ``min(r_j, tent(E_a, E_b, w T))`` with the envelope
        ``E`` at the piece's ends and ``T`` the segment's slopes
        (:func:`~dvc_pin.travel.tent.tent_integral`, written out in place), summed over
        each direction's joints with weights ``w |Δq_j|``; it replaces ℓ of the ``need``
        pairs when smaller.
        """
        E_a = pa.envelope
        if E_a is None:
            E_a = pa.envelope = self._envelope_at(pa.s)
        E_b = pb.envelope
        if E_b is None:
            E_b = pb.envelope = self._envelope_at(pb.s)
        slopes = self._slopes.get(w)
        if slopes is None:
            t = self._root_slope * w
            t += 1e-12
            slopes = self._slopes[w] = (t, -t, t * t, 4.0 * t)
        t, neg_t, t2, t4 = slopes
        h = E_b - E_a
        _maximum(h, neg_t, out=h)
        _minimum(h, t, out=h)
        h *= h
        _subtract(t2, h, out=h)
        h /= t4
        radius = E_a + E_b
        radius *= 0.5
        radius += h
        _minimum(radius, self._r_independent, out=radius)
        if self._any_prismatic:
            radius[:, self._prismatic] = 1.0
        flat = self._root_flat
        if flat is None:  # (G n, pairs), both directions side by side for self pairs: (G n, 2 pairs)
            flat = self._root_flat = self._flat_mask12 * self._root_steps[self._flat_joint][:, None]
        both = radius.ravel() @ flat  # every pair's sum (both directions for self pairs)
        if self._has_self:
            n = self.n_channels
            tight = _minimum(both[:n], both[n:])[channels]
        else:
            tight = both[channels]
        tight *= w
        _minimum(ell, tight, out=ell, where=need)
        return ell

    # -------------------------------------------------------------- envelope
    def upper_radii(self, sample: Sample) -> np.ndarray:
        """``D`` at a sample, or the envelope's upper bound on it (exact off the segment)."""
        if sample.radii is not None:
            return sample.radii
        if not np.isfinite(sample.s):
            return self.radii(sample)
        if sample.envelope is None:
            sample.envelope = self._radii_at(sample.s)
        return sample.envelope

    def _end_radii(self) -> tuple[np.ndarray, np.ndarray]:
        """``D`` at both ends of the checked segment (lazy; remembered with the ends)."""
        if self._ends is None:
            ends = (self._root_a, self._root_b)
            entries = [self._cache_get(q.tobytes()) for q in ends]
            remembered = [None if e is None else e.radii for e in entries]
            if remembered[0] is None or remembered[1] is None:
                H = []  # both ends' radii in one batch
                for q in ends:
                    pin.forwardKinematics(self.model, self.data, q)
                    H.append([M.homogeneous for M in self.data.oMi])
                radii = self.bounds.radii_of(np.array(H))
                for e, D in zip(entries, radii, strict=True):
                    if e is not None:
                        e.radii = D
                self._ends = (radii[0], radii[1])
            else:
                self._ends = (remembered[0], remembered[1])
        return self._ends

    def _radii_at(self, s: float) -> np.ndarray:
        """Upper bounds on ``D`` at parameter ``s``: ``min(D(0) + T s, D(1) + T (1 − s))``.

        The 1e-9 in ``s`` and the 1e-10 m cover the rounding of ``s`` recovered from the
        sample's configuration and a configuration off the segment by at most 1e-12 rad
        (checked in :meth:`evaluate`; its radii move by at most ``1e-12 Σ r_m``).
        """
        D_0, D_1 = self._end_radii()
        slope = self._root_slope
        s = min(max(s, 0.0), 1.0)
        E = np.minimum(D_0 + slope * (s + 1e-9), D_1 + slope * (1.0 + 1e-9 - s))
        E += 1e-10
        return E

    def _envelope_at(self, s: float) -> np.ndarray:
        """:meth:`_radii_at` for a sample the engine placed at ``s`` in [0, 1] (fewer operations).

        ``min(A + T s, B − T s)`` with ``A = D(0) + T·1e-9 + 1e-10`` and
        ``B = D(1) + T (1 + 1e-9) + 1e-10``: the same two lines.
        """
        lines = self._lines
        if lines is None:
            D_0, D_1 = self._end_radii()
            slope = self._root_slope
            lines = self._lines = (D_0 + slope * 1e-9 + 1e-10, D_1 + slope * (1.0 + 1e-9) + 1e-10, slope)
        A, B, slope = lines
        Ts = slope * s
        E = A + Ts
        np.minimum(E, B - Ts, out=E)
        return E


PROVIDERS: dict[str, type[CollisionProvider]] = {
    "tight": TightProvider,
    "exact": ExactProvider,
    "independent": IndependentProvider,
}
"""The provider class of each ``bound`` option (the only dispatch on it)."""

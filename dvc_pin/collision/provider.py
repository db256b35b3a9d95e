"""The collision check's provider for the engine: one object per check.

:class:`CollisionProvider` gives :func:`~dvc_pin.certifier.certify` the two things of
Eq. (1) for every channel (a pair of geometries): the clearance ``d(q)``
(:meth:`~CollisionProvider.evaluate`, a lower bound on the pair's distance,
:mod:`dvc_pin.collision.distances`) and the bound ℓ on how far the moving geometry's
points travel relative to the other one (:meth:`~dvc_pin.certifier.Provider.bound`,
:mod:`dvc_pin.travel.body`). The bound is the checker's choice, one subclass each
(:mod:`dvc_pin.collision.bounds`).

A provider is made by :meth:`CollisionChecker.provider
<dvc_pin.collision.CollisionChecker.provider>` for one check. It holds that check's
state — the segment (:meth:`~CollisionProvider.begin_segment`), the constants derived
from it, the query counters — and the calling thread's Pinocchio ``Data`` and
``GeometryData``; everything else it reads from the checker, which never changes after
construction. So two threads checking two segments with one checker never share
mutable state but the endpoint cache (:mod:`dvc_pin.collision.cache`), whose values
are deterministic.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dvc_pin.certifier import Provider

if TYPE_CHECKING:
    from dvc_pin.collision.checker import CollisionChecker

__all__ = ["CollisionProvider", "Sample"]


class Sample:
    """A provider payload: the configuration, the distances seen there, lazy radii ``D``.

    Attributes:
        q: the configuration.
        distances: every pair's clearance there [m] (NaN for pairs not evaluated).
        radii: the exact radii ``D`` (geometry × joint), once computed.
        envelope: an upper bound on ``D`` (``bound="tight"``), once computed.
        s: ``q``'s parameter on the segment being checked (NaN when not on it).
        exact_s: True when the engine gave ``s`` (so a piece's joint steps are
            ``(s_b − s_a) |Δq|`` of the whole segment).
    """

    __slots__ = ("q", "distances", "radii", "envelope", "s", "exact_s")

    def __init__(self, q: np.ndarray, distances: np.ndarray, s: float, exact_s: bool = False):
        self.q = q
        self.distances = distances
        self.radii: np.ndarray | None = None
        self.envelope: np.ndarray | None = None
        self.s = s
        self.exact_s = exact_s


class CollisionProvider(Provider):
    """One collision check's clearances and bounds (base of the three bound choices).

    Args:
        checker: the checker (read only).
        data: a Pinocchio ``Data`` of the model, used by this thread only.
        geometry_data: a ``GeometryData`` of the checker's geometry model, configured by
            :func:`~dvc_pin.collision.distances.configure_requests`, used by this
            thread only.

    Attributes:
        distance_queries: pair distances evaluated so far (computed or remembered).
        distances_remembered: how many of those came from the endpoint cache.
    """

    def __init__(self, checker: CollisionChecker, data: pin.Data, geometry_data: pin.GeometryData):
        self.n_channels = checker.n_channels
        self.pair_names = checker.pair_names
        self.model = checker.model
        self.geometry_model = checker.geometry_model
        self.data = data
        self.geometry_data = geometry_data
        self.padding = checker.padding
        self.try_tight = checker.try_tight
        travel = self.travel = checker.pair_travel
        self.bounds = travel.bounds
        self._ci1, self._ci2, self._has_self = travel.independent_1, travel.independent_2, travel.has_self
        self._idx_q = travel.bounds.idx_q
        self._distances_at = checker.pair_distances.at
        self._cache = cache = checker.endpoint_cache
        self._cache_get = cache.get
        self._all_channels = checker._all_channels  # read only
        self._all_list = checker._all_list
        self._nan_distances = checker._nan_distances  # read only: copied before a write
        self.distance_queries = 0
        self.distances_remembered = 0
        self._begun = False
        self._root_a = self._root_b = self._root_dq = self._root_steps = self._root_ell = np.zeros(0)
        self._root_inv = 0.0

    def channel_name(self, channel: int) -> str:
        """``"geometry_a / geometry_b"`` of one pair."""
        a, b = self.pair_names[channel]
        return f"{a} / {b}"

    def begin_segment(self, q_a: np.ndarray, q_b: np.ndarray) -> None:
        """Remember the segment being checked (for the samples' parameters and ``D``).

        Also the per-segment constants of the bounds: the joint steps ``|Δq|`` and the
        config-independent ℓ of every pair over the whole segment (a piece of share
        ``w`` has ``w`` times that).
        """
        self._begun = True
        self._root_a = q_a
        self._root_b = q_b
        self._root_dq = q_b - q_a
        norm = float(self._root_dq @ self._root_dq)
        self._root_inv = 1.0 / norm if norm > 0 else 0.0
        self._root_steps = steps = np.abs(self._root_dq)[self._idx_q]
        if self.n_channels:
            ell = self._ci1 @ steps
            if self._has_self:
                ell = np.minimum(ell, self._ci2 @ steps)
            self._root_ell = ell

    def evaluate(
        self, q: np.ndarray, channels: np.ndarray, s: float | None = None
    ) -> tuple[np.ndarray, Sample]:
        """Clearances of the ``channels`` pairs at ``q`` [m], and a :class:`Sample` payload.

        ``s``, when given (the engine gives it, after :meth:`begin_segment`), is ``q``'s
        parameter on the segment being checked; otherwise it is recovered from ``q``
        (NaN when ``q`` is off that segment, or no segment was begun). The all-pair
        distances of a configuration are remembered in the checker's endpoint cache;
        they still count in :attr:`distance_queries`.
        """
        n_all = self.n_channels
        full = len(channels) == n_all and channels.tolist() == self._all_list
        key = q.tobytes() if full else b""
        entry = self._cache_get(key) if full else None
        if entry is not None:
            d = entry.distances.copy()
            self.distances_remembered += n_all
        else:
            d = self._distances_at(
                self.model, self.data, self.geometry_model, self.geometry_data, q, channels
            )
            if full:
                self._cache.add(key, d)
        self.distance_queries += len(d)
        exact_s = s is not None
        if s is None:
            s = self._parameter_of(q)
        if full:
            return d, Sample(q, d, s, exact_s)
        distances = self._nan_distances.copy()
        distances[channels] = d
        return d, Sample(q, distances, s, exact_s)

    def _parameter_of(self, q: np.ndarray) -> float:
        """``q``'s parameter on the segment being checked, NaN if it is off it (by > 1e-12)."""
        if not self._begun:
            return np.nan
        s = float((q - self._root_a) @ self._root_dq) * self._root_inv if self._root_inv else 0.0
        off = self._root_a + s * self._root_dq - q
        if np.abs(off).max() > 1e-12:
            return np.nan  # (e.g. a segment other than the one begun): no envelope
        return s

    # ----------------------------------------------------------------- radii
    def radii(self, sample: Sample) -> np.ndarray:
        """The exact radii ``D`` at a sample, computed once (FK and the support points)."""
        if sample.radii is None:
            sample.radii = self._radii_of_q(sample.q)
        return sample.radii

    def upper_radii(self, sample: Sample) -> np.ndarray:
        """Upper bounds on the radii ``D`` at a sample: here the exact ones (:meth:`radii`)."""
        return self.radii(sample)

    def _radii_of_q(self, q: np.ndarray) -> np.ndarray:
        """Exact ``D`` at ``q``; remembered with a segment end's distances when it is one."""
        entry = self._cache_get(q.tobytes())
        if entry is not None and entry.radii is not None:
            return entry.radii
        pin.forwardKinematics(self.model, self.data, q)
        D = self.bounds.radii(self.data)
        if entry is not None:
            entry.radii = D
        return D

    # -------------------------------------------------------- shared pieces
    def _in_need(
        self, ell: np.ndarray, payload_a: Sample, payload_b: Sample, channels: np.ndarray
    ) -> np.ndarray:
        """The pairs whose config-independent ℓ does not pass Eq. (1) on a piece (engine path).

        With ``try_tight > 0``, only those it nearly passes: ``room > try_tight · ℓ``.
        """
        room = payload_a.distances[channels] + payload_b.distances[channels]
        if self.padding:
            room -= 2.0 * self.padding
        if self.try_tight:
            return (ell >= room) & (room > self.try_tight * ell)
        return ell >= room  # every pair the cheap bound fails (the smaller of both is tested)

    def _tighten(
        self,
        ell: np.ndarray,
        need: np.ndarray,
        channels: np.ndarray,
        D_a: np.ndarray,
        D_b: np.ndarray,
        steps: np.ndarray,
    ) -> np.ndarray:
        """``ell`` with the ``need`` pairs' entries lowered to the segment ℓ where smaller."""
        tight = self.travel.segment_bound(D_a, D_b, steps, channels[need])
        ell[need] = np.minimum(ell[need], tight)
        return ell

    def _bound_from_configurations(
        self, q_a: np.ndarray, payload_a: Sample, q_b: np.ndarray, payload_b: Sample, channels: np.ndarray
    ) -> np.ndarray:
        """ℓ on ``[q_a, q_b]`` with the joint steps ``|q_b − q_a|`` (a piece not placed by the engine).

        The config-independent ℓ, lowered to the segment ℓ (from :meth:`upper_radii`) for
        the pairs it does not clear and where ``room > try_tight · ℓ``.
        """
        steps = np.abs(q_b - q_a)[self._idx_q]
        ell = self.travel.independent_bound(steps, channels)
        room = payload_a.distances[channels] + payload_b.distances[channels]
        if self.padding:
            room -= 2.0 * self.padding
        need = (ell >= room) & (room > self.try_tight * ell)
        if not need.any():
            return ell
        D_a, D_b = self.upper_radii(payload_a), self.upper_radii(payload_b)
        return self._tighten(ell, need, channels, D_a, D_b, steps)

"""What a collision check returns: a :class:`CollisionResult`, with a :class:`CollisionWitness` on failure."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dvc_pin.certifier import Certificate

__all__ = ["CollisionResult", "CollisionWitness"]


@dataclass(frozen=True)
class CollisionWitness:
    """Where a motion failed: segment parameter, configuration, the pair, its clearance [m]."""

    s: float
    q: np.ndarray
    pair: tuple[str, str]
    clearance: float


@dataclass(frozen=True, repr=False)
class CollisionResult:
    """What :meth:`~dvc_pin.collision.CollisionChecker.check` found.

    Attributes:
        collision_free: True only when certified (never for a collision, a clearance
            within the padding or tolerance, or the evaluation cap).
        evaluations: Eq. (1) tests (one per sub-segment and pair).
        distance_queries: pair distances the check used (one per sample and pair
            evaluated there), whether computed by coal or remembered: it depends on the
            segment only, not on what the checker checked before.
        witness: where it failed (None when free).
        reason: "collision-free", "collision", "within padding",
            "grazing within tolerance" or "evaluation cap reached".
        certificate: the engine's :class:`~dvc_pin.certifier.Certificate`.
        distances_computed: how many of ``distance_queries`` coal computed; the rest
            were the all-pair distances of a segment end remembered from an earlier
            check (a roadmap vertex ends many edges).

    Two clearances, read from the certificate: :attr:`clearance_lower_bound`, a
    certified lower bound on the distance between every checked pair along the whole
    motion (when free), and :attr:`min_sampled_clearance`, the smallest distance at the
    samples the bisection took (an upper estimate of the true minimum, not a bound).
    """

    collision_free: bool
    evaluations: int
    distance_queries: int
    witness: CollisionWitness | None
    reason: str
    certificate: Certificate
    distances_computed: int = 0

    @property
    def clearance_lower_bound(self) -> float:
        """Certified: every checked pair stays at least this far apart along the motion [m].

        ``min over certified pieces of (d_a + d_b - ℓ) / 2`` (see
        :attr:`~dvc_pin.certifier.Certificate.clearance_lower_bound`); NaN unless free.
        """
        return self.certificate.clearance_lower_bound

    @property
    def min_sampled_clearance(self) -> float:
        """The smallest pair distance at the samples the bisection took [m] (not a bound)."""
        return self.certificate.min_sampled_clearance

    def __repr__(self) -> str:
        where = ("" if self.witness is None
                 else f", witness_s={self.witness.s:.4g}, pair={self.witness.pair!r}")
        return (f"CollisionResult(collision_free={self.collision_free}, reason={self.reason!r}, "
                f"evaluations={self.evaluations}, distance_queries={self.distance_queries}, "
                f"clearance_lower_bound={self.clearance_lower_bound:.4g}, "
                f"min_sampled_clearance={self.min_sampled_clearance:.4g}{where})")

    def summary(self) -> str:
        """A few human-readable lines; the full record stays in the attributes."""
        head = "collision-free" if self.collision_free else f"not collision-free: {self.reason}"
        lines = [head, f"{self.evaluations} Eq. (1) tests, {self.distance_queries} distance queries "
                       f"({self.distances_computed} computed, the rest remembered)"]
        sampled = f"sampled minimum clearance {self.min_sampled_clearance:.4g} m"
        if self.collision_free:
            lines.append(f"certified clearance >= {self.clearance_lower_bound:.4g} m, {sampled}")
        else:
            lines.append(sampled)
        if self.witness is not None:
            a, b = self.witness.pair
            lines.append(f"failed at s = {self.witness.s:.4g}: {a} - {b} "
                         f"at clearance {self.witness.clearance:.4g} m")
        return "\n".join(lines)

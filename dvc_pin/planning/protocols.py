"""What the planner needs of the checkers it is given, and of a vertex sampler.

The roadmap works with any objects that offer these methods and attributes (structural
typing, :class:`typing.Protocol`): :class:`~dvc_pin.collision.CollisionChecker` and
:class:`~dvc_pin.visibility.VisibilityChecker` do, and so may a test double or a baseline
that checks by dense sampling. Nothing here is looked up by name at run time except
the two optional capabilities, :class:`ReportsClearance` and :class:`ChecksMany`
(``isinstance`` on a ``runtime_checkable`` protocol).

Soundness rests on the checkers: the planner returns a path only if every edge of it
got ``collision_free`` and ``visible`` True from them, so a checker must answer True
only for a segment it has certified (the certified checkers of dvc_pin never answer
True otherwise).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.scene.loader import Scene

__all__ = [
    "CertificateLike",
    "ChecksMany",
    "CollisionChecking",
    "ReportsClearance",
    "Sampler",
    "SegmentCollision",
    "SegmentVisibility",
    "VisibilityChecking",
    "clearance_lower_bound",
]


class CertificateLike(Protocol):
    """The part of a :class:`~dvc_pin.certifier.Certificate` the roadmap stores."""

    @property
    def clearance_lower_bound(self) -> float:
        """A certified lower bound on the clearance along the segment [m] (NaN: not free)."""
        ...


class SegmentCollision(Protocol):
    """A collision checker's verdict on one segment (e.g. ``CollisionResult``)."""

    @property
    def collision_free(self) -> bool:
        """True only when the segment is certified collision-free."""
        ...

    @property
    def evaluations(self) -> int:
        """Eq. (1) tests the check spent."""
        ...

    @property
    def distance_queries(self) -> int:
        """Distance queries the check spent."""
        ...

    @property
    def reason(self) -> str:
        """Why it ended (reported for a failing edge)."""
        ...

    @property
    def certificate(self) -> CertificateLike | None:
        """The certificate whose ``clearance_lower_bound`` is stored per edge; None: unknown (nan)."""
        ...


class CollisionChecking(Protocol):
    """What a roadmap needs of its collision checker.

    It must be picklable when edges are certified in other processes (the default
    process pool, or a caller's executor).
    """

    def check(self, q_a: np.ndarray, q_b: np.ndarray) -> SegmentCollision:
        """Certify the straight joint-space motion ``q_a → q_b``."""
        ...

    def is_valid(self, q: np.ndarray) -> bool:
        """True when the configuration ``q`` is collision-free (a vertex may be kept)."""
        ...


@runtime_checkable
class ReportsClearance(Protocol):
    """Optional: a collision checker that can say which pair is closest at ``q``.

    Used only to word the failure of a query whose start or goal is in collision.
    """

    def clearance(self, q: np.ndarray) -> tuple[float, tuple[str, str] | None]:
        """Smallest distance over the pairs at ``q`` [m] and that pair's names."""
        ...


@runtime_checkable
class ChecksMany(Protocol):
    """Optional: a collision checker that certifies many segments in one call.

    Used by :func:`~dvc_pin.planning.parallel.check_segments` for a chunk of candidate
    edges. Its rows must be those a loop over ``check`` gives for every segment it
    certifies (verdict, counts, clearance bound), and "not certified" for the others.
    """

    def check_many(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """``(B, 4)`` rows: free 0/1, Eq. (1) tests, distance queries, clearance bound [m] or nan."""
        ...


class SegmentVisibility(Protocol):
    """A visibility checker's verdict on one segment (e.g. ``VisibilityResult``)."""

    @property
    def visible(self) -> bool:
        """True only when the target provably stays in view along the segment."""
        ...

    @property
    def evaluations(self) -> int:
        """Eq. (1) tests the check spent."""
        ...

    @property
    def reason(self) -> str:
        """Why it ended (reported for a failing edge)."""
        ...


class VisibilityChecking(Protocol):
    """What a query needs of its visibility checker.

    It is called from the querying thread: to plan from several threads at once it must
    be safe to share between threads, as :class:`~dvc_pin.visibility.VisibilityChecker`
    is.
    """

    def check(self, q_a: np.ndarray, q_b: np.ndarray, target: np.ndarray) -> SegmentVisibility:
        """Certify that ``target`` stays in view along ``q_a → q_b``."""
        ...

    def is_visible(self, q: np.ndarray, target: np.ndarray) -> bool:
        """Whether ``target`` is in view at the configuration ``q``."""
        ...


class Sampler(Protocol):
    """A source of candidate vertices: ``(robot, scene, rng, n) -> (candidates, drawn)``.

    ``candidates`` is an ``(m, nq)`` array (``m <= n`` is allowed: the sampler may
    reject some of its draws itself) and ``drawn`` the number of draws it made, counted
    in :attr:`~dvc_pin.planning.BuildStats.samples_drawn`. The roadmap then drops the
    candidates outside the joint limits or in collision. The draws must come from
    ``rng`` only, so that a roadmap depends on its seed only.
    """

    def __call__(
        self, robot: Robot, scene: Scene | None, rng: np.random.Generator, n: int
    ) -> tuple[Any, int]:
        """Draw ``n`` candidates."""
        ...


def clearance_lower_bound(result: SegmentCollision) -> float:
    """The certified clearance lower bound of a verdict's certificate [m], nan when it has none."""
    certificate = result.certificate
    return float(certificate.clearance_lower_bound) if certificate is not None else float("nan")

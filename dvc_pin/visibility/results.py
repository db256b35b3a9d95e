"""What a visibility check returns: one segment, or a piecewise-linear path."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from dvc_pin.certifier import Certificate, Outcome, Witness

__all__ = ["PathVisibilityResult", "VisibilityResult"]


def _deprecated_min_clearance() -> None:
    warnings.warn(
        "min_clearance is the smallest *sampled* clearance; use min_sampled_clearance "
        "(or clearance_lower_bound for a certified bound)",
        DeprecationWarning,
        stacklevel=3,
    )


@dataclass(frozen=True, eq=False)
class VisibilityResult:
    """The answer of :meth:`VisibilityChecker.check` for one segment.

    Attributes:
        visible: True only if the target provably stays strictly inside the frustum
            (more than ``tolerance`` from its boundary at every sample, Eq. (1) on
            every piece).
        evaluations: tests of Eq. (1) (the paper's measure).
        kinematics_calls: FK (+ Jacobian) evaluations (the real cost).
        min_sampled_clearance: smallest clearance ``d`` at the samples the bisection
            took [m] (negative: outside). Not a bound: the target may come closer to the
            border between samples.
        clearance_lower_bound: when visible, a certified lower bound on the target's
            distance to the frustum's boundary along the whole motion [m]
            (:attr:`~dvc_pin.certifier.Certificate.clearance_lower_bound`); NaN otherwise.
        witness: when not visible, where: ``s`` in [0, 1], the configuration ``q``,
            the clearance there; None when visible.
        face: the frustum face nearest the target at the witness (e.g. ``"x_min (-320 px)"``).
        reason: "stays in view", "left the view", "grazes the border within
            tolerance", "evaluation cap reached (inconclusive)", or "outside at an
            endpoint" (with "behind the camera" when it is).
        certificate: the engine's :class:`~dvc_pin.certifier.Certificate` (``tree``
            filled when ``record=True``).
        derivative_tests: tests of the optional derivative test (0 when it is off).
        occluder: with occlusion, the obstacle or robot link that hides the target at
            the witness (its reason says ``"occluded by <occluder>"``); None otherwise.
        line_of_sight: with occlusion, what the line-of-sight certificate covers (the
            occluders, the stretch next to the target and the links left out); None
            when occlusion is off.
    """

    visible: bool
    evaluations: int
    kinematics_calls: int
    min_sampled_clearance: float
    witness: Witness | None
    face: str | None
    reason: str
    certificate: Certificate
    derivative_tests: int = 0
    occluder: str | None = None
    line_of_sight: str | None = None

    @property
    def clearance_lower_bound(self) -> float:
        """A certified lower bound on the clearance along the motion [m] (NaN unless visible)."""
        return self.certificate.clearance_lower_bound

    @property
    def min_clearance(self) -> float:
        """Deprecated alias of :attr:`min_sampled_clearance` (a sampled value, not a bound)."""
        _deprecated_min_clearance()
        return self.min_sampled_clearance

    @property
    def outcome(self) -> Outcome:
        """The engine's :class:`~dvc_pin.certifier.Outcome`."""
        return self.certificate.outcome


@dataclass(frozen=True, eq=False)
class PathVisibilityResult:
    """The answer of :meth:`VisibilityChecker.check_path` for a piecewise-linear path.

    Attributes:
        visible: True only if every segment is visible.
        failed_segment: index of the first segment that is not (waypoints
            ``failed_segment`` → ``failed_segment + 1``), None when visible.
        segments: the results of the segments checked, in order (the check stops at
            the first failure).
        evaluations, kinematics_calls: totals over the checked segments.
        min_sampled_clearance: smallest clearance at any segment's samples [m].
        clearance_lower_bound: when visible, a certified lower bound on the clearance
            along the whole path [m] (the smallest of the segments'); NaN otherwise.
        reason: the failing segment's reason, or "stays in view".
    """

    visible: bool
    failed_segment: int | None
    segments: tuple[VisibilityResult, ...]
    evaluations: int
    kinematics_calls: int
    min_sampled_clearance: float
    reason: str

    @property
    def clearance_lower_bound(self) -> float:
        """A certified lower bound on the clearance along the path [m] (NaN unless visible)."""
        if not self.visible:
            return float("nan")
        return min(r.clearance_lower_bound for r in self.segments)

    @property
    def min_clearance(self) -> float:
        """Deprecated alias of :attr:`min_sampled_clearance` (a sampled value, not a bound)."""
        _deprecated_min_clearance()
        return self.min_sampled_clearance

    @property
    def witness(self) -> Witness | None:
        """The failing segment's witness (its ``s`` is local to that segment)."""
        if self.failed_segment is None:
            return None
        return self.segments[self.failed_segment].witness

"""What a visibility check returns: one segment, or a piecewise-linear path."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from dvc_pin.certifier import Certificate, Outcome, Witness

__all__ = ["PathVisibilityResult", "VisibilityResult"]


def _metres(value: float) -> str:
    return f"{value:.4g} m"


def _deprecated_min_clearance() -> None:
    warnings.warn(
        "min_clearance is the smallest *sampled* clearance; use min_sampled_clearance "
        "(or clearance_lower_bound for a certified bound)",
        DeprecationWarning,
        stacklevel=3,
    )


@dataclass(frozen=True, eq=False, repr=False)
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

    @classmethod
    def from_certificate(cls, cert: Certificate, kinematics_calls: int, face: str | None, reason: str,
                         *, occluder: str | None = None,
                         line_of_sight: str | None = None) -> VisibilityResult:
        """The result of a check from its engine certificate, its cost, its face and reason."""
        return cls(
            visible=cert.certified,
            evaluations=cert.evaluations,
            kinematics_calls=kinematics_calls,
            min_sampled_clearance=cert.min_sampled_clearance,
            witness=cert.witness,
            face=face,
            reason=reason,
            certificate=cert,
            derivative_tests=cert.second_tests,
            occluder=occluder,
            line_of_sight=line_of_sight,
        )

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

    def __repr__(self) -> str:
        where = ("" if self.witness is None
                 else f", witness_s={self.witness.s:.4g}, face={self.face!r}")
        return (f"VisibilityResult(visible={self.visible}, reason={self.reason!r}, "
                f"evaluations={self.evaluations}, kinematics_calls={self.kinematics_calls}, "
                f"clearance_lower_bound={self.clearance_lower_bound:.4g}, "
                f"min_sampled_clearance={self.min_sampled_clearance:.4g}{where})")

    def summary(self) -> str:
        """A few human-readable lines; the full record stays in the attributes."""
        head = f"visible: {self.reason}" if self.visible else f"not visible: {self.reason}"
        cost = f"{self.evaluations} Eq. (1) tests, {self.kinematics_calls} kinematics calls"
        if self.derivative_tests:
            cost += f", {self.derivative_tests} derivative tests"
        lines = [head, cost]
        sampled = f"sampled minimum clearance {_metres(self.min_sampled_clearance)}"
        if self.visible:
            lines.append(f"certified clearance >= {_metres(self.clearance_lower_bound)}, {sampled}")
        else:
            lines.append(sampled)
        if self.witness is not None:
            face = f", nearest face {self.face}" if self.face else ""
            lines.append(f"failed at s = {self.witness.s:.4g} "
                         f"(clearance {_metres(self.witness.clearance)}{face})")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False, repr=False)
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

    def __repr__(self) -> str:
        where = ("" if self.failed_segment is None else f", failed_segment={self.failed_segment}"
                 + ("" if self.witness is None else f", witness_s={self.witness.s:.4g}"))
        return (f"PathVisibilityResult(visible={self.visible}, reason={self.reason!r}, "
                f"segments_checked={len(self.segments)}{where}, evaluations={self.evaluations}, "
                f"clearance_lower_bound={self.clearance_lower_bound:.4g}, "
                f"min_sampled_clearance={self.min_sampled_clearance:.4g})")

    def summary(self) -> str:
        """A few human-readable lines; the full record stays in the attributes (``segments``)."""
        if self.visible:
            head = f"visible: {self.reason} ({len(self.segments)} segments)"
        else:
            before = len(self.segments) - 1
            head = (f"not visible: {self.reason} (segment {self.failed_segment}, after "
                    f"{before} visible segment{'' if before == 1 else 's'})")
        lines = [head, f"{self.evaluations} Eq. (1) tests, {self.kinematics_calls} kinematics calls"]
        sampled = f"sampled minimum clearance {_metres(self.min_sampled_clearance)}"
        if self.visible:
            lines.append(f"certified clearance >= {_metres(self.clearance_lower_bound)}, {sampled}")
        else:
            lines.append(sampled)
        if self.witness is not None:
            lines.append(f"failed at s = {self.witness.s:.4g} of segment {self.failed_segment} "
                         f"(clearance {_metres(self.witness.clearance)})")
        return "\n".join(lines)

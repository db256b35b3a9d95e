"""One check of a ball, a point set or a line of sight, and the words of its result.

The frustum-only check of a plain point is :meth:`VisibilityChecker._check
<dvc_pin.visibility.VisibilityChecker>`'s own (the paper's, one channel); everything else
runs here through a :class:`~dvc_pin.visibility.view_provider.ViewProvider` and the one
engine. The reason names what failed: a frustum face (``"left the view"``, ``"outside at
an endpoint (…)"``) or an occluder (``"occluded by <name>"``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dvc_pin.certifier import Certificate, Outcome, certify
from dvc_pin.certifier.reasons import visibility_reason
from dvc_pin.targets import TargetSet
from dvc_pin.visibility.results import VisibilityResult
from dvc_pin.visibility.view_provider import ViewProvider

if TYPE_CHECKING:
    from dvc_pin.visibility.checker import VisibilityChecker

__all__ = ["line_of_sight_note", "run_view_check"]


def line_of_sight_note(checker: VisibilityChecker, target: TargetSet) -> str | None:
    """What the line-of-sight certificate covers, in words (None without occlusion)."""
    sight = checker.sight
    if sight is None:
        return None
    cut = sight.sight_clearance + target.radius
    excluded = ", ".join(sight.excluded_links) or "none"
    return (
        f"sight line checked against {sight.n_obstacles} obstacles and {sight.n_links} robot "
        f"geometries, up to {cut:g} m from the target; not occluders: the links {excluded}"
    )


def _frustum_reason(checker, cert: Certificate, point: np.ndarray, radius: float, label: str):
    """``(face, reason)`` of a failure on a frustum channel (as the point check words it)."""
    assert cert.witness is not None
    p = checker.target_in_camera(cert.witness.q, point)
    frustum = checker.camera.frustum
    face = frustum.names[int(np.argmin(frustum.face_distances(p)))]
    reason = visibility_reason(cert.outcome)
    what = f"{label}: " if label else ""
    if cert.outcome is Outcome.ENDPOINT:
        where = "start" if cert.witness.s == 0.0 else "end"
        if p[2] <= 0.0:
            reason = f"outside at an endpoint ({what}{where}: behind the camera)"
        elif cert.witness.clearance > 0.0:
            reason = f"outside at an endpoint ({what}{where}: within tolerance of {face})"
        else:
            reason = f"outside at an endpoint ({what}{where}: beyond {face})"
    elif label and cert.outcome is not Outcome.CAP:
        reason = f"{reason} ({label})"
    return face, reason


def _sight_reason(provider: ViewProvider, cert: Certificate, occluder: str, label: str) -> str:
    """The reason of a failure on a sight channel: ``"occluded by <occluder>"`` and where."""
    assert cert.witness is not None
    witness = cert.witness
    what = f" ({label})" if label else ""
    sight = provider.sight
    assert sight is not None
    point = provider.target.points[provider.point_of(witness.channel)]
    sample = sight.sample(witness.q, *provider._sight_data)  # type: ignore[misc]
    if sight.range_limited(sample, point, provider.radius, witness.clearance):
        cut = sight.sight_clearance + provider.radius
        return (f"camera within {cut:g} m of the target{what} (sight_clearance): "
                "its line of sight is not certified")
    if cert.outcome is Outcome.CAP:
        return visibility_reason(cert.outcome)
    at = ""
    if cert.outcome is Outcome.ENDPOINT:
        at = f" at an endpoint ({'start' if witness.s == 0.0 else 'end'})"
    if witness.clearance > 0.0:
        return (f"occluded by {occluder}{at}{what}: the sight line passes within tolerance "
                f"({witness.clearance:.3g} m)")
    return f"occluded by {occluder}{at}{what}"


def run_view_check(
    checker: VisibilityChecker, q_a: np.ndarray, q_b: np.ndarray, target: TargetSet, record: bool
) -> VisibilityResult:
    """Certify ``target`` (every point, with its radius, and its line of sight) on ``q_a → q_b``."""
    provider = ViewProvider(checker, target, checker._data(), checker.sight, checker._sight_data())
    provider.set_direction(q_b - q_a)
    cert = certify(
        provider,
        q_a,
        q_b,
        tolerance=checker.tolerance,
        max_evaluations=checker.max_evaluations,
        record=record,
        second_test=checker.derivative_test,
    )
    face = occluder = None
    reason = visibility_reason(cert.outcome)
    if cert.witness is not None:
        channel = cert.witness.channel
        i = provider.point_of(channel)
        label = target.describe(i)
        occluder = provider.occluder_of(channel)
        if occluder is None:
            face, reason = _frustum_reason(checker, cert, target.points[i], target.radius, label)
        else:
            reason = _sight_reason(provider, cert, occluder, label)
    elif checker.sight is not None:
        reason = f"{reason}, unoccluded"
    return VisibilityResult.from_certificate(cert, provider.calls, face, reason, occluder=occluder,
                                             line_of_sight=line_of_sight_note(checker, target))

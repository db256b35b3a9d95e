"""The words a result's ``reason`` uses: every outcome → text mapping of the package.

The engine's :class:`~dvc_pin.certifier.engine.Outcome` says how a certification ended;
each check words it for its user. Both wordings live here so that they are written once.
"""

from __future__ import annotations

from dvc_pin.certifier.engine import Outcome

__all__ = ["COLLISION_FREE", "IN_VIEW", "collision_reason", "visibility_reason"]

IN_VIEW = "stays in view"
COLLISION_FREE = "collision-free"

_VISIBILITY = {
    Outcome.CERTIFIED: IN_VIEW,
    Outcome.ENDPOINT: "outside at an endpoint",
    Outcome.VIOLATION: "left the view",
    Outcome.MARGIN: "left the view",
    Outcome.GRAZING: "grazes the border within tolerance",
    Outcome.CAP: "evaluation cap reached (inconclusive)",
}


def visibility_reason(outcome: Outcome) -> str:
    """The visibility check's reason for ``outcome`` (the endpoint case is refined by the caller)."""
    return _VISIBILITY[outcome]


def collision_reason(outcome: Outcome, clearance: float, padding: float) -> str:
    """The collision check's reason: by outcome, then by the witness's clearance [m].

    ``"collision-free"``, ``"evaluation cap reached"``, ``"collision"`` (clearance
    ``<= 0``), ``"within padding"`` (``<= padding``) or ``"grazing within tolerance"``.
    """
    if outcome is Outcome.CERTIFIED:
        return COLLISION_FREE
    if outcome is Outcome.CAP:
        return "evaluation cap reached"
    if clearance <= 0.0:
        return "collision"
    if clearance <= padding:
        return "within padding"
    return "grazing within tolerance"

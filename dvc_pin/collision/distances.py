r"""Clearances of geometry pairs: coal's distances, turned into lower bounds.

Eq. (1) needs every clearance ``d(q)`` to be a *lower* bound on the true distance
``d*`` between the two geometries. coal returns an approximation; this module says by
how much it may overstate, and subtracts that.

**GJK pairs.** The request is set up (:func:`configure_requests`) to stop GJK on an
*absolute duality gap* of ``GJK_GAP`` [m²]. With ``x`` GJK's closest point of the
Minkowski difference and ``w`` the support point in direction ``−x``, it stops when
``x·(x − w) ≤ GJK_GAP`` (coal tests ``2 x·(x − w) ≤ GJK_GAP``, which is stronger). The
support point gives the lower bound ``d* ≥ x·w / |x|``, hence

    d* ≥ |x| − x·(x − w) / |x| ≥ |x| − GJK_GAP / |x|:

the returned distance can exceed the true one by ``GJK_GAP / |x|`` (2e-5 m near
contact), not by ``GJK_GAP``. coal reports ``d = |x| − r`` with ``r ≥ 0`` the
swept-sphere radii of capsules and spheres, so ``|x| ≥ d`` and

    d* ≥ d − GJK_GAP / |x| ≥ d − GJK_GAP / d.

That is the clearance reported, ``d − GJK_GAP / max(d, √GJK_GAP)``: below
``√GJK_GAP`` nothing is proven, and the clearance is then ``≤ 0`` (not free).
(``d − GJK_GAP`` would *not* be a lower bound.)

**Closed-form pairs** (``CLOSED_FORM``: a sphere with a box, capsule, cylinder or
sphere, a capsule with a capsule, anything with a half-space; coal's
``src/distance/`` specialisations, no GJK) are exact to rounding: their clearance is
``d − ROUNDING``.

GJK is not warm-started from a pair's previous query, so a distance depends on the
configuration only, never on what was checked before (remembered segment ends, process
pools, threads and serial runs all give the same numbers).
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Sequence
from itertools import chain

import coal
import numpy as np
import pinocchio as pin

__all__ = [
    "CLOSED_FORM",
    "GJK_GAP",
    "ROUNDING",
    "PairDistances",
    "configure_requests",
    "new_geometry_data",
    "no_cached_guess",
    "shape_kind",
]

GJK_GAP = 1e-9  # [m²] coal's absolute duality-gap tolerance for GJK
SQRT_GJK_GAP = float(np.sqrt(GJK_GAP))  # [m] below it a GJK clearance is <= 0
ROUNDING = 1e-9  # [m] subtracted from a closed-form distance
CLOSED_FORM = frozenset(
    frozenset(p)
    for p in (
        ("Box", "Halfspace"), ("Box", "Sphere"), ("Capsule", "Capsule"), ("Capsule", "Halfspace"),
        ("Cone", "Halfspace"), ("Convex", "Halfspace"), ("Cylinder", "Halfspace"),
        ("Ellipsoid", "Halfspace"), ("Halfspace", "Halfspace"), ("Sphere", "Capsule"),
        ("Sphere", "Cylinder"), ("Sphere", "Halfspace"), ("Sphere", "Sphere"),
    )
)


def shape_kind(geometry) -> str:
    """The coal shape family of a geometry (``"Convex"`` for every convex polytope)."""
    if isinstance(geometry, coal.ConvexBase):
        return "Convex"
    return type(geometry).__name__


def configure_requests(geometry_data: pin.GeometryData) -> None:
    """Set every distance request of ``geometry_data`` as the lower bound needs (see the module)."""
    for request in geometry_data.distanceRequests:
        request.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
        request.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
        request.gjk_tolerance = GJK_GAP
        # No warm start from the pair's previous query: a distance then depends on the
        # configuration only.
        request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
        no_cached_guess(request)


_WARNINGS_LOCK = threading.Lock()


def no_cached_guess(request) -> None:
    """Turn off a coal request's deprecated cached-guess switch, which Pinocchio turns on.

    coal 3 still honours it over ``gjk_initial_guess`` (a warm start from the pair's
    previous query), so it must be off; its setter warns that it is deprecated. The
    warning is silenced under a lock: ``warnings.catch_warnings`` swaps process-wide
    filters, and two threads making their scratch data at once would otherwise restore
    each other's filters mid-way (and let the warning through).
    """
    with _WARNINGS_LOCK, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        request.enable_cached_gjk_guess = False


def new_geometry_data(geometry_model: pin.GeometryModel) -> pin.GeometryData:
    """A ``GeometryData`` of ``geometry_model`` with the requests configured (scratch memory)."""
    geometry_data = pin.GeometryData(geometry_model)
    configure_requests(geometry_data)
    return geometry_data


class PairDistances:
    """Lower bounds on the distances of a geometry model's collision pairs (the channels).

    Args:
        geometries: the coal geometry of every object of the geometry model.
        pairs: the collision pairs ``(a, b)`` in channel order (as added to the model).

    Attributes:
        gjk_gap: per pair, what GJK may overstate times ``d`` (``GJK_GAP``; 0 for a
            closed-form pair).
        rounding: per pair, the closed-form rounding margin (``ROUNDING``; 0 for GJK).
    """

    def __init__(self, geometries: Sequence, pairs: Sequence[tuple[int, int]]):
        closed = np.array(
            [frozenset((shape_kind(geometries[a]), shape_kind(geometries[b]))) in CLOSED_FORM
             for a, b in pairs],
            dtype=bool,
        ).reshape(-1)
        self.gjk_gap = np.where(closed, 0.0, GJK_GAP)
        self.rounding = np.where(closed, ROUNDING, 0.0)
        self._gaps: list[float] = self.gjk_gap.tolist()
        self._gaps_array = self.gjk_gap.copy()
        self._margins_array = self.rounding.copy()
        self._margins: list[float] = self.rounding.tolist()

    def at(
        self,
        model: pin.Model,
        data: pin.Data,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        q: np.ndarray,
        channels: np.ndarray,
    ) -> np.ndarray:
        """Clearances [m] of ``channels`` at ``q``: ``d − gap / max(d, √gap) − rounding``.

        Runs the forward kinematics and the geometry placements into ``data`` and
        ``geometry_data`` (which must be configured by :func:`configure_requests`), then
        one coal distance per channel.
        """
        pin.updateGeometryPlacements(model, data, geometry_model, geometry_data, q)  # FK too
        compute, floor = pin.computeDistance, SQRT_GJK_GAP
        gaps, margins = self._gaps, self._margins
        return np.array([
            (r := compute(geometry_model, geometry_data, c).min_distance)
            - (gaps[c] / (r if r > floor else floor) + margins[c])
            for c in channels.tolist()
        ])

    def at_many(
        self,
        model: pin.Model,
        data: pin.Data,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        qs: np.ndarray,
        channels: list[list[int]],
    ) -> np.ndarray:
        """:meth:`at` for many configurations: ``channels[k]`` at ``qs[k]``, concatenated [m].

        The same numbers as :meth:`at` (the same coal queries, and the correction
        ``d − gap / max(d, √gap) − rounding`` made elementwise by the same operations),
        with one Python call instead of one per configuration.
        """
        update, compute = pin.updateGeometryPlacements, pin.computeDistance
        raw: list[float] = []
        for q, chans in zip(qs, channels, strict=True):
            update(model, data, geometry_model, geometry_data, q)  # FK too
            raw += [compute(geometry_model, geometry_data, c).min_distance for c in chans]
        r = np.array(raw)
        c = np.fromiter(chain.from_iterable(channels), dtype=np.intp, count=r.size)
        return r - (self._gaps_array[c] / np.maximum(r, SQRT_GJK_GAP) + self._margins_array[c])

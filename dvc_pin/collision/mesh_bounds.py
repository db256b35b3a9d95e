"""Lower bounds on mesh distances, cheapest first: the hull-first cascade.

A robot mesh (a BVH of triangles, the geometry the URDF gives and HPP checks) is costly
to measure exactly (a coal BVH distance query visits every pair of bounding volumes
closer than the best triangle pair found: ~300 µs on the UR5's meshes). Eq. (1) only
needs a *lower bound* ``d ≤ δ`` of the true distance δ between the two meshes, and the
larger the bound the fewer pieces; so :class:`MeshCascade` tries three sound lower
bounds, cheapest first, and stops as soon as one is large enough (``> refine_below``):

1. **The convex hulls' distance** (~5 µs). A mesh ``M`` lies in its convex hull
   ``H = conv(M)``, so every point pair of ``M_a × M_b`` is a point pair of
   ``H_a × H_b``: ``δ_H = min_{H_a × H_b} |x − y| ≤ min_{M_a × M_b} |x − y| = δ``. The
   hulls' distance comes from GJK, made a lower bound of ``δ_H`` as every GJK distance
   is (``d − gap / d``, :mod:`dvc_pin.collision.distances`), hence of ``δ``. When the
   meshes are nearly convex (most links) this is within a percent of δ.
2. **coal's collision query on the meshes, with its distance lower bound** (median ~10
   µs, mean ~40 µs on the UR5's benchmark paths: longer near contact; what HPP asks
   for). A collision traversal of two BVHs visits bounding-volume (BV) pairs and stops
   descending a pair as soon as its BVs are proven disjoint; what it reports in
   ``CollisionResult.distance_lower_bound`` is the minimum over (i) every BV pair it
   pruned, of the separating-axis gap of the two BVs (a BV encloses its triangles, so
   the gap bounds the distance of everything inside from below), and (ii) every triangle
   pair it reached, of GJK's distance of the two triangles (or, when GJK stopped early
   on a separating plane, the plane's support gap ``ω``, a lower bound). Every triangle
   pair of ``M_a × M_b`` lies under a pruned BV pair or is a reached leaf, so ``δ ≥
   min_i δ_i ≥ min_i f(x_i) ≥ f(min_i x_i)`` with ``f(x) = x − gap / max(x, √gap) −
   rounding`` (``f(x) ≤ x``, nondecreasing; a leaf's GJK value ``x_i`` overstates its
   distance by at most ``gap / x_i``, and a BV gap or an ``ω`` not at all). So
   ``f(distance_lower_bound)`` is a lower bound of δ when the query reports no
   collision; when it reports one, the meshes touch (δ ≈ 0) and the hull bound (≤ δ) is
   kept. Weaker than the hulls on average (~0.75 δ) but positive where the hulls overlap
   and the meshes do not (a hand in a concave shoulder).
3. **The exact mesh distance** (~300 µs): coal's BVH distance with ``rel_err = abs_err
   = 0`` (prunes a BV pair only when its bound reaches the best distance found), made a
   lower bound by ``f`` (mesh-mesh leaves are closed-form triangle distances, mesh-box
   leaves GJK with the duality-gap criterion of :func:`configure_requests`).

The clearance is the largest of the bounds computed: each is ≤ δ, so their maximum is.
``tests/test_mesh_bounds.py`` checks each against coal's exact distances on random
poses of two robots.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from dvc_pin.collision.distances import (
    GJK_GAP,
    ROUNDING,
    SQRT_GJK_GAP,
    PairDistances,
    new_geometry_data,
    no_cached_guess,
)
from dvc_pin.errors import BadParameterError
from dvc_pin.shapes import spans_3d

__all__ = [
    "DEFAULT_GEOMETRY",
    "EXACT_BELOW",
    "GEOMETRIES",
    "REFINE_BELOW",
    "MeshCascade",
    "configure_collision_requests",
    "gap_corrected",
    "geometry_option",
    "with_hulls",
]

_min_reduce = np.minimum.reduce  # (no wrapper on the hot path)

REFINE_BELOW = 0.005  # [m] a hull bound at or below padding + this asks for the mesh bounds
EXACT_BELOW = 0.001  # [m] a mesh collision bound at or below padding + this asks for the exact distance


def gap_corrected(x: float) -> float:
    """``f(x) = x − gap / max(x, √gap) − rounding``: a GJK-derived value made a lower bound."""
    return x - (GJK_GAP / (x if x > SQRT_GJK_GAP else SQRT_GJK_GAP) + ROUNDING)


def configure_collision_requests(geometry_data: pin.GeometryData) -> None:
    """Collision requests that report a distance lower bound (tier 2 of the module).

    No security margin (``distance_lower_bound`` is then a bound of the distance itself),
    GJK on the triangles to an absolute duality gap of ``GJK_GAP`` (the ``f`` correction),
    no warm start (a bound depends on the configuration only).
    """
    for request in geometry_data.collisionRequests:
        request.security_margin = 0.0
        request.num_max_contacts = 1
        request.enable_contact = False
        request.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
        request.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
        request.gjk_tolerance = GJK_GAP
        request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
        # coal 3 always computes the distance lower bound (its switch is deprecated and
        # left alone); the cached-guess switch Pinocchio turns on is turned off.
        no_cached_guess(request)


GEOMETRIES = ("mesh", "hull")
DEFAULT_GEOMETRY = "mesh"


def geometry_option(geometry: str | None, convex_hulls: bool | None) -> str:
    """The ``geometry`` a checker uses from its two options (``convex_hulls`` the older one).

    Raises:
        BadParameterError: an unknown ``geometry``, or one that contradicts ``convex_hulls``.
    """
    if geometry is None:
        if convex_hulls is None:
            return DEFAULT_GEOMETRY
        return "hull" if convex_hulls else "mesh"
    if geometry not in GEOMETRIES:
        raise BadParameterError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if convex_hulls is not None and bool(convex_hulls) != (geometry == "hull"):
        raise BadParameterError(
            f"convex_hulls={convex_hulls!r} contradicts geometry={geometry!r} "
            "(convex_hulls=True is geometry='hull'; pass one of the two)"
        )
    return geometry


def with_hulls(geometry_model: pin.GeometryModel, *, keep_flat: bool = False) -> pin.GeometryModel:
    """``geometry_model`` with every mesh (BVH) replaced by its convex hull (coal's qhull), in place.

    With ``keep_flat`` a mesh whose vertices do not span 3D (a plate given as a surface)
    stays a mesh: it has no hull, and qhull would crash on it. In the cascade its "hull"
    tier is then the mesh's own distance, still a lower bound of itself.
    """
    for g in geometry_model.geometryObjects:
        if isinstance(g.geometry, coal.BVHModelBase):
            vertices = np.array(g.geometry.vertices(), dtype=float).reshape(-1, 3)
            if keep_flat and not spans_3d(vertices):
                continue
            g.geometry.buildConvexHull(True, "Qt")
            g.geometry = g.geometry.convex
    return geometry_model


class _Scratch(threading.local):
    """Per-thread: the hull model's ``GeometryData`` and the tier counters."""

    def __init__(self, hull_model: pin.GeometryModel):
        self.hull_data = new_geometry_data(hull_model)
        self.counts = [0, 0, 0]  # hull distances, mesh collision bounds, exact mesh distances


class MeshCascade:
    """Clearances of a geometry model's pairs with the meshes kept: the hull-first cascade.

    The plug-in replacement of :class:`~dvc_pin.collision.distances.PairDistances` for a
    checker whose geometry model holds the robot's meshes (``geometry="mesh"``): the
    same :meth:`at`, lower bounds of the *mesh* distances (see the module).

    Args:
        mesh_geometries: the coal geometry of every object of the (mesh) geometry model.
        hull_model: the same geometry model with every robot mesh (not a flat one) replaced by its convex
            hull, with the same collision pairs in the same order.
        pairs: the collision pairs ``(a, b)`` in channel order.
        padding: the checker's padding [m] (the refinement levels are above it).

    Attributes:
        is_mesh: per pair, True when one of its geometries is a mesh (the cascade applies).
        hull_distances: the tier-1 bounds (:class:`PairDistances` of the hull model).
    """

    def __init__(
        self,
        mesh_geometries: Sequence,
        hull_model: pin.GeometryModel,
        pairs: Sequence[tuple[int, int]],
        padding: float = 0.0,
    ):
        self.hull_model = hull_model
        self.hull_distances = PairDistances([g.geometry for g in hull_model.geometryObjects], pairs)
        mesh = [isinstance(g, coal.BVHModelBase) for g in mesh_geometries]
        self.is_mesh = np.array([mesh[a] or mesh[b] for a, b in pairs], dtype=bool).reshape(-1)
        self.refine_below = float(padding) + REFINE_BELOW
        self.exact_below = float(padding) + EXACT_BELOW
        self._local = _Scratch(hull_model)

    def new_geometry_data(self, geometry_model: pin.GeometryModel) -> pin.GeometryData:
        """A ``GeometryData`` of the mesh model with distance and collision requests configured."""
        geometry_data = new_geometry_data(geometry_model)
        configure_collision_requests(geometry_data)
        return geometry_data

    def tier_counts(self) -> tuple[int, int, int]:
        """The calling thread's queries so far: hull distances, mesh collision bounds, exact ones."""
        c = self._local.counts
        return c[0], c[1], c[2]

    def at(
        self,
        model: pin.Model,
        data: pin.Data,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        q: np.ndarray,
        channels: np.ndarray,
    ) -> np.ndarray:
        """Lower bounds [m] of the mesh distances of ``channels`` at ``q`` (the cascade).

        ``geometry_data`` must come from :meth:`new_geometry_data`. Runs the forward
        kinematics and the hulls' placements; the meshes' placements only when a pair
        needs tier 2 (one Pinocchio call fewer per configuration otherwise).
        """
        scratch = self._local
        hull_data = scratch.hull_data
        pin.updateGeometryPlacements(model, data, self.hull_model, hull_data, q)  # FK too
        hd = self.hull_distances
        compute, floor = pin.computeDistance, SQRT_GJK_GAP
        gaps, margins = hd._gaps, hd._margins
        hull_model = self.hull_model
        d = np.array([
            (r := compute(hull_model, hull_data, c).min_distance)
            - (gaps[c] / (r if r > floor else floor) + margins[c])
            for c in channels.tolist()
        ])
        counts = scratch.counts
        counts[0] += len(d)
        if not d.size or _min_reduce(d) > self.refine_below:
            return d
        low = np.flatnonzero((d <= self.refine_below) & self.is_mesh[channels])
        if low.size:
            pin.updateGeometryPlacements(model, data, geometry_model, geometry_data)  # data.oMi is set
            self._refine(d, low, channels, geometry_model, geometry_data, counts)
        return d

    def _refine(
        self,
        d: np.ndarray,
        low: np.ndarray,
        channels: np.ndarray,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        counts: list[int],
    ) -> None:
        """Tiers 2 and 3 for the entries ``low`` of ``d``, in place (placements already set)."""
        collide, distance = pin.computeCollision, pin.computeDistance
        results = geometry_data.collisionResults
        exact_below = self.exact_below
        for i in low.tolist():
            c = int(channels[i])
            counts[1] += 1
            if collide(geometry_model, geometry_data, c):
                continue  # the meshes touch: δ ≈ 0, the hull bound (≤ δ) stays
            best = max(float(d[i]), gap_corrected(results[c].distance_lower_bound))
            if best <= exact_below:
                counts[2] += 1
                best = max(best, gap_corrected(distance(geometry_model, geometry_data, c).min_distance))
            d[i] = best

    def tiers(
        self,
        model: pin.Model,
        data: pin.Data,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        q: np.ndarray,
        channel: int,
    ) -> tuple[float, float, float]:
        """Every tier's lower bound for one pair at ``q`` (for tests and benchmarks).

        ``(hull, mesh collision, exact mesh)`` [m], each made a lower bound as the module
        says; the collision bound is NaN when the query reports a collision, and the mesh
        ones are NaN for a pair without a mesh.
        """
        channels = np.array([channel], dtype=np.intp)
        pin.updateGeometryPlacements(model, data, geometry_model, geometry_data, q)
        hull_data = self._local.hull_data
        pin.updateGeometryPlacements(model, data, self.hull_model, hull_data)
        hull = float(self.hull_distances.at(model, data, self.hull_model, hull_data, q, channels)[0])
        if not self.is_mesh[channel]:
            return hull, np.nan, np.nan
        touching = pin.computeCollision(geometry_model, geometry_data, channel)
        lower = geometry_data.collisionResults[channel].distance_lower_bound
        bound = np.nan if touching else gap_corrected(lower)
        exact = gap_corrected(pin.computeDistance(geometry_model, geometry_data, channel).min_distance)
        return hull, bound, exact

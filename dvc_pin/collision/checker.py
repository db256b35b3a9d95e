"""Certified collision checking of joint-space segments (Schwarzer et al.; paper §II-A).

:class:`CollisionChecker` makes, for each check, a provider for
:func:`dvc_pin.certifier.certify` — the one bisection engine, shared with the visibility
check (:mod:`dvc_pin.collision.provider`, one class per bound choice in
:mod:`dvc_pin.collision.bounds`). It has one channel per pair of

- a *moving* robot geometry and a scene obstacle, and, with ``self_collision`` (the
  default),
- two robot geometries that are neither on the same body, nor on bodies joined by one
  joint (adjacent), nor disabled by the robot's SRDF, nor allowed to touch by the scene
  (its tool's and camera's ``touch_links``) (:mod:`dvc_pin.collision.pairs`).
- Geometry the scene fixes to the tool and camera frames (:mod:`dvc_pin.scene.attached`)
  is robot geometry like any link's.

A channel's clearance is coal's distance between the two geometries (through
Pinocchio's ``GeometryModel``) made a lower bound (:mod:`dvc_pin.collision.distances`),
and its bound ℓ is :mod:`dvc_pin.travel.body`' bound on how far any point of the moving
geometry can travel relative to the other one
(:mod:`dvc_pin.collision.pair_travel`). The engine recurses per channel: a pair that
passed Eq. (1) on a sub-segment is not looked at again inside it.

Modelling choices:

- Geometry that never moves (attached to the universe, e.g. the IRB6600's base box
  standing on the floor) is not paired with obstacles: its clearance is a constant of
  the scene, and the base touching the floor is not a collision of the motion.
- Robot meshes (UR, Panda) are checked as meshes by default (``geometry="mesh"``, the
  geometry the URDF gives): each mesh pair's clearance is the hull-first cascade of
  :mod:`dvc_pin.collision.mesh_bounds` — the convex hulls' distance (a lower bound, as
  a hull encloses its mesh), then only where that is small coal's mesh collision query
  with its distance lower bound, then only where that is small the exact mesh
  distance. ``geometry="hull"`` (or the older ``convex_hulls=True``) checks the hulls
  instead: a little faster, and conservative — a motion free for the meshes whose hulls
  overlap is rejected (4% of the UR5's free random paths).
- ``padding`` [m] is a clearance the motion must keep (the engine's threshold).
- Clearances are coal's distances ``d`` with GJK run to an absolute duality-gap
  tolerance of 1e-9, reported as ``d - 1e-9 / d``: a lower bound on the true distance,
  as Eq. (1) needs (derived in :mod:`dvc_pin.collision.distances`; ``d - 1e-9`` is not
  one). Pairs coal solves in closed form (a sphere with a box, capsule, cylinder or
  sphere, a capsule with a capsule, anything with a half-space) are exact to rounding
  and reported as ``d - 1e-9``. GJK is not warm-started from a pair's previous query,
  so a distance depends on the configuration only (not on the order of the checks).
- The all-pair distances at a segment's ends (and the radii ``D`` there, when the bound
  needs them) are remembered for the last few thousand ends
  (:mod:`dvc_pin.collision.cache`): a roadmap vertex ends many edges. They still count
  in ``CollisionResult.distance_queries``; ``distances_computed`` says how many coal
  computed.
- :meth:`CollisionChecker.check_many` certifies many segments at once, level by level
  (:mod:`dvc_pin.collision.batch`; a roadmap build's chunks of edges): the same rows as
  :meth:`~CollisionChecker.check` for every segment it certifies, ~3.5× faster.
- One checker may be shared by threads: the per-check state lives in the provider, and
  Pinocchio's ``Data`` and ``GeometryData`` (scratch memory every kinematics and
  distance call writes) are one per thread.

Choosing a bound (``benchmarks/bench_collision.py``, 500 IRB6600 segments near the bin
and 200 whole-range UR5 segments with self-collision, UR5 on hulls, on a shared 2-core
machine; ``benchmarks/bench_collision_hpp.py`` compares hulls, meshes and HPP):
``"exact"`` needs the fewest Eq. (1) tests (98 / 228 per segment), ``"tight"`` (the
default: the smaller of the config-independent and the segment bound, the latter
computed only for the pairs the former does not clear) a few more (106 / 276),
``"independent"`` the most (155 / 318). In wall time ``"independent"`` is still the
fastest on such unrelated segments (0.32 / 0.75 ms per segment against 0.54 / 1.16 for
``"tight"``, 0.75 / 1.45 for ``"exact"`` and 0.89 / 2.79 ms for a discrete check at
0.01 rad): the segment bound needs the radii at the segment's ends and a few array
operations per piece. On a roadmap, whose vertices end many edges, the ends' distances
and radii are remembered: the eager 1000-vertex, 100-neighbour build in the bin scene
takes 12-13 s on 2 cores with ``"tight"`` (0.42 ms per edge on one core) and 9.5 s
with ``"independent"``. All three are sound. (Those figures are without self-collision
and without the tool's and camera's geometry. A 300-vertex, 30-neighbour build of the
same cell, all on one loaded 2-core machine: 36 pairs and 167 Eq. (1) tests per edge
before the tool and camera had geometry, 48 pairs and 241 tests with it, 67 pairs and 304
tests with self-collision, the default — 28.7 s, 36.2 s and 47.4 s.
``benchmarks/bench_roadmap.py`` prints the build with and without self-collision.)
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from dvc_pin._checks import as_bool
from dvc_pin.certifier import certify
from dvc_pin.certifier.reasons import collision_reason
from dvc_pin.collision.batch import check_batch
from dvc_pin.collision.bounds import PROVIDERS
from dvc_pin.collision.cache import CACHE_SIZE, EndpointCache
from dvc_pin.collision.distances import PairDistances, new_geometry_data
from dvc_pin.collision.identity import checker_fingerprint, checker_pickle
from dvc_pin.collision.mesh_bounds import MeshCascade, geometry_option, with_hulls
from dvc_pin.collision.options import check_options, check_waypoints
from dvc_pin.collision.pair_travel import PairTravel
from dvc_pin.collision.pairs import RobotGeometries, collision_pairs, srdf_disabled_pairs
from dvc_pin.collision.provider import CollisionProvider
from dvc_pin.collision.results import CollisionResult, CollisionWitness
from dvc_pin.kinematics import Robot
from dvc_pin.scene.model import checked_obstacles
from dvc_pin.shapes import check_placement, check_shape

__all__ = ["CollisionChecker"]


class CollisionChecker:
    """Certified collision checks of straight joint-space motions in a scene.

    Args:
        robot: the robot (usually ``scene.robot``; its model and geometry are read, not
            changed).
        scene: a :class:`~dvc_pin.scene.Scene` whose obstacles to check, or None (self
            collision only).
        self_collision: also check pairs of robot geometries (default): all but those on
            the same body, on adjacent bodies, disabled by the SRDF or allowed by the
            scene (``Scene.allowed_contacts``, its tool's and camera's touch links), as
            MoveIt does.
        srdf: SRDF whose ``disable_collisions`` pairs are skipped; default the
            robot's own (``robot.srdf_path``); ``False`` for none.
        padding: clearance the motion must keep [m], ≥ 0.
        bound: ``"tight"`` (config-independent radii, and segment radii from the
            configurations at the segment's ends, the smaller), ``"exact"`` (the same
            with the segment radii recomputed at every sample: fewest Eq. (1) tests,
            more time in Python) or ``"independent"`` (config-independent radii only);
            see :mod:`dvc_pin.collision.bounds`.
        tolerance: a sample closer than ``padding + tolerance`` fails the check [m].
        max_evaluations: cap on Eq. (1) tests per check (reaching it = not free).
        convex_hulls: the older switch of ``geometry``: True is ``"hull"``, False
            ``"mesh"``; None (the default) follows ``geometry``.
        try_tight: the segment bound is tried only for pairs whose config-independent
            ℓ fails Eq. (1) by less than this factor (``room > try_tight · ℓ``); the
            others are split at once. A speed knob: every value is sound. The default 0
            tries it for every pair the cheap bound fails, so ``"tight"`` tests the
            smaller of the two bounds everywhere (computed lazily: the segment bound only
            where the config-independent one does not already pass).
        geometry: ``"mesh"`` (the default: verdicts on the robot's meshes, by the
            cascade of lower bounds of :mod:`dvc_pin.collision.mesh_bounds`) or
            ``"hull"`` (the meshes' convex hulls; conservative). See the module docs.

    Attributes:
        model: the robot's Pinocchio model.
        geometry_model: the robot's geometries (meshes, or hulls with ``geometry="hull"``),
            then the scene's obstacles, with the checked pairs as its collision pairs.
        n_robot_geometries: how many of its geometries are the robot's (the first ones).
        pairs: the checked pairs ``(a, b)`` of geometry indices, in channel order.
        pair_names: their geometry names.
        n_channels: how many pairs.
        pair_travel: the configuration-independent data of the pairs' bounds ℓ
            (:class:`~dvc_pin.collision.pair_travel.PairTravel`).
        bounds: its :class:`~dvc_pin.travel.body.MotionBounds`.
        pair_distances: the pairs' distance lower bounds
            (:class:`~dvc_pin.collision.distances.PairDistances`).
        endpoint_cache: the remembered segment ends
            (:class:`~dvc_pin.collision.cache.EndpointCache`; not pickled).

    Raises:
        BadParameterError: a bad ``bound``, ``padding``, ``tolerance``,
            ``max_evaluations``, ``try_tight`` or ``geometry`` (or one contradicting
            ``convex_hulls``), or an SRDF that cannot be read.
    """

    def __init__(
        self,
        robot: Robot,
        scene: Any = None,
        *,
        self_collision: bool = True,
        srdf: str | Path | bool | None = None,
        padding: float = 0.0,
        bound: str = "tight",
        tolerance: float = 1e-6,
        max_evaluations: int = 200_000,
        convex_hulls: bool | None = None,
        try_tight: float = 0.0,
        geometry: str | None = None,
    ):
        flags = {"self_collision": self_collision}
        if convex_hulls is not None:
            flags["convex_hulls"] = convex_hulls
        padding, tolerance, max_evaluations, try_tight = check_options(
            robot, scene, bound=bound, padding=padding, tolerance=tolerance,
            max_evaluations=max_evaluations, try_tight=try_tight, srdf=srdf, flags=flags,
        )
        geometry = geometry_option(geometry, convex_hulls)
        self.robot = robot
        self.scene = scene
        self.self_collision = bool(self_collision)
        self.srdf = srdf
        self.padding = float(padding)
        self.bound = bound
        self.tolerance = float(tolerance)
        self.max_evaluations = int(max_evaluations)
        self.geometry = geometry
        self.convex_hulls = geometry == "hull"
        self.try_tight = float(try_tight)
        self._provider_class = PROVIDERS[bound]
        self._build()

    # ------------------------------------------------------------------ setup
    def _build(self) -> None:
        """The geometry model, the pairs and the read-only data of their clearances and bounds."""
        robot = self.robot
        self.model = model = robot.model
        obstacles = checked_obstacles(self.scene)
        gm = robot.collision_model.copy()
        self.n_robot_geometries = n_robot = gm.ngeoms
        for g in gm.geometryObjects:  # before qhull sees a mesh: a flat one crashes it
            where = f"{robot.name}'s collision geometry {g.name!r}"
            check_shape(g.geometry, where, as_convex=self.geometry == "hull")
            check_placement(g.placement, where)
        cascade = self.geometry == "mesh" and any(
            isinstance(g.geometry, coal.BVHModelBase) for g in gm.geometryObjects
        )
        if cascade:  # the meshes, and their hulls for the cascade's first tier
            hull_model = with_hulls(robot.collision_model.copy(), keep_flat=True)
            models: tuple[pin.GeometryModel, ...] = (gm, hull_model)
        else:
            gm = gm if self.geometry == "mesh" else with_hulls(gm)
            models = (gm,)
        for model_ in models:
            for obstacle in obstacles:
                go = pin.GeometryObject(obstacle.name, 0, 0, obstacle.placement, obstacle.geometry)
                model_.addGeometryObject(go)
        disabled = srdf_disabled_pairs(self.srdf, robot.srdf_path) if self.self_collision else set()
        if self.self_collision and self.scene is not None:  # the scene's touch_links
            disabled |= set(getattr(self.scene, "allowed_contacts", ()))
        pairs = collision_pairs(
            RobotGeometries.of(model, gm, n_robot), len(obstacles),
            self_collision=self.self_collision, disabled=disabled,
        )
        for model_ in models:
            for a, b in pairs:
                model_.addCollisionPair(pin.CollisionPair(a, b))
        self.geometry_model = gm
        self.pairs = tuple(pairs)
        names = [g.name for g in gm.geometryObjects]
        self.pair_names = tuple((names[a], names[b]) for a, b in pairs)
        self.n_channels = len(pairs)
        geometries = [g.geometry for g in gm.geometryObjects]
        self.pair_distances: PairDistances | MeshCascade
        if cascade:
            self.pair_distances = MeshCascade(geometries, hull_model, pairs, self.padding)
        else:
            self.pair_distances = PairDistances(geometries, pairs)
        self.pair_travel = PairTravel(model, gm, n_robot, pairs)
        self.bounds = self.pair_travel.bounds
        self.endpoint_cache = EndpointCache(CACHE_SIZE)
        self._all_channels = np.arange(self.n_channels)
        self._all_channels.flags.writeable = False
        self._all_list = self._all_channels.tolist()
        self._nan_distances = np.full(self.n_channels, np.nan)
        self._nan_distances.flags.writeable = False
        self._local = threading.local()

    # --------------------------------------------------------- thread scratch
    def _scratch(self) -> tuple[pin.Data, pin.GeometryData]:
        """The calling thread's Pinocchio ``Data`` and ``GeometryData`` (made once per thread).

        Both are scratch memory every kinematics and distance call writes into; one pair
        per thread is what makes the checker safe to share between threads. Everything
        else it holds is read-only after construction (but the endpoint cache, which
        locks).
        """
        scratch = getattr(self._local, "scratch", None)
        if scratch is None:
            distances = self.pair_distances
            geometry_data = (
                distances.new_geometry_data(self.geometry_model) if isinstance(distances, MeshCascade)
                else new_geometry_data(self.geometry_model)
            )
            scratch = self._local.scratch = (self.model.createData(), geometry_data)
        return scratch

    @property
    def data(self) -> pin.Data:
        """The calling thread's Pinocchio ``Data`` of :attr:`model` (scratch memory)."""
        return self._scratch()[0]

    @property
    def geometry_data(self) -> pin.GeometryData:
        """The calling thread's ``GeometryData`` of :attr:`geometry_model` (scratch memory)."""
        return self._scratch()[1]

    def provider(self) -> CollisionProvider:
        """A new provider for one check (for :func:`~dvc_pin.certifier.certify`).

        It carries its own per-check state and the calling thread's ``Data`` and
        ``GeometryData``; :meth:`check` makes one per call. Its class follows the
        ``bound`` option (:mod:`dvc_pin.collision.bounds`). Useful to look at the
        clearances and bounds of a piece: call ``begin_segment(q_a, q_b)``, then
        ``evaluate(q, channels, s)`` at both ends of a piece and ``bound(...)``.
        """
        data, geometry_data = self._scratch()
        return self._provider_class(self, data, geometry_data)

    def channel_name(self, channel: int) -> str:
        """``"geometry_a / geometry_b"`` of one pair."""
        a, b = self.pair_names[channel]
        return f"{a} / {b}"

    # ------------------------------------------------------------------ API
    def check(self, q_a: Any, q_b: Any, *, record: bool = False) -> CollisionResult:
        """Certify that the straight motion from ``q_a`` to ``q_b`` touches nothing.

        Args:
            q_a: the motion's start, within the joint limits.
            q_b: its end.
            record: keep the bisection tree in ``result.certificate.tree``.

        Raises:
            ConfigurationError: a configuration of the wrong shape, not finite, or outside
                the joint limits.
        """
        # Within the limits: the prismatic hops of the bounds are bounded over [lower, upper].
        q_a = self.robot.check_q(q_a, within_limits=True, name="q_a")
        q_b = self.robot.check_q(q_b, within_limits=True, name="q_b")
        provider = self.provider()
        cert = certify(
            provider,
            q_a,
            q_b,
            threshold=self.padding,
            tolerance=self.tolerance,
            max_evaluations=self.max_evaluations,
            record=as_bool(record, "record"),
        )
        queries = provider.distance_queries
        computed = queries - provider.distances_remembered
        w = cert.witness
        witness = None if w is None else CollisionWitness(w.s, w.q, self.pair_names[w.channel], w.clearance)
        reason = collision_reason(cert.outcome, np.inf if w is None else w.clearance, self.padding)
        return CollisionResult(cert.certified, cert.evaluations, queries, witness, reason, cert, computed)

    def check_many(self, q_a: Any, q_b: Any) -> np.ndarray:
        """Certify the segments ``q_a[i] → q_b[i]`` all at once, level by level.

        Returns ``(B, 4)`` rows (collision-free 0/1, Eq. (1) tests, distance queries,
        certified clearance lower bound or NaN): for every segment :meth:`check`
        certifies, its numbers; see :mod:`dvc_pin.collision.batch`.
        """
        return check_batch(self, q_a, q_b)

    def check_path(self, waypoints: Any) -> list[CollisionResult]:
        """Check each segment of a path; stops after the first that is not free."""
        waypoints = check_waypoints(waypoints, self.robot.nq)
        results = []
        for q_a, q_b in zip(waypoints[:-1], waypoints[1:], strict=True):
            results.append(self.check(q_a, q_b))
            if not results[-1].collision_free:
                break
        return results

    def is_valid(self, q: Any) -> bool:
        """True when no pair touches at ``q`` (nor comes within ``padding``)."""
        q = self.robot.check_q(q)
        if self.n_channels == 0:
            return True
        if self.padding == 0.0:
            data, geometry_data = self._scratch()
            return not pin.computeCollisions(self.model, data, self.geometry_model, geometry_data, q, True)
        return self.clearance(q)[0] > self.padding

    def in_collision(self, q: Any) -> bool:
        """Exact collision at ``q`` (coal's collision test, padding ignored)."""
        q = self.robot.check_q(q)
        if self.n_channels == 0:
            return False
        data, geometry_data = self._scratch()
        return bool(pin.computeCollisions(self.model, data, self.geometry_model, geometry_data, q, True))

    def clearance(self, q: Any) -> tuple[float, tuple[str, str] | None]:
        """Smallest distance over the pairs at ``q`` [m] (≤ 0 in collision) and that pair."""
        q = self.robot.check_q(q)
        if self.n_channels == 0:
            return np.inf, None
        d, _ = self.provider().evaluate(q, self._all_channels)
        k = int(np.argmin(d))
        return float(d[k]), self.pair_names[k]

    def distances(self, q: Any) -> np.ndarray:
        """Every pair's distance at ``q`` [m], in channel order."""
        q = self.robot.check_q(q)
        d, _ = self.provider().evaluate(q, self._all_channels)
        return d

    def _options(self) -> dict[str, Any]:
        """The constructor's keyword arguments that rebuild this checker (with its robot and scene)."""
        return dict(
            self_collision=self.self_collision,
            srdf=self.srdf,
            padding=self.padding,
            bound=self.bound,
            tolerance=self.tolerance,
            max_evaluations=self.max_evaluations,
            geometry=self.geometry,
            try_tight=self.try_tight,
        )

    def fingerprint(self) -> str:
        """sha256 (hex) of what the verdicts depend on (:mod:`dvc_pin.collision.identity`)."""
        return checker_fingerprint(self)

    def __reduce__(self):
        """Pickle compactly and exactly (:mod:`dvc_pin.collision.identity`)."""
        return checker_pickle(self)

    def __repr__(self) -> str:
        return (
            f"CollisionChecker({self.robot.name!r}, pairs={self.n_channels}, "
            f"self_collision={self.self_collision}, padding={self.padding}, bound={self.bound!r})"
        )

"""Certified collision checking of joint-space segments (Schwarzer et al.; paper §II-A).

:class:`CollisionChecker` (through its ``provider``) is a provider for
:func:`dvc_pin.certifier.certify` — the one bisection engine, shared with the visibility
check. It has one channel per pair of

- a *moving* robot geometry and a scene obstacle, and, with ``self_collision``,
- two robot geometries that are neither on the same body, nor on bodies joined by one
  joint (adjacent), nor disabled by the robot's SRDF.

A channel's clearance is coal's distance between the two geometries (through
Pinocchio's ``GeometryModel``), and its bound ℓ is :mod:`dvc_pin.travel.body`'
bound on how far any point of the moving geometry can travel relative to the other
one. The engine recurses per channel: a pair that passed Eq. (1) on a sub-segment is
not looked at again inside it.

Modelling choices:

- Geometry that never moves (attached to the universe, e.g. the IRB6600's base box
  standing on the floor) is not paired with obstacles: its clearance is a constant of
  the scene, and the base touching the floor is not a collision of the motion.
- Robot meshes (UR, Panda) are replaced by their convex hulls (coal's qhull). A hull
  encloses its mesh, so a motion certified against it is free for the mesh too; GJK on
  a hull is fast, and its vertices give the bound's support points. Pass
  ``convex_hulls=False`` to keep the BVH meshes (slower, and a mesh is a surface).
- ``padding`` [m] is a clearance the motion must keep (the engine's threshold).
- Clearances are coal's distances ``d`` with GJK run to an absolute duality-gap
  tolerance of 1e-9, reported as ``d - 1e-9 / d``: a lower bound on the true distance,
  as Eq. (1) needs (the derivation is beside ``_GJK_GAP``; ``d - 1e-9`` is not one).
  Pairs coal solves in closed form (``_CLOSED_FORM``: a sphere with a box, capsule,
  cylinder or sphere, a capsule with a capsule, anything with a half-space) are exact
  to rounding and reported as ``d - 1e-9``. GJK is not
  warm-started from a pair's previous query, so a distance depends on the
  configuration only (not on the order of the checks).
- The all-pair distances at a segment's ends (and the radii ``D`` there, when the bound
  needs them) are remembered for the last few thousand ends: a roadmap vertex ends
  many edges. They still count in ``CollisionResult.distance_queries``;
  ``distances_computed`` says how many coal computed.

Choosing a bound (``benchmarks/bench_collision.py``, 500 IRB6600 segments near the bin
and 200 whole-range UR5 segments with self-collision, on a shared 2-core machine):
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
with ``"independent"``. All three are sound.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from dvc_pin.certifier import Certificate, Outcome, Provider, certify
from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics import Robot
from dvc_pin.travel.body import MotionBounds, SupportPoints, support_points

__all__ = ["CollisionChecker", "CollisionResult", "CollisionWitness"]

_BOUNDS = ("tight", "exact", "independent")
_GJK_GAP = 1e-9  # [m²] coal's absolute duality-gap tolerance for GJK (see below)
# Why d - gap/d is a lower bound. GJK with the absolute duality-gap criterion stops when
# x·(x - w) <= gap (coal tests 2x·(x - w) <= gap, which is stronger), x its closest point of
# the Minkowski difference and w the support point in direction -x. The support point
# gives the lower bound d* >= x·w/|x|, so d* >= |x| - gap/|x|: the returned distance can
# exceed the true one by gap/|x| (2e-5 m near contact), not by `gap`. With d = |x| - r
# (r >= 0, the swept-sphere radii of capsules and spheres), d* >= d - gap/|x| >= d - gap/d.
# Below sqrt(gap) nothing is proven: the clearance is then reported <= 0 (not free).
# Pairs coal solves in closed form (its src/distance/ specialisations, no GJK): their
# distance is exact to rounding, so only a 1e-9 m rounding margin is subtracted.
_SQRT_GJK_GAP = float(np.sqrt(_GJK_GAP))
_CLOSED_FORM = {
    frozenset(p)
    for p in (
        ("Box", "Halfspace"), ("Box", "Sphere"), ("Capsule", "Capsule"), ("Capsule", "Halfspace"),
        ("Cone", "Halfspace"), ("Convex", "Halfspace"), ("Cylinder", "Halfspace"),
        ("Ellipsoid", "Halfspace"), ("Halfspace", "Halfspace"), ("Sphere", "Capsule"),
        ("Sphere", "Cylinder"), ("Sphere", "Halfspace"), ("Sphere", "Sphere"),
    )
}
_ROUNDING = 1e-9  # [m] subtracted from a closed-form distance


def _shape_kind(geometry) -> str:
    """The coal shape family of a geometry (``"Convex"`` for every convex polytope)."""
    if isinstance(geometry, coal.ConvexBase):
        return "Convex"
    return type(geometry).__name__
_CACHE_SIZE = 4096  # segment ends whose all-pair distances (and radii) are remembered


@dataclass(frozen=True)
class CollisionWitness:
    """Where a motion failed: segment parameter, configuration, the pair, its clearance [m]."""

    s: float
    q: np.ndarray
    pair: tuple[str, str]
    clearance: float


@dataclass(frozen=True)
class CollisionResult:
    """What :meth:`CollisionChecker.check` found.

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
    """

    collision_free: bool
    evaluations: int
    distance_queries: int
    witness: CollisionWitness | None
    reason: str
    certificate: Certificate
    distances_computed: int = 0


def _srdf_disabled(path: Path) -> set[frozenset[str]]:
    """Pairs of link names an SRDF's ``<disable_collisions>`` lists."""
    try:
        root = ET.parse(str(path)).getroot()
    except (ET.ParseError, OSError) as exc:
        raise BadParameterError(f"cannot read the SRDF {path}: {exc}") from None
    return {
        frozenset((e.get("link1"), e.get("link2")))
        for e in root.iter("disable_collisions")
        if e.get("link1") and e.get("link2")
    }


class _Sample:
    """A provider payload: the configuration, the distances seen there, lazy radii D.

    ``s`` is the configuration's parameter on the segment being checked (NaN when it is
    not on it); ``exact_s`` is True when the engine said so (``begin_segment``), so that
    a piece's joint steps are ``(s_b - s_a) |Δq|`` of the whole segment.
    """

    __slots__ = ("q", "distances", "radii", "envelope", "s", "exact_s")

    def __init__(self, q: np.ndarray, distances: np.ndarray, s: float, exact_s: bool = False):
        self.q = q
        self.distances = distances
        self.radii: np.ndarray | None = None  # exact D
        self.envelope: np.ndarray | None = None  # an upper bound on D
        self.s = s  # the parameter of q on the checked segment
        self.exact_s = exact_s


class _Provider(Provider):
    """The checker seen by the engine (``bound`` is the checker's option name, a string)."""

    def __init__(self, checker: CollisionChecker):
        self.n_channels = checker.n_channels
        self.checker = checker

    def channel_name(self, channel: int) -> str:
        return self.checker.channel_name(channel)

    def begin_segment(self, q_a: np.ndarray, q_b: np.ndarray) -> None:
        self.checker._begin(q_a, q_b)

    def evaluate(self, q: np.ndarray, channels: np.ndarray, s: float) -> tuple[np.ndarray, Any]:
        return self.checker.evaluate(q, channels, s)

    def bound(self, q_a, payload_a, q_b, payload_b, channels: np.ndarray) -> np.ndarray:
        return self.checker.travel_bound(q_a, payload_a, q_b, payload_b, channels)


class CollisionChecker:
    """Certified collision checks of straight joint-space motions in a scene.

    Args:
        robot: the robot (usually ``scene.robot``; its model and geometry are read, not
            changed).
        scene: a :class:`~dvc_pin.scene.Scene` whose obstacles to check, or None (self
            collision only).
        self_collision: also check pairs of robot geometries.
        srdf: SRDF whose ``disable_collisions`` pairs are skipped; default the
            robot's own (``robot.srdf_path``); ``False`` for none.
        padding: clearance the motion must keep [m], ≥ 0.
        bound: ``"tight"`` (config-independent radii, and segment radii from the
            configurations at the segment's ends, the smaller), ``"exact"`` (the same
            with the segment radii recomputed at every sample: fewest Eq. (1) tests,
            more time in Python) or
            ``"independent"`` (config-independent radii only).
        tolerance: a sample closer than ``padding + tolerance`` fails the check [m].
        max_evaluations: cap on Eq. (1) tests per check (reaching it = not free).
        convex_hulls: replace robot meshes by their convex hulls (see module docs).
        try_tight: the segment bound is tried only for pairs whose config-independent
            ℓ fails Eq. (1) by less than this factor (``room > try_tight · ℓ``); the
            others are split at once. A speed knob: every value is sound. The default 0
            tries it for every pair the cheap bound fails, so ``"tight"`` tests the
            smaller of the two bounds everywhere (computed lazily: the segment bound only
            where the config-independent one does not already pass).
    """

    def __init__(
        self,
        robot: Robot,
        scene: Any = None,
        *,
        self_collision: bool = False,
        srdf: str | Path | bool | None = None,
        padding: float = 0.0,
        bound: str = "tight",
        tolerance: float = 1e-6,
        max_evaluations: int = 200_000,
        convex_hulls: bool = True,
        try_tight: float = 0.0,
    ):
        if bound not in _BOUNDS:
            raise BadParameterError(f"bound must be one of {_BOUNDS}, got {bound!r}")
        if not (np.isfinite(padding) and padding >= 0):
            raise BadParameterError(f"padding must be a non-negative number [m], got {padding!r}")
        if not (np.isfinite(tolerance) and tolerance > 0):
            raise BadParameterError(f"tolerance must be a positive number [m], got {tolerance!r}")
        if int(max_evaluations) < 1:
            raise BadParameterError(f"max_evaluations must be at least 1, got {max_evaluations!r}")
        self.robot = robot
        self.scene = scene
        self.self_collision = bool(self_collision)
        self.srdf = srdf
        self.padding = float(padding)
        self.bound = bound
        self.tolerance = float(tolerance)
        self.max_evaluations = int(max_evaluations)
        self.convex_hulls = bool(convex_hulls)
        if not (np.isfinite(try_tight) and 0 <= try_tight <= 1):
            raise BadParameterError(f"try_tight must be a number in [0, 1], got {try_tight!r}")
        self.try_tight = float(try_tight)
        self._build()

    # ------------------------------------------------------------------ setup
    def _build(self) -> None:
        robot = self.robot
        model = robot.model
        self.model = model
        self.data = model.createData()
        gm = robot.collision_model.copy()
        n_robot = gm.ngeoms
        if self.convex_hulls:
            for g in gm.geometryObjects:
                if isinstance(g.geometry, coal.BVHModelBase):
                    g.geometry.buildConvexHull(True, "Qt")
                    g.geometry = g.geometry.convex
        obstacles = tuple(self.scene.obstacles) if self.scene is not None else ()
        for obstacle in obstacles:
            go = pin.GeometryObject(obstacle.name, 0, 0, obstacle.placement, obstacle.geometry)
            gm.addGeometryObject(go)
        self.geometry_model = gm
        names = [g.name for g in gm.geometryObjects]
        joints = [int(g.parentJoint) for g in gm.geometryObjects]
        moving = [i for i in range(n_robot) if joints[i] != 0]
        pairs: list[tuple[int, int]] = [(i, n_robot + k) for i in moving for k in range(len(obstacles))]
        if self.self_collision:
            disabled: set[frozenset[str]] = set()
            srdf = self.srdf if self.srdf is not None else robot.srdf_path
            if srdf:
                disabled = _srdf_disabled(Path(srdf))
            links = [model.frames[g.parentFrame].name for g in gm.geometryObjects[:n_robot]]
            parents = model.parents
            for a in range(n_robot):
                for b in range(a + 1, n_robot):
                    ja, jb = joints[a], joints[b]
                    if ja == jb or parents[ja] == jb or parents[jb] == ja:
                        continue  # same body, or adjacent bodies
                    if frozenset((links[a], links[b])) in disabled:
                        continue
                    pairs.append((a, b))
        for a, b in pairs:
            gm.addCollisionPair(pin.CollisionPair(a, b))
        self.geometry_data = pin.GeometryData(gm)
        for request in self.geometry_data.distanceRequests:
            # GJK stops when its duality gap x·(x - w) is below _GJK_GAP, so the distance d
            # it returns exceeds the true one by at most _GJK_GAP / d; evaluate() subtracts
            # that (the derivation is beside _GJK_GAP).
            request.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
            request.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
            request.gjk_tolerance = _GJK_GAP
            # No warm start from the pair's previous query: a distance then depends on the
            # configuration only, never on what was checked before (so remembered segment
            # ends, process pools and serial runs all give the same numbers).
            request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
            with warnings.catch_warnings():  # the switch pinocchio sets is the deprecated one
                warnings.simplefilter("ignore", DeprecationWarning)
                request.enable_cached_gjk_guess = False
        self.pairs = tuple(pairs)
        geometries = [g.geometry for g in gm.geometryObjects]
        closed = np.array(
            [frozenset((_shape_kind(geometries[a]), _shape_kind(geometries[b]))) in _CLOSED_FORM
             for a, b in pairs], dtype=bool,
        ).reshape(-1)
        self._gjk_gap = np.where(closed, 0.0, _GJK_GAP)  # per pair: what GJK may overstate, × d
        self._rounding = np.where(closed, _ROUNDING, 0.0)
        self._gjk_gap_list, self._rounding_list = self._gjk_gap.tolist(), self._rounding.tolist()
        self.pair_names = tuple((names[a], names[b]) for a, b in pairs)
        self.n_channels = len(pairs)
        self._n_robot = n_robot
        supports = []
        for g in gm.geometryObjects[:n_robot]:
            points, radius = support_points(g.geometry, g.placement)
            supports.append(SupportPoints(int(g.parentJoint), points, radius))
        directions = []
        dir1, dir2 = [], []
        index: dict[tuple[int, int], int] = {}

        def direction(g: int, ref_joint: int) -> int:
            key = (g, ref_joint)
            if key not in index:
                index[key] = len(directions)
                directions.append(key)
            return index[key]

        for a, b in pairs:
            if b >= n_robot:  # obstacle pair: a's travel in the world
                d = direction(a, 0)
                dir1.append(d)
                dir2.append(d)
            else:  # self pair: b seen from a's body, and a seen from b's
                dir1.append(direction(b, joints[a]))
                dir2.append(direction(a, joints[b]))
        self._dir1 = np.array(dir1, dtype=np.intp)
        self._dir2 = np.array(dir2, dtype=np.intp)
        self.bounds = MotionBounds(model, supports, directions) if supports else None
        self._has_self = bool(np.any(self._dir1 != self._dir2))
        if self.bounds is not None and pairs:
            b = self.bounds
            self._ci1 = b.dir_independent[self._dir1]
            self._ci2 = b.dir_independent[self._dir2]
            self._mask1, self._mask2 = b.dir_mask[self._dir1], b.dir_mask[self._dir2]
            self._geom1, self._geom2 = b.dir_geom[self._dir1], b.dir_geom[self._dir2]
            # per_direction = flat_mask @ radius.ravel() with the steps folded in per check
            G, n = b.r_independent.shape
            flat = np.zeros((len(directions), G * n))
            for i, g in enumerate(b.dir_geom):
                flat[i, g * n:(g + 1) * n] = b.dir_mask[i]
            # (G n, pairs): column c is the mask of pair c's first (second) direction
            self._flat_mask1 = np.ascontiguousarray(flat[self._dir1].T)
            self._flat_mask2 = np.ascontiguousarray(flat[self._dir2].T)
            self._flat_joint = np.tile(np.arange(n), G)
            self._any_prismatic = bool(b._prismatic.any())
        self._queries = 0
        self._cached = 0
        self._all_channels = np.arange(self.n_channels)
        self._nan_distances = np.full(self.n_channels, np.nan)
        self._idx_q = self.bounds.idx_q if self.bounds is not None else np.arange(model.nq)
        # Segment ends seen recently: q's bytes -> [distances of every pair, radii D or
        # None]. A roadmap vertex ends ~2k edges; the geometry never changes, so a
        # remembered value is the value (not pickled: a rebuilt checker starts empty).
        self._ends: dict[bytes, list] = {}
        self.provider = _Provider(self)
        self._begin(np.zeros(model.nq), np.zeros(model.nq))

    def _begin(self, q_a: np.ndarray, q_b: np.ndarray) -> None:
        """Remember the segment being checked (for the samples' parameters and ``D``).

        Also the per-segment constants of the bounds: the joint steps ``|Δq|`` and the
        config-independent ℓ of every pair over the whole segment (a piece of share
        ``w`` has ``w`` times that).
        """
        self._root_a = q_a
        self._root_b = q_b
        self._root_dq = q_b - q_a
        norm = float(self._root_dq @ self._root_dq)
        self._root_inv = 1.0 / norm if norm > 0 else 0.0
        self._root = None
        self._root_steps = steps = np.abs(self._root_dq)[self._idx_q]
        if self.bounds is not None and self.n_channels:
            ell = self._ci1 @ steps
            if self._has_self:
                ell = np.minimum(ell, self._ci2 @ steps)
            self._root_ell = ell
            if self.bound == "tight":
                self._root_slope = self.bounds.slope_matrix @ steps
                tiled = steps[:, None][self._flat_joint]
                self._root_flat1 = self._flat_mask1 * tiled  # (G n, pairs)
                if self._has_self:
                    self._root_flat2 = self._flat_mask2 * tiled
                self._slopes: dict[float, tuple] = {}  # per piece share w: T w + 1e-12, ...
                self._lines = None  # the envelope's two lines, set with the end radii

    # --------------------------------------------------------------- provider
    def channel_name(self, channel: int) -> str:
        """``"geometry_a / geometry_b"`` of one pair."""
        a, b = self.pair_names[channel]
        return f"{a} / {b}"

    def evaluate(self, q: np.ndarray, channels: np.ndarray, s: float | None = None) -> tuple[np.ndarray, Any]:
        """Distances of the ``channels`` pairs at ``q`` [m], and a payload for :meth:`travel_bound`.

        ``s``, when given (by the engine, after :meth:`_begin`), is ``q``'s parameter on
        the segment being checked; otherwise it is recovered from ``q`` (NaN when ``q``
        is off that segment). Every pair's distances at a configuration are remembered
        (for the last ``_CACHE_SIZE`` configurations evaluated with all pairs: the ends
        of checked segments); they still count in ``distance_queries``.
        """
        n_all = self.n_channels
        full = len(channels) == n_all and np.array_equal(channels, self._all_channels)
        entry = self._ends.get(q.tobytes()) if full else None
        if entry is not None:
            d = entry[0].copy()
            self._cached += n_all
        else:
            model, data, gm, gd = self.model, self.data, self.geometry_model, self.geometry_data
            pin.updateGeometryPlacements(model, data, gm, gd, q)  # forward kinematics too
            compute, floor = pin.computeDistance, _SQRT_GJK_GAP
            gaps, margins = self._gjk_gap_list, self._rounding_list
            # see _GJK_GAP: a lower bound (gap / d for GJK pairs, rounding for closed forms)
            d = np.array([
                (r := compute(gm, gd, c).min_distance) - (gaps[c] / (r if r > floor else floor) + margins[c])
                for c in channels.tolist()
            ])
            if full:
                ends = self._ends
                if len(ends) >= _CACHE_SIZE:
                    del ends[next(iter(ends))]
                entry = ends[q.tobytes()] = [d.copy(), None]
        self._queries += len(d)
        exact_s = s is not None
        if not exact_s:
            s = float((q - self._root_a) @ self._root_dq) * self._root_inv if self._root_inv else 0.0
            if self.bound == "tight":
                off = self._root_a + s * self._root_dq - q  # q must lie on the segment being checked
                if np.abs(off).max() > 1e-12:
                    s = np.nan  # (e.g. certify() called on the provider directly): no envelope
        if full:
            sample = _Sample(q, d, s, exact_s)
        else:
            distances = self._nan_distances.copy()
            distances[channels] = d
            sample = _Sample(q, distances, s, exact_s)
        return d, sample

    def _radii(self, sample: _Sample) -> np.ndarray:
        """The exact radii ``D`` at a sample, computed once (FK and the support points)."""
        if sample.radii is None:
            sample.radii = self._radii_of_q(sample.q)
        return sample.radii

    def _radii_of_q(self, q: np.ndarray) -> np.ndarray:
        """Exact ``D`` at ``q``; remembered with a segment end's distances when it is one."""
        entry = self._ends.get(q.tobytes())
        if entry is not None and entry[1] is not None:
            return entry[1]
        pin.forwardKinematics(self.model, self.data, q)
        D = self.bounds.radii(self.data)
        if entry is not None:
            entry[1] = D
        return D

    def _root_envelope(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``D`` at both ends of the checked segment and the slope ``T`` over it (lazy)."""
        if self._root is None:
            b = self.bounds
            slope = b.slope_matrix @ self._root_steps
            ends = (self._root_a, self._root_b)
            entries = [self._ends.get(q.tobytes()) for q in ends]
            if any(e is None or e[1] is None for e in entries):
                H = []  # both ends' radii in one batch
                for q in ends:
                    pin.forwardKinematics(self.model, self.data, q)
                    H.append([M.homogeneous for M in self.data.oMi])
                radii = b.radii_of(np.array(H))
                for e, D in zip(entries, radii, strict=True):
                    if e is not None:
                        e[1] = D
            else:
                radii = [e[1] for e in entries]
            self._root = (radii[0], radii[1], slope)
        return self._root

    def _radii_at(self, s: float) -> np.ndarray:
        """Upper bounds on ``D`` at parameter ``s``: ``min(D(0) + T s, D(1) + T (1 − s))``.

        ``R_j`` is ``T``-Lipschitz in ``s`` on the checked segment (see
        :mod:`dvc_pin.travel.body`), so both lines bound it. The 1e-9 in ``s`` and
        the 1e-10 m cover the rounding of ``s`` recovered from the sample's configuration
        and a configuration off the segment by at most 1e-12 rad (checked in
        :meth:`evaluate`; its radii move by at most ``1e-12 Σ r_m``).
        """
        D_0, D_1, slope = self._root_envelope()
        s = min(max(s, 0.0), 1.0)
        E = np.minimum(D_0 + slope * (s + 1e-9), D_1 + slope * (1.0 + 1e-9 - s))
        E += 1e-10
        return E

    def _envelope_at(self, s: float) -> np.ndarray:
        """:meth:`_radii_at` for a sample the engine placed at ``s`` in [0, 1] (fewer operations).

        ``min(A + T s, B − T s)`` with ``A = D(0) + T·1e-9 + 1e-10`` and
        ``B = D(1) + T (1 + 1e-9) + 1e-10``: the same two lines.
        """
        lines = self._lines
        if lines is None:
            D_0, D_1, slope = self._root_envelope()
            lines = self._lines = (D_0 + slope * 1e-9 + 1e-10, D_1 + slope * (1.0 + 1e-9) + 1e-10, slope)
        A, B, slope = lines
        Ts = slope * s
        E = A + Ts
        np.minimum(E, B - Ts, out=E)
        return E

    def travel_bound(self, q_a, payload_a, q_b, payload_b, channels: np.ndarray) -> np.ndarray:
        """ℓ of each of ``channels`` on ``[q_a, q_b]`` (see :mod:`dvc_pin.travel.body`).

        The config-independent bound comes first. For the pairs it does not clear (and,
        with ``try_tight > 0``, nearly does: ``room > try_tight · ℓ``), the segment bound
        replaces it when smaller: with ``bound="exact"`` from the radii ``D`` computed at both ends of
        this piece; with ``bound="tight"`` from ``D`` computed at the two ends of the
        whole checked segment only and carried inside by their Lipschitz envelope
        (:meth:`_radii_at`) — two radii computations per check instead of one per
        sample. Every value is a sound ℓ. The segment bound is computed only for the
        pairs that need it; ℓ is still the smaller of the two bounds there.

        On a piece ``[s_a, s_b]`` of the segment being checked whose ends' parameters
        the engine gave (``begin_segment``), the joint steps are ``w |Δq|`` with
        ``w = s_b − s_a``, so the config-independent ℓ is ``w`` times the segment's
        (computed once per check in :meth:`_begin`), and the slopes ``T`` of the
        envelope are ``w`` times the segment's. Otherwise the steps are ``|q_b − q_a|``.
        """
        b = self.bounds
        if payload_a is not None and payload_a.exact_s and payload_b.exact_s:
            w = payload_b.s - payload_a.s
            ell = self._root_ell[channels] * w
            if self.bound == "independent":
                return ell
            room = payload_a.distances[channels] + payload_b.distances[channels]
            if self.padding:
                room -= 2.0 * self.padding
            if self.try_tight:
                need = (ell >= room) & (room > self.try_tight * ell)
            else:  # every pair the cheap bound fails (the smaller of both is tested)
                need = ell >= room
            if not np.count_nonzero(need):
                return ell
            if self.bound == "tight":
                return self._tight_on_piece(payload_a, payload_b, w, channels, need, ell)
            steps = self._root_steps * w
        else:
            w = None
            steps = np.abs(q_b - q_a)[b.idx_q]
            ell = self._ci1[channels] @ steps
            if self._has_self:
                ell = np.minimum(ell, self._ci2[channels] @ steps)
            if self.bound == "independent":
                return ell
            room = payload_a.distances[channels] + payload_b.distances[channels]
            if self.padding:
                room -= 2.0 * self.padding
            need = (ell >= room) & (room > self.try_tight * ell)
            if not need.any():
                return ell
        if self.bound == "exact":
            D_a, D_b = self._radii(payload_a), self._radii(payload_b)
        else:
            D_a, D_b = self._upper_radii(payload_a), self._upper_radii(payload_b)
        radius = b.segment_radii(D_a, D_b, steps)
        per_direction = (b.dir_mask * radius[b.dir_geom]) @ steps
        c = channels[need]
        tight = per_direction[self._dir1[c]]
        if self._has_self:
            tight = np.minimum(tight, per_direction[self._dir2[c]])
        ell[need] = np.minimum(ell[need], tight)
        return ell

    def _tight_on_piece(self, pa: _Sample, pb: _Sample, w: float, channels, need, ell) -> np.ndarray:
        """``bound="tight"`` on a piece of share ``w`` of the checked segment (engine path).

        The same ℓ as the general path with steps ``w |Δq|``: per joint
        ``min(r_j, tent(E_a, E_b, w T))`` with the envelope ``E`` at the piece's ends and
        ``T`` the segment's slopes (:func:`~dvc_pin.travel.body.tent_integral`,
        written out in place), summed over each direction's joints with weights
        ``w |Δq_j|``; it replaces ℓ of the ``need`` pairs when smaller.
        """
        E_a = pa.envelope
        if E_a is None:
            E_a = pa.envelope = self._envelope_at(pa.s)
        E_b = pb.envelope
        if E_b is None:
            E_b = pb.envelope = self._envelope_at(pb.s)
        slopes = self._slopes.get(w)
        if slopes is None:
            t = self._root_slope * w
            t += 1e-12
            slopes = self._slopes[w] = (t, -t, t * t, 4.0 * t)
        t, neg_t, t2, t4 = slopes
        h = E_b - E_a
        np.maximum(h, neg_t, out=h)
        np.minimum(h, t, out=h)
        h *= h
        np.subtract(t2, h, out=h)
        h /= t4
        radius = E_a + E_b
        radius *= 0.5
        radius += h
        np.minimum(radius, self.bounds.r_independent, out=radius)
        if self._any_prismatic:
            radius[:, self.bounds._prismatic] = 1.0
        radius = radius.ravel()
        tight = (radius @ self._root_flat1)[channels]
        if self._has_self:
            np.minimum(tight, (radius @ self._root_flat2)[channels], out=tight)
        tight *= w
        np.minimum(ell, tight, out=ell, where=need)
        return ell

    def _upper_radii(self, sample: _Sample) -> np.ndarray:
        """``D`` at a sample, or the envelope's upper bound on it (exact off the segment)."""
        if sample.radii is not None:
            return sample.radii
        if not np.isfinite(sample.s):
            return self._radii(sample)
        if sample.envelope is None:
            sample.envelope = self._radii_at(sample.s)
        return sample.envelope

    # ------------------------------------------------------------------ API
    def check(self, q_a: Any, q_b: Any, *, record: bool = False) -> CollisionResult:
        """Certify that the straight motion from ``q_a`` to ``q_b`` touches nothing.

        Raises:
            ConfigurationError: a configuration of the wrong shape, not finite, or outside
                the joint limits.
        """
        # Within the limits: the prismatic hops of the bounds are bounded over [lower, upper].
        q_a = self.robot.check_q(q_a, within_limits=True, name="q_a")
        q_b = self.robot.check_q(q_b, within_limits=True, name="q_b")
        self._queries = 0
        self._cached = 0
        cert = certify(
            self.provider,
            q_a,
            q_b,
            threshold=self.padding,
            tolerance=self.tolerance,
            max_evaluations=self.max_evaluations,
            record=record,
        )
        queries = self._queries
        computed = queries - self._cached
        if cert.certified:
            return CollisionResult(True, cert.evaluations, queries, None, "collision-free", cert, computed)
        w = cert.witness
        if cert.outcome is Outcome.CAP:
            reason = "evaluation cap reached"
        elif w.clearance <= 0.0:
            reason = "collision"
        elif w.clearance <= self.padding:
            reason = "within padding"
        else:
            reason = "grazing within tolerance"
        witness = CollisionWitness(w.s, w.q, self.pair_names[w.channel], w.clearance)
        return CollisionResult(False, cert.evaluations, queries, witness, reason, cert, computed)

    def check_path(self, waypoints: Any) -> list[CollisionResult]:
        """Check each segment of a path; stops after the first that is not free."""
        waypoints = np.asarray(waypoints, dtype=float)
        if waypoints.ndim != 2 or len(waypoints) < 2:
            raise BadParameterError("waypoints must be an (M >= 2, nq) array")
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
            return not pin.computeCollisions(
                self.model, self.data, self.geometry_model, self.geometry_data, q, True
            )
        return self.clearance(q)[0] > self.padding

    def in_collision(self, q: Any) -> bool:
        """Exact collision at ``q`` (coal's collision test, padding ignored)."""
        q = self.robot.check_q(q)
        if self.n_channels == 0:
            return False
        return bool(
            pin.computeCollisions(self.model, self.data, self.geometry_model, self.geometry_data, q, True)
        )

    def clearance(self, q: Any) -> tuple[float, tuple[str, str] | None]:
        """Smallest distance over the pairs at ``q`` [m] (≤ 0 in collision) and that pair."""
        q = self.robot.check_q(q)
        if self.n_channels == 0:
            return np.inf, None
        d, _ = self.evaluate(q, np.arange(self.n_channels))
        k = int(np.argmin(d))
        return float(d[k]), self.pair_names[k]

    def distances(self, q: Any) -> np.ndarray:
        """Every pair's distance at ``q`` [m], in channel order."""
        q = self.robot.check_q(q)
        d, _ = self.evaluate(q, np.arange(self.n_channels))
        return d

    def __reduce__(self):  # picklable for process pools: rebuilt from its inputs
        # A checker on its scene's robot pickles as the scene's path (the scene reloads
        # its robot): far smaller than a pickled Robot with its meshes.
        on_scene_robot = self.scene is not None and self.robot is self.scene.robot
        options = dict(
            self_collision=self.self_collision,
            srdf=self.srdf,
            padding=self.padding,
            bound=self.bound,
            tolerance=self.tolerance,
            max_evaluations=self.max_evaluations,
            convex_hulls=self.convex_hulls,
            try_tight=self.try_tight,
        )
        return (_rebuild_checker, (None if on_scene_robot else self.robot, self.scene, options))

    def __repr__(self) -> str:
        return (
            f"CollisionChecker({self.robot.name!r}, pairs={self.n_channels}, "
            f"self_collision={self.self_collision}, padding={self.padding}, bound={self.bound!r})"
        )


def _rebuild_checker(robot, scene, options):
    return CollisionChecker(scene.robot if robot is None else robot, scene, **options)

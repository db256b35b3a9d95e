"""Dynamic sampling at query time: vertices that see the target, added where a query needs them.

When the seeing subgraph holds no path from start to goal (:mod:`~dvc_pin.planning.lazy`),
:func:`grow` first steers (:func:`steer_between`): chains of waypoints that keep the
target in view (:func:`~dvc_pin.planning.steer.steer`) from the start to the goal, then
between the closest pairs of vertices the start and the goal reach, the gap the roadmap
failed to bridge. Then it draws configurations along the joint-space interpolation between start and
goal, ``q = q_start + s (q_goal − q_start) + ε`` with ``s ~ U(0, 1)`` and
``ε ~ N(0, σ_r² I)``, ``σ_r = 2^(r − 2) · dynamic_spread`` in round ``r`` (:func:`spread`: the
first rounds stay close, because an end whose target sits near the image border keeps
it in view only under small motions; later rounds widen); and ``dynamic_samples`` more
by IK on cameras placed between the start's and the goal's, aimed at the target
(:func:`_camera_interpolation`). It keeps those within the joint
limits that see the target (the endpoint test of
:func:`~dvc_pin.planning.search.seeing_mask`) and are collision-free.
Draws near ``s = 0`` and ``s = 1`` fill the neighbourhoods of the start's and goal's camera
poses, the rest the gap between them. Each kept vertex is joined to its ``k_connect``
nearest among the seeing roadmap vertices, the vertices added before it, the start and
the goal; those edges are certified on first use, like a lazy roadmap's (collision when
the search first uses them, visibility always), so a path through them is certified
edge by edge exactly like any other.

Last, from the second round on, vertices drawn uniformly over the seeing set
(:func:`_draw_uniform`: uniform in the joint limits, kept if they pass the same two
tests), ``dynamic_uniform · 2^(r − 1)`` of them in round ``r ≥ 1`` (:func:`uniform_count`).
The draws above stay near the two ends and the line between them, so they cannot find a
detour through another part of the seeing set, e.g. the arm unfolding from reaching
back over its head (elbow folded past its stretched posture) into the working posture;
uniform draws make the search probabilistically complete over the seeing set, as a PRM
is over the free space, and doubling them each round spends little on the queries the
first rounds solve and much on the hard ones (on the bin-picking cell it solved 8 of 9
hard queries in 10 s, against 4 of 9 with a constant 100 a round).

The vertices live in the query's overlay while it runs (the roadmap is only read);
:func:`commit_vertices` then appends to the roadmap those on the path a successful query
returns, with their edges that were not refuted (certified ones marked so, the others
left to be certified on first use), so later queries, and a saved roadmap, keep them.
The other vertices a query tried are dropped: a failing query's hundreds of steered and
drawn vertices would otherwise make every later query's seeing subgraph larger and
slower, for vertices no path has used.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from dvc_pin.planning.added import _add_vertices, _edge_data
from dvc_pin.planning.protocols import clearance_lower_bound
from dvc_pin.planning.search import seeing_mask

if TYPE_CHECKING:
    from dvc_pin.planning.query import Query
    from dvc_pin.planning.roadmap import Roadmap

__all__ = ["commit_vertices", "grow", "spread", "uniform_count"]

START, GOAL = -1, -2
_DRAWS_PER_VERTEX = 30  # candidates drawn per vertex wanted
STEER_PAIRS = 4  # pairs steered per round (and the start and goal in round 0)
STEER_STEP = 0.15  # [rad] spacing of a steered chain's waypoints
STEER_NEIGHBOURS = 8  # seeing vertices a steered waypoint is joined to besides its chain
_STEER_POOL = 400  # vertices reached from each end the closest pairs are looked for among
UNIFORM_NEIGHBOURS = 15  # seeing vertices a uniformly drawn vertex is joined to
UNIFORM_BATCH = 1024  # configurations drawn at a time by _draw_uniform
UNIFORM_DRAWS_PER_VERTEX = 500  # draws per vertex wanted before _draw_uniform stops
UNIFORM_MAX_DRAWS = 65_536  # draws of one call at most (a target seen from few configurations)
_JOIN_CHUNK = 64  # uniformly drawn vertices joined to their nearest at a time


def spread(dynamic_spread: float, round_: int) -> float:
    """``σ_r = 2^(r − 2) · dynamic_spread`` [rad], the joint perturbation of round ``r``."""
    return float(dynamic_spread) * 2.0 ** (round_ - 2)


def grow(query: Query, rng: np.random.Generator, round_: int, deadline: float,
         reach: tuple[np.ndarray, np.ndarray] | None = None) -> int:
    """Add seeing, collision-free vertices to the query; how many were added.

    First the steered chains of :func:`steer_between` (when ``reach``, the vertex ids the
    start and the goal reach, is given), then up to ``dynamic_samples`` drawn vertices.
    """
    added = steer_between(query, reach, round_, deadline) if reach is not None else 0
    added += _draw(query, rng, round_, deadline)
    return added + _draw_uniform(query, rng, uniform_count(int(query.options.dynamic_uniform), round_),
                                 deadline)


def uniform_count(dynamic_uniform: int, round_: int) -> int:
    """Vertices :func:`_draw_uniform` adds in round ``r``: 0 in round 0, ``dynamic_uniform · 2^(r−1)`` after.

    Round 0 has only the targeted draws (most gaps are near the ends or between them).
    """
    return 0 if round_ == 0 else int(dynamic_uniform) * 2 ** (round_ - 1)


def steer_between(query: Query, reach: tuple[np.ndarray, np.ndarray], round_: int, deadline: float) -> int:
    """Steered chains (:func:`~dvc_pin.planning.steer.steer`) between what the start and the goal reach.

    The pairs steered: in round 0 the start and the goal themselves; then, each round,
    the :data:`STEER_PAIRS` closest pairs in joint space ``(x, y)``, ``x`` reached from the
    start and ``y`` from the goal, not steered before (the gap a path needs bridged, and
    the place the roadmap's straight edges failed to). A chain's waypoints that see the
    target and are collision-free become the query's vertices, joined to the waypoint
    before and after them (and the chain's ends) and to their :data:`STEER_NEIGHBOURS`
    nearest seeing vertices; a waypoint that fails cuts the chain. Their edges are
    certified on first use like every other.
    """
    from dvc_pin.planning.steer import steer_many

    from_start, from_goal = (np.asarray(r, dtype=np.int64) for r in reach)
    checker = query.visibility_checker
    if len(from_start) == 0 or len(from_goal) == 0 or not hasattr(checker, "chain"):
        return 0  # nothing to steer between, or a checker without batched FK and Jacobians
    pairs: list[tuple[int, int]] = [(START, GOAL)] if round_ == 0 else []
    X, Y = from_start[:_STEER_POOL], from_goal[:_STEER_POOL]  # nearest to their end first
    qx = np.array([query._q(int(x)) for x in X])
    qy = np.array([query._q(int(y)) for y in Y])
    d = np.linalg.norm(qx[:, None, :] - qy[None, :, :], axis=2)
    for flat in np.argsort(d, axis=None, kind="stable"):
        if len(pairs) >= STEER_PAIRS + (round_ == 0):
            break
        pair = (int(X[flat // len(Y)]), int(Y[flat % len(Y)]))
        if pair not in query.steered:
            pairs.append(pair)
    if time.perf_counter() >= deadline:
        return 0
    query.steered.update(pairs)
    added = 0
    chains = steer_many(checker, [(query._q(x), query._q(y)) for x, y in pairs], query.target, STEER_STEP)
    for (x, y), pair_chains in zip(pairs, chains, strict=True):
        for chain in pair_chains:
            added += _add_chain(query, x, y, chain, deadline)
    return added


def _add_chain(query: Query, x: int, y: int, chain: np.ndarray, deadline: float) -> int:
    """Add a steered chain's inner waypoints (see :func:`steer_between`); how many."""
    q_x, q_y = query._q(x), query._q(y)
    sees = seeing_mask(query.visibility_checker, chain, query.target)
    checker = query.roadmap.collision_checker
    ids: list[int | None] = []  # per waypoint: its vertex, or None where the chain is cut
    kept: list[int] = []  # the waypoints added, in chain order
    for i, q in enumerate(chain):
        if np.array_equal(q, q_x) or np.array_equal(q, q_y):  # a chain's end is the vertex itself
            ids.append(x if np.array_equal(q, q_x) else y)
        elif time.perf_counter() < deadline and sees[i] and checker.is_valid(q):
            ids.append(None)
            kept.append(i)
        else:
            ids.append(None)
    # in one batch: each joined to its nearest among the vertices before it, as one by one
    new = _add_vertices(query, chain[kept], STEER_NEIGHBOURS, join_ends=False) if kept else []
    for i, vertex in zip(kept, new, strict=True):
        ids[i] = vertex
    for previous, current in zip(ids[:-1], ids[1:], strict=True):
        if previous is not None and current is not None:
            _join(query, previous, current)
    return len(kept)


def _join(query: Query, a: int, b: int) -> None:
    data = _edge_data(float(np.linalg.norm(query._q(a) - query._q(b))))
    if a < 0 or b < 0:
        end, other = (a, b) if a < 0 else (b, a)
        if other >= 0:
            query._overlay.join(end, other, data)
    else:
        query._overlay.add_edges(a, [b], [data])


def _draw(query: Query, rng: np.random.Generator, round_: int, deadline: float) -> int:
    """Add up to ``dynamic_samples`` drawn seeing, collision-free vertices; how many were added."""
    opts = query.options
    robot = query.roadmap.robot
    q_s, q_g = query.q_start, query.q_goal
    tries = int(opts.dynamic_samples) * _DRAWS_PER_VERTEX
    s = rng.uniform(0.0, 1.0, size=(tries, 1))
    noise = rng.normal(0.0, spread(opts.dynamic_spread, round_), size=(tries, robot.nq))
    candidates = q_s + s * (q_g - q_s) + noise
    candidates = np.concatenate([_camera_interpolation(query, rng, int(opts.dynamic_samples), round_),
                                 candidates])
    inside = np.all((candidates >= robot.lower) & (candidates <= robot.upper), axis=1)
    candidates = candidates[inside]
    candidates = candidates[seeing_mask(query.visibility_checker, candidates, query.target)]
    checker = query.roadmap.collision_checker
    kept: list[np.ndarray] = []
    for q in candidates:
        if len(kept) >= opts.dynamic_samples or time.perf_counter() >= deadline:
            break
        if checker.is_valid(q):
            kept.append(q)
    if kept:
        _add_vertices(query, np.array(kept), int(query.k_connect), join_ends=True)
    return len(kept)


def _draw_uniform(query: Query, rng: np.random.Generator, n: int, deadline: float) -> int:
    """Add up to ``n`` vertices drawn uniformly over the seeing, collision-free set; how many.

    Rejection sampling: configurations uniform in the joint limits, in batches of
    :data:`UNIFORM_BATCH`, kept if they pass the endpoint test of
    :func:`~dvc_pin.planning.search.seeing_mask` and the collision checker's ``is_valid``,
    so the kept ones are uniform over that set. At most ``n ·`` :data:`UNIFORM_DRAWS_PER_VERTEX`
    draws, and :data:`UNIFORM_MAX_DRAWS` (a target seen from almost nowhere gives few
    vertices at a bounded cost, not a round spent drawing). Each
    is joined to its :data:`UNIFORM_NEIGHBOURS` nearest seeing vertices (roadmap and added
    ones, and the start or the goal if no further than those), edges certified on first
    use like every other.
    """
    robot = query.roadmap.robot
    checker = query.roadmap.collision_checker
    added = draws = 0
    cap = min(n * UNIFORM_DRAWS_PER_VERTEX, UNIFORM_MAX_DRAWS)
    kept: list[np.ndarray] = []
    while added + len(kept) < n and draws < cap and time.perf_counter() < deadline:
        qs = rng.uniform(robot.lower, robot.upper, size=(UNIFORM_BATCH, robot.nq))
        draws += UNIFORM_BATCH
        for q in qs[seeing_mask(query.visibility_checker, qs, query.target)]:
            if added + len(kept) >= n or time.perf_counter() >= deadline:
                break
            if checker.is_valid(q):
                kept.append(q)
        if len(kept) >= _JOIN_CHUNK:  # joined in the order drawn, each to the vertices before it
            added += len(_add_vertices(query, np.array(kept), UNIFORM_NEIGHBOURS, join_ends=False,
                                       near_ends=True))
            kept = []
    if kept:
        added += len(_add_vertices(query, np.array(kept), UNIFORM_NEIGHBOURS, join_ends=False,
                                   near_ends=True))
    return added


def _camera_interpolation(query: Query, rng: np.random.Generator, n: int, round_: int) -> np.ndarray:
    """Up to ``n`` configurations by IK on cameras between the start's and the goal's, aimed at the target.

    For ``s ~ U(0, 1)``: the camera's origin ``c(s) = (1 − s) c_a + s c_b + η`` (``η ~ N(0,
    (σ_r / 4)² I)`` [m]), its optical axis aimed at the target, its roll that of the
    rotation ``R_a exp(s log(R_aᵀ R_b))`` (the x axis of that rotation projected normal to
    the optical axis), solved by batched IK (:func:`~dvc_pin.kinematics.ik.solve_ik_batch`)
    from the joint interpolation at ``s``. A target on the optical axis is as far inside
    the frustum as it can be, so such a vertex's edges keep
    it in view over the longest motions; and interpolating the origin and the roll keeps
    the vertices between the two ends. A visibility checker without a ``frame`` gives none.
    """
    import pinocchio as pin

    from dvc_pin.kinematics.ik import solve_ik_batch

    frame = getattr(query.visibility_checker, "frame", None)
    robot = query.roadmap.robot
    if frame is None or n == 0:
        return np.empty((0, robot.nq))
    T_a, T_b = robot.fk(query.q_start, frame), robot.fk(query.q_goal, frame)
    turn = pin.log3(T_a.rotation.T @ T_b.rotation)
    sigma = 0.25 * spread(query.options.dynamic_spread, round_)
    s = rng.uniform(0.0, 1.0, size=n)
    c = ((1 - s)[:, None] * T_a.translation + s[:, None] * T_b.translation
         + rng.normal(0.0, sigma, size=(n, 3)))
    z = query.target - c
    x = np.array([(T_a.rotation @ pin.exp3(si * turn))[:, 0] for si in s])
    z_norm = np.linalg.norm(z, axis=1)
    z = z / np.maximum(z_norm, 1e-300)[:, None]
    x = x - np.einsum("ni,ni->n", x, z)[:, None] * z
    x_norm = np.linalg.norm(x, axis=1)
    ok = (z_norm >= 1e-6) & (x_norm >= 1e-6)
    x = x / np.maximum(x_norm, 1e-300)[:, None]
    R = np.stack([x, np.cross(z, x), z], axis=2)  # columns x, y, z
    q_init = np.clip(query.q_start + s[:, None] * (query.q_goal - query.q_start), robot.lower, robot.upper)
    q, converged = solve_ik_batch(robot, frame, R[ok], c[ok], q_init[ok], position_tolerance=1e-4,
                                  rotation_tolerance=1e-3, max_iterations=40)
    return q[converged].reshape(-1, robot.nq)


def commit_vertices(roadmap: Roadmap, query: Query, keep: Iterable[int] | None = None) -> int:
    """Append the query's dynamic vertices and their unrefuted edges to the roadmap; how many.

    ``keep``: the query's vertex ids to append (default all); edges to the others are
    dropped with them.

    Ids are given anew (``len(roadmap.vertices) + i``, in the order the query added
    them), so queries that ran at once commit without clashing. Edges to the query's
    start and goal are not kept. The visibility verdicts of the kept edges enter the
    roadmap's cache under the new ids. Takes the graph's write lock.
    """
    from dvc_pin.planning.query import edge_key

    extra = query.extra_vertices
    if keep is not None:
        wanted = {int(x) for x in keep}
        extra = {t: q for t, q in extra.items() if t in wanted}
    if not extra:
        return 0
    cache = roadmap.visibility_cache
    key = cache.key(query.visibility_checker, query.target)
    with roadmap._locks.graph.writing():
        n0 = len(roadmap.vertices)
        order = sorted(extra)
        remap = {t: n0 + i for i, t in enumerate(order)}
        roadmap.vertices = np.vstack([roadmap.vertices, np.array([extra[t] for t in order])])
        remembered = roadmap.graph.graph.pop("_weighted_edges", None)
        if remembered is not None and remembered[0] != (roadmap.graph.number_of_nodes(),
                                                        roadmap.graph.number_of_edges()):
            remembered = None
        roadmap.graph.add_nodes_from(remap.values())
        added: list[tuple[int, int, float]] = []
        seen: set[tuple[int, int]] = set()
        for u, nbrs in query._overlay.extra.items():
            if u >= query.n_base and u not in remap:
                continue  # a vertex not kept: every edge of it is dropped
            for v, data in nbrs.items():
                k = edge_key(u, v)
                dropped = (u >= query.n_base and u not in remap) or (v >= query.n_base and v not in remap)
                if k in seen or dropped:
                    continue  # seen, or an edge of a vertex not kept
                seen.add(k)
                verdict = query.collision.get(k)
                if verdict is not None and not verdict.collision_free:
                    continue  # refuted: not kept
                row = dict(data)
                if verdict is not None:
                    row.update(certified=True, evaluations=int(verdict.evaluations),
                               distance_queries=int(verdict.distance_queries),
                               clearance_lower_bound=clearance_lower_bound(verdict))
                a, b = remap.get(u, u), remap.get(v, v)
                roadmap.graph.add_edge(a, b, **row)
                added.append((a, b, float(row["weight"])))
                visibility = query.visibility.get(k)
                if visibility is not None:
                    cache.put(key, edge_key(a, b), visibility)
        roadmap._tree = cKDTree(roadmap.vertices)
        counts = (roadmap.graph.number_of_nodes(), roadmap.graph.number_of_edges())
        if remembered is not None and counts[1] == remembered[0][1] + len(added):  # every edge new
            new = np.array(added, dtype=float).reshape(-1, 3)
            u, v, w = remembered[1]
            roadmap.graph.graph["_weighted_edges"] = (counts, (
                np.concatenate([u, new[:, 0].astype(np.int64)]),
                np.concatenate([v, new[:, 1].astype(np.int64)]), np.concatenate([w, new[:, 2]])))
    return len(order)

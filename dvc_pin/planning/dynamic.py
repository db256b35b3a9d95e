"""Dynamic sampling at query time: vertices that see the target, added where a query needs them.

When the seeing subgraph holds no path from start to goal (:mod:`~dvc_pin.planning.lazy`),
:func:`grow` draws configurations along the joint-space interpolation between start and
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

The vertices live in the query's overlay while it runs (the roadmap is only read);
:func:`commit_vertices` then appends them to the roadmap with their edges that were not
refuted (certified ones marked so, the others left to be certified on first use), so
later queries, and a saved roadmap, keep them.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from dvc_pin.planning.protocols import clearance_lower_bound
from dvc_pin.planning.search import seeing_mask

if TYPE_CHECKING:
    from dvc_pin.planning.query import Query
    from dvc_pin.planning.roadmap import Roadmap

__all__ = ["commit_vertices", "grow", "spread"]

START, GOAL = -1, -2
_DRAWS_PER_VERTEX = 30  # candidates drawn per vertex wanted


def spread(dynamic_spread: float, round_: int) -> float:
    """``σ_r = 2^(r − 2) · dynamic_spread`` [rad], the joint perturbation of round ``r``."""
    return float(dynamic_spread) * 2.0 ** (round_ - 2)


def _edge_data(q_a: np.ndarray, q_b: np.ndarray) -> dict[str, object]:
    return {"weight": float(np.linalg.norm(q_a - q_b)), "certified": False, "evaluations": 0,
            "distance_queries": 0, "clearance_lower_bound": float("nan")}


def grow(query: Query, rng: np.random.Generator, round_: int, deadline: float) -> int:
    """Add up to ``dynamic_samples`` seeing, collision-free vertices to the query; how many were added."""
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
    if not kept:
        return 0
    n = query.n_base
    cache = query.roadmap.visibility_cache
    key = cache.key(query.visibility_checker, query.target)
    mask = cache.mask(key, lambda start: seeing_mask(query.visibility_checker,
                                                     query.roadmap.vertices[start:n], query.target), n)
    seeing = np.flatnonzero(mask)
    for q in kept:
        new_id = n + len(query.extra_vertices)
        others = [*seeing.tolist(), *query.extra_vertices]
        query.extra_vertices[new_id] = q
        k = int(query.k_connect)
        if others:
            points = np.array([query._q(u) for u in others])
            _, idx = cKDTree(points).query(q, k=min(k, len(others)))
            for i in np.atleast_1d(idx):
                u = others[int(i)]
                query._overlay.add_edge(new_id, u, _edge_data(q, query._q(u)))
        for end in (START, GOAL):
            query._overlay.join(end, new_id, _edge_data(q, query._q(end)))
    return len(kept)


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


def commit_vertices(roadmap: Roadmap, query: Query) -> int:
    """Append the query's dynamic vertices and their unrefuted edges to the roadmap; how many.

    Ids are given anew (``len(roadmap.vertices) + i``, in the order the query added
    them), so queries that ran at once commit without clashing. Edges to the query's
    start and goal are not kept. The visibility verdicts of the kept edges enter the
    roadmap's cache under the new ids. Takes the graph's write lock.
    """
    from dvc_pin.planning.query import edge_key

    extra = query.extra_vertices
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
            for v, data in nbrs.items():
                k = edge_key(u, v)
                if k in seen:
                    continue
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

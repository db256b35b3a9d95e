"""Planning figures in the bin-picking cell: many pick points, one roadmap, three schemes.

1. Two roadmaps with the same size and seed, ``sampler="joints"`` and ``sampler="view"``:
   build times (sampling, neighbours, edges) and the fraction of their vertices that see
   a random target on the bin floor (mean over the queries' targets).
2. ``--queries`` queries (default 50) on the view roadmap, each between two random
   collision-free configurations that see a random bin-floor target (cameras placed by
   :func:`~dvc_pin.planning.view_sampler.sample_views` aimed at that point, not roadmap
   vertices; ``--ends work`` (default): IK started near the scene's ``start``, the arm's
   working posture facing the bin; ``--ends any``: IK from random configurations, every
   branch including the arm folded over its head; ``--ends uniform``, the issue's words
   read literally: each end drawn uniformly within the joint limits and kept if it is
   collision-free and sees the target, by the planner's own tests
   (:func:`uniform_seeing_configurations`, at most :data:`UNIFORM_MAX_TRIES` draws per
   target, a target given up being named), planned side by side with
   ``replan="paper"``, ``"restart"`` (capped at ``--max-dijkstra`` calls, a capped query
   counting as a failure) and the default ``"lazy"``: success rate, median and slowest
   query time (start/goal connection included; wall and this process's CPU time, the
   steadier figure on a shared machine), searches. Paper and restart run as
   read-only :class:`~dvc_pin.planning.Query` objects; lazy runs through
   ``Roadmap.plan``, so the roadmap keeps the vertices dynamic sampling adds, as it
   would in use.

Measured (1000 / 100 eager roadmaps from the cache, seed 7, one thread, a shared 2-core
machine; success, median and slowest wall time):

=======  ============================  =============================  ==========================
ends     paper                         restart (≤ 100 calls)          lazy (default: 10 s)
=======  ============================  =============================  ==========================
work     50/50, 447 ms, 1.43 s         49/50, 481 ms, 8.61 s          50/50, 20 ms, 0.19 s
any      7/10, 1.27 s, 7.66 s          5/10, 3.91 s, 11.1 s           50/50, 42 ms, 2.08 s
uniform  1/10, 8.71 s, 13.0 s          1/10, 10.2 s, 12.5 s           50/50, 33 ms, 2.19 s
=======  ============================  =============================  ==========================

(paper and restart spend 7–17 s on each query they fail with any or uniform ends, so
those ran on 10 queries.) The slow lazy queries are those with one end reaching back
over its head (elbow folded past its stretched posture): its seeing neighbours form a
component of about 200 vertices apart from the main one, and the path found unfolds the
arm through vertices that dynamic sampling draws uniformly over the seeing set (2–6
rounds, 1000–3300 vertices tried). Their time goes to dynamic sampling (about two
thirds: joining the drawn vertices to their nearest, the rejection sampling's FK and
``is_valid``, steering, IK), the inner-point sweeps of the new edges and the subgraph
rebuilds after each round; collision and visibility checks of edges are under a tenth.
The same run with the code before the batched FK, the growing vertex arrays, the
batched steering and ``check_many`` on a path's edges: any 50/50, 64 ms, 5.73 s (CPU
slowest 3.70 s, now 1.42 s); uniform 50/50, 101 ms, 6.04 s (CPU 6.03 s, now 2.18 s).
With ``--max-time 2`` lazy solved 49/50 (any) and 47/50 (uniform) on a loaded machine
(load 2.6 on 2 cores: wall time ran up to 1.6 times the CPU time, and two of the
uniform queries lost take 0.5 s unloaded): the budget is wall time, so the default stays
10 s; the work ends meet 2 s (0.19 s, the first query computing the kept edge poses).

The issue's figures are for 1000 vertices / 100 neighbours, eager. ``--small`` runs 200 / 20
(a quick look on a shared machine).

Since then the lazy queries lost most of their fixed and per-vertex costs: the products
of the batched FK and of the kept edge poses by small matrices run on one BLAS thread
(:func:`~dvc_pin._blas.thin_matmul`; OpenBLAS threads on these thin shapes cost a loaded
2-core machine more than they give: median uniform query 78 ms with them, 44 ms with
``OPENBLAS_NUM_THREADS=1`` before the change, the same either way after it), the
target's camera-frame position is computed on the point, not the pose
(:meth:`~dvc_pin.kinematics.CameraChain.point_in_frame`), the frustum's minimum over its
faces avoids numpy's slow short-axis reduction (:func:`~dvc_pin._blas.row_min`), and
dynamic sampling joins its vertices from a k-d tree, a steered chain in one batch, and
rebuilds the subgraph without re-reading its edges. The same vertices, edges and paths;
back to back with the code before (lazy only, 3 runs each, load 2.2–2.5 on 2 cores):
any 94–115 ms median, 2.1–3.6 s slowest before, 37–59 ms and 1.4–2.4 s after; uniform
120–131 ms and 5.2–6.0 s before, 67–79 ms and 3.4–3.7 s after. At load 1.2–1.5 (2 runs
each): any 42 ms (CPU 77–79 ms: BLAS threads on the other core) and 1.8–2.1 s before, 33–37
ms and 1.34–1.36 s after; uniform 42–44 ms (CPU 75–78 ms) and 2.8 s before, 39–40 ms and
1.76–1.77 s after. The slowest uniform
query (index 6) needs 6 rounds and 3246 dynamic vertices; its time is spread over
dynamic sampling's FK, IK and steering, the inner-point sweep of its 70,000 new edges,
collision tests of the drawn vertices and Python bookkeeping.

``--cache DIR`` keeps the built roadmaps in ``DIR`` (one ``.npz`` per sampler, size, seed
and laziness) and loads them on the next run, printing the build figures stored with them:
the 1000/100 eager build takes minutes with self-collision on, the queries seconds.

Run: ``python benchmarks/bench_planning.py [--vertices 1000 --neighbours 100 --queries 50]
[--small] [--lazy] [--workers N] [--cache DIR] [--samplers joints,view] [--verbose]
[--ends work|any|uniform] [--schemes paper,restart,lazy] [--diagnose] [--only I,J]
[--profile FILE [--profile-only I,J]]``. ``--only`` runs the given query indices (the
others are drawn, so the queries are the same, but not run: the roadmap then lacks the
vertices their dynamic sampling would have kept); ``--profile`` writes a cProfile of
the lazy queries (or of those in ``--profile-only``). ``--diagnose`` prints, for each
failing lazy query, its ends' certified links to seeing vertices and the components of
the seeing subgraph they reach.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from dvc_pin.camera import PinholeCamera
from dvc_pin.collision import CollisionChecker
from dvc_pin.planning import Query, Roadmap
from dvc_pin.planning.search import seeing_mask
from dvc_pin.planning.view_sampler import region_of_interest, sample_views
from dvc_pin.scene import load_scene
from dvc_pin.visibility import VisibilityChecker

FLOOR_BAND = (0.02, 0.15)  # [m] targets this high above the bin's inside bottom
WALL_GAP = 0.10  # [m] targets this far from the walls
WORK_SPREAD = 0.3  # [rad] IK starts of --ends work: the scene's start perturbed by this much


def bin_floor_targets(scene, rng, n):
    """``(n, 3)`` random points just above the bin's floor, away from its walls."""
    lower, upper = region_of_interest(scene)
    xy = rng.uniform(lower[:2] + WALL_GAP, upper[:2] - WALL_GAP, size=(n, 2))
    z = lower[2] + rng.uniform(*FLOOR_BAND, size=(n, 1))
    return np.hstack([xy, z])


def seeing_configurations(scene, collision, visibility, target, rng, k=2, tries=60, inits=None):
    """``k`` collision-free configurations that see ``target`` (IK on cameras aimed at it).

    ``inits``: IK starts (None: random configurations, so any IK branch of the arm).
    """
    found = []
    for _ in range(tries):
        qs, _ = sample_views(scene.robot, scene, rng, 4, region=(target, target), inits=inits)
        for q in qs:
            if seeing_mask(visibility, q[None], target)[0] and collision.is_valid(q):
                found.append(q)
        if len(found) >= k:
            return found[:k]
    return None


UNIFORM_BATCH = 1024  # configurations drawn at a time by --ends uniform
UNIFORM_MAX_TRIES = 200_000  # draws per target before --ends uniform gives the target up


def uniform_seeing_configurations(collision, visibility, target, rng, k=2, max_tries=UNIFORM_MAX_TRIES):
    """``k`` configurations drawn uniformly in the joint limits, kept if they can be a query's ends.

    Rejection sampling with the planner's own tests: the endpoint test of the seeing
    subgraph (:func:`~dvc_pin.planning.search.seeing_mask`, the frustum clearance above
    the checker's tolerance), the visibility checker's ``is_visible`` and the collision
    checker's ``is_valid`` (those :class:`~dvc_pin.planning.Query` applies to its start
    and goal). So the ends are distributed uniformly over the collision-free joint
    configurations that see ``target`` (about 2 % of the box passes the first test on
    this cell, 85 % of those the last). Returns ``(configurations, draws)``;
    ``configurations`` is None when fewer than ``k`` passed within ``max_tries`` draws.
    """
    robot = visibility.robot
    found: list[np.ndarray] = []
    draws = 0
    while draws < max_tries:
        n = min(UNIFORM_BATCH, max_tries - draws)
        qs = rng.uniform(robot.lower, robot.upper, size=(n, robot.nq))
        draws += n
        for q in qs[seeing_mask(visibility, qs, target)]:
            if visibility.is_visible(q, target) and collision.is_valid(q):
                found.append(q)
                if len(found) == k:
                    return found, draws
    return None, draws


def diagnose(roadmap, visibility, collision, q_a, q_b, target, result, nearest=30):
    """Why a lazy query failed: its ends' certified links to seeing vertices, and their components.

    Components of the seeing subgraph over the edges passing the inner-point test (a
    necessary condition, so an upper bound on what certified edges connect); an end's
    links are those of its ``nearest`` seeing vertices whose straight edge both checkers
    certify.
    """
    import networkx as nx

    from dvc_pin.planning.graph import weighted_edges

    V = roadmap.vertices
    mask = seeing_mask(visibility, V, target)
    u, v, _ = weighted_edges(roadmap.graph)
    rows = np.flatnonzero(mask[u] & mask[v])
    sees = roadmap.edge_poses.sees(visibility, V, u, v, rows, target)
    graph = nx.Graph()
    graph.add_nodes_from(np.flatnonzero(mask).tolist())
    graph.add_edges_from(zip(u[rows[sees]].tolist(), v[rows[sees]].tolist(), strict=True))
    component = {x: i for i, c in enumerate(sorted(nx.connected_components(graph), key=len, reverse=True))
                 for x in c}
    sizes = sorted((len(c) for c in nx.connected_components(graph)), reverse=True)
    ends = []
    for q in (q_a, q_b):
        ids = np.flatnonzero(mask)
        d = np.linalg.norm(V[ids] - q, axis=1)
        links = [int(i) for i in ids[np.argsort(d)[:nearest]]
                 if visibility.check(q, V[i], target).visible and collision.check(q, V[i]).collision_free]
        ends.append((float(d.min()) if len(d) else np.inf, sorted({component[i] for i in links}), len(links)))
    (da, ca, na), (db, cb, nb) = ends
    if not na or not nb:
        why = f"{'start' if not na else 'goal'} joined to none of its {nearest} nearest seeing vertices"
    elif not set(ca) & set(cb):
        why = "start and goal reach different components of the seeing subgraph"
    else:
        why = "a shared component, but no certified path found"
    if "max_time" in result.reason:
        why += "; time budget ran out"
    return (f"{len(sizes)} components (largest {sizes[:3]}); start: nearest seeing {da:.2f} rad, "
            f"{na} links, components {ca[:4]}; goal: nearest {db:.2f} rad, {nb} links, components "
            f"{cb[:4]}; {why}; dynamic vertices {result.dynamic_vertices}")


def _row(name, results, times, cpu):
    ok = [r.success for r in results]
    searches = [r.dijkstra_calls for r in results]
    return (f"{name:<8} {sum(ok):>3}/{len(ok):<3} {100 * np.mean(ok):6.1f}% "
            f"{1e3 * np.median(times):10.1f} {1e3 * np.max(times):10.1f} "
            f"{1e3 * np.median(cpu):8.1f} {1e3 * np.max(cpu):8.1f} "
            f"{np.median(searches):9.0f} {np.max(searches):8.0f}")


def _timed(call, *args, **kwargs):
    """``(result, wall s, CPU s of this process)``: on a shared machine the CPU time is the steadier."""
    t, c = time.perf_counter(), time.process_time()
    result = call(*args, **kwargs)
    return result, time.perf_counter() - t, time.process_time() - c


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vertices", type=int, default=1000)
    parser.add_argument("--neighbours", type=int, default=100)
    parser.add_argument("--queries", type=int, default=50)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--small", action="store_true", help="200 vertices / 20 neighbours")
    parser.add_argument("--lazy", action="store_true", help="lazy roadmaps (edges checked on use)")
    parser.add_argument("--max-dijkstra", type=int, default=100, help="cap of restart's calls")
    parser.add_argument("--verbose", action="store_true", help="a line per query")
    parser.add_argument("--ends", choices=("work", "any", "uniform"), default="work",
                        help="start/goal IK from near the scene's start (work) or from random "
                             "configurations (any: every IK branch, e.g. the arm over its head), "
                             "or drawn uniformly in the joint limits and kept if collision-free "
                             "and seeing the target (uniform)")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--cache", default=None, help="folder to keep built roadmaps in and load them from")
    parser.add_argument("--samplers", default="joints,view", help="comma-separated; queries use 'view'")
    parser.add_argument("--diagnose", action="store_true", help="why each failing lazy query failed")
    parser.add_argument("--max-time", type=float, default=None,
                        help="lazy's max_time [s] (default: LazyOptions' own)")
    parser.add_argument("--schemes", default="paper,restart,lazy", help="comma-separated subset")
    parser.add_argument("--only", default=None,
                        help="comma-separated query indices to run (the others are drawn, not run)")
    parser.add_argument("--profile", default=None, help="cProfile the lazy queries into this file")
    parser.add_argument("--profile-only", default=None,
                        help="comma-separated query indices to profile (default: every lazy query)")
    args = parser.parse_args()
    if args.small:
        args.vertices, args.neighbours = 200, 20
    scene = load_scene("bin_picking")
    robot = scene.robot
    collision = CollisionChecker(robot, scene)
    visibility = VisibilityChecker(robot, PinholeCamera.paper(), frame=scene.camera_frame)
    rng = np.random.default_rng(args.seed)

    roadmaps = {}
    print(f"roadmaps: {args.vertices} vertices, {args.neighbours} neighbours, seed {args.seed}"
          f"{', lazy' if args.lazy else ', eager'}")
    print(f"  {'sampler':<7} {'build s':>8} {'sampling':>9} {'neighbours':>10} {'edges s':>8} "
          f"{'edges':>7} {'tests/edge':>10} {'workers':>7}")
    for sampler in args.samplers.split(","):
        path = None
        if args.cache:
            kind = "lazy" if args.lazy else "eager"
            path = Path(args.cache) / f"{sampler}_{args.vertices}_{args.neighbours}_{args.seed}_{kind}.npz"
        loaded = path is not None and path.exists()
        if loaded:
            roadmaps[sampler] = Roadmap.load(path, robot, scene, collision)
        else:
            roadmaps[sampler] = Roadmap.build(
                robot, scene, collision, n_vertices=args.vertices, k_neighbours=args.neighbours,
                seed=args.seed, sampler=sampler, lazy=args.lazy, progress=False, workers=args.workers)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                roadmaps[sampler].save(path)
        s = roadmaps[sampler].stats
        tests = s.checks / max(1, s.edges_tried) if not s.lazy else float("nan")
        print(f"  {sampler:<7} {s.time_total_s:8.2f} {s.time_sampling_s:9.2f} {s.time_neighbours_s:10.2f} "
              f"{s.time_edges_s:8.2f} {s.edges_kept:>7} {tests:10.0f} {s.workers:>7}"
              f"{'  (loaded: the build stored with it)' if loaded else ''}")

    targets = bin_floor_targets(scene, rng, args.queries)
    for sampler, roadmap in roadmaps.items():
        fraction = np.mean([seeing_mask(visibility, roadmap.vertices, t).mean() for t in targets])
        print(f"  {sampler:<7}: {100 * fraction:.1f}% of the vertices see a random bin-floor target")

    roadmap = roadmaps["view" if "view" in roadmaps else next(iter(roadmaps))]
    queries = []
    inits = None
    if args.ends == "work":  # IK started near the scene's start: the arm facing the bin, elbow up
        q0 = np.asarray(scene.configurations["start"], float)
        inits = q0 + rng.normal(0.0, WORK_SPREAD, size=(64, robot.nq))
    for target in targets:
        if args.ends == "uniform":
            pair, draws = uniform_seeing_configurations(collision, visibility, target, rng)
            if pair is None:
                print(f"  target {np.round(target, 3).tolist()}: fewer than 2 collision-free "
                      f"configurations seeing it in {draws} uniform draws (the cap "
                      f"UNIFORM_MAX_TRIES); skipped")
        else:
            pair = seeing_configurations(scene, collision, visibility, target, rng, inits=inits)
        if pair is not None:
            queries.append((pair[0], pair[1], target))
    print(f"\n{len(queries)} queries (of {args.queries} targets, a target with no two "
          f"collision-free seeing configurations found is skipped), ends '{args.ends}', on the "
          f"{'view' if 'view' in roadmaps else 'first'} roadmap:")
    schemes = args.schemes.split(",")
    diagnoses: list[tuple[int, str]] = []
    out: dict[str, tuple[list, list, list]] = {name: ([], [], []) for name in schemes}
    only = None if args.only is None else {int(x) for x in args.only.split(",")}
    profiler = None
    if args.profile:
        import cProfile

        profiler = cProfile.Profile()
    for i, (q_a, q_b, target) in enumerate(queries):
        if only is not None and i not in only:
            continue
        for name in [x for x in ("paper", "restart") if x in schemes]:
            query = Query(roadmap, q_a, q_b, target, visibility, replan=name,
                          max_dijkstra_calls=args.max_dijkstra)
            timed = _timed(query.run)
            for column, value in zip(out[name], timed, strict=True):
                column.append(value)
        if "lazy" not in schemes:
            continue
        budget = {} if args.max_time is None else {"max_time": args.max_time}
        profiled = profiler is not None and (args.profile_only is None
                                             or i in {int(x) for x in args.profile_only.split(",")})
        if profiled:
            profiler.enable()
        timed = _timed(roadmap.plan, q_a, q_b, target, visibility, **budget)
        if profiled:
            profiler.disable()
        for column, value in zip(out["lazy"], timed, strict=True):
            column.append(value)
        result = timed[0]
        if args.diagnose and not result.success:
            diagnoses.append((i, diagnose(roadmap, visibility, collision, q_a, q_b, target, result)))
        if args.verbose:
            print(f"  {i:>3}: " + "  ".join(
                f"{name} {'ok' if res[-1].success else '--'} {1e3 * ts[-1]:7.1f} ms"
                for name, (res, ts, _) in out.items()), flush=True)
    if profiler is not None:
        profiler.dump_stats(args.profile)
    print(f"{'scheme':<8} {'success':>15} {'median ms':>10} {'max ms':>10} {'cpu med':>8} {'cpu max':>8} "
          f"{'searches':>9} {'max':>8}")
    for name, (results, times, cpu) in out.items():
        print(_row(name, results, times, cpu))
    if "lazy" not in out:
        return
    lazy = out["lazy"][0]
    failures = [r.reason for r in lazy if not r.success]
    print(f"lazy: {sum(r.dynamic_vertices for r in lazy)} vertices added by dynamic sampling "
          f"(roadmap now {len(roadmap.vertices)}); failures: {failures or 'none'}")
    if diagnoses:
        print("\nfailing lazy queries:")
        for i, why in diagnoses:
            print(f"  {i:>3}: {why}")


if __name__ == "__main__":
    main()

"""Roadmap edges certified one by one against all at once (``CollisionChecker.check_many``).

Both in the same process, alternately (``--rounds`` times, the fastest kept), with the
checker's defaults (``bound="tight"``, self-collision on) in ``scenes/bin_picking.yaml``:

- ``--edges`` random candidate edges of the seeded 1000-vertex, 100-neighbour roadmap
  (``bench_collision_query.bin_edges``), in build order, checked in chunks of
  ``planning.parallel.CHUNK`` edges: with the ends' distances and radii not yet known
  (the endpoint cache cleared), then known (as for almost every edge of a build);
- a real serial ``Roadmap.build`` of ``--build V/K``, whose edges go through
  ``check_segments`` (the batch) or, for "one by one", through a checker whose
  ``check_many`` loops over ``check`` (what ``check_segments`` did before).

Printed: ms per edge of each (CPU time of this process for the edges, robust to other
load on the machine; wall time for the builds), their ratios, whether the verdicts
(and, for the certified edges, the Eq. (1) tests, distance queries and clearance bounds)
are equal, whether the builds kept the same edges with the same counts (and how far
apart their stored clearance bounds are), the eager 1000/100 build extrapolated from the
ms per edge with the ends known (on one and two workers), and with ``--profile``
cProfile's top functions of the batch with the ends known. With ``--ur5 N``, also ``N``
random whole-range UR5 paths in ``scenes/ur5_boxes.yaml`` on the meshes and on the hulls
(ends not known), one by one and at once:

    python benchmarks/bench_batch.py [--edges 2000] [--build 300/30] [--rounds 3] [--profile]
        [--ur5 128] [--chunk 512]

"no skip" is the batch asking coal at every midpoint (``check_batch(..., skip=False)``);
"batch" uses the cheap primitive bounds in place of coal wherever they are clear of the
failure level (:mod:`dvc_pin.collision.primitive_bounds`): queries per edge (all, and at
midpoints: the ends' ``2 P`` are counted whether remembered or not) show how many are
left, and its Eq. (1) tests per edge against the engine's what the looser bounds cost.
"""

from __future__ import annotations

import argparse
import cProfile
import hashlib
import io
import os
import pstats
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_collision_query import bin_edges, ur5_paths  # noqa: E402

from dvc_pin import CollisionChecker  # noqa: E402
from dvc_pin.collision.batch import check_batch  # noqa: E402
from dvc_pin.planning import Roadmap  # noqa: E402
from dvc_pin.planning.parallel import CHUNK  # noqa: E402


class OneByOne(CollisionChecker):
    """The checker with ``check_many`` looping over ``check``: edges certified one by one."""

    def check_many(self, q_a, q_b):
        out = np.empty((len(q_a), 4))
        for i, (a, b) in enumerate(zip(q_a, q_b, strict=True)):
            r = self.check(a, b)
            out[i] = (r.collision_free, r.evaluations, r.distance_queries, r.clearance_lower_bound)
        return out


class NoSkip(CollisionChecker):
    """The checker with ``check_many`` asking coal at every midpoint (no cheap primitive bounds)."""

    def check_many(self, q_a, q_b):
        return check_batch(self, q_a, q_b, skip=False)


def _chunks(check_many, qa, qb, size=CHUNK):
    return np.concatenate([check_many(qa[s:s + size], qb[s:s + size]) for s in range(0, len(qa), size)])


def _timed(checker, qa, qb, profiler=None, size=CHUNK):
    """Rows and CPU seconds of this process (robust to other load), cold ends then known ends."""
    checker.endpoint_cache.clear()
    t = time.process_time()
    cold = _chunks(checker.check_many, qa, qb, size)
    t_cold = time.process_time() - t
    if profiler is not None:
        profiler.enable()
    t = time.process_time()
    known = _chunks(checker.check_many, qa, qb, size)
    t_known = time.process_time() - t
    if profiler is not None:
        profiler.disable()
    return cold, known, t_cold, t_known


def _digest(rows):
    return hashlib.sha256("".join("1" if r else "0" for r in rows[:, 0] > 0.5).encode()).hexdigest()[:12]


def _agree(a, b):
    free = b[:, 0] == 1
    return bool((a[:, 0] == b[:, 0]).all() and (a[free, 1:3] == b[free, 1:3]).all()
                and np.allclose(a[free, 3], b[free, 3], rtol=0, atol=1e-9))


def _agree_skipping(a, b):
    """Same verdicts, no fewer Eq. (1) tests (their ratio); how the certified clearance bounds differ."""
    free = b[:, 0] == 1
    same = bool((a[:, 0] == b[:, 0]).all() and (a[free, 1] >= b[free, 1]).all())
    diff = a[free, 3] - b[free, 3]
    return (same, float(a[free, 1].sum() / b[free, 1].sum()), float(np.mean(diff < -1e-12)),
            float(np.mean(diff > 1e-12)), float(np.abs(diff).max()))


def _same_build(a, b, counts=True):
    """Same edges with the same counts; the largest difference of their stored clearance bounds."""
    ea = {(u, v): d for u, v, d in a.graph.edges(data=True)}
    eb = {(u, v): d for u, v, d in b.graph.edges(data=True)}
    if ea.keys() != eb.keys():
        return False, np.inf
    keys = ("evaluations", "distance_queries") if counts else ()
    same = all([ea[e][k] for k in keys] == [eb[e][k] for k in keys] for e in ea)
    return same, max((abs(ea[e]["clearance_lower_bound"] - eb[e]["clearance_lower_bound"]) for e in ea),
                     default=0.0)


def _ur5(args):
    scene, _, paths = ur5_paths(args.ur5, args.seed)
    qa, qb = np.array([p[0] for p in paths]), np.array([p[1] for p in paths])
    for geometry in ("mesh", "hull"):
        best = {}
        for cls in (OneByOne, CollisionChecker):
            checker = cls(scene.robot, scene, geometry=geometry)
            for _ in range(args.rounds):
                checker.endpoint_cache.clear()
                t = time.perf_counter()
                rows = _chunks(checker.check_many, qa, qb)
                best[cls] = min(best.get(cls, (np.inf,)), (time.perf_counter() - t, rows), key=lambda x: x[0])
        (t_one, one), (t_batch, batch) = best[OneByOne], best[CollisionChecker]
        print(f"ur5 {geometry}: {len(qa)} paths, {int(one[:, 0].sum())} free; ms/path one by one "
              f"{1e3 * t_one / len(qa):.2f}, batch {1e3 * t_batch / len(qa):.2f}, "
              f"ratio {t_one / t_batch:.2f}; rows agree: {_agree(batch, one)}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--edges", type=int, default=2000)
    parser.add_argument("--build", default="300/30")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--ur5", type=int, default=0, help="also N random UR5 paths")
    parser.add_argument("--chunk", type=int, default=CHUNK, help="edges per check_many (not in the build)")
    args = parser.parse_args(argv)
    scene, _, edges, n_full = bin_edges(1000, 100, args.edges, args.seed)
    qa, qb = np.array([e[0] for e in edges]), np.array([e[1] for e in edges])
    checkers = {"one by one": OneByOne(scene.robot, scene), "no skip": NoSkip(scene.robot, scene),
                "batch": CollisionChecker(scene.robot, scene)}
    best = {k: [np.inf, np.inf, np.inf] for k in checkers}  # cold, known, build [s]
    rows, builds = {}, {}
    profiler = cProfile.Profile() if args.profile else None
    v, k = (int(x) for x in args.build.split("/"))
    for r in range(args.rounds):
        for name, checker in checkers.items():
            cold, known, t_cold, t_known = _timed(checker, qa, qb, profiler if name == "batch" and r == 0
                                                  else None, args.chunk)
            rows[name] = (cold, known)
            fresh = type(checker)(scene.robot, scene)
            roadmap = Roadmap.build(scene.robot, scene, fresh, n_vertices=v, k_neighbours=k, seed=args.seed,
                                    progress=False, workers=1)
            builds[name] = roadmap
            b = best[name]
            b[0], b[1] = min(b[0], t_cold), min(b[1], t_known)
            b[2] = min(b[2], roadmap.stats.time_edges_s)
    n = len(qa)
    one, batch = best["one by one"], best["batch"]
    print(f"bin 1000/100: {n} of its {n_full} candidate edges, chunks of {args.chunk}, "
          f"fastest of {args.rounds}")
    print(f"{'':<12}{'cold ms/edge':>14}{'known ms/edge':>15}{'build ' + args.build + ' edges s':>22}"
          f"{'ms/edge':>9}{'queries/edge':>14}{'at midpoints':>14}  digest")
    n_build = builds["batch"].stats.edges_tried
    n_ends = 2 * checkers["batch"].n_channels
    for name in checkers:
        c, kn, bs = best[name]
        queries = rows[name][1][:, 2].mean()
        print(f"{name:<12}{1e3 * c / n:>14.3f}{1e3 * kn / n:>15.3f}{bs:>22.2f}{1e3 * bs / n_build:>9.3f}"
              f"{queries:>14.1f}{queries - n_ends:>14.1f}  {_digest(rows[name][1])}")
    no_skip = best["no skip"]
    print(f"ratio one by one / batch: cold {one[0] / batch[0]:.2f}, known {one[1] / batch[1]:.2f}, "
          f"build {one[2] / batch[2]:.2f}; no skip / batch: cold {no_skip[0] / batch[0]:.2f}, "
          f"known {no_skip[1] / batch[1]:.2f}, build {no_skip[2] / batch[2]:.2f}")
    same = all(_agree(rows["no skip"][i], rows["one by one"][i]) for i in (0, 1))
    print(f"no skip: verdicts equal, and counts and clearance bounds of the certified: {same}")
    same, tests, lower, higher, gap = _agree_skipping(rows["batch"][1], rows["one by one"][1])
    print(f"batch: verdicts equal, no fewer Eq. (1) tests: {same} ({tests:.3f} times the engine's); "
          f"certified clearance bounds lower than the engine's on {100 * lower:.1f}% of the certified, "
          f"higher on {100 * higher:.1f}% (the tight ℓ), by at most {gap:.1e} m")
    for name in ("no skip", "batch"):
        same, gap = _same_build(builds[name], builds["one by one"], counts=name == "no skip")
        kept = builds[name].stats.edges_kept
        print(f"build {args.build} ({name}): {n_build} candidate edges, {kept} kept; "
              f"same edges{' and counts' if name == 'no skip' else ''}: {same}; "
              f"stored clearance bounds differ by at most {gap:.1e} m")
    for name in checkers:
        per_core = n_full * best[name][1] / n
        print(f"eager 1000/100 extrapolated ({name}, ends known): {per_core:.1f} s on one worker, "
              f"{per_core / 2:.1f} s on two")
    if args.ur5:
        _ur5(args)
    if profiler is not None:
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(16)
        print(text.getvalue())


if __name__ == "__main__":
    main()

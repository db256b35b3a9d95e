"""Where a certified collision check spends its time: per coal query, per configuration, per edge.

Two workloads, both with the checker's defaults (``bound="tight"``, self-collision on):

- ``bin``: roadmap edges in ``scenes/bin_picking.yaml`` (IRB6600, its tool and camera
  geometry): the vertices a ``Roadmap.build`` draws (``sampler="joints"``, seeded), their
  k-nearest-neighbour candidate edges, ``--edges`` of them drawn at random and checked in
  this process in the build's order twice: with the ends' distances and radii not yet
  known, then known (as for almost every edge of a build: a vertex ends ~100 edges);
  then a real serial build of a small roadmap (``--build V/K``), and the eager 1000/100
  build time extrapolated from the per-edge time (ends known) and the edge count;
- ``ur5``: ``--paths`` random whole-range straight paths of the UR5 in
  ``scenes/ur5_boxes.yaml`` (self-collision with its SRDF), on the meshes (the default)
  and on the hulls.

Printed per workload: ms per check (median, mean), coal queries per check and µs per
query (the check's time divided by its coal queries: everything, Python included),
configurations evaluated per check and µs per configuration, and a digest of the
verdicts (compare two runs: equal digests are equal verdicts, path by path).
``--profile`` adds cProfile's top functions of the bin workload.

``--against DIR`` runs the same script on another copy of the package (e.g. an export
of the main branch, ``git archive main | tar -x -C DIR``) and on this one, alternately in
child processes (``--rounds`` times each, the fastest kept), so both figures come from
one run under the same load:

    python benchmarks/bench_collision_query.py [--edges 600] [--paths 200] [--build 200/20]
        [--against /tmp/dvc_before] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import hashlib
import io
import json
import os
import pstats
import subprocess
import sys
import time

import numpy as np

from dvc_pin import CollisionChecker, load_scene
from dvc_pin.planning import Roadmap
from dvc_pin.planning.graph import candidate_pairs
from dvc_pin.planning.samplers import draw_vertices, resolve_sampler


def _time_checks(checker, segments):
    """Check each segment; returns per-check seconds, the results and the coal queries."""
    distances = checker.pair_distances
    tiers = getattr(distances, "tier_counts", None)
    before = sum(tiers()) if tiers else 0
    clock = time.perf_counter
    times, results = [], []
    for q_a, q_b in segments:
        t = clock()
        results.append(checker.check(q_a, q_b))
        times.append(clock() - t)
    queries = (sum(tiers()) - before) if tiers else sum(r.distances_computed for r in results)
    return np.array(times), results, queries


def _figures(name, checker, segments):
    times, results, queries = _time_checks(checker, segments)
    n = len(segments)
    samples = sum(r.certificate.samples for r in results)
    computed = sum(r.distances_computed for r in results)
    verdicts = "".join("1" if r.collision_free else "0" for r in results)
    return {
        "name": name,
        "checks": n,
        "pairs": checker.n_channels,
        "free": verdicts.count("1"),
        "digest": hashlib.sha256(verdicts.encode()).hexdigest()[:12],
        "verdicts": verdicts,
        "ms_median": 1e3 * float(np.median(times)),
        "ms_mean": 1e3 * float(times.mean()),
        "queries_per_check": queries / n,
        "distances_computed_per_check": computed / n,
        "us_per_query": 1e6 * float(times.sum()) / max(queries, 1),
        "configs_per_check": samples / n,
        "us_per_config": 1e6 * float(times.sum()) / max(samples, 1),
        "evaluations_per_check": sum(r.evaluations for r in results) / n,
    }


def bin_edges(n_vertices, k, n_edges, seed):
    """``n_edges`` random candidate edges of a seeded joint-sampled bin roadmap, in build order."""
    scene = load_scene("bin_picking")
    checker = CollisionChecker(scene.robot, scene)
    name, sample = resolve_sampler("joints")
    V, _ = draw_vertices(scene.robot, scene, checker, sample, np.random.default_rng(seed), n_vertices,
                         max_samples=100 * n_vertices, name=name)
    pairs = candidate_pairs(V, k)
    keep = np.sort(np.random.default_rng(seed).choice(len(pairs), min(n_edges, len(pairs)), replace=False))
    return scene, checker, [(V[i], V[j]) for i, j in pairs[keep]], len(pairs)


def ur5_paths(n, seed):
    scene = load_scene("ur5_boxes")
    rng = np.random.default_rng(seed)
    mesh = CollisionChecker(scene.robot, scene)
    qs = []
    while len(qs) < 2 * n:
        q = scene.robot.random_configuration(rng)
        if mesh.is_valid(q):
            qs.append(q)
    return scene, mesh, list(zip(qs[::2], qs[1::2], strict=True))


def measure(args) -> dict:
    out: dict = {"rows": []}
    scene, checker, edges, n_full = bin_edges(1000, 100, args.edges, args.seed)
    out["rows"].append(_figures("bin 1000/100 edges, cold ends", checker, edges))
    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
    row = _figures("bin 1000/100 edges, ends known", checker, edges)
    if args.profile:
        profiler.disable()
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(18)
        out["profile"] = text.getvalue()
    out["rows"].append(row)
    out["eager_1000_100_edges"] = n_full
    out["eager_1000_100_s_per_core"] = n_full * row["ms_mean"] / 1e3
    v, k = (int(x) for x in args.build.split("/"))
    fresh = CollisionChecker(scene.robot, scene)
    roadmap = Roadmap.build(scene.robot, scene, fresh, n_vertices=v, k_neighbours=k, seed=args.seed,
                            progress=False, workers=1)
    st = roadmap.stats
    out["build"] = {"size": args.build, "edges": st.edges_tried, "kept": st.edges_kept,
                    "total_s": st.time_total_s, "edges_s": st.time_edges_s}
    scene, mesh, paths = ur5_paths(args.paths, args.seed)
    out["rows"].append(_figures("ur5 meshes (default)", mesh, paths))
    hull = CollisionChecker(scene.robot, scene, geometry="hull")
    out["rows"].append(_figures("ur5 hulls", hull, paths))
    return out


def _fastest(runs):
    """One run's figures with every time the smallest over the runs (the verdicts are equal)."""
    best = runs[0]
    for run in runs[1:]:
        for row, other in zip(best["rows"], run["rows"], strict=True):
            if other["ms_mean"] < row["ms_mean"]:
                row.update(other)
        if run["build"]["edges_s"] < best["build"]["edges_s"]:
            best["build"] = run["build"]
        best["eager_1000_100_s_per_core"] = min(best["eager_1000_100_s_per_core"],
                                                run["eager_1000_100_s_per_core"])
    return best


def _print(label, out):
    print(f"\n=== {label}")
    print(f"{'workload':<34}{'checks':>7}{'pairs':>6}{'free':>6}{'ms med':>9}{'ms mean':>9}"
          f"{'queries':>9}{'µs/query':>10}{'configs':>9}{'µs/config':>11}  verdicts")
    for r in out["rows"]:
        print(f"{r['name']:<34}{r['checks']:>7}{r['pairs']:>6}{r['free']:>6}{r['ms_median']:>9.3f}"
              f"{r['ms_mean']:>9.3f}{r['queries_per_check']:>9.1f}{r['us_per_query']:>10.2f}"
              f"{r['configs_per_check']:>9.1f}{r['us_per_config']:>11.1f}  {r['digest']}")
    b = out["build"]
    print(f"eager 1000/100: {out['eager_1000_100_edges']} edges x ms/edge (ends known) = "
          f"{out['eager_1000_100_s_per_core']:.1f} s on one core, "
          f"{out['eager_1000_100_s_per_core'] / 2:.1f} s on two (extrapolated; a vertex's distances "
          "and radii are computed once per worker)")
    print(f"serial build {b['size']}: {b['edges']} edges, {b['kept']} kept, edges "
          f"{b['edges_s']:.2f} s ({1e3 * b['edges_s'] / max(b['edges'], 1):.2f} ms/edge), "
          f"total {b['total_s']:.2f} s")
    if "profile" in out:
        print(out["profile"])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--edges", type=int, default=600, help="bin roadmap edges checked")
    parser.add_argument("--paths", type=int, default=200, help="UR5 random paths")
    parser.add_argument("--build", default="200/20", help="a real serial build V/K")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true", help="cProfile the bin workload")
    parser.add_argument("--against", help="another copy of the package, measured first")
    parser.add_argument("--rounds", type=int, default=2, help="alternations with --against")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.json:
        print(json.dumps(measure(args)))
        return
    if args.against:  # alternate the two copies, each in a child process; keep each's fastest
        cmd = [sys.executable, __file__, "--json", "--edges", str(args.edges), "--paths",
               str(args.paths), "--build", args.build, "--seed", str(args.seed)]
        runs: dict[str, list[dict]] = {"other": [], "this": []}
        for _ in range(args.rounds):
            for key, path in (("other", args.against), ("this", os.path.dirname(os.path.dirname(
                    os.path.abspath(__file__))))):
                env = dict(os.environ, PYTHONPATH=path)
                runs[key].append(json.loads(subprocess.run(
                    cmd, env=env, check=True, capture_output=True, text=True).stdout))
        other, out = (_fastest(runs[k]) for k in ("other", "this"))
    else:
        out = measure(args)
    if args.against:
        _print(f"against {args.against}", other)
    _print("this copy", out)
    if args.against:
        for a, b in zip(other["rows"], out["rows"], strict=True):
            differ = [i for i, (x, y) in enumerate(zip(a["verdicts"], b["verdicts"], strict=True))
                      if x != y]
            print(f"{b['name']}: time ratio (this / other) median {b['ms_median'] / a['ms_median']:.2f}, "
                  f"mean {b['ms_mean'] / a['ms_mean']:.2f}; verdicts differ on {len(differ)} "
                  f"checks {differ[:10]}")


if __name__ == "__main__":
    main()

"""This tree against an earlier revision of dvc_pin, in the same run: the build and the paths.

A figure in seconds depends on the host's speed, which varies from day to day
(:mod:`_host`); a figure measured in the same run against an older revision does not.
This benchmark exports ``REV`` (``git archive``) into a temporary folder and times both
trees in child interpreters, alternately (``REV``, this tree, ``REV``, ...), so that a
drift of the host's speed during the run falls on both alike:

- **build**: the eager 1000/100 roadmap in the bin-picking cell with each tree's defaults
  (``Roadmap.build(robot, scene, CollisionChecker(robot, scene))``): total seconds, edges
  tried and kept;
- **paths**: the UR5 among three boxes with self-collision (``bench_collision_hpp``'s
  paths, drawn once by this tree and given to both), each path by ``check`` on the CPU
  clock after a warm-up path: mean and median ms, and the share of the total time taken
  by the slowest 1 % of the paths, on hulls and on meshes (an older tree without the
  ``geometry`` option gets ``convex_hulls``; its meshes are its exact distances).

Printed: each run's figures, then per figure the ratio of this tree's median run to
``REV``'s. Needs ``git`` and this repository's history.

Run: ``python benchmarks/bench_revisions.py REV [--what build paths] [--rounds 2] [--paths 1000]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from bench_collision_hpp import free_paths

from dvc_pin import CollisionChecker, load_scene

ROOT = Path(__file__).resolve().parent.parent

_DRIVER = r'''
import gc, inspect, json, sys, time
import numpy as np
from dvc_pin import CollisionChecker, Roadmap, load_scene
what = sys.argv[1]
if what == "build":
    scene = load_scene("bin_picking")
    t = time.perf_counter()
    roadmap = Roadmap.build(scene.robot, scene, CollisionChecker(scene.robot, scene), n_vertices=1000,
                            k_neighbours=100, progress=False)
    total = time.perf_counter() - t
    print(json.dumps({"build s": total, "edges tried": roadmap.stats.edges_tried,
                      "edges kept": roadmap.stats.edges_kept}))
else:
    geometry, paths = sys.argv[2], np.load(sys.argv[3])
    scene = load_scene("ur5_boxes")
    if "geometry" in inspect.signature(CollisionChecker.__init__).parameters:
        checker = CollisionChecker(scene.robot, scene, self_collision=True, geometry=geometry)
    else:
        checker = CollisionChecker(scene.robot, scene, self_collision=True, convex_hulls=geometry == "hull")
    checker.check(paths["warm_a"], paths["warm_b"])
    checker.endpoint_cache.clear()
    gc.collect()
    gc.freeze()
    A, B = paths["a"], paths["b"]
    T, free = np.empty(len(A)), 0
    for i in range(len(A)):
        t = time.process_time()
        free += checker.check(A[i], B[i]).collision_free
        T[i] = time.process_time() - t
    slow = np.sort(T)[::-1][: max(1, len(T) // 100)]
    print(json.dumps({f"{geometry} mean ms": 1e3 * T.mean(), f"{geometry} median ms": 1e3 * np.median(T),
                      f"{geometry} slow 1 %": slow.sum() / T.sum(), f"{geometry} free": free}))
'''


def export(rev: str, folder: Path) -> Path:
    """The tree of ``rev`` written under ``folder`` (``git archive``)."""
    target = folder / rev.replace("/", "_")
    target.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(target)], input=archive, check=True)
    return target


def run(tree: Path, *args: str) -> dict:
    """The driver's figures for one tree (a child interpreter importing that tree's dvc_pin)."""
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tree), "HOME": str(tree)}
    out = subprocess.run([sys.executable, "-c", _DRIVER, *args], env=env, check=True, capture_output=True,
                         text=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("rev", help="the earlier revision (a commit, tag or branch of this repository)")
    parser.add_argument("--what", nargs="+", choices=("build", "paths"), default=["build", "paths"])
    parser.add_argument("--rounds", type=int, default=2, help="runs of each tree, alternately")
    parser.add_argument("--paths", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        trees = {args.rev: export(args.rev, folder), "this tree": ROOT}
        jobs = []
        if "build" in args.what:
            jobs.append(("build",))
        if "paths" in args.what:
            rng = np.random.default_rng(args.seed)
            scene = load_scene("ur5_boxes")
            mesh = CollisionChecker(scene.robot, scene, self_collision=True, geometry="mesh")
            paths = free_paths(scene.robot, mesh, rng, args.paths)
            warm = free_paths(scene.robot, mesh, rng, 1)[0]
            while not mesh.check(*warm).collision_free:
                warm = free_paths(scene.robot, mesh, rng, 1)[0]
            file = folder / "paths.npz"
            np.savez(file, a=np.array([a for a, _ in paths]), b=np.array([b for _, b in paths]),
                     warm_a=warm[0], warm_b=warm[1])
            jobs += [("paths", "hull", str(file)), ("paths", "mesh", str(file))]
        figures: dict[str, dict[str, list[float]]] = {name: {} for name in trees}
        for round_ in range(args.rounds):
            for job in jobs:
                for name, tree in trees.items():
                    found = run(tree, *job)
                    shown = ", ".join(f"{k} {v:.4g}" for k, v in found.items())
                    print(f"round {round_ + 1}, {name}: {shown}", flush=True)
                    for key, value in found.items():
                        figures[name].setdefault(key, []).append(value)
    print(f"\nthis tree / {args.rev} (median runs):")
    for key, values in figures["this tree"].items():
        ours, theirs = np.median(values), np.median(figures[args.rev][key])
        print(f"  {key:<18} {theirs:10.4g} -> {ours:10.4g}   ratio {ours / theirs:.3f}")


if __name__ == "__main__":
    main()

"""Certified collision on hulls and meshes, side by side with HPP's continuous validation.

The UR5 of ``scenes/ur5_boxes.yaml`` among three boxes, self-collision on, random
straight paths between configurations free on the meshes (seeded). Timed path by path,
interleaved, in one process:

- ``hull``: dvc_pin, ``geometry="hull"`` (robot meshes replaced by their convex hulls);
- ``mesh``: dvc_pin, ``geometry="mesh"`` (the default: the hull-first cascade of
  :mod:`dvc_pin.collision.mesh_bounds`);
- ``mesh, exact``: the same checker with every mesh clearance from coal's exact mesh
  distance (what ``convex_hulls=False`` did before the cascade);
- ``HPP Progressive(0.001)`` and ``HPP Dichotomy(0)`` (hpp-core's continuous validation,
  on the meshes), when ``pyhpp`` imports; skipped with a message otherwise. Run HPP's
  Python with its libraries on the path (``LD_LIBRARY_PATH=<site>/cmeel.prefix/lib
  ROS_PACKAGE_PATH=<site>/cmeel.prefix/share``).

``dvc_pin ..., at once``: the same paths certified by one ``check_many`` call
(:mod:`dvc_pin.collision.batch`, the way a roadmap build checks its edges), on a fresh
checker (no remembered ends), fastest of ``--rounds``: its mean ms per path is the
call's time over the paths, and its verdicts must equal the path-by-path ones (a
mismatch is printed). It has no per-path times, so no median or slowest-1% figure.

Before the timed loop every method checks one more collision-free path (HPP 9.0.2 throws
``boost::bad_get`` and aborts when the first path it validates collides), untimed, not among
the timed ones (first-call costs: each checker's per-thread Pinocchio data, coal's and
numpy's first calls; HPP's too), and the checkers' remembered segment ends are then
cleared, so no method's first timed path carries a warm-up and every method starts alike.
The objects alive then (the imported modules', the models', ~87,000) are moved out of the
garbage collector's reach (``gc.freeze``): a full collection scans them all (~50 ms here),
and one falling inside a path's timing made that path the slowest of 1000 (75 ms, 61 of
them the collection, on a path of 15). Collections still run, over the objects the checks
make, for every method alike.

Printed per method: mean and median ms per path, the per-path time ratio to HPP
Progressive (median) and the ratio of the means, the share of the total time taken by
the slowest 1% of paths, coal queries per path and µs per query (dvc_pin), and how many
paths each says are free. Soundness: every path some method calls free is re-checked
by coal's exact mesh collision test at ``--dense`` evenly spaced configurations; an
*unsound* verdict is "free" on a path with a colliding sample (on hulls too: a hull
encloses its mesh, so hull-free must be mesh-free). Run:

    python benchmarks/bench_collision_hpp.py [--paths 200] [--dense 2000] [--seed 0] [--no-exact]
        [--clock cpu]

``--clock cpu`` times with the process's CPU time (``time.process_time``) instead of the
wall clock: on a shared machine the wall clock also counts the time other processes hold
the core, which swings a single path's time by 2× and moves the slowest-1% share.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time

import numpy as np
import pinocchio as pin

from dvc_pin import CollisionChecker, load_scene

_KEEP: list = []  # HPP objects live until the process ends (freeing them may crash)


def hpp_validators(scene):
    """HPP's Progressive and Dichotomy validations of the scene, or None (with a message)."""
    try:
        import pyhpp.core as hpp_core
        import pyhpp.pinocchio as hpp_pinocchio
        import pyhpp.pinocchio.urdf as hpp_urdf
    except ImportError as exc:
        print(f"(HPP skipped: pyhpp does not import here: {exc})")
        return None
    robot = scene.robot
    device = hpp_pinocchio.Device(robot.name)
    urdf, srdf = str(robot.urdf_path), str(robot.srdf_path)
    hpp_urdf.loadModel(device, 0, "", "anchor", urdf, srdf, pin.SE3.Identity())
    gm = device.geomModel()
    n_robot = gm.ngeoms
    for obstacle in scene.obstacles:
        go = pin.GeometryObject(obstacle.name, 0, 0, obstacle.placement, obstacle.geometry)
        k = gm.addGeometryObject(go)
        for a in range(n_robot):
            if gm.geometryObjects[a].parentJoint != 0:
                gm.addCollisionPair(pin.CollisionPair(a, k))
    problem = hpp_core.Problem(device)
    steer = hpp_core.Straight(problem)
    print(f"HPP: {len(gm.collisionPairs)} pairs (its SRDF's self pairs and the obstacle pairs)")
    validators = {
        "HPP Progressive(0.001)": hpp_core.Progressive(device, 0.001),
        "HPP Dichotomy(0)": hpp_core.Dichotomy(device, 0.0),
    }
    _KEEP.extend((device, problem, steer, validators))  # HPP holds weak references: keep them alive
    return steer, validators


def warm_up(checkers, hpp, q_a, q_b):
    """Check one path with every method, untimed, then forget the checkers' remembered ends."""
    for checker in checkers.values():
        checker.check(q_a, q_b)
        checker.endpoint_cache.clear()
    if hpp:
        steer, validators = hpp
        for validator in validators.values():
            validator.validate(steer.steer(q_a, q_b), False)


def free_paths(robot, checker, rng, n):
    qs = []
    while len(qs) < 2 * n:
        q = robot.random_configuration(rng)
        if checker.is_valid(q):
            qs.append(q)
    return list(zip(qs[::2], qs[1::2], strict=True))


def dense_collides(checker, q_a, q_b, steps):
    """Does some of ``steps`` evenly spaced configurations collide (coal's exact mesh test)?"""
    model, data, gm, gd = checker.model, checker.data, checker.geometry_model, checker.geometry_data
    dq = q_b - q_a
    return any(
        pin.computeCollisions(model, data, gm, gd, q_a + s * dq, True) for s in np.linspace(0.0, 1.0, steps)
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--paths", type=int, default=200, help="random straight paths")
    parser.add_argument("--dense", type=int, default=2000, help="samples of the soundness re-check")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the at-once timing (fastest kept)")
    parser.add_argument("--no-exact", action="store_true", help="skip the exact-mesh column (slow)")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="wall clock (default) or the process's CPU time")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    scene = load_scene("ur5_boxes")
    robot = scene.robot
    hull = CollisionChecker(robot, scene, self_collision=True, geometry="hull")
    mesh = CollisionChecker(robot, scene, self_collision=True, geometry="mesh")
    exact = CollisionChecker(robot, scene, self_collision=True, geometry="mesh")
    exact.pair_distances.refine_below = exact.pair_distances.exact_below = np.inf  # every mesh pair exact
    checkers = {"dvc_pin hull": hull, "dvc_pin mesh": mesh, "dvc_pin mesh, exact": exact}
    if args.no_exact:
        del checkers["dvc_pin mesh, exact"]
    paths = free_paths(robot, mesh, rng, args.paths)
    warm_path = free_paths(robot, mesh, rng, 1)[0]  # drawn after the timed ones: they are unchanged
    while not mesh.check(*warm_path).collision_free:  # (HPP 9.0.2 aborts if its first path collides)
        warm_path = free_paths(robot, mesh, rng, 1)[0]
    hpp = hpp_validators(scene)
    warm_up(checkers, hpp, *warm_path)
    tiers_before = mesh.pair_distances.tier_counts()
    gc.collect()
    gc.freeze()  # the setup's objects: no full collection scans them inside a path's timing
    names = list(checkers) + (list(hpp[1]) if hpp else [])
    times = {k: np.zeros(len(paths)) for k in names}
    free = {k: np.zeros(len(paths), dtype=bool) for k in names}
    queries = {k: np.zeros(len(paths)) for k in checkers}
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    for i, (q_a, q_b) in enumerate(paths):
        for name, checker in checkers.items():
            t = clock()
            result = checker.check(q_a, q_b)
            times[name][i] = clock() - t
            free[name][i] = result.collision_free
            queries[name][i] = result.distances_computed
        if hpp:
            steer, validators = hpp
            for name, validator in validators.items():
                t = clock()
                ok, _, _ = validator.validate(steer.steer(q_a, q_b), False)
                times[name][i] = clock() - t
                free[name][i] = ok

    reference = "HPP Progressive(0.001)" if hpp else "dvc_pin hull"
    n_slow = max(1, len(paths) // 100)
    print(f"\n== UR5 among three boxes, self-collision, {len(paths)} paths, "
          f"{mesh.n_channels} pairs (dvc_pin); ratios against {reference}; {args.clock} clock; "
          f"slow 1% = the share of the {n_slow} slowest paths")
    print(f"{'method':<26}{'mean ms':>9}{'median ms':>11}{'ratio med':>11}{'ratio mean':>12}"
          f"{'slow 1%':>9}{'queries':>9}{'us/query':>10}{'free':>6}")
    ref = times[reference]
    for name in names:
        t = times[name]
        slow = np.sort(t)[-n_slow:].sum() / t.sum()
        q = queries.get(name)
        per_query = f"{1e6 * t.sum() / q.sum():>10.1f}" if q is not None and q.sum() else f"{'-':>10}"
        n_queries = f"{q.mean():>9.0f}" if q is not None else f"{'-':>9}"
        print(f"{name:<26}{1e3 * t.mean():>9.3f}{1e3 * np.median(t):>11.3f}{np.median(t / ref):>11.2f}"
              f"{t.mean() / ref.mean():>12.2f}{100 * slow:>8.1f}%{n_queries}{per_query}"
              f"{int(free[name].sum()):>6}")
    Q_a = np.array([p[0] for p in paths])
    Q_b = np.array([p[1] for p in paths])
    for geometry in ("hull", "mesh"):
        name = f"dvc_pin {geometry}"
        best, rows = np.inf, None
        for _ in range(max(1, args.rounds)):
            fresh = CollisionChecker(robot, scene, self_collision=True, geometry=geometry)
            t = clock()
            rows = fresh.check_many(Q_a, Q_b)
            best = min(best, clock() - t)
        at_once = rows[:, 0].astype(bool)
        same = "same verdicts" if np.array_equal(at_once, free[name]) else (
            f"VERDICTS DIFFER on {int((at_once != free[name]).sum())} paths")
        mean = best / len(paths)
        print(f"{name + ', at once':<26}{1e3 * mean:>9.3f}{'-':>11}{'-':>11}{mean / ref.mean():>12.2f}"
              f"{'-':>9}{rows[:, 2].mean():>9.0f}{1e6 * best / rows[:, 2].sum():>10.1f}"
              f"{int(at_once.sum()):>6}  ({same})")
    h1, h2, h3 = (n - n0 for n, n0 in zip(mesh.pair_distances.tier_counts(), tiers_before, strict=True))
    print(f"mesh cascade: {h1} hull distances, {h2} mesh collision bounds ({100 * h2 / max(h1, 1):.1f}%), "
          f"{h3} exact mesh distances ({100 * h3 / max(h1, 1):.2f}%)")
    lost = int((free["dvc_pin mesh"] & ~free["dvc_pin hull"]).sum())
    print(f"free on the meshes but not on the hulls: {lost} of {int(free['dvc_pin mesh'].sum())}")

    claimed = np.zeros(len(paths), dtype=bool)
    for name in names:
        claimed |= free[name]
    t = clock()
    colliding = np.zeros(len(paths), dtype=bool)
    for i in np.flatnonzero(claimed):
        colliding[i] = dense_collides(mesh, *paths[i], args.dense)
    print(f"dense re-check ({args.dense} samples, coal's mesh test) of {int(claimed.sum())} paths "
          f"called free, {clock() - t:.1f} s: {int(colliding.sum())} collide")
    for name in names:
        print(f"  unsound verdicts, {name}: {int((free[name] & colliding).sum())}")


if __name__ == "__main__":
    main()
    sys.stdout.flush()
    os._exit(0)  # HPP's bindings may crash while Python tears down; the figures are printed

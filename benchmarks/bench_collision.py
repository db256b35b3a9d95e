"""Certified collision checking against dense discrete checking: Eq. (1) tests, queries and times.

Two workloads, both on straight joint-space segments between collision-free
configurations (seeded):

- ``bin``: the IRB6600 of ``scenes/bin_picking.yaml``, segments near the bin (the tool
  in the scene's sampling volume), obstacles only (the paper's PRM edges);
- ``ur5``: the UR5 of ``scenes/ur5_boxes.yaml`` among three boxes, endpoints uniform
  over the whole joint range, self-collision on.

Random segments rarely share ends, so the checker's memory of segment ends (a roadmap
vertex ends many edges) saves little here; ``benchmarks/bench_roadmap.py`` measures it
on a roadmap. For each segment: the certified check (``bound="tight"``, ``"exact"``, ``"independent"``) and a
discrete check at 0.01 rad resolution (``ceil(max|Δq| / 0.01)`` steps, coal's exact
collision test at each, stopping at the first hit), timed in the same run. A
collision the certified check finds (at a witness configuration that really collides)
but the discrete check steps over is a *miss* of the discrete check. Run:

    python benchmarks/bench_collision.py [--bin 500] [--ur5 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from dvc_pin import CollisionChecker, load_scene

BOUNDS = ("tight", "exact", "independent")


def near_bin_segments(scene, checker, rng, n):
    robot = scene.robot
    centre = scene.configurations["approach"]
    spread = np.array([0.7, 0.5, 0.6, 1.5, 0.9, 1.5])
    qs = []
    while len(qs) < 2 * n:
        q = np.clip(centre + rng.uniform(-1, 1, 6) * spread, robot.lower, robot.upper)
        if scene.sampling_volume.contains(robot.fk(q, scene.tool_frame).translation) and checker.is_valid(q):
            qs.append(q)
    return list(zip(qs[::2], qs[1::2], strict=True))


def whole_range_segments(robot, checker, rng, n):
    qs = []
    while len(qs) < 2 * n:
        q = robot.random_configuration(rng)
        if checker.is_valid(q):
            qs.append(q)
    return list(zip(qs[::2], qs[1::2], strict=True))


def discrete_check(checker, q_a, q_b, resolution=0.01):
    """Collision-free at every step of ``resolution`` rad? Returns (free, configurations)."""
    model, data, gm, gd = checker.model, checker.data, checker.geometry_model, checker.geometry_data
    dq = q_b - q_a
    steps = max(1, int(np.ceil(np.abs(dq).max() / resolution)))
    for k in range(steps + 1):
        if pin.computeCollisions(model, data, gm, gd, q_a + (k / steps) * dq, True):
            return False, k + 1
    return True, steps + 1


def run(name, checkers, segments):
    """Time every method on each segment in turn (interleaved, so load changes hit all alike)."""
    reference = checkers["tight"]
    elapsed = dict.fromkeys(checkers, 0.0)
    results = {k: [] for k in checkers}
    t_discrete = 0.0
    discrete = []
    clock = time.perf_counter
    for q_a, q_b in segments:
        for kind, checker in checkers.items():
            t = clock()
            results[kind].append(checker.check(q_a, q_b))
            elapsed[kind] += clock() - t
        t = clock()
        discrete.append(discrete_check(reference, q_a, q_b))
        t_discrete += clock() - t
    rows = {k: (elapsed[k], results[k]) for k in checkers}
    n = len(segments)
    free = [r.collision_free for r in rows["tight"][1]]
    real = [
        (not r.collision_free) and r.reason == "collision" and reference.in_collision(r.witness.q)
        for r in rows["tight"][1]
    ]
    misses = sum(1 for hit, (d_free, _) in zip(real, discrete, strict=True) if hit and d_free)
    d_free_count = sum(d for d, _ in discrete)
    print(
        f"\n== {name}: {n} segments, {reference.n_channels} pairs, "
        f"{sum(free)} certified free, {sum(real)} with a confirmed collision, "
        f"{n - sum(free) - sum(real)} other (grazing / cap)"
    )
    print(
        f"{'check':<26}{'ms/segment':>12}{'Eq.(1) tests':>14}{'dist. queries':>15}"
        f"{'computed':>10}{'configs':>10}"
    )
    for kind, (elapsed, results) in rows.items():
        print(
            f"{'certified, ' + kind:<26}{1e3 * elapsed / n:>12.3f}"
            f"{np.mean([r.evaluations for r in results]):>14.1f}"
            f"{np.mean([r.distance_queries for r in results]):>15.1f}"
            f"{np.mean([r.distances_computed for r in results]):>10.1f}"
            f"{np.mean([r.certificate.samples for r in results]):>10.1f}"
        )
    print(
        f"{'discrete, 0.01 rad':<26}{1e3 * t_discrete / n:>12.3f}{'-':>14}"
        f"{'(collision tests)':>15}{'':>10}{np.mean([c for _, c in discrete]):>10.1f}"
    )
    print(
        "(dist. queries: pair distances each check used; computed: those coal computed, the "
        "rest remembered segment ends)"
    )
    for kind, (elapsed, _) in rows.items():
        print(f"time ratio discrete / certified ({kind}): {t_discrete / elapsed:.2f}")
    print(
        f"discrete says free: {d_free_count}; collisions it misses: {misses} "
        f"(of {sum(real)} confirmed by the certified check's witness)"
    )
    free_times = [r.certificate.samples for r, f in zip(rows["tight"][1], free, strict=True) if f]
    if free_times:
        print(f"certified-free segments only: mean configurations {np.mean(free_times):.1f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", type=int, default=500, help="IRB6600 segments near the bin")
    parser.add_argument("--ur5", type=int, default=200, help="UR5 whole-range segments")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)

    scene = load_scene("bin_picking")
    checkers = {k: CollisionChecker(scene.robot, scene, bound=k) for k in BOUNDS}
    segments = near_bin_segments(scene, checkers["tight"], rng, args.bin)
    run("IRB6600 near the bin (obstacles only)", checkers, segments)

    scene = load_scene("ur5_boxes")
    checkers = {k: CollisionChecker(scene.robot, scene, self_collision=True, bound=k) for k in BOUNDS}
    segments = whole_range_segments(scene.robot, checkers["tight"], rng, args.ur5)
    run("UR5 among three boxes, whole joint range, self-collision", checkers, segments)


if __name__ == "__main__":
    main()

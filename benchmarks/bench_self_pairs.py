"""Which link pairs of a scene's robot touch, measured over the whole joint range.

For every pair of robot geometries on different bodies (adjacent ones too, marked), the
coal distance at q = 0 and its minimum, maximum and fraction of contacts (distance <= 0)
over configurations drawn uniformly within the joint limits. These are the figures behind
``robots/irb6600/irb6600.srdf`` (its README's table). Sampling shows a pair can collide;
it cannot show one never does.

Run: ``python benchmarks/bench_self_pairs.py [--scene bin_picking --samples 20000 --seed 0]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from dvc_pin.scene import load_scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default="bin_picking")
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    robot = load_scene(args.scene).robot
    model = robot.model
    gm = robot.collision_model.copy()
    objects = list(gm.geometryObjects)
    pairs = [(a, b) for a in range(len(objects)) for b in range(a + 1, len(objects))
             if objects[a].parentJoint != objects[b].parentJoint]
    for a, b in pairs:
        gm.addCollisionPair(pin.CollisionPair(a, b))
    data, gdata = model.createData(), pin.GeometryData(gm)

    def distances(q: np.ndarray) -> np.ndarray:
        pin.computeDistances(model, data, gm, gdata, q)
        return np.array([r.min_distance for r in gdata.distanceResults])

    rng = np.random.default_rng(args.seed)
    qs = rng.uniform(robot.lower, robot.upper, (args.samples, robot.nq))
    t0 = time.perf_counter()
    D = np.array([distances(q) for q in qs])
    elapsed = time.perf_counter() - t0
    d0 = distances(np.zeros(robot.nq))
    parents = list(model.parents)
    print(f"{args.scene}: {robot.name}, {len(pairs)} pairs, {args.samples} configurations "
          f"(seed {args.seed}) in {elapsed:.1f} s; distances [m], negative = penetration")
    print(f"{'pair':<32} {'adjacent':>8} {'q = 0':>8} {'min':>8} {'max':>8} {'contact':>8}")
    for k, (a, b) in enumerate(pairs):
        ja, jb = objects[a].parentJoint, objects[b].parentJoint
        adjacent = parents[ja] == jb or parents[jb] == ja
        name = f"{objects[a].name} / {objects[b].name}"
        print(f"{name:<32} {'yes' if adjacent else '':>8} {d0[k]:+8.4f} {D[:, k].min():+8.4f} "
              f"{D[:, k].max():+8.4f} {np.mean(D[:, k] <= 0):8.2%}")


if __name__ == "__main__":
    main()

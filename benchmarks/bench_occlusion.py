"""Line-of-sight figures in the bin cell: certified occlusion-aware vs frustum-only vs sampled.

Run: ``python benchmarks/bench_occlusion.py`` (about a minute). On seeded random segments
of the bin cell's IRB6600 between two views of the pick point (the camera 0.7–1.2 m
from it, 17°–52° above the horizon, from the robot's side: low views see it over the
bin's near wall, or do not), prints

1. time per check of the frustum-only check, the occlusion-aware check
   (``occlusion=True``) and a sampled check that tests the frustum and casts the sight
   segment against every occluder at 200 evenly spaced configurations, all on the same
   segments; the occlusion-aware check's Eq. (1) tests;
2. the share of segments the frustum-only check certifies as visible that are in fact
   occluded somewhere (ground truth: the same sight test at 2001 samples), and how many
   the 200-sample check calls visible although they are not.

Not occluders: the camera's own body (``link_6``, the camera's housing and the tool on
it) and its touch link ``link_4`` (its convex hull, the wrist fork, encloses the flange
where the camera sits): :func:`dvc_pin.cli._occlusion.sight_exclusions`, the cell's
default. (Naming only ``link_4`` and ``link_6`` leaves the housing in front of the lens
an occluder, and every view hidden.)
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from dvc_pin import PinholeCamera, VisibilityChecker, load_scene, solve_ik
from dvc_pin.cli._occlusion import sight_exclusions
from dvc_pin.errors import IKError


def look_at(scene, position, rng):
    """A configuration whose camera sits at ``position`` looking at the pick point (or None)."""
    P = scene.targets["pick"]
    z = (P - position) / np.linalg.norm(P - position)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    pose = pin.SE3(np.column_stack([x, np.cross(z, x), z]), np.asarray(position, dtype=float))
    try:
        return solve_ik(scene.robot, scene.camera_frame, pose, scene.configurations["approach"],
                        position_tolerance=1e-4, rotation_tolerance=1e-3, restarts=2,
                        seed=int(rng.integers(1 << 30))).q
    except IKError:
        return None


def segments(scene, n, seed):
    """``n`` segments between two random views of the pick point."""
    rng = np.random.default_rng(seed)
    P = scene.targets["pick"]
    out = []
    while len(out) < n:
        ends = []
        for _ in range(2):
            azimuth = np.pi + rng.uniform(-0.9, 0.9)
            elevation = rng.uniform(0.3, 0.9)
            d = rng.uniform(0.7, 1.2)
            c = P + d * np.array([np.cos(elevation) * np.cos(azimuth),
                                  np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
            ends.append(look_at(scene, c, rng))
        if ends[0] is not None and ends[1] is not None:
            out.append((ends[0], ends[1]))
    return out


def sampled(checker, q_a, q_b, P, n):
    """The frustum and the sight segment tested at ``n`` evenly spaced configurations."""
    s = np.linspace(0.0, 1.0, n)
    qs = q_a + s[:, None] * (q_b - q_a)
    in_view = checker.camera.frustum.clearance(checker.target_in_camera_batch(qs, P)) > 0
    sight = checker.sight
    data, geometry_data = checker._sight_data()
    occluders = list(range(sight.n_occluders))
    clear = np.array([min(sight.distances(sight.sample(q, data, geometry_data), P, 0.0, occluders)) > 0
                      for q in qs])
    return bool(in_view.all() and clear.all()), bool(clear.all())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    scene = load_scene("bin_picking")
    camera = PinholeCamera.paper()
    P = scene.targets["pick"]
    plain = VisibilityChecker(scene.robot, camera, frame=scene.camera_frame)
    aware = VisibilityChecker(scene.robot, camera, frame=scene.camera_frame, scene=scene,
                              occlusion=True, sight_excluded_links=sight_exclusions(scene))
    rows = []
    for q_a, q_b in segments(scene, args.segments, args.seed):
        t0 = time.perf_counter()
        r_plain = plain.check(q_a, q_b, P)
        t1 = time.perf_counter()
        r_aware = aware.check(q_a, q_b, P)
        t2 = time.perf_counter()
        visible_200, _ = sampled(aware, q_a, q_b, P, 200)
        t3 = time.perf_counter()
        _, truly_clear = sampled(aware, q_a, q_b, P, 2001)
        if r_aware.visible and not truly_clear:
            raise AssertionError("certified visible but occluded at a sample")
        rows.append((r_plain.visible, r_aware.visible, visible_200, truly_clear, r_aware.evaluations,
                     t1 - t0, t2 - t1, t3 - t2))
    n = len(rows)
    plain_visible = [r for r in rows if r[0]]
    hidden = [r for r in plain_visible if not r[3]]
    certified = [r for r in rows if r[1]]
    sampled_wrong = [r for r in rows if r[2] and not r[3]]
    ms = 1e3
    print(f"{n} bin-cell segments between two views of the pick point (seed {args.seed})")
    print(f"  frustum-only check        {ms * statistics.mean(r[5] for r in rows):7.2f} ms per check, "
          f"{len(plain_visible)} certified visible")
    print(f"  occlusion-aware check     {ms * statistics.mean(r[6] for r in rows):7.2f} ms per check, "
          f"{len(certified)} certified visible and unoccluded, "
          f"{statistics.mean(r[4] for r in rows):.0f} Eq. (1) tests per check")
    print(f"  200-sample ray check      {ms * statistics.mean(r[7] for r in rows):7.2f} ms per check, "
          f"{sum(r[2] for r in rows)} called visible")
    if certified:
        ratio = statistics.mean(r[6] for r in certified) / statistics.mean(r[7] for r in certified)
        print(f"  on the segments that stay visible: certified / 200-sample time = {ratio:.2f}")
    share = len(hidden) / len(plain_visible) if plain_visible else float("nan")
    print(f"  frustum-only visible but occluded (2001-sample truth): {len(hidden)} of "
          f"{len(plain_visible)} ({100 * share:.0f} %)")
    print(f"  200-sample check visible but occluded: {len(sampled_wrong)}")


if __name__ == "__main__":
    main()

"""Visibility checking figures: the paper's Experiments 1–3 and certified vs sampled checks.

Run: ``python benchmarks/bench_visibility.py`` (about a minute). Prints

1. Eq. (1) evaluations, kinematics calls and time per check on Experiments 1–3 for
   ``bound="paper"`` and ``bound="tight"``, beside the paper's counts and the floor that
   bisecting with the *exact* arc length (an oracle, measured here by dense sampling)
   gives;
   and with the optional derivative test (its tests counted apart);
2. on 500 seeded random IRB6600 segments with the target in view at both ends (half
   with a random target in view along the way, half with a target that grazes a face
   tangentially somewhere, 1 µm to 3 mm (log-uniform) inside or outside it), the
   certified check against a sampling-based constraint that tests 200 evenly spaced
   configurations (the MoveIt-style resolution): time ratio, and how many segments the
   sampling calls visible while the target leaves (ground truth: 20 001 samples).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from dvc_pin import PinholeCamera, VisibilityChecker, load_robot, paper_experiments
from dvc_pin.certifier import Provider, certify


class ExactLengthOracle(Provider):
    """The checker's clearances with ℓ = the measured arc length (a floor, not a bound)."""

    n_channels = 1

    def __init__(self, checker, target, samples=2001):
        self.inner = checker.provider(target)
        self.checker, self.target, self.samples = checker, target, samples

    def channel_name(self, channel):
        return "frustum"

    def evaluate(self, q, channels, s):
        return self.inner.evaluate(q, channels, s)

    def bound(self, q_a, pa, q_b, pb, channels):
        s = np.linspace(0.0, 1.0, self.samples)
        p = self.checker.target_in_camera_batch(q_a + s[:, None] * (q_b - q_a), self.target)
        return (float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()),)


def time_check(checker, e, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        checker.check(e.q_start, e.q_end, e.target)
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def experiments(robot, camera, repeat):
    print("== Paper §V-A, IRB6600, camera = tool0, f = 500 px, 640x480 ==")
    checkers = {b: VisibilityChecker(robot, camera, bound=b) for b in ("paper", "tight")}
    deriv = VisibilityChecker(robot, camera, bound="tight", derivative_test=True)
    head = (f"{'':<14}{'paper':>6}{'floor':>6}{'Eq.4':>6}{'tight':>6}{'paper/tight':>12}"
            f"{'tight/floor':>12}{'FK Eq.4':>8}{'FK tight':>9}{'µs/check':>9}{'median':>8}"
            f"{'µs/eval':>8}{'+deriv: Eq.1+d':>16}{'FK':>4}{'µs':>6}")
    print(head)
    for e in paper_experiments():
        r = {b: c.check(e.q_start, e.q_end, e.target) for b, c in checkers.items()}
        rd = deriv.check(e.q_start, e.q_end, e.target)
        floor = certify(ExactLengthOracle(checkers["tight"], e.target), e.q_start, e.q_end)
        best, med = time_check(checkers["tight"], e, repeat)
        best_d, _ = time_check(deriv, e, repeat)
        assert r["tight"].visible == e.paper_visible == r["paper"].visible == rd.visible
        both = f"{rd.evaluations}+{rd.derivative_tests}"
        print(f"{e.name:<14}{e.paper_evaluations:>6}{floor.evaluations:>6}"
              f"{r['paper'].evaluations:>6}{r['tight'].evaluations:>6}"
              f"{e.paper_evaluations / r['tight'].evaluations:>12.1f}"
              f"{r['tight'].evaluations / floor.evaluations:>12.2f}"
              f"{r['paper'].kinematics_calls:>8}{r['tight'].kinematics_calls:>9}"
              f"{1e6 * best:>9.0f}{1e6 * med:>8.0f}{1e6 * best / r['tight'].evaluations:>8.1f}"
              f"{both:>16}{rd.kinematics_calls:>4}{1e6 * best_d:>6.0f}")
    print("paper = the paper's count; floor = bisection with the exact arc length (oracle);")
    print("Eq.4 / tight = Eq. (1) tests with bound='paper' / 'tight'; FK = kinematics calls;")
    print("µs = best of the repeats; +deriv = tight with derivative_test=True: Eq. (1) tests +")
    print("derivative tests. Targets: tight <= paper/3 (117, 1194, 28), aim <= 2 x floor")


def tangent_graze(robot, camera, frame_id, q, dq, face, rng):
    """A target on a frustum face at q whose camera-frame velocity runs along the face."""
    data = robot.model.createData()
    J = pin.computeFrameJacobian(robot.model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    pose = data.oMf[frame_id]
    R, c = pose.rotation, pose.translation
    V, W = R.T @ (J[:3] @ dq), R.T @ (J[3:] @ dq)
    n = camera.frustum.normals[face]
    corners = camera.corner_directions()
    u, w = corners[face], corners[(face + 1) % 4]
    m = np.cross(n, W)  # d/ds (n . p) = -n.V - p.(n x W) = 0 on the line below
    alpha = rng.uniform(0.3, 2.5)
    if abs(w @ m) < 1e-9:
        return None
    beta = (-(n @ V) - alpha * (u @ m)) / (w @ m)
    if not 0.0 < beta < 2.5:
        return None
    return c + R @ (alpha * u + beta * w), R @ n


def random_cases(robot, checker, camera, rng, n):
    cases = []
    x0, x1, y0, y1 = camera.image_bounds
    frame_id = checker.chain.frame_id
    while len(cases) < n:
        q_a = robot.random_configuration(rng)
        q_b = q_a + 10 ** rng.uniform(-1.5, -0.3) * (robot.random_configuration(rng) - q_a)
        s0 = rng.uniform(0.05, 0.95)
        q0 = q_a + s0 * (q_b - q_a)
        if len(cases) % 2 == 0:
            pose = robot.fk(q0, checker.frame)
            p = camera.ray(rng.uniform(x0, x1), rng.uniform(y0, y1)) * rng.uniform(0.3, 3.0)
            target = pose.rotation @ p + pose.translation
        else:
            found = tangent_graze(robot, camera, frame_id, q0, q_b - q_a, int(rng.integers(4)), rng)
            if found is None:
                continue
            depth = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-6, -2.5)  # 1 µm .. 3 mm
            target = found[0] + depth * found[1]
        if checker.is_visible(q_a, target) and checker.is_visible(q_b, target):
            cases.append((q_a, q_b, target))
    return cases


def sampled_check(robot, frame_id, data, normals, q_a, q_b, target, n=200):
    """A sampling constraint: visible iff the target is inside at n evenly spaced q."""
    dq = q_b - q_a
    model = robot.model
    for s in np.linspace(0.0, 1.0, n):
        pin.forwardKinematics(model, data, q_a + s * dq)
        pose = pin.updateFramePlacement(model, data, frame_id)
        p = (target - pose.translation) @ pose.rotation
        if (normals @ p).min() <= 0.0:
            return False
    return True


def sampling_comparison(robot, camera, n_segments, seed):
    print(f"\n== {n_segments} random IRB6600 segments: certified (tight) vs 200 samples ==")
    checker = VisibilityChecker(robot, camera, bound="tight")
    rng = np.random.default_rng(seed)
    cases = random_cases(robot, checker, camera, rng, n_segments)
    data = robot.model.createData()
    normals = camera.frustum.normals
    frame_id = checker.chain.frame_id

    deriv = VisibilityChecker(robot, camera, bound="tight", derivative_test=True)

    def timed(fn):
        out, times = [], []
        for c in cases:
            t0 = time.perf_counter()
            out.append(fn(*c))
            times.append(time.perf_counter() - t0)
        return out, np.array(times)

    certified, times_cert = timed(checker.check)
    certified_d, times_d = timed(deriv.check)
    sampled, times_samp = timed(lambda *c: sampled_check(robot, frame_id, data, normals, *c))
    t_cert, t_cert_d, t_samp = times_cert.sum(), times_d.sum(), times_samp.sum()

    s = np.linspace(0.0, 1.0, 20001)
    truth = []
    for q_a, q_b, target in cases:
        p = checker.target_in_camera_batch(q_a + s[:, None] * (q_b - q_a), target)
        truth.append(bool((camera.frustum.clearance(p) > 0).all()))
    truth = np.array(truth)
    cert_vis = np.array([r.visible for r in certified])
    samp_vis = np.array(sampled)
    evals = np.array([r.evaluations for r in certified])
    calls = np.array([r.kinematics_calls for r in certified])
    outcomes = {}
    for r in certified:
        outcomes[r.outcome.value] = outcomes.get(r.outcome.value, 0) + 1
    print(f"ground truth (20001 samples): {truth.sum()} stay in view, {(~truth).sum()} leave")
    print(f"certified: {cert_vis.sum()} visible; outcomes {outcomes}")
    print(f"  unsound (visible but leaves): {(cert_vis & ~truth).sum()}")
    print(f"  conservative (not visible, truth stays): {(~cert_vis & truth).sum()}")
    print(f"  Eq. (1) tests per segment: mean {evals.mean():.1f}, median {np.median(evals):.0f}, "
          f"max {evals.max()}; kinematics calls mean {calls.mean():.1f}")
    vis_d = np.array([r.visible for r in certified_d])
    print(f"  with derivative_test: unsound {(vis_d & ~truth).sum()}, conservative "
          f"{(~vis_d & truth).sum()}, Eq. (1) tests mean "
          f"{np.mean([r.evaluations for r in certified_d]):.1f} + derivative tests mean "
          f"{np.mean([r.derivative_tests for r in certified_d]):.1f}, kinematics calls mean "
          f"{np.mean([r.kinematics_calls for r in certified_d]):.1f}")
    print(f"200 samples: {samp_vis.sum()} visible; misses (visible but the target leaves): "
          f"{(samp_vis & ~truth).sum()} of {(~truth).sum()} that leave")
    n = len(cases)
    print(f"time: certified {1e3 * t_cert:.0f} ms ({1e6 * t_cert / n:.0f} µs/segment), "
          f"+derivative test {1e3 * t_cert_d:.0f} ms ({1e6 * t_cert_d / n:.0f} µs/segment), "
          f"200 samples {1e3 * t_samp:.0f} ms ({1e6 * t_samp / n:.0f} µs/segment)")
    print(f"ratio time(200 samples) / time(certified) = {t_samp / t_cert:.2f} "
          f"(with the derivative test: {t_samp / t_cert_d:.2f})")
    for name, sel in (("random targets", slice(0, None, 2)), ("tangent grazes", slice(1, None, 2))):
        print(f"  {name:<15} µs/segment: certified {1e6 * times_cert[sel].mean():.0f}, "
              f"+derivative {1e6 * times_d[sel].mean():.0f}, 200 samples "
              f"{1e6 * times_samp[sel].mean():.0f}; sampling misses {(samp_vis & ~truth)[sel].sum()}"
              f" of {(~truth)[sel].sum()} leaving")
    per_case_cert = np.array([r.kinematics_calls for r in certified])
    print(f"kinematics calls: certified {per_case_cert.sum()} in all, 200 samples at most {200 * n}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=50)
    parser.add_argument("--segments", type=int, default=500)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    robot = load_robot("irb6600")
    camera = PinholeCamera.paper()
    experiments(robot, camera, args.repeat)
    sampling_comparison(robot, camera, args.segments, args.seed)


if __name__ == "__main__":
    main()

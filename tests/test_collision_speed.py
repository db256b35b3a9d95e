"""The collision check's fast paths give the same bounds, verdicts and counts as the plain ones.

The engine tells the collision provider each sample's parameter ``s``
(``begin_segment``); the provider then takes a piece's joint steps as its share of the
segment's, computes the segment bound only for the pairs that need it, and remembers
the all-pair distances of segment ends. None of this may change what is certified.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from _geometry import dyadic_piece, random_segments, relative_travel, surface_points

from dvc_pin import CollisionChecker, load_robot, load_scene
from dvc_pin.certifier import Provider, certify


def _far_obstacle_scene():
    class _Obstacle:
        name = "far"
        placement = pin.SE3(np.eye(3), np.array([50.0, 0, 0]))
        geometry = coal.Sphere(0.1)

    class _Scene:
        obstacles = (_Obstacle(),)

    return _Scene()


@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_engine_path_bounds_match_the_plain_path_and_exceed_measured_travel(name):
    """On dyadic pieces, ℓ from the parameters (engine path) = ℓ from the configurations, ≥ travel."""
    robot = load_robot(name)
    checker = CollisionChecker(robot, _far_obstacle_scene(), self_collision=True, try_tight=0.0)
    model, data, gm = checker.model, checker.model.createData(), checker.geometry_model
    n_robot = checker.n_robot_geometries
    points = [surface_points(g.geometry, g.placement) for g in gm.geometryObjects[:n_robot]]
    joints = [g.parentJoint for g in gm.geometryObjects[:n_robot]]
    channels = np.arange(checker.n_channels)
    rng = np.random.default_rng(33)

    def travel(traj, g, ref):
        return relative_travel(traj, points[g], joints[g], ref)

    for q_a, q_b in random_segments(robot, rng, 60):
        provider = checker.provider()
        provider.begin_segment(q_a, q_b)
        s0, s1 = dyadic_piece(rng, 6)
        qa, qb = q_a + s0 * (q_b - q_a), q_a + s1 * (q_b - q_a)
        _, fast_a = provider.evaluate(qa, channels, s0)
        _, fast_b = provider.evaluate(qb, channels, s1)
        _, plain_a = provider.evaluate(qa, channels)
        _, plain_b = provider.evaluate(qb, channels)
        assert fast_a.exact_s and not plain_a.exact_s
        for p in (fast_a, fast_b, plain_a, plain_b):
            p.distances[:] = 1e-12  # every pair "in need": the segment bound everywhere
        fast = provider.bound(qa, fast_a, qb, fast_b, channels)
        plain = provider.bound(qa, plain_a, qb, plain_b, channels)
        np.testing.assert_allclose(fast, plain, rtol=1e-9, atol=1e-12)
        traj = []
        for s in np.linspace(0, 1, 31):
            pin.forwardKinematics(model, data, qa + s * (qb - qa))
            traj.append([pin.SE3(data.oMi[j]) for j in range(model.njoints)])
        for c, (a, b) in enumerate(checker.pairs):
            if b >= n_robot:
                measured = travel(traj, a, 0)
            else:
                measured = min(travel(traj, b, joints[a]), travel(traj, a, joints[b]))
            assert measured <= fast[c] * (1 + 1e-9) + 1e-12, (name, c, measured, fast[c])


class _BothBounds(Provider):
    """A provider computing both bounds for every pair on every piece, from configurations.

    Clearances and the radii envelope come from a provider of ``checker`` (its segment
    begun with this one's); the bounds are assembled here.
    """

    def __init__(self, checker):
        self.checker = checker
        self.inner = checker.provider()
        self.n_channels = checker.n_channels

    def channel_name(self, channel):
        return self.checker.channel_name(channel)

    def begin_segment(self, q_a, q_b):
        self.inner.begin_segment(q_a, q_b)  # the envelope of this segment, for the reference

    def evaluate(self, q, channels, s):
        return self.inner.evaluate(q, channels)  # no s: the plain path

    def bound(self, q_a, pa, q_b, pb, channels):
        c = self.checker
        steps = np.abs(q_b - q_a)[c.bounds.idx_q]
        ell = c.pair_travel.independent_bound(steps, channels)
        D_a, D_b = self.inner.upper_radii(pa), self.inner.upper_radii(pb)
        per_direction = c.bounds.segment(D_a, D_b, steps, np.arange(len(c.bounds.dir_geom)))
        first, second = c.pair_travel.directions[channels].T
        tight = np.minimum(per_direction[first], per_direction[second])
        return np.minimum(ell, tight)


@pytest.mark.parametrize("scene_name", ["bin_picking", "ur5_boxes"])
def test_lazy_tight_gives_the_verdicts_and_counts_of_computing_both_bounds(scene_name):
    scene = load_scene(scene_name)
    robot = scene.robot
    self_collision = scene_name == "ur5_boxes"
    lazy = CollisionChecker(robot, scene, self_collision=self_collision, try_tight=0.0)
    both = _BothBounds(CollisionChecker(robot, scene, self_collision=self_collision))
    rng = np.random.default_rng(8)
    centre = scene.configurations.get("approach")
    compared = free = 0
    while compared < 40:
        if centre is not None:
            spread = np.array([0.7, 0.5, 0.6, 1.5, 0.9, 1.5])  # around the bin
            q_a, q_b = (np.clip(centre + rng.uniform(-1, 1, robot.nq) * spread, robot.lower, robot.upper)
                        for _ in range(2))
        else:
            q_a, q_b = robot.random_configuration(rng), robot.random_configuration(rng)
        if not (lazy.is_valid(q_a) and lazy.is_valid(q_b)):
            continue
        result = lazy.check(q_a, q_b)
        reference = certify(both, q_a, q_b, tolerance=lazy.tolerance,
                            max_evaluations=lazy.max_evaluations)
        assert result.collision_free == reference.certified
        assert result.evaluations == reference.evaluations
        assert result.certificate.samples == reference.samples
        compared += 1
        free += result.collision_free
    assert 0 < free < compared, (compared, free)


def test_remembered_segment_ends_change_nothing_but_the_work():
    scene = load_scene("bin_picking")
    checker = CollisionChecker(scene.robot, scene)
    start, pick, corner = (scene.configurations[k] for k in ("start", "pick", "corner"))
    first = checker.check(start, pick)
    second = checker.check(start, corner)  # start's distances are remembered
    fresh = CollisionChecker(scene.robot, scene).check(start, corner)
    for field in ("collision_free", "evaluations", "distance_queries", "reason"):
        assert getattr(second, field) == getattr(fresh, field)
    # GJK is not warm-started
    assert second.certificate.min_sampled_clearance == fresh.certificate.min_sampled_clearance
    assert first.distances_computed == first.distance_queries
    assert second.distances_computed == fresh.distances_computed - checker.n_channels
    np.testing.assert_array_equal(
        checker.distances(start), CollisionChecker(scene.robot, scene).distances(start)
    )
    # a remembered end's distances are copies: changing a payload leaves the memory intact
    _, sample = checker.provider().evaluate(start, np.arange(checker.n_channels))
    sample.distances[:] = -1.0
    assert checker.check(start, corner).evaluations == fresh.evaluations

"""The hull-first cascade of mesh lower bounds (dvc_pin.collision.mesh_bounds) against exact distances."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from dvc_pin import CollisionChecker, load_robot, load_scene
from dvc_pin.errors import BadParameterError

OVERSTATEMENT = 1e-12  # [m] what the oracle's own rounding may hide


def _boxes_scene(centres):
    """A duck-typed scene of 12 cm boxes at ``centres`` (near the robot: mesh-box pairs get close)."""

    class _Obstacle:
        def __init__(self, k, centre):
            self.name = f"box{k}"
            self.placement = pin.SE3(pin.rpy.rpyToMatrix(0.3 * k, 0.2, -0.1 * k), np.asarray(centre, float))
            self.geometry = coal.Box(0.12, 0.12, 0.12)

    class _Scene:
        obstacles = tuple(_Obstacle(k, c) for k, c in enumerate(centres))

    return _Scene()


def _checker(name):
    if name == "ur5":
        scene = load_scene("ur5_boxes")
        return CollisionChecker(scene.robot, scene, self_collision=True, geometry="mesh")
    robot = load_robot(name)
    scene = _boxes_scene([[0.45, 0.0, 0.35], [0.0, 0.45, 0.6], [-0.3, -0.3, 0.2]])
    return CollisionChecker(robot, scene, self_collision=True, geometry="mesh")


def _exact_mesh_distance(checker, c):
    """coal's exact BVH distance of pair ``c`` at the placements set (no correction: the oracle)."""
    a, b = checker.pairs[c]
    gd = checker.geometry_data
    objects = checker.geometry_model.geometryObjects
    request = coal.DistanceRequest()
    result = coal.DistanceResult()
    coal.distance(
        objects[a].geometry, coal.Transform3s(gd.oMg[a]), objects[b].geometry, coal.Transform3s(gd.oMg[b]),
        request, result,
    )
    return float(result.min_distance)


@pytest.mark.parametrize(("name", "n_poses"), [("ur5", 60), ("panda", 40)])
def test_every_tier_is_a_lower_bound_of_the_mesh_distance(name, n_poses):
    """Hull, mesh-collision and exact bounds ≤ coal's exact mesh distance, on random poses."""
    checker = _checker(name)
    cascade = checker.pair_distances
    mesh_pairs = np.flatnonzero(cascade.is_mesh)
    assert mesh_pairs.size > 10
    rng = np.random.default_rng(13)
    model, data, gm, gd = checker.model, checker.data, checker.geometry_model, checker.geometry_data
    hull_overlaps_mesh_free = tier2_tested = 0
    for _ in range(n_poses):
        q = checker.robot.random_configuration(rng)
        d = cascade.at(model, data, gm, gd, q, mesh_pairs)
        for i, c in enumerate(mesh_pairs.tolist()):
            hull, bound, exact_bound = cascade.tiers(model, data, gm, gd, q, c)
            delta = _exact_mesh_distance(checker, c)
            assert hull <= delta + OVERSTATEMENT
            assert exact_bound <= delta + OVERSTATEMENT
            assert d[i] <= delta + OVERSTATEMENT
            assert d[i] >= hull  # the cascade never loses what the hull bound gave
            if np.isnan(bound):  # the collision query says the meshes touch
                assert delta <= 1e-6
            else:
                tier2_tested += 1
                assert bound <= delta + OVERSTATEMENT
            if hull <= 0 < delta - 1e-3:
                hull_overlaps_mesh_free += 1
                assert d[i] > 0  # the mesh bounds recover clearance the hulls lose
    assert tier2_tested > 100
    assert hull_overlaps_mesh_free > 0  # the case the cascade is for did occur


def test_mesh_verdicts_sound_on_dense_samples():
    """Segments certified on the meshes are free at 400 samples each (coal's exact mesh test)."""
    checker = _checker("ur5")
    robot = checker.robot
    rng = np.random.default_rng(5)
    certified = 0
    while certified < 6:
        q_a, q_b = robot.random_configuration(rng), robot.random_configuration(rng)
        if not (checker.is_valid(q_a) and checker.is_valid(q_b)):
            continue
        q_b = q_a + 0.4 * (q_b - q_a)
        result = checker.check(q_a, q_b)
        if not result.collision_free:
            assert checker.in_collision(result.witness.q) or result.witness.clearance <= checker.tolerance
            continue
        certified += 1
        for s in np.linspace(0.0, 1.0, 400):
            assert not checker.in_collision(q_a + s * (q_b - q_a))


def test_mesh_geometry_keeps_what_hulls_lose():
    """A configuration free on the meshes whose hulls overlap: hull checks reject it, mesh ones accept it."""
    scene = load_scene("ur5_boxes")
    mesh = CollisionChecker(scene.robot, scene, self_collision=True)  # the default: meshes
    hull = CollisionChecker(scene.robot, scene, self_collision=True, geometry="hull")
    assert mesh.geometry == "mesh" and hull.geometry == "hull" and hull.convex_hulls
    rng = np.random.default_rng(2)
    for _ in range(3000):
        q = scene.robot.random_configuration(rng)
        if mesh.is_valid(q) and not hull.is_valid(q):
            break
    else:
        pytest.fail("no configuration free on the meshes with overlapping hulls")
    assert mesh.clearance(q)[0] > 0
    assert hull.clearance(q)[0] <= 0
    assert mesh.check(q, q).collision_free and not hull.check(q, q).collision_free


def test_geometry_option():
    scene = load_scene("ur5_boxes")
    assert CollisionChecker(scene.robot, scene, convex_hulls=True).geometry == "hull"
    assert CollisionChecker(scene.robot, scene, convex_hulls=False).geometry == "mesh"
    with pytest.raises(BadParameterError, match="geometry must be one of"):
        CollisionChecker(scene.robot, scene, geometry="voxels")
    with pytest.raises(BadParameterError, match="contradicts"):
        CollisionChecker(scene.robot, scene, geometry="mesh", convex_hulls=True)

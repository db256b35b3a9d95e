"""Cheap primitive-pair bounds (dvc_pin/collision/primitive_bounds.py) against coal's distances.

Two geometries on a small chain of Pinocchio joints (three slides, three turns about
random axes, random joint placements): random poses, poses where the two nearly touch
(found by bisection on coal's distance), and overlapping ones. The cheap bound must
never exceed the checker's clearance there (coal's distance turned into a lower bound),
must be exact for the shapes where the module says so, and must bound the separated
poses away from zero often enough to be of use.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from dvc_pin.collision.distances import PairDistances, new_geometry_data
from dvc_pin.collision.primitive_bounds import PrimitiveBounds

_SHAPES = {
    "box": lambda: coal.Box(0.4, 0.1, 0.25),
    "cylinder": lambda: coal.Cylinder(0.08, 0.5),
    "sphere": lambda: coal.Sphere(0.12),
    "capsule": lambda: coal.Capsule(0.05, 0.3),
    "halfspace": lambda: coal.Halfspace(np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93]), 0.1),
}
_PAIRS = [
    ("box", "box"), ("box", "cylinder"), ("cylinder", "cylinder"), ("box", "halfspace"),
    ("halfspace", "cylinder"), ("sphere", "box"), ("sphere", "cylinder"), ("sphere", "sphere"),
    ("capsule", "box"), ("capsule", "capsule"), ("capsule", "cylinder"), ("halfspace", "capsule"),
    ("sphere", "halfspace"),
]
_EXACT = {("box", "halfspace"), ("halfspace", "cylinder"), ("sphere", "sphere"), ("halfspace", "capsule"),
          ("sphere", "halfspace")}


def _random_se3(rng, spread):
    return pin.SE3(pin.Quaternion(*rng.normal(size=4)).normalized().matrix(), rng.uniform(-spread, spread, 3))


def _cell(first, second, rng):
    """A model moving geometry ``second`` (slides, then turns) and ``first`` fixed, posed at random."""
    model = pin.Model()
    parent = 0
    for k, joint in enumerate([pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ()]
                              + [pin.JointModelRevoluteUnaligned(*(a / np.linalg.norm(a)))
                                 for a in rng.normal(size=(3, 3))]):
        placement = pin.SE3.Identity() if k < 3 else _random_se3(rng, 0.05)
        parent = model.addJoint(parent, joint, placement, f"j{k}")
        model.lowerPositionLimit[k], model.upperPositionLimit[k] = -10.0, 10.0
    gm = pin.GeometryModel()
    gm.addGeometryObject(pin.GeometryObject("a", 0, 0, _random_se3(rng, 0.1), _SHAPES[first]()))
    gm.addGeometryObject(pin.GeometryObject("b", parent, parent, _random_se3(rng, 0.1), _SHAPES[second]()))
    gm.addCollisionPair(pin.CollisionPair(0, 1))
    distances = PairDistances([g.geometry for g in gm.geometryObjects], [(0, 1)])
    return model, gm, distances, PrimitiveBounds(model, gm, ((0, 1),), distances)


def _poses(model, gm, distances, rng, n=60):
    """Random, near-contact and overlapping configurations; and the checker's clearances there."""
    data, gd = model.createData(), new_geometry_data(gm)

    def clearance(q):
        return distances.at(model, data, gm, gd, q, np.array([0]))[0]

    qs = []
    for _ in range(n):
        q = np.concatenate([rng.normal(0.0, 0.6, 3), rng.uniform(-np.pi, np.pi, 3)])
        qs.append(q.copy())
        far, near = 1.0, 0.0  # scale the slides: from touching-or-inside to apart
        while clearance(np.concatenate([far * q[:3], q[3:]])) <= 0.0 and far < 64.0:
            far *= 2.0
        if clearance(np.concatenate([near * q[:3], q[3:]])) > 0.0:
            continue  # apart even at the centre (a half-space seen from outside)
        for _ in range(40):
            mid = 0.5 * (near + far)
            near, far = (mid, far) if clearance(np.concatenate([mid * q[:3], q[3:]])) <= 0.0 else (near, mid)
        for scale in (far * (1.0 + 1e-7), far * (1.0 + 1e-3), far * 1.05, near * 0.9):
            qs.append(np.concatenate([scale * q[:3], q[3:]]))
    qs = np.array(qs)
    return qs, np.array([clearance(q) for q in qs]), data, gd


@pytest.mark.parametrize(("first", "second"), _PAIRS)
def test_the_cheap_bound_never_exceeds_the_checkers_clearance(first, second):
    rng = np.random.default_rng(_PAIRS.index((first, second)))
    model, gm, distances, bounds = _cell(first, second, rng)
    qs, exact, data, gd = _poses(model, gm, distances, rng)
    cheap = bounds.at(qs, np.arange(len(qs)), np.zeros(len(qs), dtype=np.intp))
    assert np.isfinite(cheap).all()
    assert (cheap <= exact).all(), np.max(cheap - exact)
    near = (exact > 0.0) & (exact < 1e-3)
    assert near.sum() >= 8  # near-contact poses were tested
    assert (exact <= 0.0).any()  # and overlapping ones (where the bound is <= 0 too)
    assert (cheap[exact <= 0.0] <= 0.0).all()
    apart = exact > 0.05
    assert (cheap[apart] > 0.0).mean() > 0.5  # of use: positive on most separated poses
    if (first, second) in _EXACT:  # a sphere pair or a half-space pair: exact but for the margins
        np.testing.assert_allclose(cheap, exact, rtol=0, atol=1e-8)
    # the placements are Pinocchio's
    X = bounds.placements(qs[:5])
    for k, q in enumerate(qs[:5]):
        pin.updateGeometryPlacements(model, data, gm, gd, q)
        for g in range(2):
            np.testing.assert_allclose(X[:, :3, k, g], gd.oMg[g].rotation, atol=1e-12)
            np.testing.assert_allclose(X[:, 3, k, g], gd.oMg[g].translation, atol=1e-12)


def test_pairs_with_other_shapes_get_no_bound():
    rng = np.random.default_rng(3)
    model, gm, distances, _ = _cell("box", "sphere", rng)
    hull = coal.Convex.convexHull(list(rng.normal(size=(20, 3))), False, "")
    gm.addGeometryObject(pin.GeometryObject("hull", 0, 0, pin.SE3.Identity(), hull))
    ellipsoid = coal.Ellipsoid(0.1, 0.2, 0.3)
    gm.addGeometryObject(pin.GeometryObject("ellipsoid", 0, 0, pin.SE3.Identity(), ellipsoid))
    pairs = ((0, 1), (1, 2), (3, 1), (2, 3))
    distances = PairDistances([g.geometry for g in gm.geometryObjects], pairs)
    bounds = PrimitiveBounds(model, gm, pairs, distances)
    cheap = bounds.at(np.zeros((1, model.nq)) + 2.0, np.zeros(4, dtype=np.intp), np.arange(4))
    assert np.isfinite(cheap[0]) and np.isneginf(cheap[1:]).all()

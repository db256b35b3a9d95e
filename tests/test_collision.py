"""The certified collision check (dvc_pin.collision) and its travel bounds (dvc_pin.travel.body)."""

from __future__ import annotations

import pickle

import coal
import numpy as np
import pinocchio as pin
import pytest
from _dense import dense_min_distance
from _geometry import (
    configurations_in_volume,
    dyadic_piece,
    random_segments,
    relative_travel,
    surface_points,
)
from _threads import race

from dvc_pin import CollisionChecker, load_robot, load_scene
from dvc_pin.errors import BadParameterError, ConfigurationError
from dvc_pin.travel.body import hop_lengths, path_joints, support_points
from dvc_pin.travel.tent import tent_integral


# ---------------------------------------------------------------- helpers
def _far_obstacle_scene(robot):
    """A duck-typed scene with one far sphere, so every moving geometry gets a world channel."""

    class _Obstacle:
        name = "far"
        placement = pin.SE3(np.eye(3), np.array([50.0, 0, 0]))
        geometry = coal.Sphere(0.1)

    class _Scene:
        obstacles = (_Obstacle(),)

    return _Scene()


# ------------------------------------------------------------------ bounds
@pytest.mark.parametrize(("name", "n_segments"), [("irb6600", 300), ("ur5", 300), ("panda", 120)])
def test_bounds_exceed_measured_travel(name, n_segments):
    """ℓ (config-independent and segment) ≥ the travel of points on each geometry, world and self."""
    robot = load_robot(name)
    checker = CollisionChecker(robot, _far_obstacle_scene(robot), self_collision=True)
    b = checker.bounds
    model, data, gm = checker.model, checker.model.createData(), checker.geometry_model
    n_robot = checker.n_robot_geometries
    points = [surface_points(g.geometry, g.placement) for g in gm.geometryObjects[:n_robot]]
    joints = [g.parentJoint for g in gm.geometryObjects[:n_robot]]
    # every direction: (points of geometry g, reference joint)
    directions = list(zip(b.dir_geom, [None] * len(b.dir_geom), strict=True))
    refs = {}
    for (a, bb), (d1, d2) in zip(checker.pairs, checker.pair_travel.directions, strict=True):
        if bb >= n_robot:
            refs[int(d1)] = 0
        else:
            refs[int(d1)] = joints[a]
            refs[int(d2)] = joints[bb]
    directions = np.arange(len(b.dir_geom))
    rng = np.random.default_rng(11)
    worst = 0.0
    steps_s = np.linspace(0, 1, 81)
    for q_a, q_b in random_segments(robot, rng, n_segments):
        pin.forwardKinematics(model, data, q_a)
        D_a = b.radii(data)
        pin.forwardKinematics(model, data, q_b)
        D_b = b.radii(data)
        steps = b.joint_steps(q_b - q_a)
        l_ind = b.independent(steps, directions)
        l_seg = b.segment(D_a, D_b, steps, directions)
        assert np.all(l_seg <= l_ind + 1e-12)
        # measured: polyline through 81 samples (a lower bound on the arc length)
        traj = []
        for s in steps_s:
            pin.forwardKinematics(model, data, q_a + s * (q_b - q_a))
            traj.append([pin.SE3(data.oMi[j]) for j in range(model.njoints)])
        for k in directions:
            g, ref = int(b.dir_geom[k]), refs[int(k)]
            pts = points[g]
            rel = []
            for placements in traj:
                M = placements[ref].actInv(placements[joints[g]])
                rel.append(pts @ M.rotation.T + M.translation)
            rel = np.array(rel)
            travel = np.linalg.norm(np.diff(rel, axis=0), axis=2).sum(0).max()
            assert travel <= l_seg[k] * (1 + 1e-9) + 1e-12, (name, k, travel, l_seg[k])
            assert travel <= l_ind[k] * (1 + 1e-9) + 1e-12
            if l_seg[k] > 1e-6:
                worst = max(worst, travel / l_seg[k])
    assert worst > 0.3  # the bound is not vacuous


def test_support_points_enclose_the_geometry():
    box = coal.Box(0.2, 0.4, 0.6)
    placement = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([1.0, 2.0, 3.0]))
    points, radius = support_points(box, placement)
    assert radius == 0 and points.shape == (8, 3)
    cyl = coal.Cylinder(0.1, 0.5)
    points, radius = support_points(cyl, pin.SE3.Identity())
    # the octagon prism encloses the rims: every rim point within the hull's radial extent
    rim = surface_points(cyl, pin.SE3.Identity())
    assert np.all(np.linalg.norm(rim[:, :2], axis=1) <= np.linalg.norm(points[:, :2], axis=1).min() + 1e-12)
    capsule = coal.Capsule(0.1, 0.5)
    points, radius = support_points(capsule, pin.SE3.Identity())
    assert radius == 0.1 and points.shape == (2, 3)
    with pytest.raises(BadParameterError, match="no motion bound"):
        support_points(coal.Halfspace(np.array([0, 0, 1.0]), 0.0), pin.SE3.Identity())


def test_tent_integral_matches_the_visibility_helper():
    from dvc_pin.travel.tent import tent_integral as scalar_tent

    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 2, 200), rng.uniform(0, 2, 200)
    lipschitz = np.abs(a - b) + rng.uniform(0, 1, 200)
    ours = tent_integral(a, b, lipschitz)
    theirs = np.array([scalar_tent(x, y, t) for x, y, t in zip(a, b, lipschitz, strict=True)])
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9)


def test_hops_and_paths_irb6600():
    model = load_robot("irb6600").model
    hops = hop_lengths(model)
    np.testing.assert_allclose(hops[1:], [0.78, 0.32, 1.075, 0.2, 1.142, 0.2])
    assert path_joints(model, 0, 6) == [1, 2, 3, 4, 5, 6]
    assert path_joints(model, 2, 5) == [3, 4, 5]


# ------------------------------------------------------- soundness vs dense
def _dense_collides(checker, q_a, q_b, n=2001):
    model, data, gm, gd = checker.model, checker.data, checker.geometry_model, checker.geometry_data
    dq = q_b - q_a
    for s in np.linspace(0.0, 1.0, n):
        if pin.computeCollisions(model, data, gm, gd, q_a + s * dq, True):
            return True
    return False


_NEAR_BIN_SPREAD = np.array([0.7, 0.5, 0.6, 1.5, 0.9, 1.5])  # [rad] about 'approach'


def _check_soundness(checker, segments):
    free = not_free = confirmed = 0
    for q_a, q_b in segments:
        result = checker.check(q_a, q_b)
        if result.collision_free:
            free += 1
            assert not _dense_collides(checker, q_a, q_b), "certified free, but a dense sample collides"
            assert result.witness is None
        else:
            not_free += 1
            assert result.witness is not None and result.reason != "collision-free"
            if result.reason == "collision":
                assert checker.in_collision(result.witness.q) or result.witness.clearance <= 0
                confirmed += 1
    return free, not_free, confirmed


def test_sound_against_dense_sampling_near_the_bin():
    scene = load_scene("bin_picking")
    checker = CollisionChecker(scene.robot, scene)
    rng = np.random.default_rng(2024)
    qs = configurations_in_volume(scene, checker, rng, 1000, _NEAR_BIN_SPREAD)
    free, not_free, confirmed = _check_soundness(checker, zip(qs[::2], qs[1::2], strict=True))
    assert free + not_free == 500
    assert free > 100 and confirmed >= 5, (free, not_free, confirmed)


def test_sound_against_dense_sampling_ur5_among_boxes_with_self_collision():
    scene = load_scene("ur5_boxes")
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    robot = scene.robot
    rng = np.random.default_rng(5)
    segments = []
    while len(segments) < 200:
        q_a = robot.random_configuration(rng)
        if len(segments) % 2:
            q_b = robot.random_configuration(rng)
        else:
            q_b = np.clip(q_a + rng.normal(0, 0.6, robot.nq), robot.lower, robot.upper)
        if checker.is_valid(q_a) and checker.is_valid(q_b):
            segments.append((q_a, q_b))
    free, not_free, confirmed = _check_soundness(checker, segments)
    assert free >= 40 and confirmed >= 20, (free, not_free, confirmed)


@pytest.mark.parametrize(
    ("scene_name", "geometry", "n_segments", "n_samples"),
    [("bin_picking", "mesh", 25, 1001), ("ur5_boxes", "hull", 25, 1001), ("ur5_boxes", "mesh", 5, 301)],
)
def test_the_certified_clearance_bound_holds_along_the_motion(scene_name, geometry, n_segments, n_samples):
    """(d_a + d_b - ℓ)/2 over the certified pieces is below every pair's distance at every s.

    On the UR5's meshes the oracle is coal's exact mesh distance (~0.3 ms a pair): fewer cases.
    """
    scene = load_scene(scene_name)
    robot = scene.robot
    checker = CollisionChecker(robot, scene, self_collision=scene_name == "ur5_boxes", geometry=geometry)
    rng = np.random.default_rng(77)
    checked = 0
    while checked < n_segments:
        if scene_name == "bin_picking":
            q_a, q_b = configurations_in_volume(scene, checker, rng, 2, _NEAR_BIN_SPREAD)
        else:
            q_a = robot.random_configuration(rng)
            q_b = np.clip(q_a + rng.normal(0, 0.4, robot.nq), robot.lower, robot.upper)
        result = checker.check(q_a, q_b)
        if not result.collision_free:
            assert np.isnan(result.clearance_lower_bound)
            continue
        dense = dense_min_distance(checker, q_a, q_b, n_samples)
        assert 0.0 < result.clearance_lower_bound <= dense + 1e-12, (q_a, q_b)
        assert result.clearance_lower_bound <= result.min_sampled_clearance
        checked += 1


def test_every_bound_is_sound_and_tighter_costs_fewer_tests():
    scene = load_scene("bin_picking")
    checkers = {k: CollisionChecker(scene.robot, scene, bound=k) for k in ("exact", "tight", "independent")}
    rng = np.random.default_rng(9)
    qs = configurations_in_volume(scene, checkers["tight"], rng, 80, _NEAR_BIN_SPREAD)
    totals = dict.fromkeys(checkers, 0)
    for q_a, q_b in zip(qs[::2], qs[1::2], strict=True):
        results = {k: c.check(q_a, q_b) for k, c in checkers.items()}
        if any(r.collision_free for r in results.values()):
            assert not _dense_collides(checkers["tight"], q_a, q_b, 1001)
        if all(r.collision_free for r in results.values()):
            for k, r in results.items():
                totals[k] += r.evaluations
    assert totals["exact"] <= totals["tight"] < totals["independent"], totals


# --------------------------------------------------------------- analytic
_URDF = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base"/>
  <link name="arm">
    <collision><origin xyz="{offset} 0 0"/><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
  <joint name="j" type="{kind}">
    <parent link="base"/><child link="arm"/>
    <axis xyz="{axis}"/>
    <limit lower="-4" upper="4" velocity="1" effort="0"/>
  </joint>
</robot>
"""


def _one_joint_scene(tmp_path, kind, box_xyz):
    axis, offset = ("1 0 0", 0.0) if kind == "prismatic" else ("0 0 1", 1.0)
    urdf = tmp_path / f"{kind}.urdf"
    urdf.write_text(_URDF.format(name=kind, kind=kind, axis=axis, offset=offset))
    scene = tmp_path / f"{kind}.yaml"
    scene.write_text(
        f"robot: {urdf.name}\nobstacles:\n  - name: box\n    box: {{size: [0.2, 0.2, 0.2]}}\n"
        f"    xyz: [{box_xyz[0]}, {box_xyz[1]}, {box_xyz[2]}]\n"
    )
    return load_scene(scene)


@pytest.mark.parametrize(
    ("gap", "padding", "free", "reason"),
    [
        (0.05, 0.0, True, "collision-free"),
        (0.05, 0.1, False, "within padding"),
        (-0.01, 0.0, False, "collision"),
        (3e-7, 0.0, False, "grazing within tolerance"),
    ],
)
def test_sphere_sliding_past_a_box(tmp_path, gap, padding, free, reason):
    # a sphere of radius 0.1 slides along x from -2 to 2; the box's near face is at y = 0.1 + gap
    scene = _one_joint_scene(tmp_path, "prismatic", (0.0, 0.2 + gap, 0.0))
    checker = CollisionChecker(scene.robot, scene, padding=padding)
    result = checker.check([-2.0], [2.0])
    assert result.collision_free is free and result.reason == reason
    if free:
        assert result.certificate.min_sampled_clearance >= gap - 2e-9
        assert 0.0 < result.clearance_lower_bound <= gap + 1e-9  # the true minimum is the gap
        assert result.evaluations > 1 and result.distance_queries >= result.certificate.samples
    else:
        w = result.witness
        assert w.pair == ("arm_0", "box")
        assert abs(w.q[0]) < 0.1 + 1e-6  # beside the box
        assert w.clearance <= max(padding, 0.0) + 1e-6


@pytest.mark.parametrize(("gap", "free"), [(0.05, True), (-0.01, False)])
def test_results_read_in_a_few_lines(tmp_path, gap, free):
    """``summary()`` states the verdict, reason, counts and clearances; ``repr`` is one short line."""
    scene = _one_joint_scene(tmp_path, "prismatic", (0.0, 0.2 + gap, 0.0))
    result = CollisionChecker(scene.robot, scene).check([-2.0], [2.0])
    text, line = result.summary(), repr(result)
    assert f"{result.evaluations} Eq. (1) tests" in text
    assert f"{result.distance_queries} distance queries" in text
    assert f"sampled minimum clearance {result.min_sampled_clearance:.4g} m" in text
    assert line.startswith(f"CollisionResult(collision_free={free}, reason={result.reason!r}")
    assert f"evaluations={result.evaluations}" in line and "array" not in line and len(line) < 300
    if free:
        assert text.splitlines()[0] == "collision-free"
        assert f"certified clearance >= {result.clearance_lower_bound:.4g} m" in text
    else:
        assert text.splitlines()[0] == "not collision-free: collision"
        assert f"failed at s = {result.witness.s:.4g}: arm_0 - box" in text
        assert "certified" not in text and "('arm_0', 'box')" in line


def test_sphere_swinging_past_a_box(tmp_path):
    # a sphere of radius 0.1 on a 1 m arm turns about z; the box's near face is at y = 1.4
    scene = _one_joint_scene(tmp_path, "revolute", (0.0, 1.5, 0.0))
    checker = CollisionChecker(scene.robot, scene)
    result = checker.check([0.0], [np.pi])
    assert result.collision_free
    assert result.certificate.min_sampled_clearance >= 0.3 - 2e-9
    assert 0.0 < result.clearance_lower_bound <= 0.3 + 1e-9
    assert checker.clearance([np.pi / 2]) == (pytest.approx(0.3, abs=1e-6), ("arm_0", "box"))
    closer = _one_joint_scene(tmp_path, "revolute", (0.0, 1.15, 0.0))
    result = CollisionChecker(closer.robot, closer).check([0.0], [np.pi])
    assert not result.collision_free and result.reason == "collision"
    assert 0.3 < result.witness.s < 0.7


# --------------------------------------------------------------------- API
@pytest.fixture(scope="module")
def ur5_checker():
    scene = load_scene("ur5_boxes")
    return CollisionChecker(scene.robot, scene, self_collision=True)


def test_pairs_skip_fixed_adjacent_and_srdf_disabled(ur5_checker):
    names = ur5_checker.pair_names
    obstacles = {"crate", "pillar", "shelf"}
    assert not any(a == "base_link_0" and b in obstacles for a, b in names)  # the base never moves
    assert ("upper_arm_link_0", "crate") in names
    self_pairs = [(a, b) for a, b in names if b not in obstacles]
    assert ("shoulder_link_0", "upper_arm_link_0") not in self_pairs  # adjacent
    assert ("wrist_3_link_0", "ee_link_0") not in self_pairs  # same body
    assert ("upper_arm_link_0", "wrist_1_link_0") in self_pairs
    no_srdf = CollisionChecker(ur5_checker.robot, ur5_checker.scene, self_collision=True, srdf=False)
    assert len(no_srdf.pairs) >= len(ur5_checker.pairs)
    bin_scene = load_scene("bin_picking")
    irb = CollisionChecker(bin_scene.robot, bin_scene)
    obstacle_names = {o.name for o in bin_scene.obstacles}
    assert not any(a == "base_link_0" and b in obstacle_names for a, b in irb.pair_names)
    assert all(
        isinstance(g.geometry, coal.BVHModelBase) for g in ur5_checker.geometry_model.geometryObjects[:7]
    )  # the meshes by default (geometry="mesh"); geometry="hull" replaces them by their hulls
    hulls = CollisionChecker(ur5_checker.robot, ur5_checker.scene, geometry="hull")
    assert all(isinstance(g.geometry, coal.ConvexBase) for g in hulls.geometry_model.geometryObjects[:7])


def test_single_configurations_and_paths(ur5_checker):
    home = ur5_checker.scene.configurations["home"]
    assert ur5_checker.is_valid(home)
    distance, pair = ur5_checker.clearance(home)
    assert distance > 0 and len(pair) == 2
    assert len(ur5_checker.distances(home)) == ur5_checker.n_channels
    q_bad = home.copy()
    q_bad[1] = 0.0
    q_bad[2] = 2.8  # forearm folded onto the upper arm
    assert not ur5_checker.is_valid(q_bad)
    assert ur5_checker.clearance(q_bad)[0] <= 0
    path = ur5_checker.check_path([home, home + 0.1, q_bad])
    assert len(path) == 2 and path[0].collision_free and not path[1].collision_free
    padded = CollisionChecker(
        ur5_checker.robot, ur5_checker.scene, self_collision=True, padding=distance + 0.01
    )
    assert not padded.is_valid(home)


def test_pickles_and_gives_the_same_answers(ur5_checker):
    again = pickle.loads(pickle.dumps(ur5_checker))
    rng = np.random.default_rng(1)
    for _ in range(5):
        q_a, q_b = ur5_checker.robot.random_configuration(rng), ur5_checker.robot.random_configuration(rng)
        a, b = ur5_checker.check(q_a, q_b), again.check(q_a, q_b)
        assert (a.collision_free, a.evaluations, a.reason) == (b.collision_free, b.evaluations, b.reason)


def test_bad_arguments(ur5_checker):
    robot, scene = ur5_checker.robot, ur5_checker.scene
    with pytest.raises(BadParameterError, match="try_tight"):
        CollisionChecker(robot, scene, try_tight=2)
    with pytest.raises(BadParameterError, match="bound must be one of"):
        CollisionChecker(robot, scene, bound="loose")
    with pytest.raises(BadParameterError, match="padding"):
        CollisionChecker(robot, scene, padding=-0.1)
    with pytest.raises(BadParameterError, match="tolerance"):
        CollisionChecker(robot, scene, tolerance=0)
    with pytest.raises(ConfigurationError, match="shape"):
        ur5_checker.check(np.zeros(5), np.zeros(6))
    with pytest.raises(BadParameterError, match="waypoints"):
        ur5_checker.check_path(np.zeros(6))


def test_evaluation_cap_is_not_free(ur5_checker):
    capped = CollisionChecker(ur5_checker.robot, ur5_checker.scene, self_collision=True, max_evaluations=1)
    home = ur5_checker.scene.configurations["home"]
    q_far = home + np.array([0.5, 0.0, 0.0, 1.0, 1.0, 1.0])
    assert ur5_checker.check(home, q_far).collision_free
    result = capped.check(home, q_far)
    assert not result.collision_free and result.reason == "evaluation cap reached"
    assert result.witness is not None


# --------------------------------------------------------------------- CLI
def test_cli_check_collision(capsys):
    import json

    from dvc_pin.cli import main

    assert main(["check-collision", "bin_picking", "start", "pick"]) == 0
    out = capsys.readouterr().out
    assert "verdict: certified collision-free" in out and "Eq. (1) tests:" in out
    assert main(["check-collision", "bin_picking", "start", "0.4,0.9,0.3,0,0.4,0"]) == 1
    out = capsys.readouterr().out
    assert "NOT free: collision" in out and "link_4_0 / bin/wall_y+" in out and "s = 1.000000" in out
    assert (
        main(["check-collision", "ur5_boxes", "home", "[0, 0, 2.8, 0, 0, 0]", "--self-collision", "--json"])
        == 1
    )
    result = json.loads(capsys.readouterr().out)
    assert result["collision_free"] is False and result["witness"]["pair"] == [
        "upper_arm_link_0",
        "wrist_2_link_0",
    ]
    assert main(["check-collision", "bin_picking", "start", "nope"]) == 2
    assert "neither a named configuration" in capsys.readouterr().err
    assert main(["check-collision", "bin_picking", "start", "1,2"]) == 2
    assert "must have shape (6,)" in capsys.readouterr().err


def test_provider_used_directly_on_another_segment_stays_sound():
    """The tight envelope belongs to the segment the provider began; other segments get exact radii."""
    from dvc_pin.certifier import certify

    scene = load_scene("bin_picking")
    checker = CollisionChecker(scene.robot, scene)
    start, pick, corner = (scene.configurations[k] for k in ("start", "pick", "corner"))
    provider = checker.provider()
    certify(provider, start, pick)  # leaves the envelope of start -> pick behind
    direct = certify(provider, start, corner)
    again = checker.check(start, corner)
    assert direct.certified == again.collision_free
    _, sample = provider.evaluate(corner, np.arange(checker.n_channels))
    assert np.isfinite(sample.s)  # on the segment of the provider's last check
    _, sample = provider.evaluate(pick, np.arange(checker.n_channels))
    assert not np.isfinite(sample.s)


@pytest.mark.parametrize("engine_path", [False, True])
@pytest.mark.parametrize("name", ["irb6600", "ur5"])
def test_tight_envelope_bounds_exceed_measured_travel_on_pieces(name, engine_path):
    """bound="tight" on dyadic pieces of a checked segment (radii carried from its two ends).

    For an obstacle pair ℓ must exceed the geometry's travel; for a self pair ℓ is the
    smaller of the two directions' bounds, so it must exceed the smaller travel. On the
    engine's path (samples placed by their parameter ``s``: both directions of every pair
    in one product over the envelope) ℓ is also the reference segment bound of
    :class:`~dvc_pin.collision.pair_travel.PairTravel` fed the same envelope.
    """
    robot = load_robot(name)
    checker = CollisionChecker(robot, _far_obstacle_scene(robot), self_collision=True, try_tight=0.0)
    model, data, gm = checker.model, checker.model.createData(), checker.geometry_model
    n_robot = checker.n_robot_geometries
    points = [surface_points(g.geometry, g.placement) for g in gm.geometryObjects[:n_robot]]
    joints = [g.parentJoint for g in gm.geometryObjects[:n_robot]]
    channels = np.arange(checker.n_channels)
    rng = np.random.default_rng(21)
    tightened = 0

    def travel(traj, g, ref):
        return relative_travel(traj, points[g], joints[g], ref)

    for q_a, q_b in random_segments(robot, rng, 150):
        provider = checker.provider()
        provider.begin_segment(q_a, q_b)
        s0, s1 = dyadic_piece(rng, 5)
        qa, qb = q_a + s0 * (q_b - q_a), q_a + s1 * (q_b - q_a)
        _, pa = provider.evaluate(qa, channels, s0 if engine_path else None)
        _, pb = provider.evaluate(qb, channels, s1 if engine_path else None)
        pa.distances[:] = pb.distances[:] = 1e-12  # every pair "in need": tight everywhere
        ell = provider.bound(qa, pa, qb, pb, channels)
        steps = np.abs(qb - qa)[checker.bounds.idx_q]
        ell_ind = checker.pair_travel.independent_bound(steps, channels)
        tightened += int(np.sum(ell < ell_ind - 1e-9))
        if engine_path:
            assert pa.envelope is not None and pb.envelope is not None
            reference = checker.pair_travel.segment_bound(pa.envelope, pb.envelope, steps, channels)
            np.testing.assert_allclose(ell, np.minimum(ell_ind, reference), rtol=1e-9, atol=1e-12)
        traj = []
        for s in np.linspace(0, 1, 41):
            pin.forwardKinematics(model, data, qa + s * (qb - qa))
            traj.append([pin.SE3(data.oMi[j]) for j in range(model.njoints)])
        for c, (a, b) in enumerate(checker.pairs):
            if b >= n_robot:
                measured = travel(traj, a, 0)
            else:
                measured = min(travel(traj, b, joints[a]), travel(traj, a, joints[b]))
            assert measured <= ell[c] * (1 + 1e-9) + 1e-12, (name, c, measured, ell[c])
    assert tightened > 0


# ----------------------------------------------------------------- threads
def _summary(result):
    w = result.witness
    return (result.collision_free, result.evaluations, result.certificate.samples,
            result.distance_queries, result.reason, None if w is None else (w.s, w.pair, w.clearance))


def _threaded_segments(scene, checker, rng):
    """40 segments between collision-free configurations; a few share an end (the cache is hit)."""
    if "approach" in scene.configurations:
        qs = list(configurations_in_volume(scene, checker, rng, 64, _NEAR_BIN_SPREAD))
    else:
        qs = []
        while len(qs) < 64:
            q = scene.robot.random_configuration(rng)
            if checker.is_valid(q):
                qs.append(q)
    return list(zip(qs[:32:2], qs[1:32:2], strict=True)) + [(qs[32], q) for q in qs[40:64]]


@pytest.mark.parametrize(("scene_name", "self_collision"), [("bin_picking", False), ("ur5_boxes", True)])
def test_one_checker_shared_by_four_threads_gives_the_serial_answers(scene_name, self_collision):
    """Verdicts, Eq. (1) tests, samples and witnesses of 4 threads on one checker = a serial run."""
    scene = load_scene(scene_name)
    serial_checker = CollisionChecker(scene.robot, scene, self_collision=self_collision)
    segments = _threaded_segments(scene, serial_checker, np.random.default_rng(77))
    assert len(segments) == 40
    serial = [_summary(serial_checker.check(q_a, q_b)) for q_a, q_b in segments]
    assert 0 < sum(r[0] for r in serial) < len(serial)  # both verdicts occur

    shared = CollisionChecker(scene.robot, scene, self_collision=self_collision)  # a cold cache
    threaded: list = [None] * len(segments)
    scratch = {}

    def work(k):
        scratch[k] = (shared.data, shared.geometry_data)
        for i in range(k, len(segments), 4):
            threaded[i] = _summary(shared.check(*segments[i]))

    race(work)
    assert threaded == serial
    assert len({id(d) for d, _ in scratch.values()}) == 4  # one Data per thread
    assert len({id(g) for _, g in scratch.values()}) == 4  # one GeometryData per thread


def test_a_robot_without_collision_geometry_has_no_pairs(tmp_path):
    urdf = tmp_path / "bare.urdf"
    urdf.write_text(_URDF.format(name="bare", kind="revolute", axis="0 0 1", offset=1.0)
                    .replace("<collision>", "<!--").replace("</collision>", "-->"))
    (tmp_path / "bare.yaml").write_text(
        "robot: bare.urdf\nobstacles:\n  - name: box\n    box: {size: [0.2, 0.2, 0.2]}\n    xyz: [1, 0, 0]\n"
    )
    scene = load_scene(tmp_path / "bare.yaml")
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    assert checker.n_channels == 0 and checker.n_robot_geometries == 0
    result = checker.check([0.0], [1.0])
    assert result.collision_free and result.evaluations == 0
    assert checker.distances([0.0]).shape == (0,) and checker.clearance([0.0]) == (np.inf, None)
    assert checker.is_valid([0.0]) and not checker.in_collision([0.0])


# ------------------------------------------------------- self-collision by default
def test_self_collision_is_on_by_default_and_skips_srdf_and_touch_link_pairs():
    scene = load_scene("bin_picking")
    checker = CollisionChecker(scene.robot, scene)
    assert checker.self_collision
    obstacles = {o.name for o in scene.obstacles}
    self_pairs = {(a, b) for a, b in checker.pair_names if b not in obstacles}
    for disabled in [("link_2_0", "link_4_0"), ("link_4_0", "link_6_0"), ("link_3_0", "link_5_0"),
                     ("link_3_0", "link_6_0"), ("link_4_0", "tool/shaft"), ("link_4_0", "camera/housing")]:
        assert disabled not in self_pairs, disabled  # the SRDF's pairs and the scene's touch_links
    assert ("link_4_0", "link_5_0") not in self_pairs  # adjacent
    for checked in [("link_1_0", "link_3_0"), ("base_link_0", "link_4_0"), ("link_3_0", "tool/shaft"),
                    ("link_1_0", "camera/housing"), ("base_link_0", "tool/shaft")]:
        assert checked in self_pairs, checked
    assert ("tool/shaft", "bin/floor") in checker.pair_names
    off = CollisionChecker(scene.robot, scene, self_collision=False)
    assert all(b in obstacles for _, b in off.pair_names)
    assert off.n_channels == checker.n_channels - len(self_pairs)
    # the robot folded onto itself: found by default, missed without self pairs
    rng = np.random.default_rng(5)
    folded = [q for q in rng.uniform(scene.robot.lower, scene.robot.upper, (400, 6))
              if checker.in_collision(q) and not off.in_collision(q)]
    assert folded
    distance, pair = checker.clearance(folded[0])
    assert distance <= 0 and pair[1] not in obstacles


def test_geometry_edited_after_loading_is_refused_when_a_checker_is_built():
    from dvc_pin.errors import GeometryError

    scene = load_scene("bin_picking")
    scene.obstacle("bin/floor").geometry.halfSide = np.array([-0.5, 0.5, 0.015])
    with pytest.raises(GeometryError, match="obstacle 'bin/floor'.*must be positive"):
        CollisionChecker(scene.robot, scene)
    robot = load_robot("irb6600")
    flat = coal.BVHModelOBBRSS()
    flat.beginModel(2, 4)
    flat.addVertices(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float))
    flat.addTriangles(np.array([[0, 1, 2], [1, 3, 2]]))
    flat.endModel()
    robot.collision_model.addGeometryObject(pin.GeometryObject("plate", 6, 0, pin.SE3.Identity(), flat))
    with pytest.raises(GeometryError, match="geometry 'plate'.*one plane.*convex_hulls=False"):
        CollisionChecker(robot, geometry="hull")
    assert CollisionChecker(robot).n_channels > 0  # a surface is allowed (meshes, the default)
    robot.collision_model.geometryObjects[0].placement = pin.SE3(2 * np.eye(3), np.zeros(3))
    with pytest.raises(GeometryError, match="not a rotation"):
        CollisionChecker(robot, convex_hulls=False)


def test_cli_check_collision_without_self_collision(capsys):
    from dvc_pin.cli import main

    assert main(["check-collision", "bin_picking", "start", "pick"]) == 0
    with_self = int(capsys.readouterr().out.split(", ")[1].split()[0])
    assert main(["check-collision", "bin_picking", "start", "pick", "--no-self-collision"]) == 0
    without = int(capsys.readouterr().out.split(", ")[1].split()[0])
    assert without < with_self

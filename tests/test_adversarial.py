"""Adversarial soundness tests (an auditor's): try to make a certified check lie.

Every test compares a certified answer or a bound with a dense-sampling oracle (>= 2000
steps, refined near the minimum) on cases built to be hard:

- targets on or within nanometres of a joint axis (radii near zero), far targets;
- cameras mounted with rotated and offset hand-eye transforms, and mid-chain (wrist)
  frames, on the IRB6600, the UR5 (±2π joints, whole-range segments) and the Panda;
- tangent grazes: a target whose camera-frame path touches a face (side, margin-shrunk,
  near or far plane) with zero normal speed, pushed just outside or just inside, with
  and without the derivative test;
- the bisection's pieces: bounds of a piece computed with the whole segment's direction
  (the third-order refinement scales end accelerations by h²);
- collision checks with padding, with the robot base placed off the origin
  (``tests/data/adversarial_*.yaml``), self-collision, in both directions and repeated
  on the same checker object (no stale state).

Two real defects this audit found are fixed and kept as regression tests: coal's GJK,
as the collision checker configured it, could return a distance 2e-5 m above the true
one near contact (``test_gjk_distance_is_a_lower_bound_near_contact``; the checker now
reports ``d - 1e-9/d``), and the collision check accepted configurations outside the
joint limits that its prismatic-joint bounds assume
(``test_configurations_outside_prismatic_limits_are_rejected_or_not_certified``).
"""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from _geometry import dyadic_piece

import dvc_pin
from dvc_pin.camera import PinholeCamera
from dvc_pin.collision import CollisionChecker
from dvc_pin.errors import ConfigurationError
from dvc_pin.scene import Obstacle, Scene
from dvc_pin.visibility import VisibilityChecker

DATA = Path(__file__).parent / "data"
CAMERA = PinholeCamera.paper()
DEPTH_CAMERA = PinholeCamera.paper(margin_px=12.0, near=0.35, far=2.8)
ONE = np.zeros(1, dtype=np.intp)
# (robot, flange frame, a mid-chain frame): the camera is mounted on both
MOUNTS = {"irb6600": ("tool0", "link_5"), "ur5": ("tool0", "wrist_2_link"),
          "panda": ("panda_hand", "panda_link6")}


def _mounted(robot: dvc_pin.Robot, seed: int) -> dvc_pin.Robot:
    """A copy of ``robot`` with two cameras: ``cam_flange`` (rotated, offset hand-eye
    transform on the flange) and ``cam_wrist`` (on a wrist link, further offset)."""
    robot = robot.copy()
    rng = np.random.default_rng(seed)
    flange, wrist = MOUNTS[robot.name]
    for name, parent, reach in (("cam_flange", flange, 0.15), ("cam_wrist", wrist, 0.3)):
        R = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        robot.add_frame(name, parent, pin.SE3(R, rng.uniform(-reach, reach, 3)))
    if robot.name == "panda":  # a camera on a finger: a prismatic joint in its chain
        R = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        robot.add_frame("cam_finger", "panda_leftfinger", pin.SE3(R, rng.uniform(-0.1, 0.1, 3)))
    return robot


@pytest.fixture(scope="module")
def mounted(irb6600, ur5, panda):
    return {r.name: _mounted(r, seed) for seed, r in enumerate((irb6600, ur5, panda))}


def _path(chk: VisibilityChecker, q_a, q_b, target, s) -> np.ndarray:
    return chk.target_in_camera_batch(q_a + np.asarray(s)[:, None] * (q_b - q_a), target)


def _arc_length(chk, q_a, q_b, target, n=2001) -> float:
    """Polyline length of the camera-frame path (a lower bound on the arc length)."""
    p = _path(chk, q_a, q_b, target, np.linspace(0.0, 1.0, n))
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _dense_min_clearance(chk, q_a, q_b, target, extra=(), n=2001) -> float:
    """Smallest frustum clearance on a 2001-step grid, refined around its minimum and
    around ``extra`` parameters (2001 more steps over ±2 grid cells each)."""
    frustum = chk.camera.frustum
    s = np.linspace(0.0, 1.0, n)
    d = frustum.clearance(_path(chk, q_a, q_b, target, s))
    centres = [float(s[int(np.argmin(d))]), *extra]
    best = float(d.min())
    for c in centres:
        fine = np.clip(np.linspace(c - 2.0 / (n - 1), c + 2.0 / (n - 1), 2001), 0.0, 1.0)
        best = min(best, float(frustum.clearance(_path(chk, q_a, q_b, target, fine)).min()))
    return best


def _near_axis_target(robot, chk, q, rng) -> np.ndarray:
    """A point on (or within 1e-9..1e-3 m of) one of the camera's supporting axes at ``q``."""
    axes = robot.joint_axes(q)
    j = int(rng.choice(chk.chain.joint_ids)) - 1
    offset = 0.0 if rng.random() < 0.25 else 10 ** rng.uniform(-9, -3)
    return axes.points[j] + rng.uniform(-1.5, 1.5) * axes.directions[j] + offset * rng.normal(size=3)


def _segment(robot, rng) -> tuple[np.ndarray, np.ndarray]:
    """Segments from 1e-7 of the joint range up to the whole range (corner to corner)."""
    q_a = robot.random_configuration(rng)
    u = rng.random()
    if u < 0.1:  # the whole range, lower corner to upper corner (±2π joints on the UR5)
        lo, hi = robot.lower, robot.upper
        flip = rng.random(robot.nq) < 0.5
        return np.where(flip, hi, lo), np.where(flip, lo, hi)
    q_b = q_a + 10 ** rng.uniform(-7, 0) * (robot.random_configuration(rng) - q_a)
    return q_a, q_b


# ----------------------------------------------------------------- visibility bounds
@pytest.mark.parametrize("name", ["irb6600", "ur5", "panda"])
def test_bound_exceeds_arc_length_near_axes_and_with_mounted_cameras(name, mounted):
    """ℓ >= the measured arc length, for targets on/near axes, mounted cameras, tiny to
    whole-range segments, both bounds; the batch kinematics agree with Pinocchio."""
    robot = mounted[name]
    rng = np.random.default_rng(100 + len(name))
    frames = ("cam_flange", "cam_wrist") + (("cam_finger",) if name == "panda" else ())
    checks = [VisibilityChecker(robot, CAMERA, frame=f, bound=b) for f in frames
              for b in ("tight", "paper")]
    worst = 0.0
    for trial in range(90):
        chk = checks[trial % len(checks)]
        q_a, q_b = _segment(robot, rng)
        kind = trial % 3
        if kind == 0:
            target = _near_axis_target(robot, chk, q_a, rng)
        elif kind == 1:
            target = _near_axis_target(robot, chk, 0.5 * (q_a + q_b), rng)
        else:
            pose = robot.fk(q_a, chk.frame)
            target = pose.act(np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(0.05, 3.0)]))
        ell = chk.motion_bound(q_a, q_b, target)
        length = _arc_length(chk, q_a, q_b, target, n=4001 if np.abs(q_b - q_a).max() > 1 else 2001)
        assert length <= ell * (1 + 1e-9) + 1e-13, (name, chk.frame, chk.bound, q_a, q_b, target)
        worst = max(worst, length / ell if ell > 0 else 0.0)
        if trial < 6:  # the oracle's kinematics are Pinocchio's, for these frames too
            pose = robot.fk(q_b, chk.frame)
            p = chk.target_in_camera_batch(q_b[None], target)[0]
            assert np.allclose(pose.act(p), target, atol=1e-9)
    assert worst > 0.5  # the cases are not all trivially loose


@pytest.mark.parametrize("name", ["irb6600", "ur5", "panda"])
def test_piece_bounds_and_acceleration_with_the_whole_segments_direction(name, mounted):
    """On a bisection piece (end accelerations from the whole segment's direction, scaled
    by h²), ℓ >= the arc length and A >= the measured |dv/ds| (finite differences)."""
    robot = mounted[name]
    rng = np.random.default_rng(200 + len(name))
    frame = "cam_finger" if name == "panda" else "cam_flange"
    chk = VisibilityChecker(robot, CAMERA, frame=frame, derivative_test=True)
    meaningful = 0
    for trial in range(60):
        q_a, q_b = _segment(robot, rng)
        target = (_near_axis_target(robot, chk, q_a, rng) if trial % 2
                  else rng.uniform(-1.5, 1.5, 3))
        provider = chk.provider(target)
        provider.set_direction(q_b - q_a)
        s0, s1 = dyadic_piece(rng, 14)
        q0 = q_a + s0 * (q_b - q_a)
        q1 = q_a + s1 * (q_b - q_a)
        _, pa = provider.evaluate(q0, ONE, 0.0)
        _, pb = provider.evaluate(q1, ONE, 1.0)
        ell = float(provider.bound(q0, pa, q1, pb, ONE)[0])
        accel = provider.last_accel
        length = _arc_length(chk, q0, q1, target)
        assert length <= ell * (1 + 1e-9) + 1e-13, (name, trial, s0, s1)
        s = np.linspace(0.0, 1.0, 41)  # coarse: rounding stays far below the measured value
        p = _path(chk, q0, q1, target, s)
        h = s[1]
        fd = np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=1).max() / h**2
        noise = 1e-13 * max(1.0, np.abs(p).max()) / h**2  # FK rounding, amplified
        assert fd <= accel * (1 + 2e-3) + noise, (name, trial, s0, s1, fd, accel)
        meaningful += accel > 100 * noise
    assert meaningful >= 20


# --------------------------------------------------------------- visibility checks
def _tangent_target(chk, q0, dq, face, eps, rng):
    """A target on face ``face`` of the frustum at ``q0``, moved ``eps`` along its inward
    normal (eps < 0: outside), whose normal speed there is zero (a tangent graze), and at
    least 1e-3 m inside every other face. None when the draw does not fit."""
    robot = chk.robot
    data = robot.model.createData()
    J = pin.computeFrameJacobian(robot.model, data, q0, chk.chain.frame_id, pin.LOCAL_WORLD_ALIGNED)
    pose = data.oMf[chk.chain.frame_id]
    R, c = pose.rotation, pose.translation
    V, W = R.T @ (J[:3] @ dq), R.T @ (J[3:] @ dq)
    frustum = chk.camera.frustum
    n, off = frustum.normals[face], frustum.offsets[face]
    m = np.cross(n, W)  # d/ds (n · p) = -n · V - p · m
    if face < 4:  # side faces pass through the pinhole: span them by a corner ray
        e1 = chk.camera.corner_directions()[face]
    else:
        e1 = np.array([1.0, 0.0, 0.0])
    e1 = e1 - (e1 @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    base = off * n
    b = rng.uniform(-1.0, 1.0) * (0.5 if face >= 4 else 0.3)
    if abs(e1 @ m) < 1e-9:
        return None
    a = (-(n @ V) - (base + b * e2 + eps * n) @ m) / (e1 @ m)
    p = base + a * e1 + b * e2 + eps * n
    others = np.delete(frustum.normals @ p - frustum.offsets, face)
    if p[2] <= 0.05 or others.min() < 1e-3 or np.linalg.norm(p) > 4.0:
        return None
    return R @ p + c


@pytest.mark.parametrize(
    ("name", "camera", "derivative_test"),
    [("irb6600", CAMERA, True), ("ur5", DEPTH_CAMERA, True), ("panda", DEPTH_CAMERA, False),
     ("irb6600", DEPTH_CAMERA, False)],
    ids=["irb6600-derivative", "ur5-derivative-margin-near-far", "panda-margin-near-far",
         "irb6600-margin-near-far"],
)
def test_tangent_grazes_on_every_face_are_never_certified_when_outside(
    name, camera, derivative_test, mounted
):
    """Targets whose path touches a face tangentially and dips ``eps`` (1e-9..1e-4 m)
    outside are never certified; those kept ``eps`` inside are certified only when the
    refined oracle agrees. Both directions, one checker reused for every case."""
    robot = mounted[name]
    rng = np.random.default_rng(300 + len(name) + int(derivative_test))
    frame = "cam_finger" if name == "panda" else "cam_flange"
    chk = VisibilityChecker(robot, camera, frame=frame, max_evaluations=20_000,
                            derivative_test=derivative_test)
    n_faces = len(camera.frustum.normals)
    outside = inside_visible = 0
    while outside < 40 or inside_visible < 8:
        q_a = robot.random_configuration(rng)
        q_b = q_a + 10 ** rng.uniform(-2.0, -0.3) * (robot.random_configuration(rng) - q_a)
        s0 = float(rng.uniform(0.1, 0.9))
        face = int(rng.integers(n_faces))
        eps = float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-9, -4))
        target = _tangent_target(chk, q_a + s0 * (q_b - q_a), q_b - q_a, face, eps, rng)
        if target is None:
            continue
        forward, backward = chk.check(q_a, q_b, target), chk.check(q_b, q_a, target)
        if eps < 0:
            outside += 1
            assert not forward.visible and not backward.visible, (name, face, eps, s0)
            continue
        if not (forward.visible or backward.visible):
            continue
        truth = _dense_min_clearance(chk, q_a, q_b, target, extra=(s0,))
        assert truth > 0.0, (name, face, eps, s0, truth)
        inside_visible += 1
        assert chk.check(q_a, q_b, target).visible == forward.visible  # repeatable


@pytest.mark.parametrize(("name", "derivative_test"), [("irb6600", True), ("ur5", False), ("panda", True)])
def test_random_checks_agree_with_the_refined_oracle_both_ways(name, derivative_test, mounted):
    """Random segments (tiny to whole-range) and targets (in view, near axes): a visible
    answer in either direction needs the refined oracle's clearance > 0, and the two
    directions and a repeated check agree when the oracle is clear of the tolerance."""
    robot = mounted[name]
    rng = np.random.default_rng(400 + len(name))
    chk = VisibilityChecker(robot, DEPTH_CAMERA, frame="cam_wrist", max_evaluations=20_000,
                            derivative_test=derivative_test)
    x0, x1, y0, y1 = DEPTH_CAMERA.image_bounds
    counts = {True: 0, False: 0}
    for trial in range(60):
        q_a, q_b = _segment(robot, rng)
        if trial % 3 == 2:
            target = _near_axis_target(robot, chk, q_a, rng)
        else:
            pose = robot.fk(q_a + rng.uniform() * (q_b - q_a), chk.frame)
            ray = DEPTH_CAMERA.ray(rng.uniform(x0, x1), rng.uniform(y0, y1))
            target = pose.act(ray * rng.uniform(0.4, 2.6))
        results = [chk.check(q_a, q_b, target), chk.check(q_b, q_a, target),
                   chk.check(q_a, q_b, target)]
        assert results[0].visible == results[2].visible
        if any(r.visible for r in results):
            truth = _dense_min_clearance(chk, q_a, q_b, target)
            assert truth > 0.0, (name, trial, q_a, q_b, target)
            if truth > 1e-3:
                assert all(r.visible for r in results)
        counts[results[0].visible] += 1
    assert counts[True] >= 5 and counts[False] >= 5


def test_visibility_on_a_scene_robot_with_an_offset_base_and_hand_eye_camera():
    """The IRB6600 scene's base is placed off the origin and its camera frame has a rotated,
    offset hand-eye transform: targets (world frame) near axes and in view; bound >= arc
    length, and a visible answer (either direction, with the derivative test or not) only
    when the refined oracle agrees."""
    scene = dvc_pin.load_scene(DATA / "adversarial_irb6600_offset_base.yaml")
    robot = scene.robot
    assert not scene.base_placement.isIdentity() and scene.camera_frame == "camera"
    checks = [VisibilityChecker(robot, DEPTH_CAMERA, frame="camera", derivative_test=dt,
                                max_evaluations=20_000) for dt in (False, True)]
    rng = np.random.default_rng(700)
    x0, x1, y0, y1 = DEPTH_CAMERA.image_bounds
    visible = 0
    for trial in range(40):
        chk = checks[trial % 2]
        q_a, q_b = _segment(robot, rng)
        if trial % 4 == 3:
            target = _near_axis_target(robot, chk, q_a, rng)
        else:
            pose = robot.fk(q_a + rng.uniform() * (q_b - q_a), "camera")
            ray = DEPTH_CAMERA.ray(rng.uniform(x0, x1), rng.uniform(y0, y1))
            target = pose.act(ray * rng.uniform(0.4, 2.6))
        length = _arc_length(chk, q_a, q_b, target)
        assert length <= chk.motion_bound(q_a, q_b, target) * (1 + 1e-9) + 1e-13
        forward, backward = chk.check(q_a, q_b, target), chk.check(q_b, q_a, target)
        if forward.visible or backward.visible:
            assert _dense_min_clearance(chk, q_a, q_b, target) > 0.0, (trial, q_a, q_b, target)
            visible += 1
    assert visible >= 3


# ----------------------------------------------------------------------- collision
def _oracle_geometry_data(checker: CollisionChecker) -> pin.GeometryData:
    """Distances for the oracle: the checker's geometry with coal's default request (GJK
    stopped on the distance gap, 1e-6 m). A tighter tolerance does not converge on some
    cylinder pairs and returns garbage (-DBL_MAX, or 0.04 m for a true 0.2 m)."""
    return pin.GeometryData(checker.geometry_model)


def _oracle_min_distance(checker, gd, q_a, q_b, n=2001) -> float:
    model, data, gm = checker.model, checker.model.createData(), checker.geometry_model
    best = np.inf
    for s in np.linspace(0.0, 1.0, n):
        pin.computeDistances(model, data, gm, gd, q_a + s * (q_b - q_a))
        best = min(best, min(r.min_distance for r in gd.distanceResults))
    return best


def _geometry_vertices(checker: CollisionChecker) -> list[np.ndarray]:
    """Each robot geometry's points whose travel the bound must cover, in its joint frame
    (box corners, hull vertices, a cylinder's rim circles, sphere/capsule centres + surface)."""
    out = []
    for g in checker.geometry_model.geometryObjects[: checker.n_robot_geometries]:
        geom = g.geometry
        if isinstance(geom, coal.Box):
            h = np.asarray(geom.halfSide)
            local = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
        elif isinstance(geom, coal.Cylinder):
            t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
            ring = np.c_[geom.radius * np.cos(t), geom.radius * np.sin(t)]
            h = geom.halfLength
            local = np.r_[np.c_[ring, np.full(24, -h)], np.c_[ring, np.full(24, h)]]
        elif isinstance(geom, coal.ConvexBase):
            local = np.array(geom.points(), dtype=float).reshape(-1, 3)
        else:
            local = np.array(geom.vertices(), dtype=float).reshape(-1, 3)
        out.append(local @ g.placement.rotation.T + g.placement.translation)
    return out


@pytest.mark.parametrize(
    ("scene_file", "self_collision", "padding", "hulls", "n_trials"),
    [("adversarial_ur5_offset_base.yaml", True, 0.02, True, 10),
     ("adversarial_irb6600_offset_base.yaml", False, 0.05, True, 12),
     ("adversarial_panda_offset_base.yaml", True, 0.01, True, 6),
     ("adversarial_panda_offset_base.yaml", True, 0.0, False, 4)],
    ids=["ur5-self-padding", "irb6600-padding", "panda-self-fingers", "panda-bvh-meshes"],
)
def test_collision_travel_bounds_with_an_offset_base(scene_file, self_collision, padding, hulls,
                                                      n_trials):
    """With the base placed off the origin: every channel's ℓ (each bound variant) >= the
    measured travel of the geometry's points (world for obstacles, the other body's
    frame for self pairs), on whole segments and on bisection pieces."""
    scene = dvc_pin.load_scene(DATA / scene_file)
    robot = scene.robot
    assert not scene.base_placement.isIdentity()
    checkers = {b: CollisionChecker(robot, scene, self_collision=self_collision, padding=padding,
                                    bound=b, try_tight=0.0, convex_hulls=hulls)
                for b in ("tight", "exact", "independent")}
    ref = checkers["exact"]
    vertices = _geometry_vertices(ref)
    joints = [int(g.parentJoint) for g in ref.geometry_model.geometryObjects]
    rng = np.random.default_rng(500 + len(scene_file))
    data = robot.model.createData()
    for trial in range(n_trials):
        q_a, q_b = _segment(robot, rng)
        s_a, s_b = dyadic_piece(rng, 6, None if trial % 2 else 0)
        q0, q1 = q_a + s_a * (q_b - q_a), q_a + s_b * (q_b - q_a)
        s = np.linspace(0.0, 1.0, 2001)
        rot = np.empty((len(s), robot.model.njoints, 3, 3))
        pos = np.empty((len(s), robot.model.njoints, 3))
        for i, si in enumerate(s):
            pin.forwardKinematics(robot.model, data, q0 + si * (q1 - q0))
            for j, M in enumerate(data.oMi):
                rot[i, j], pos[i, j] = M.rotation, M.translation
        travel, cache = {}, {}
        for channel, (a, b) in enumerate(ref.pairs):
            moving = [(a, 0)] if b >= ref.n_robot_geometries else [(b, joints[a]), (a, joints[b])]
            lengths = []
            for g, ref_joint in moving:
                if (g, ref_joint) not in cache:
                    jg = joints[g]
                    world = np.einsum("nij,kj->nki", rot[:, jg], vertices[g]) + pos[:, jg, None, :]
                    # in the reference body's frame (the world for obstacles: joint 0)
                    rel = np.einsum("nji,nkj->nki", rot[:, ref_joint],
                                    world - pos[:, ref_joint, None, :])
                    cache[g, ref_joint] = np.linalg.norm(np.diff(rel, axis=0), axis=2).sum(axis=0).max()
                lengths.append(cache[g, ref_joint])
            travel[channel] = min(lengths)
        for bound, chk in checkers.items():
            provider = chk.provider()
            provider.begin_segment(q_a, q_b)
            channels = np.arange(chk.n_channels)
            _, pa = provider.evaluate(q0, channels)
            _, pb = provider.evaluate(q1, channels)
            ell = provider.bound(q0, pa, q1, pb, channels)
            for channel in channels:
                assert travel[channel] <= ell[channel] * (1 + 1e-9) + 1e-12, (
                    scene_file, bound, trial, ref.channel_name(channel), travel[channel], ell[channel])


@pytest.mark.parametrize(
    ("scene_file", "self_collision", "padding", "n_segments"),
    [("adversarial_ur5_offset_base.yaml", True, 0.02, 14),
     ("adversarial_irb6600_offset_base.yaml", False, 0.05, 24),
     ("adversarial_panda_offset_base.yaml", True, 0.01, 10)],
    ids=["ur5-self-padding", "irb6600-padding", "panda-self-fingers"],
)
def test_collision_checks_both_ways_and_repeated_agree_with_the_oracle(
    scene_file, self_collision, padding, n_segments
):
    """Certified free (forward, backward, repeated, one checker object for all) only when
    the 2001-step oracle keeps every pair above the padding. The oracle's own GJK and
    the checker's can differ by ~2e-5 m near contact (see the GJK test below), hence the
    3e-5 m slack; no case here comes that close."""
    scene = dvc_pin.load_scene(DATA / scene_file)
    robot = scene.robot
    # on the hulls: the oracle's exact mesh distances would cost ~0.3 ms a pair and step
    # (the meshes' verdicts are checked against them in tests/test_mesh_bounds.py)
    chk = CollisionChecker(robot, scene, self_collision=self_collision, padding=padding, geometry="hull")
    gd = _oracle_geometry_data(chk)
    rng = np.random.default_rng(600 + len(scene_file))
    free = blocked = 0
    while free + blocked < n_segments:
        q_a = robot.random_configuration(rng)
        q_b = q_a + rng.uniform(0.05, 1.0) * (robot.random_configuration(rng) - q_a)
        if not (chk.is_valid(q_a) and chk.is_valid(q_b)):
            continue
        results = [chk.check(q_a, q_b), chk.check(q_b, q_a), chk.check(q_a, q_b)]
        if any(r.collision_free for r in results):
            truth = _oracle_min_distance(chk, gd, q_a, q_b)
            assert truth > padding - 3e-5, (scene_file, q_a, q_b, truth)
            if truth > padding + 1e-3:
                assert all(r.collision_free for r in results)
            free += 1
        else:
            blocked += 1
            for r in results:
                assert r.witness is not None and r.reason
    assert free >= 3 and blocked >= 1


# --------------------------------------------------------------- the defect found
def _cube_under_cylinder(robot, q, depth):
    """A 2 cm cube whose top face is ``depth`` [m] above the lowest rim point of the
    IRB6600's link_6 cylinder at ``q``: that rim point is inside the cube, so the true
    signed distance is <= -depth (the two overlap)."""
    gm = robot.collision_model
    gid = [g.name for g in gm.geometryObjects].index("link_6_0")
    g = gm.geometryObjects[gid]
    data, gd = robot.model.createData(), pin.GeometryData(gm)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, gm, gd)
    M = gd.oMg[gid]
    axis = M.rotation[:, 2]
    down = np.array([0.0, 0.0, -1.0])
    radial = down - (down @ axis) * axis
    low = (M.translation + g.geometry.halfLength * np.sign(down @ axis) * axis
           + g.geometry.radius * radial / np.linalg.norm(radial))
    size = 0.02
    centre = low + np.array([0.0, 0.0, depth - size / 2])
    return Obstacle("cube", "box", {"size": (size,) * 3}, pin.SE3(np.eye(3), centre),
                    coal.Box(size, size, size))


def test_gjk_distance_is_a_lower_bound_near_contact(irb6600):
    """The cylinder of link_6 dips 2..20 µm into a cube along a 1e-7 rad motion of joint 1
    (a vertical axis: heights do not change, the cube is 2 cm wide): in collision all along,
    so no check may certify it. Numbers for the record: at depth 2e-6 m coal returns about
    +2e-6..+1.6e-5 m; with ``sqrt(max(d² - 1e-9, 0))`` instead of ``d - 1e-9`` it would be
    a lower bound (coal's own guarantee for this criterion)."""
    rng = np.random.default_rng(3)
    certified = []
    for trial in range(80):
        q = irb6600.random_configuration(rng)
        depth = float(10 ** rng.uniform(-5.7, -4.7))
        cube = _cube_under_cylinder(irb6600, q, depth)
        chk = CollisionChecker(irb6600, Scene("probe", None, irb6600, (cube,)))
        q_b = q.copy()
        q_b[0] += 1e-7
        result = chk.check(q, q_b)
        if result.collision_free:
            certified.append((trial, depth, chk.distances(q).min()))
    assert not certified, f"motions in collision certified free: {certified[:5]}"


def test_configurations_outside_prismatic_limits_are_rejected_or_not_certified(panda):
    """Fingers far beyond their limits, joint 1 turning 0.5 rad, a 2 cm ball where the left
    finger is half-way (it overlaps the ball by 2.75 cm there): the check must raise a
    ConfigurationError or answer not free; it certifies the motion after 16 tests."""
    q_a = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8, 2.0, 2.0])
    q_b = q_a.copy()
    q_b[0] = 0.5
    gm = panda.collision_model
    data, gd = panda.model.createData(), pin.GeometryData(gm)
    pin.forwardKinematics(panda.model, data, 0.5 * (q_a + q_b))
    pin.updateGeometryPlacements(panda.model, data, gm, gd)
    finger = [g.name for g in gm.geometryObjects].index("panda_leftfinger_0")
    ball = Obstacle("ball", "sphere", {"radius": 0.02}, pin.SE3(np.eye(3), gd.oMg[finger].translation.copy()),
                    coal.Sphere(0.02))
    chk = CollisionChecker(panda, Scene("probe", None, panda, (ball,)))
    assert chk.clearance(0.5 * (q_a + q_b))[0] < -0.02  # in collision half-way
    try:
        result = chk.check(q_a, q_b)
    except ConfigurationError:
        return
    assert not result.collision_free

"""Line of sight: soundness against an independent dense ray test, and each option's cases.

The oracle is written here: at each of 5000 steps of a segment it places every occluder
with Pinocchio's own kinematics, and clips the cut sight segment (from ``P + e u`` to
the camera centre) against each occluder's half-spaces (Cyrus–Beck): a box's six faces,
a half-space, or the convex hull of a robot mesh (trimesh's hull of the mesh's vertices,
the shape the checker replaces the mesh with). The interval left after clipping is
non-empty iff the segment meets the (closed) occluder. Nothing of dvc_pin's sight code
or its distances is used.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

import dvc_pin
from dvc_pin.camera import PinholeCamera
from dvc_pin.certifier import Outcome, certify
from dvc_pin.errors import BadParameterError, BadTargetError, IKError, UnknownFrameError
from dvc_pin.scene import Obstacle, Scene
from dvc_pin.visibility import VisibilityChecker
from dvc_pin.visibility.occlusion import scene_exclusions

STEPS = 5000
WIDE = PinholeCamera(focal_length_mm=1.5, pixels_per_mm=(100.0, 100.0))  # ±73° across


# ------------------------------------------------------------------ the oracle
def _halfspaces_of(geometry) -> tuple[np.ndarray, np.ndarray]:
    """Outward normals and offsets (``n · x <= o`` inside) of a shape, in its own frame."""
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, dtype=float)
        normals = np.vstack([np.eye(3), -np.eye(3)])
        return normals, np.concatenate([h, h])
    if isinstance(geometry, coal.Halfspace):
        return np.asarray(geometry.n, dtype=float).reshape(1, 3), np.array([float(geometry.d)])
    vertices = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
    hull = trimesh.Trimesh(vertices=vertices).convex_hull
    normals = np.asarray(hull.face_normals)
    offsets = np.einsum("fi,fi->f", normals, hull.vertices[hull.faces[:, 0]])
    planes = np.unique(np.round(np.c_[normals, offsets], 12), axis=0)  # coplanar triangles once
    return planes[:, :3], planes[:, 3] + 1e-9


def _hits(A, B, normals, offsets) -> np.ndarray:
    """Per row, whether the segment ``A → B`` meets ``{x : n · x <= o for every face}``."""
    start = (normals @ A[:, :, None])[..., 0] - offsets
    slope = (normals @ (B - A)[:, :, None])[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -start / slope
    t_lo = np.where(slope < 0, t, 0.0).max(axis=1, initial=0.0)
    t_hi = np.where(slope > 0, t, 1.0).min(axis=1, initial=1.0)
    parallel_out = ((slope == 0) & (start > 0)).any(axis=1)
    return (t_lo <= t_hi) & ~parallel_out


class DenseRays:
    """The sight segments of a robot camera at dense steps, against obstacles and links."""

    def __init__(self, robot, frame, obstacles, excluded_links, clearance=0.01):
        self.robot = robot
        self.frame_id = robot.frame_id(frame)
        self.clearance = clearance
        model = robot.model
        self.obstacles = [(_halfspaces_of(o.geometry), o.placement) for o in obstacles]
        self.links = []
        for g, obj in enumerate(robot.collision_model.geometryObjects):
            if model.frames[obj.parentFrame].name not in excluded_links:
                self.links.append((g, _halfspaces_of(obj.geometry)))
        # a bounding ball of each link in its frame, to skip the steps far from it
        self.balls = {}
        for g, _ in self.links:
            geometry = robot.collision_model.geometryObjects[g].geometry
            if isinstance(geometry, coal.Box):
                centre, radius = np.zeros(3), float(np.linalg.norm(geometry.halfSide))
            else:
                v = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
                centre = 0.5 * (v.min(0) + v.max(0))
                radius = float(np.linalg.norm(v - centre, axis=1).max())
            self.balls[g] = (centre, radius + 1e-6)

    def occluded(self, q_a, q_b, targets, steps=STEPS, radius=0.0, rays=12) -> np.ndarray:
        """``(steps,)`` True where some target's cut sight segment meets an occluder.

        With ``radius > 0`` each target is a ball: ``rays`` lines from the camera centre to
        points of its surface (and its centre) are cast, each cut where the matching point
        of the centre's line is within ``clearance + radius`` of the centre.
        """
        model, gm = self.robot.model, self.robot.collision_model
        data = model.createData()
        s = np.linspace(0.0, 1.0, steps)
        centres = np.empty((steps, 3))
        joints = np.empty((steps, model.njoints, 4, 4))  # Pinocchio's joint placements
        for k, sk in enumerate(s):
            pin.forwardKinematics(model, data, q_a + sk * (q_b - q_a))
            centres[k] = pin.updateFramePlacement(model, data, self.frame_id).translation
            joints[k] = [M.homogeneous for M in data.oMi]
        link_poses = {}
        for g, _ in self.links:
            obj = gm.geometryObjects[g]
            H = joints[:, obj.parentJoint] @ obj.placement.homogeneous
            link_poses[g] = (H[:, :3, :3], H[:, :3, 3])
        hit = np.zeros(steps, dtype=bool)
        cut = self.clearance + radius
        directions = np.random.default_rng(0).normal(size=(rays, 3))
        directions /= np.linalg.norm(directions, axis=1)[:, None]
        offsets = np.vstack([np.zeros((1, 3)), radius * directions]) if radius > 0 else np.zeros((1, 3))
        for P in np.atleast_2d(targets):
            r = np.linalg.norm(centres - P, axis=1)
            hit |= r <= cut
            for x in P + offsets:  # the line c -> x, from c to its point paired with P + cut u
                A = centres + (1.0 - cut / np.maximum(r, 1e-12))[:, None] * (x - centres)
                hit |= self._segments_hit(A, centres, link_poses)
        return hit

    def _segments_hit(self, A, centres, link_poses) -> np.ndarray:
        """Per step, whether the segment ``A → centre`` meets an obstacle or a link."""
        steps = len(A)
        hit = np.zeros(steps, dtype=bool)
        for (n, o), M in self.obstacles:
            nw = np.broadcast_to(n @ M.rotation.T, (steps, *n.shape))
            ow = np.broadcast_to(o + nw[0] @ M.translation, (steps, len(o)))
            hit |= _hits(A, centres, nw, ow)
        for g, (n, o) in self.links:
            R, t = link_poses[g]
            centre, radius = self.balls[g]
            x = np.einsum("nij,j->ni", R, centre) + t  # the ball's centre per step
            d = centres - A
            w = np.clip(np.einsum("ni,ni->n", x - A, d) / np.einsum("ni,ni->n", d, d), 0.0, 1.0)
            near = np.flatnonzero(np.linalg.norm(A + w[:, None] * d - x, axis=1) <= radius)
            if near.size == 0:
                continue
            nw = n @ R[near].transpose(0, 2, 1)  # the faces' normals in the world, per step
            hit[near] |= _hits(A[near], centres[near], nw, o + (nw @ t[near][:, :, None])[..., 0])
        return hit


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def bin_scene():
    return dvc_pin.load_scene("bin_picking")


def _hand_eye(name, parent, xyz):
    robot = dvc_pin.load_robot(name)
    robot.add_frame("camera", parent, pin.SE3(np.eye(3), np.array(xyz, dtype=float)))
    return robot


@pytest.fixture(scope="module")
def hand_eye_robots():
    return {
        "ur5": _hand_eye("ur5", "tool0", (0.0, 0.07, 0.02)),
        "panda": _hand_eye("panda", "panda_hand", (0.07, 0.0, 0.04)),
    }


def _box(name, centre, axis, size):
    """A box obstacle of ``size`` (x, y, z) with its z along ``axis``."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(axis, x), axis])
    return Obstacle(name, "box", {"size": tuple(size)}, pin.SE3(R, np.asarray(centre, dtype=float)),
                    coal.Box(*size))


def _scene_with(robot, obstacles):
    return Scene("test", None, robot, tuple(obstacles), camera_frame="camera")


def _camera(robot, q, frame="camera"):
    pose = robot.fk(q, frame)
    return pose.translation.copy(), pose.rotation.copy()


def _short_segment(robot, rng, scale):
    q_mid = robot.random_configuration(rng)
    dq = rng.normal(size=robot.nq)
    dq *= scale / np.linalg.norm(dq)
    q_a = np.clip(q_mid - dq, robot.lower, robot.upper)
    q_b = np.clip(q_mid + dq, robot.lower, robot.upper)
    return q_a, q_b


def _bar_case(robot, rng, where):
    """A segment, a target ahead of the camera and a 5 mm bar across the mid sight line.

    The bar is perpendicular to the mid sight line and to the camera's motion, so the
    line sweeps across it; ``where`` puts it near the camera, near the target, or anywhere.
    A box under the target (its top 4 mm below it, facing the camera) is the object the
    target sits on.
    """
    q_a, q_b = _short_segment(robot, rng, rng.uniform(0.05, 0.3))
    c_a, _ = _camera(robot, q_a)
    c_b, _ = _camera(robot, q_b)
    c_m, R_m = _camera(robot, 0.5 * (q_a + q_b))
    P = c_m + rng.uniform(0.5, 1.2) * R_m[:, 2] + rng.normal(scale=0.05, size=3)
    u = (c_m - P) / np.linalg.norm(c_m - P)
    spans = {"camera": (0.8, 0.95), "target": (0.03, 0.15)}
    lam = rng.uniform(*spans.get(where, (0.1, 0.9)))
    motion = c_b - c_a
    axis = np.cross(u, motion) if np.linalg.norm(np.cross(u, motion)) > 1e-6 else np.cross(u, [0, 0, 1.0])
    sweep = np.cross(axis / np.linalg.norm(axis), u)  # the direction the sight line sweeps
    offset = rng.uniform(-1.0, 1.0) * (0.7 * lam * np.linalg.norm(motion) + 0.01) * sweep
    x = P + lam * (c_m - P) + offset
    bar = _box("bar", x, axis, (0.005, 0.005, 0.4))
    support = _box("support", P - (0.004 + 0.05) * u, u, (0.2, 0.2, 0.1))
    return q_a, q_b, P, [bar, support]


# ------------------------------------------------------------------ soundness
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_thin_bars_near_camera_and_target_are_never_missed(name, hand_eye_robots):
    robot = hand_eye_robots[name]
    rng = np.random.default_rng(12 if name == "ur5" else 13)
    tally = {"certified": 0, "occluded": 0, "caught": 0}
    for i in range(14):
        q_a, q_b, P, obstacles = _bar_case(robot, rng, ("camera", "target", "any")[i % 3])
        checker = VisibilityChecker(robot, WIDE, frame="camera", scene=_scene_with(robot, obstacles),
                                    occlusion=True)
        oracle = DenseRays(robot, "camera", obstacles, checker.sight.excluded_links)
        result = checker.check(q_a, q_b, P)
        occluded = oracle.occluded(q_a, q_b, P)
        tally["certified"] += result.visible
        tally["occluded"] += occluded.any()
        if occluded.any():
            assert not result.visible, (name, i, np.flatnonzero(occluded)[:3])
            tally["caught"] += result.occluder is not None
    assert tally["certified"] >= 2 and tally["occluded"] >= 3, tally


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_balls_and_point_sets_behind_thin_bars_are_never_missed(name, hand_eye_robots):
    """A ball's sight lines (12 to its surface and its centre, cast densely) and each point of a set."""
    robot = hand_eye_robots[name]
    rng = np.random.default_rng(31 if name == "ur5" else 32)
    certified = occluded_cases = 0
    for i in range(8):
        q_a, q_b, P, obstacles = _bar_case(robot, rng, "any")
        checker = VisibilityChecker(robot, WIDE, frame="camera", scene=_scene_with(robot, obstacles[:1]),
                                    occlusion=True)
        oracle = DenseRays(robot, "camera", obstacles[:1], checker.sight.excluded_links)
        if i % 2:
            radius = rng.uniform(0.005, 0.05)
            result = checker.check(q_a, q_b, dvc_pin.Sphere(P, radius))
            occluded = oracle.occluded(q_a, q_b, P, radius=radius)
        else:
            points = P + rng.normal(scale=0.03, size=(3, 3))
            result = checker.check(q_a, q_b, points)
            occluded = oracle.occluded(q_a, q_b, points)
        certified += result.visible
        occluded_cases += occluded.any()
        if occluded.any():
            assert not result.visible, (name, i)
    assert certified >= 1 and occluded_cases >= 2, (certified, occluded_cases)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_link_crossing_the_sight_line_is_never_missed(name, hand_eye_robots):
    """Sight channels alone (the engine's ``channels``): targets behind a link at mid-segment."""
    robot = hand_eye_robots[name]
    rng = np.random.default_rng(21 if name == "ur5" else 22)
    checker = VisibilityChecker(robot, WIDE, frame="camera", scene=_scene_with(robot, []), occlusion=True)
    oracle = DenseRays(robot, "camera", [], checker.sight.excluded_links)
    links = [g for g, _ in oracle.links]
    certified = occluded_cases = 0
    for _ in range(12):
        q_a, q_b = _short_segment(robot, rng, rng.uniform(0.05, 0.25))
        q_m = 0.5 * (q_a + q_b)
        data = robot.model.createData()
        gdata = pin.GeometryData(robot.collision_model)
        pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q_m)
        g = int(rng.choice(links))  # the sight line grazes one of its vertices at mid-segment
        geometry = robot.collision_model.geometryObjects[g].geometry
        local = (np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
                 if not isinstance(geometry, coal.Box) else np.asarray(geometry.halfSide).reshape(1, 3))
        x = gdata.oMg[g].act(local[rng.integers(len(local))])
        c_m, _ = _camera(robot, q_m)
        P = c_m + rng.uniform(1.3, 2.0) * (x - c_m) + rng.normal(scale=0.02, size=3)
        provider = checker.provider(P)
        provider.set_direction(q_b - q_a)
        cert = certify(provider, q_a, q_b, tolerance=1e-6, max_evaluations=200_000,
                       channels=np.arange(1, provider.n_channels))
        occluded = oracle.occluded(q_a, q_b, P)
        certified += cert.certified
        occluded_cases += occluded.any()
        if occluded.any():
            assert not cert.certified
    assert certified >= 1 and occluded_cases >= 3, (certified, occluded_cases)


@pytest.mark.parametrize("name", ["ur5", "panda", "irb6600"])
def test_every_point_of_the_cut_sight_segment_travels_less_than_the_bound(name, hand_eye_robots, bin_scene):
    """ℓ of a sight channel: the paired points' measured arc lengths vs the camera centre's bound."""
    if name == "irb6600":
        robot, frame = bin_scene.robot, bin_scene.camera_frame
    else:
        robot, frame = hand_eye_robots[name], "camera"
    checker = VisibilityChecker(robot, WIDE, frame=frame, scene=_scene_with(robot, []), occlusion=True)
    sight, (data, gdata) = checker.sight, checker._sight_data()
    rng = np.random.default_rng(41)
    lam = np.linspace(0.0, 1.0, 11)[:, None, None]
    e = checker.sight_clearance
    tested = 0
    while tested < 12:
        q_a, q_b = _short_segment(robot, rng, 10 ** rng.uniform(-2.0, 0.0))
        s = np.linspace(0.0, 1.0, 2001)
        c = np.array([robot.fk(q_a + si * (q_b - q_a), frame).translation for si in s])
        P = c[1000] + rng.normal(scale=0.5, size=3)
        r = np.linalg.norm(c - P, axis=1)
        if r.min() <= 2 * e:
            continue
        u = (c - P) / r[:, None]
        X = (1.0 - lam) * (P + e * u) + lam * c  # (λ, s, 3): the pairing of the derivation
        arc = np.linalg.norm(np.diff(X, axis=1), axis=2).sum(axis=1)
        L_c, _ = sight.travel(sight.sample(q_a, data, gdata), sight.sample(q_b, data, gdata), q_b - q_a)
        assert arc.max() <= L_c * (1 + 1e-9) + 1e-12, (name, arc.max(), L_c)
        tested += 1


def _look_at(scene, position, rng):
    """A configuration whose camera sits at ``position`` and looks at the pick point."""
    P = scene.targets["pick"]
    z = (P - position) / np.linalg.norm(P - position)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    pose = pin.SE3(np.column_stack([x, np.cross(z, x), z]), np.asarray(position, dtype=float))
    try:
        return dvc_pin.solve_ik(scene.robot, scene.camera_frame, pose, scene.configurations["approach"],
                                position_tolerance=1e-4, rotation_tolerance=1e-3, restarts=2,
                                seed=int(rng.integers(1 << 30))).q
    except IKError:
        return None


def test_bin_walls_hide_the_pick_point_from_low_views(bin_scene):
    """The bin cell (IRB6600): random low and high views, the walls and the arm as occluders."""
    rng = np.random.default_rng(5)
    P = bin_scene.targets["pick"]
    checker = VisibilityChecker(bin_scene.robot, WIDE, frame=bin_scene.camera_frame, scene=bin_scene,
                                occlusion=True)  # default: camera body and touch links
    plain = VisibilityChecker(bin_scene.robot, WIDE, frame=bin_scene.camera_frame)
    oracle = DenseRays(bin_scene.robot, bin_scene.camera_frame, bin_scene.obstacles,
                       scene_exclusions(bin_scene.robot, bin_scene.camera_frame, bin_scene))
    counts = {"plain visible": 0, "plain visible, occluded": 0, "certified": 0}
    cases = 0
    while cases < 10:
        ends = []
        for _ in range(2):
            azimuth = rng.uniform(-0.9, 0.9) + np.pi
            elevation = rng.uniform(0.3, 0.9)
            d = rng.uniform(0.7, 1.2)
            ends.append(P + d * np.array([np.cos(elevation) * np.cos(azimuth),
                                          np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]))
        q_a, q_b = (_look_at(bin_scene, c, rng) for c in ends)
        if q_a is None or q_b is None:
            continue
        cases += 1
        occluded = oracle.occluded(q_a, q_b, P)
        result = checker.check(q_a, q_b, P)
        base = plain.check(q_a, q_b, P)
        counts["plain visible"] += base.visible
        counts["plain visible, occluded"] += base.visible and occluded.any()
        counts["certified"] += result.visible
        if occluded.any():
            assert not result.visible
        if result.visible:
            assert base.visible  # the frustum channel is the plain check's
    assert counts["certified"] >= 1 and counts["plain visible, occluded"] >= 1, counts


# ------------------------------------------------------------- each option
@pytest.fixture(scope="module")
def ur5_view(hand_eye_robots):
    """A UR5 segment along which the target 0.8 m ahead stays in view and unhidden by the arm."""
    robot = hand_eye_robots["ur5"]
    free = VisibilityChecker(robot, WIDE, frame="camera", scene=_scene_with(robot, []), occlusion=True)
    rng = np.random.default_rng(3)
    while True:
        q_a = robot.random_configuration(rng)
        q_b = np.clip(q_a + 0.08 * rng.normal(size=robot.nq), robot.lower, robot.upper)
        c, R = _camera(robot, 0.5 * (q_a + q_b))
        P = c + 0.8 * R[:, 2]
        if free.check(q_a, q_b, P).visible:
            return robot, q_a, q_b, P


def _checker(robot, obstacles, **options):
    return VisibilityChecker(robot, WIDE, frame="camera", scene=_scene_with(robot, obstacles),
                             occlusion=True, **options)


def _bar_across(robot, q, P, lam, shift=0.0, width=0.005):
    """A bar across the sight line of ``q`` at fraction ``lam`` from the target, moved by ``shift``."""
    c, R = _camera(robot, q)
    u = (c - P) / np.linalg.norm(c - P)
    side = np.cross(u, R[:, 0])
    side /= np.linalg.norm(side)
    return _box("bar", P + lam * (c - P) + shift * np.cross(side, u), side, (width, width, 0.4))


def test_an_occluder_at_an_endpoint_is_named(ur5_view):
    robot, q_a, q_b, P = ur5_view
    hidden = _checker(robot, [_bar_across(robot, q_a, P, 0.5)]).check(q_a, q_b, P)
    assert not hidden.visible and hidden.outcome is Outcome.ENDPOINT
    assert hidden.occluder == "bar" and "occluded by bar" in hidden.reason and "start" in hidden.reason
    assert hidden.witness.s == 0.0 and np.array_equal(hidden.witness.q, q_a)
    clear = _checker(robot, [_bar_across(robot, q_a, P, 0.5, shift=0.3)]).check(q_a, q_b, P)
    assert clear.visible and clear.occluder is None and "unoccluded" in clear.reason
    assert clear.line_of_sight is not None and "0.01 m" in clear.line_of_sight


def test_an_occluder_inside_the_motion_is_found_with_its_witness(ur5_view):
    robot, q_a, q_b, P = ur5_view
    q_m = 0.5 * (q_a + q_b)
    result = _checker(robot, [_bar_across(robot, q_m, P, 0.3)]).check(q_a, q_b, P)
    plain = VisibilityChecker(robot, WIDE, frame="camera").check(q_a, q_b, P)
    assert plain.visible and not result.visible
    assert result.occluder == "bar" and "occluded by bar" in result.reason
    s = result.witness.s
    assert np.allclose(result.witness.q, q_a + s * (q_b - q_a))
    assert DenseRays(robot, "camera", [_bar_across(robot, q_m, P, 0.3)], ()).occluded(
        result.witness.q, result.witness.q, P, steps=1)[0]


def test_the_object_the_target_sits_on_is_not_an_occluder(ur5_view):
    robot, q_a, q_b, P = ur5_view
    c, _ = _camera(robot, q_a)
    u = (c - P) / np.linalg.norm(c - P)
    support = _box("table", P - 0.05 * u, u, (0.3, 0.3, 0.1))  # its top face through P
    assert _checker(robot, [support]).check(q_a, q_b, P).visible
    touching = _checker(robot, [support], sight_clearance=0.0).check(q_a, q_b, P)
    assert not touching.visible and touching.occluder == "table"


def test_excluded_links_are_not_occluders(hand_eye_robots):
    robot = hand_eye_robots["ur5"]
    default = _checker(robot, [])
    assert default.sight.excluded_links == ("ee_link", "wrist_3_link")
    rng = np.random.default_rng(8)
    for _ in range(200):  # a view the forearm hides, with the target in the frustum
        q = robot.random_configuration(rng)
        data = robot.model.createData()
        c, R = _camera(robot, q)
        forearm = robot.collision_model.geometryObjects[3]
        gdata = pin.GeometryData(robot.collision_model)
        pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q)
        P = c + 1.8 * (gdata.oMg[3].translation - c)
        if (VisibilityChecker(robot, WIDE, frame="camera").clearance(q, P) > 0.01
                and default.check(q, q, P).occluder == forearm.name):
            break
    else:
        pytest.fail("no view hidden by the forearm found")
    again = _checker(robot, [], sight_excluded_links=["ee_link", "wrist_3_link", "forearm_link"])
    assert again.check(q, q, P).occluder != forearm.name


def test_a_ball_must_be_whole_in_view_and_unhidden(ur5_view):
    robot, q_a, q_b, P = ur5_view
    near_miss = _bar_across(robot, q_a, P, 0.5, shift=0.04)
    checker = _checker(robot, [near_miss])
    assert checker.check(q_a, q_b, dvc_pin.Sphere(P, 0.0)).visible
    assert checker.check(q_a, q_b, dvc_pin.Sphere(P, 0.01)).visible
    hidden = checker.check(q_a, q_b, dvc_pin.Sphere(P, 0.08))  # its edge passes behind the bar
    assert not hidden.visible and hidden.occluder == "bar"
    plain = VisibilityChecker(robot, WIDE, frame="camera")
    assert plain.check(q_a, q_b, dvc_pin.Sphere(P, 0.05)).visible
    huge = plain.check(q_a, q_b, dvc_pin.Sphere(P, 2.0))  # wider than the view at 0.8 m
    assert not huge.visible and huge.occluder is None and "outside" in huge.reason


def test_every_point_of_a_set_must_be_in_view_and_unhidden(ur5_view):
    robot, q_a, q_b, P = ur5_view
    c, R = _camera(robot, q_a)
    other = P + 0.1 * R[:, 0]
    bar = _bar_across(robot, q_a, other, 0.5)
    points = np.array([P, other])
    checker = _checker(robot, [bar])
    assert checker.check(q_a, q_b, points[:1]).visible
    hidden = checker.check(q_a, q_b, points)
    assert not hidden.visible and hidden.occluder == "bar" and "point 1" in hidden.reason
    plain = VisibilityChecker(robot, WIDE, frame="camera")
    assert plain.check(q_a, q_b, points).visible
    outside = plain.check(q_a, q_b, np.array([P, c - R[:, 2]]))  # behind the camera
    assert not outside.visible and "point 1" in outside.reason


def test_occlusion_off_keeps_the_plain_check(bin_scene):
    q = bin_scene.configurations
    P = bin_scene.targets["pick"]
    camera = PinholeCamera.paper()
    plain = VisibilityChecker(bin_scene.robot, camera, frame=bin_scene.camera_frame)
    with_scene = VisibilityChecker(bin_scene.robot, camera, frame=bin_scene.camera_frame, scene=bin_scene)
    for a, b in (("start", "approach"), ("approach", "pick"), ("start", "corner")):
        r1, r2 = plain.check(q[a], q[b], P), with_scene.check(q[a], q[b], P)
        assert (r1.visible, r1.evaluations, r1.reason) == (r2.visible, r2.evaluations, r2.reason)
        assert r2.line_of_sight is None and r2.occluder is None


def test_a_checker_with_occlusion_pickles(bin_scene):
    import pickle

    q = bin_scene.configurations
    checker = VisibilityChecker(bin_scene.robot, WIDE, frame=bin_scene.camera_frame, scene=bin_scene,
                                occlusion=True)  # default: camera body and touch links
    copy = pickle.loads(pickle.dumps(checker))
    r1 = checker.check(q["approach"], q["pick"], bin_scene.targets["pick"])
    r2 = copy.check(q["approach"], q["pick"], bin_scene.targets["pick"])
    assert (r1.visible, r1.evaluations, r1.reason) == (r2.visible, r2.evaluations, r2.reason)


# ------------------------------------------------------------------ bad input
def test_bad_options_raise_typed_errors(bin_scene):
    robot, frame = bin_scene.robot, bin_scene.camera_frame
    with pytest.raises(BadParameterError, match="scene"):
        VisibilityChecker(robot, WIDE, frame=frame, occlusion=True)
    with pytest.raises(UnknownFrameError, match="link_9"):
        VisibilityChecker(robot, WIDE, frame=frame, scene=bin_scene, occlusion=True,
                          sight_excluded_links=["link_9"])
    for bad in ({"sight_clearance": -0.01}, {"sight_radius": float("nan")}, {"occlusion": "yes"}):
        with pytest.raises(BadParameterError):
            VisibilityChecker(robot, WIDE, frame=frame, scene=bin_scene, **bad)
    with pytest.raises(BadParameterError, match="Scene"):
        VisibilityChecker(robot, WIDE, frame=frame, scene="bin_picking", occlusion=True)


@pytest.mark.parametrize(
    "target",
    [np.zeros((0, 3)), np.zeros((2, 4)), np.zeros((2, 3, 3)), [[1.0, np.nan, 0.5]], "pick",
     [[1.0, 2.0, 3.0], [1.0, 2.0]]],
)
def test_bad_targets_raise_typed_errors(bin_scene, target):
    checker = VisibilityChecker(bin_scene.robot, WIDE, frame=bin_scene.camera_frame)
    q = bin_scene.configurations
    with pytest.raises(BadTargetError):
        checker.check(q["approach"], q["pick"], target)


def test_bad_spheres_raise_typed_errors():
    for centre, radius in (([0.0, 0.0, 1.0], -0.1), ([0.0, np.nan, 1.0], 0.1), ([0.0, 1.0], 0.1),
                           ([0.0, 0.0, 1.0], float("inf")), ([0.0, 0.0, 1.0], "big")):
        with pytest.raises(BadTargetError):
            dvc_pin.Sphere(centre, radius)


def test_binpick_certifies_the_line_of_sight(tmp_path, capsys):
    from dvc_pin.cli import main

    common = ["binpick", "--vertices", "30", "--neighbours", "6", "--workers", "1", "--no-progress",
              "--out", str(tmp_path)]
    assert main([*common, "--occlusion", "--sight-exclude", "link_9"]) == 2
    assert "link_9" in capsys.readouterr().err
    code = main([*common, "--occlusion", "--sight-exclude", "link_4", "--sight-exclude", "link_6"])
    out = capsys.readouterr().out
    assert code in (0, 1) and "line of sight certified too" in out and "link_4, link_6" in out


def test_threads_share_an_occlusion_checker(bin_scene):
    from concurrent.futures import ThreadPoolExecutor

    q = bin_scene.configurations
    checker = VisibilityChecker(bin_scene.robot, WIDE, frame=bin_scene.camera_frame, scene=bin_scene,
                                occlusion=True)  # default: camera body and touch links
    P = bin_scene.targets["pick"]
    pairs = [(a, b) for a in ("start", "approach", "pick", "corner") for b in ("approach", "pick", "corner")
             if a != b]

    def run(pair):
        r = checker.check(q[pair[0]], q[pair[1]], P)
        return r.visible, r.evaluations, r.reason

    serial = [run(p) for p in pairs]
    with ThreadPoolExecutor(4) as pool:
        assert list(pool.map(run, pairs)) == serial

"""The bundled IRB6600-225/2.55 model against the reference table (robots/irb6600/README.md)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from scipy.spatial.transform import Rotation

from dvc_pin._resources import data_dir

URDF = data_dir("robots") / "irb6600" / "irb6600.urdf"

# The reference table: joint origin in the parent (every rpy = 0), axis, limits, velocity.
TABLE = [
    ("joint_1", (0, 0, 0.780), (0, 0, 1), -3.14159, 3.14159, 1.74533),
    ("joint_2", (0.320, 0, 0), (0, 1, 0), -1.13446, 1.39626, 1.57080),
    ("joint_3", (0, 0, 1.075), (0, 1, 0), -3.14159, 1.04720, 1.57080),
    ("joint_4", (0, 0, 0.200), (1, 0, 0), -5.23599, 5.23599, 2.61799),
    ("joint_5", (1.142, 0, 0), (0, 1, 0), -2.09440, 2.09440, 2.09440),
    ("joint_6", (0.200, 0, 0), (1, 0, 0), -5.23599, 5.23599, 3.31613),
]

# Link envelopes (boxes in each link frame) from the reference table.
ENVELOPES = {
    "base_link": ((-0.726, 0.41), (-0.395, 0.395), (0.0, 0.35)),
    "link_1": ((-0.351, 0.569), (-0.455, 0.391), (-0.566, 0.25)),
    "link_2": ((-0.215, 0.215), (-0.435, 0.014), (-0.144, 1.224)),
    "link_3": ((-0.296, 0.23), (-0.282, 0.339), (-0.198, 0.385)),
    "link_4": ((0.23, 1.276), (-0.183, 0.174), (-0.134, 0.134)),
    "link_5": ((-0.125, 0.163), (-0.096, 0.096), (-0.103, 0.103)),
}


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _exp_twist(omega, point, theta):
    """exp([S] θ) for a revolute screw with unit axis omega through point."""
    R = Rotation.from_rotvec(np.asarray(omega) * theta).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = (np.eye(3) - R) @ np.asarray(point)
    return T


def _poe_tool0(q):
    """tool0 by the product of exponentials, written from the table alone."""
    points, origin = [], np.zeros(3)
    for _, offset, *_ in TABLE:
        origin = origin + np.asarray(offset)  # every rpy is 0: offsets add up at q = 0
        points.append(origin.copy())
    M = np.eye(4)
    M[:3, :3] = Rotation.from_euler("xyz", [0, np.pi / 2, 0]).as_matrix()
    M[:3, 3] = points[-1]
    T = np.eye(4)
    for (_, _, axis, *_), point, theta in zip(TABLE, points, q, strict=True):
        T = T @ _exp_twist(axis, point, theta)
    return T @ M


def test_zero_configuration(irb6600):
    q = np.zeros(6)
    tool0 = irb6600.fk(q, "tool0")
    np.testing.assert_allclose(tool0.translation, [1.662, 0, 2.055], atol=1e-12)
    np.testing.assert_allclose(tool0.rotation[:, 2], [1, 0, 0], atol=1e-12)  # z along base +x
    np.testing.assert_allclose(tool0.rotation[:, 0], [0, 0, -1], atol=1e-12)  # x along base -z
    wrist = irb6600.joint_axes(q).points[4]  # joint 5's axis passes through the wrist centre
    np.testing.assert_allclose(wrist, [1.462, 0, 2.055], atol=1e-12)
    np.testing.assert_allclose(irb6600.fk(q, "link_5").translation, [1.462, 0, 2.055], atol=1e-12)


def test_fk_matches_product_of_exponentials(irb6600):
    rng = np.random.default_rng(6600)
    for _ in range(200):
        q = irb6600.random_configuration(rng)
        expected = _poe_tool0(q)
        np.testing.assert_allclose(irb6600.fk(q, "tool0").homogeneous, expected, atol=1e-9)


def test_limits_and_velocities_match_table(irb6600):
    assert irb6600.joint_names == tuple(row[0] for row in TABLE)
    np.testing.assert_allclose(irb6600.lower, [row[3] for row in TABLE], atol=1e-12)
    np.testing.assert_allclose(irb6600.upper, [row[4] for row in TABLE], atol=1e-12)
    np.testing.assert_allclose(irb6600.velocity_limit, [row[5] for row in TABLE], atol=1e-12)


def test_urdf_parses_with_yourdfpy_and_pinocchio():
    urdf = yourdfpy.URDF.load(str(URDF), build_scene_graph=False, load_meshes=False)
    joints = {j.name: j for j in urdf.robot.joints}
    for name, origin, axis, lower, upper, velocity in TABLE:
        joint = joints[name]
        assert joint.type == "revolute"
        np.testing.assert_allclose(joint.origin[:3, 3], origin, atol=1e-12)
        np.testing.assert_allclose(joint.origin[:3, :3], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(joint.axis, axis)
        assert (joint.limit.lower, joint.limit.upper, joint.limit.velocity) == pytest.approx(
            (lower, upper, velocity)
        )
    model = pin.buildModelFromUrdf(str(URDF))
    assert model.nq == 6
    # No meshes anywhere: every geometry is a primitive.
    for link in urdf.robot.links:
        for element in [*link.collisions, *link.visuals]:
            assert element.geometry.mesh is None, link.name


def _corners(envelope):
    return np.array([[x, y, z] for x in envelope[0] for y in envelope[1] for z in envelope[2]])


def _inside(geometry, points_local):
    """Whether points (in the primitive's own frame) are inside a coal primitive."""
    kind = type(geometry).__name__
    if kind == "Box":
        half = np.asarray(geometry.halfSide)
        return np.all(np.abs(points_local) <= half + 1e-12, axis=1)
    if kind == "Cylinder":
        radial = np.hypot(points_local[:, 0], points_local[:, 1])
        return (radial <= geometry.radius + 1e-12) & (
            np.abs(points_local[:, 2]) <= geometry.halfLength + 1e-12
        )
    if kind == "Capsule":
        z = np.clip(points_local[:, 2], -geometry.halfLength, geometry.halfLength)
        gap = points_local - np.c_[np.zeros_like(z), np.zeros_like(z), z]
        return np.linalg.norm(gap, axis=1) <= geometry.radius + 1e-12
    raise AssertionError(f"unexpected primitive {kind}")


def _in_link_frame(robot, geometry_object):
    frame = robot.model.frames[geometry_object.parentFrame]
    return frame.name, frame.placement.inverse() * geometry_object.placement


def test_collision_primitives_enclose_link_envelopes(irb6600):
    covered = set()
    for geometry_object in irb6600.collision_model.geometryObjects:
        link, T_link_geometry = _in_link_frame(irb6600, geometry_object)
        if link in ENVELOPES:
            corners = _corners(ENVELOPES[link])
        elif link == "link_6":  # a disc of diameter 0.20 m, 0.037 m thick, x -0.037..0
            angles = np.linspace(0, 2 * np.pi, 73)
            rim = np.c_[np.zeros_like(angles), 0.1 * np.cos(angles), 0.1 * np.sin(angles)]
            corners = np.vstack([rim, rim - [0.037, 0, 0]])
        else:
            raise AssertionError(f"no envelope for {link}")
        local = (T_link_geometry.inverse().homogeneous @ np.c_[corners, np.ones(len(corners))].T).T
        assert _inside(geometry_object.geometry, local[:, :3]).all(), link
        covered.add(link)
    assert covered == {*ENVELOPES, "link_6"}


def test_folder_has_readme():
    readme = URDF.parent / "README.md"
    assert readme.is_file()
    text = readme.read_text()
    assert "irb6600.md" in text or "ROS-Industrial" in text


# ------------------------------------------------------------ self-collision SRDF
def _pair_distances(robot, qs, pairs):
    """coal distances of the named link pairs (their first collision geometries) at each q."""
    gm = robot.collision_model.copy()
    ids = {g.name: i for i, g in enumerate(gm.geometryObjects)}
    for a, b in pairs:
        gm.addCollisionPair(pin.CollisionPair(ids[f"{a}_0"], ids[f"{b}_0"]))
    data, gdata = robot.model.createData(), pin.GeometryData(gm)
    out = np.empty((len(qs), len(pairs)))
    for i, q in enumerate(qs):
        pin.computeDistances(robot.model, data, gm, gdata, q)
        out[i] = [r.min_distance for r in gdata.distanceResults]
    return out


def test_the_srdf_disables_only_the_measured_and_proved_pairs():
    """robots/irb6600/README.md's table: the four disabled pairs, re-measured by sampling."""
    from dvc_pin import load_robot
    from dvc_pin.collision.pairs import read_srdf

    robot = load_robot("irb6600")
    assert robot.srdf_path == URDF.with_suffix(".srdf")
    disabled = read_srdf(robot.srdf_path)
    assert disabled == {frozenset(p) for p in [("link_2", "link_4"), ("link_4", "link_6"),
                                               ("link_3", "link_5"), ("link_3", "link_6")]}
    pairs = [("link_2", "link_4"), ("link_4", "link_6"), ("link_3", "link_5"), ("link_3", "link_6")]
    rng = np.random.default_rng(7)
    qs = rng.uniform(robot.lower, robot.upper, (3000, robot.nq))
    d = _pair_distances(robot, qs, pairs)
    d0 = _pair_distances(robot, np.zeros((1, robot.nq)), pairs)[0]
    assert d0[0] < 0  # link_2 / link_4: in contact at the zero pose ("default")
    assert np.mean(d[:, 0] <= 0) > 0.7
    assert d[:, 1].max() <= 0.009 + 1e-9 and np.mean(d[:, 1] <= 0) > 0.95  # "always"
    assert d[:, 2:].min() >= 0.665  # "never", the README's bound


def test_link_3_never_reaches_the_wrist_links():
    """The README's proof: the wrist centre is fixed in link_3's frame, 0.902 m from its box."""
    from dvc_pin import load_robot

    robot = load_robot("irb6600")
    model = robot.model
    j3, j5 = model.getJointId("joint_3"), model.getJointId("joint_5")
    rng = np.random.default_rng(3)
    data = model.createData()
    wrist_in_link3 = []
    for q in rng.uniform(robot.lower, robot.upper, (200, robot.nq)):
        pin.forwardKinematics(model, data, q)
        wrist_in_link3.append(data.oMi[j3].actInv(data.oMi[j5].translation))
    np.testing.assert_allclose(wrist_in_link3, np.tile([1.142, 0.0, 0.2], (200, 1)), atol=1e-9)
    # farthest point of link_5's box and of link_6's cylinder from the wrist centre
    by_link = {robot.model.frames[g.parentFrame].name: g for g in robot.collision_model.geometryObjects}
    box5 = by_link["link_5"]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    half5 = np.asarray(box5.geometry.halfSide)
    r5 = max(np.linalg.norm(box5.placement.act(c * half5)) for c in corners)
    cyl6 = by_link["link_6"]
    far6 = 0.2 + cyl6.placement.translation[0] + cyl6.geometry.halfLength
    r6 = np.hypot(far6, cyl6.geometry.radius)
    assert r5 == pytest.approx(0.232, abs=1e-3) and r6 == pytest.approx(0.237, abs=1e-3)
    box3 = by_link["link_3"]
    x_max3 = box3.placement.translation[0] + box3.geometry.halfSide[0]
    assert 1.142 - x_max3 - max(r5, r6) == pytest.approx(0.665, abs=1e-3)

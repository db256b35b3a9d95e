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

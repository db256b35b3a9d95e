"""Robot loading, configuration checks, kinematics and joint axes, on several arms."""

from __future__ import annotations

import pickle
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import dvc_pin
from dvc_pin.errors import (
    BadParameterError,
    BadUrdfError,
    ConfigurationError,
    DvcPinError,
    GeometryError,
    UnknownFrameError,
    UnknownRobotError,
)
from dvc_pin.shapes import shape_digest


@pytest.mark.parametrize("name", ["ur5", "ur10", "panda"])
def test_example_robot_data_arms_load_with_collision_geometry(name):
    robot = dvc_pin.load_robot(name)
    assert robot.nq >= 6
    assert robot.collision_model.ngeoms > 0
    assert robot.visual_model.ngeoms > 0
    assert robot.srdf_path is not None and robot.srdf_path.is_file()
    assert np.all(robot.lower < robot.upper)


def _finite_difference_check(robot, rng, n_configs=20):
    """A point rigidly attached after joint j moves, when q_j changes, as the axis says."""
    eps = 1e-6
    for _ in range(n_configs):
        q = robot.random_configuration(rng)
        axes = robot.joint_axes(q)
        for j in range(robot.nq):
            joint_id = j + 1
            frames = [f for f in robot.model.frames if f.parentJoint == joint_id]
            frame = frames[-1].name
            pose = robot.fk(q, frame)
            offset = np.array([0.1, -0.2, 0.3])
            point = pose.translation + pose.rotation @ offset
            dq = np.zeros(robot.nq)
            dq[j] = eps
            plus, minus = robot.fk(q + dq, frame), robot.fk(q - dq, frame)
            velocity = (
                plus.translation + plus.rotation @ offset - minus.translation - minus.rotation @ offset
            ) / (2 * eps)
            if axes.revolute[j]:
                expected = np.cross(axes.directions[j], point - axes.points[j])
            else:
                expected = axes.directions[j]
            np.testing.assert_allclose(velocity, expected, atol=1e-6, err_msg=f"{robot.name} {j}")
            assert np.linalg.norm(axes.directions[j]) == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["irb6600", "ur5", "ur10", "panda"])
def test_joint_axes_agree_with_finite_differences(name):
    robot = dvc_pin.load_robot(name)
    _finite_difference_check(robot, np.random.default_rng(7))


def test_panda_has_prismatic_fingers(panda):
    axes = panda.joint_axes(pin.neutral(panda.model))
    assert axes.revolute[:7].all()
    assert not axes.revolute[7:].any()


def test_add_frame_hand_eye(ur5):
    robot = ur5.copy()
    T = pin.SE3(pin.utils.rotate("x", 0.3), np.array([0.0, 0.05, 0.1]))
    robot.add_frame("camera", "tool0", T)
    assert "camera" in robot.frame_names
    q = robot.random_configuration(np.random.default_rng(1))
    np.testing.assert_allclose(
        robot.fk(q, "camera").homogeneous, (robot.fk(q, "tool0") * T).homogeneous, atol=1e-12
    )
    with pytest.raises(BadParameterError, match="exists already"):
        robot.add_frame("camera", "tool0", T)
    with pytest.raises(UnknownFrameError, match="tool0"):
        robot.add_frame("cam2", "no_such_frame", T)
    with pytest.raises(BadParameterError, match="SE3"):
        robot.add_frame("cam3", "tool0", np.eye(4))
    assert "camera" not in ur5.frame_names  # the copy is independent


def test_robot_pickles(irb6600):
    clone = pickle.loads(pickle.dumps(irb6600))
    q = np.full(6, 0.3)
    np.testing.assert_allclose(clone.fk(q, "tool0").homogeneous, irb6600.fk(q, "tool0").homogeneous)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_mesh_robots_pickle_compactly_and_exactly(name, request):
    robot = request.getfixturevalue(name)
    blob = pickle.dumps(robot)
    assert len(blob) < 8e6  # Pinocchio's own serialisation: 186 MB (UR5), 255 MB (Panda)
    clone = pickle.loads(blob)
    assert clone.fingerprint() == robot.fingerprint()
    for a, b in zip(robot.collision_model.geometryObjects, clone.collision_model.geometryObjects,
                    strict=True):
        assert a.name == b.name and a.parentJoint == b.parentJoint
        assert shape_digest(a.geometry) == shape_digest(b.geometry)
    assert clone.visual_model.ngeoms == robot.visual_model.ngeoms


def test_fingerprint_sees_every_edit_that_changes_a_verdict(ur5):
    base = ur5.fingerprint()
    assert ur5.copy().fingerprint() == base
    framed = ur5.copy()
    framed.add_frame("cam", "tool0", pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])))
    assert framed.fingerprint() != base
    moved = ur5.copy()
    lift = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1]))
    moved.model.jointPlacements[1] = lift * moved.model.jointPlacements[1]
    assert moved.fingerprint() != base
    bodied = ur5.copy()
    bodied.collision_model.addGeometryObject(
        pin.GeometryObject("camera_body", 6, 0, pin.SE3.Identity(), coal.Box(0.1, 0.1, 0.1)))
    assert bodied.fingerprint() != base
    limited = ur5.copy()
    upper = limited.model.upperPositionLimit.copy()
    upper[0] = 1.0
    limited.model.upperPositionLimit = upper
    assert limited.fingerprint() != base
    # what does not change a verdict does not change it: colours
    recoloured = ur5.copy()
    recoloured.collision_model.geometryObjects[0].meshColor = np.array([1.0, 0.0, 0.0, 1.0])
    assert recoloured.fingerprint() == base


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize("rotation", [100 * np.eye(3), np.diag([1.0, 1.0, -1.0]),
                                      np.array([[1.0, 0.2, 0], [0, 1, 0], [0, 0, 1]])],
                         ids=["scaled", "mirrored", "sheared"])
def test_add_frame_refuses_a_placement_that_is_not_rigid(ur5, rotation):
    robot = ur5.copy()
    with pytest.raises(GeometryError, match="not a rotation"):
        robot.add_frame("camera", "tool0", pin.SE3(rotation, np.zeros(3)))
    nan = pin.SE3.Identity()
    nan.translation = np.array([np.nan, 0.0, 0.0])
    with pytest.raises(GeometryError, match="not finite"):
        robot.add_frame("camera", "tool0", nan)
    assert "camera" not in robot.frame_names


def test_unknown_robot_lists_known_names():
    with pytest.raises(UnknownRobotError) as info:
        dvc_pin.load_robot("irb9999")
    message = str(info.value)
    assert "irb9999" in message and "irb6600" in message and "ur5" in message
    assert isinstance(info.value, DvcPinError)


def test_unknown_frame_lists_frames(irb6600):
    with pytest.raises(UnknownFrameError) as info:
        irb6600.fk(np.zeros(6), "camera_link")
    assert "camera_link" in str(info.value) and "tool0" in str(info.value)


def test_wrong_q_length(irb6600):
    with pytest.raises(ConfigurationError, match=r"shape \(6,\)"):
        irb6600.fk(np.zeros(5), "tool0")


def test_nan_in_q(irb6600):
    q = np.zeros(6)
    q[2] = np.nan
    with pytest.raises(ConfigurationError, match="joint_3"):
        irb6600.fk(q, "tool0")


def test_q_outside_limits(irb6600):
    q = np.zeros(6)
    q[1] = 2.0
    with pytest.raises(ConfigurationError, match="joint_2"):
        irb6600.check_q(q, within_limits=True)
    irb6600.check_q(q)  # shape and finiteness only


def test_non_numeric_q(irb6600):
    with pytest.raises(ConfigurationError):
        irb6600.fk(["a"] * 6, "tool0")


def test_missing_urdf_path(tmp_path):
    with pytest.raises(BadUrdfError, match="does not exist"):
        dvc_pin.load_robot(tmp_path / "nothing.urdf")


def test_malformed_urdf(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(BadUrdfError, match="broken.urdf"):
        dvc_pin.load_robot(path)


_TWO_LINKS = """<robot name="two">
  <link name="a"/>
  <link name="b">{geometry}</link>
  <joint name="j" type="{kind}">
    <parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{limit}
  </joint>
</robot>"""


def test_joint_without_limits(tmp_path):
    path = tmp_path / "nolimit.urdf"
    path.write_text(_TWO_LINKS.format(kind="revolute", limit="", geometry=""))
    with pytest.raises(BadUrdfError, match="'j'"):
        dvc_pin.load_robot(path)


def test_continuous_joint(tmp_path):
    path = tmp_path / "continuous.urdf"
    path.write_text(_TWO_LINKS.format(kind="continuous", limit="", geometry=""))
    with pytest.raises(BadUrdfError, match="continuous"):
        dvc_pin.load_robot(path)


def test_missing_mesh(tmp_path):
    geometry = '<collision><geometry><mesh filename="meshes/gone.stl"/></geometry></collision>'
    limit = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'
    path = tmp_path / "mesh.urdf"
    path.write_text(_TWO_LINKS.format(kind="revolute", limit=limit, geometry=geometry))
    with pytest.raises(BadUrdfError, match="gone.stl") as info:
        dvc_pin.load_robot(path)
    assert "'b'" in str(info.value)


@pytest.mark.parametrize(
    ("geometry", "message"),
    [
        ('<box size="-0.1 0.2 0.2"/>', "box size"),
        ('<box size="0 0.2 0.2"/>', "box size"),
        ('<cylinder radius="-0.05" length="0.3"/>', "cylinder radius"),
        ('<cylinder radius="0.05" length="0"/>', "cylinder length"),
        ('<sphere radius="0"/>', "sphere radius"),
    ],
    ids=["negative-box", "zero-box", "negative-radius", "zero-length", "zero-sphere"],
)
def test_geometry_that_cannot_be_right_is_refused(tmp_path, geometry, message):
    limit = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'
    path = tmp_path / "bad.urdf"
    element = f"<collision><geometry>{geometry}</geometry></collision>"
    path.write_text(_TWO_LINKS.format(kind="revolute", limit=limit, geometry=element))
    with pytest.raises(BadUrdfError, match=message) as info:
        dvc_pin.load_robot(path)
    assert "'b'" in str(info.value) and "positive" in str(info.value)


def test_zero_mesh_scale_and_nan_vertices_are_refused(tmp_path):
    limit = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'
    stl = tmp_path / "part.stl"
    stl.write_bytes(Path(__file__).with_name("data").joinpath("part.stl").read_bytes())
    path = tmp_path / "scaled.urdf"
    element = f'<collision><geometry><mesh filename="{stl}" scale="0 0 0"/></geometry></collision>'
    path.write_text(_TWO_LINKS.format(kind="revolute", limit=limit, geometry=element))
    with pytest.raises(BadUrdfError, match="scale"):
        dvc_pin.load_robot(path)
    nan_stl = tmp_path / "nan.stl"
    nan_stl.write_text("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\n"
                       "vertex 0 1 0\nendloop\nendfacet\nendsolid x\n")
    path = tmp_path / "nan.urdf"
    element = f'<collision><geometry><mesh filename="{nan_stl}"/></geometry></collision>'
    path.write_text(_TWO_LINKS.format(kind="revolute", limit=limit, geometry=element))
    with pytest.raises(BadUrdfError, match="non-finite"):
        dvc_pin.load_robot(path)


def test_a_valid_urdf_file_loads(tmp_path):
    geometry = '<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>'
    limit = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'
    path = tmp_path / "ok.urdf"
    path.write_text(_TWO_LINKS.format(kind="revolute", limit=limit, geometry=geometry))
    robot = dvc_pin.load_robot(path)
    assert robot.nq == 1 and robot.name == "ok" and robot.collision_model.ngeoms == 1


def test_missing_example_robot_data_names_the_package(monkeypatch):
    from dvc_pin import _resources
    from dvc_pin.errors import MissingPackageError

    _resources.example_robot_data_share.cache_clear()
    monkeypatch.setattr("sys.path", [p for p in __import__("sys").path if "site-packages" not in p])
    try:
        with pytest.raises(MissingPackageError, match="example-robot-data"):
            dvc_pin.load_robot("ur5")
    finally:
        _resources.example_robot_data_share.cache_clear()

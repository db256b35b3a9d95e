"""The motion bounds against the measured arc length (dense sampling, vectorised FK)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dvc_pin.camera import PinholeCamera
from dvc_pin.kinematics import camera_chain, load_robot
from dvc_pin.travel.target import (
    bound_paper,
    bound_tight,
    clearance_stays_positive,
    paper_radii,
    second_order,
    segment_radii,
    velocity_columns,
)
from dvc_pin.travel.target_fast import bound_tight_and_accel, end_acceleration
from dvc_pin.travel.tent import tent_integral
from dvc_pin.visibility import VisibilityChecker

N_SEGMENTS = 300
N_STEPS = 2000

# A chain with prismatic joints that support the camera: a rail, a turret, a shoulder,
# a telescopic arm and a wrist.
RAIL_URDF = """<?xml version="1.0"?>
<robot name="rail_arm">
  <link name="base_link"/><link name="carriage"/><link name="turret"/><link name="upper"/>
  <link name="tele"/><link name="wrist"/><link name="tool0"/>
  <joint name="rail" type="prismatic"><parent link="base_link"/><child link="carriage"/>
    <origin xyz="0.1 0.2 0.3" rpy="0 0 0.3"/><axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="2.0" effort="1" velocity="1"/></joint>
  <joint name="turn" type="revolute"><parent link="carriage"/><child link="turret"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper"/>
    <origin xyz="0.2 0 0.4" rpy="0.1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="extend" type="prismatic"><parent link="upper"/><child link="tele"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="0.0" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="wrist_joint" type="revolute"><parent link="tele"/><child link="wrist"/>
    <origin xyz="0.3 0 0" rpy="0 0.2 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="flange" type="fixed"><parent link="wrist"/><child link="tool0"/>
    <origin xyz="0.1 0 0" rpy="0 1.5707963 0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def rail_robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "rail_arm.urdf"
    path.write_text(RAIL_URDF)
    return load_robot(path)


def _segments(robot, chain_checker, camera, rng, n):
    """Random segments of all lengths, with a random target in view at a random s."""
    q_a = rng.uniform(robot.lower, robot.upper, (n, robot.nq))
    u = rng.uniform(robot.lower, robot.upper, (n, robot.nq))
    scale = 10.0 ** rng.uniform(-2.5, 0.0, n)
    q_b = q_a + scale[:, None] * (u - q_a)
    s_t = rng.uniform(0, 1, n)
    q_t = q_a + s_t[:, None] * (q_b - q_a)
    x0, x1, y0, y1 = camera.image_bounds
    rays = np.array([camera.ray(a, b) for a, b in zip(rng.uniform(x0, x1, n),
                                                       rng.uniform(y0, y1, n), strict=True)])
    p_cam = rays * rng.uniform(0.3, 3.0, n)[:, None]
    R, t = chain_checker.chain.poses(q_t)
    targets = t + np.einsum("nij,nj->ni", R, p_cam)
    return q_a, q_b, targets


def _arc_lengths(checker, q_a, q_b, targets, steps=N_STEPS, chunk=50):
    """Measured arc length, largest |d²p/ds²| (second differences), and |d²p/ds²| at the ends."""
    s = np.linspace(0.0, 1.0, steps + 1)
    h = 1.0 / steps
    lengths, accels, ends = [], [], []
    for lo in range(0, len(q_a), chunk):
        qa, qb, P = q_a[lo:lo + chunk], q_b[lo:lo + chunk], targets[lo:lo + chunk]
        k = len(qa)
        qs = (qa[:, None, :] + s[None, :, None] * (qb - qa)[:, None, :]).reshape(-1, qa.shape[1])
        R, t = checker.chain.poses(qs)
        rel = np.repeat(P, len(s), axis=0) - t
        p = np.einsum("nji,nj->ni", R, rel).reshape(k, len(s), 3)
        lengths.append(np.linalg.norm(np.diff(p, axis=1), axis=2).sum(axis=1))
        second = np.diff(p, n=2, axis=1) / h**2  # centred at s = h, 2h, ..., 1 - h
        accels.append(np.linalg.norm(second, axis=2).max(axis=1))
        at_0 = 2 * second[:, 0] - second[:, 1]  # extrapolated to the ends, O(h²)
        at_1 = 2 * second[:, -1] - second[:, -2]
        ends.append(np.stack([np.linalg.norm(at_0, axis=1), np.linalg.norm(at_1, axis=1)], axis=1))
    return np.concatenate(lengths), np.concatenate(accels), np.concatenate(ends)


def _components(robot, chain, q_a, q_b, target):
    """The three candidates of the tight bound, and A, computed from Pinocchio Jacobians."""
    model, data = robot.model, robot.model.createData()
    cols = chain.q_index
    rev = tuple(bool(x) for x in chain.revolute)
    r, D = paper_radii(chain, target)
    Xs, rhos, ends = [], [], []
    dq = (q_b - q_a)[cols]
    for q in (q_a, q_b):
        J = pin.computeFrameJacobian(model, data, q, chain.frame_id, pin.LOCAL_WORLD_ALIGNED)
        X = velocity_columns(J, data.oMf[chain.frame_id].translation, target, cols)
        Xs.append(X)
        rhos.append(np.linalg.norm(X, axis=0).tolist())
        ends.append(end_acceleration(X, J[3:, cols], dq))
    dq_abs = np.abs(dq).tolist()
    ell_p = bound_paper(r, dq)
    ell_1, sup = segment_radii(dq_abs, rev, rhos[0], rhos[1], D.tolist())
    a, b = np.linalg.norm(Xs[0] @ dq), np.linalg.norm(Xs[1] @ dq)
    ell_2, accel = second_order(dq_abs, rev, sup, a, b)
    tight = bound_tight(dq, rev, r.tolist(), D.tolist(), Xs[0], rhos[0], Xs[1], rhos[1])
    assert tight == pytest.approx(min(ell_p, ell_1, ell_2))
    refined, accel3 = bound_tight_and_accel(dq, rev, r.tolist(), D.tolist(), Xs[0], rhos[0],
                                            Xs[1], rhos[1], ends[0], ends[1])
    assert refined <= tight * (1 + 1e-12) and accel3 <= accel * (1 + 1e-12)
    return ell_p, ell_1, ell_2, accel, accel3, refined, ends


@pytest.mark.parametrize(
    ("name", "frame", "seed"),
    [("irb6600", "tool0", 10), ("ur5", "tool0", 11), ("panda", "panda_hand", 12), ("rail", "tool0", 13)],
)
def test_both_bounds_exceed_the_measured_arc_length(name, frame, seed, rail_robot):
    robot = rail_robot if name == "rail" else load_robot(name)
    camera = PinholeCamera.paper()
    paper = VisibilityChecker(robot, camera, frame=frame, bound="paper")
    tight = VisibilityChecker(robot, camera, frame=frame, bound="tight")
    rng = np.random.default_rng(seed)
    q_a, q_b, targets = _segments(robot, paper, camera, rng, N_SEGMENTS)
    measured, accel_measured, accel_ends = _arc_lengths(paper, q_a, q_b, targets)
    chain = camera_chain(robot, frame)
    worst = {"paper": 0.0, "segment": 0.0, "second": 0.0, "accel": 0.0}
    for i in range(N_SEGMENTS):
        ell_paper = paper.motion_bound(q_a[i], q_b[i], targets[i])
        ell_tight = tight.motion_bound(q_a[i], q_b[i], targets[i])
        ell_p, ell_1, ell_2, accel, accel3, ell_t, ends = _components(
            robot, chain, q_a[i], q_b[i], targets[i])
        assert ell_paper == pytest.approx(ell_p)
        assert ell_tight == pytest.approx(ell_t)
        # the exact end accelerations agree with second differences at the ends
        assert ends[0] == pytest.approx(accel_ends[i, 0], rel=2e-3, abs=1e-6)
        assert ends[1] == pytest.approx(accel_ends[i, 1], rel=2e-3, abs=1e-6)
        slack = 1e-9 * (1.0 + measured[i])
        assert measured[i] <= ell_paper + slack, (i, measured[i], ell_paper)
        assert measured[i] <= ell_tight + slack, (i, measured[i], ell_tight)
        assert measured[i] <= ell_1 + slack
        assert measured[i] <= ell_2 + slack
        assert accel_measured[i] <= accel * (1 + 1e-6) + 1e-6, (i, accel_measured[i], accel)
        assert accel_measured[i] <= accel3 * (1 + 1e-6) + 1e-6, (i, accel_measured[i], accel3)
        worst["paper"] = max(worst["paper"], measured[i] / ell_paper)
        worst["segment"] = max(worst["segment"], measured[i] / ell_1)
        worst["second"] = max(worst["second"], measured[i] / ell_2)
    # The tight bound is at least as tight as the paper's and nearly exact on short segments.
    assert worst["second"] > 0.9
    assert worst["paper"] < 1.0


@pytest.mark.parametrize(("name", "frame"), [("irb6600", "tool0"), ("ur5", "tool0"),
                                             ("panda", "panda_hand")])
def test_paper_radii_hold_in_every_configuration(name, frame):
    robot = load_robot(name)
    chain = camera_chain(robot, frame)
    rng = np.random.default_rng(5)
    for _ in range(20):
        target = rng.uniform(-2, 2, 3)
        r, D = paper_radii(chain, target)
        assert np.all(np.diff(D) >= 0)
        for _ in range(20):
            axes = robot.joint_axes(robot.random_configuration(rng))
            for k, j in enumerate(chain.joint_ids):
                rel = target - axes.points[j - 1]
                dist = np.linalg.norm(np.cross(axes.directions[j - 1], rel))
                assert dist <= r[k] + 1e-12
                if k > 0:  # D_1 is the distance to axis 1, D_k (k > 1) bounds |P - o_k|
                    assert np.linalg.norm(rel) <= D[k] + 1e-12


def test_only_supporting_joints_count(panda):
    chain = camera_chain(panda, "panda_hand")
    assert chain.m == 7
    assert [panda.joint_names[i] for i in chain.q_index] == [f"panda_joint{k}" for k in range(1, 8)]
    checker = VisibilityChecker(panda, PinholeCamera.paper(), frame="panda_hand")
    rng = np.random.default_rng(0)
    q_a, q_b = panda.random_configuration(rng), panda.random_configuration(rng)
    target = np.array([0.5, 0.1, 0.3])
    base = checker.motion_bound(q_a, q_b, target)
    q_b2 = q_b.copy()
    q_b2[7:] = panda.lower[7:] if q_b[7] > 0.02 else panda.upper[7:]
    assert checker.motion_bound(q_a, q_b2, target) == pytest.approx(base)


def test_prismatic_chain_geometry(rail_robot):
    chain = camera_chain(rail_robot, "tool0")
    assert list(chain.revolute) == [False, True, True, False, True]
    assert chain.reach[0] == 2.0 and chain.reach[3] == 0.5


@pytest.mark.parametrize(("name", "frame"),
                         [("rail", "tool0"), ("irb6600", "tool0"), ("panda", "panda_hand")])
def test_point_in_frame_is_the_inverse_pose_applied_to_the_point(name, frame, rail_robot):
    robot = rail_robot if name == "rail" else load_robot(name)
    chain = camera_chain(robot, frame)
    rng = np.random.default_rng(4)
    qs = rng.uniform(robot.lower, robot.upper, (300, robot.nq))
    for point in (np.array([0.7, -0.3, 0.9]), rng.normal(0.0, 2.0, 3)):
        R, t = chain.poses(qs)
        got = chain.point_in_frame(qs, point)
        assert got.shape == (len(qs), 3)
        assert np.abs(got - np.einsum("nji,nj->ni", R, point - t)).max() < 1e-12
        for q, p in zip(qs[:5], got[:5], strict=True):  # against Pinocchio's FK
            pose = robot.fk(q, frame)
            assert np.allclose(pose.rotation @ p + pose.translation, point, atol=1e-12)
    assert chain.point_in_frame(qs[:0], point).shape == (0, 3)


def test_tent_integral_matches_numerical_integration():
    s = np.linspace(0, 1, 200001)
    for a, b, lip in [(1.0, 1.0, 0.0), (0.2, 0.5, 1.0), (2.0, 0.1, 1.9), (0.0, 0.0, 3.0)]:
        exact = np.trapezoid(np.minimum(a + lip * s, b + lip * (1 - s)), s)
        assert tent_integral(a, b, lip) == pytest.approx(exact, abs=1e-9)
    # rounding that makes |b - a| > L is absorbed upward
    assert tent_integral(0.0, 1.0 + 1e-12, 1.0) >= 0.5


def test_derivative_test_against_the_worst_function():
    # For random (d, d', A) the test may say True only if every C² function with those
    # end values, end slopes and |f''| <= A stays positive; the lowest such function
    # is max(L_a, L_b), sampled here densely.
    rng = np.random.default_rng(8)
    s = np.linspace(0.0, 1.0, 4001)
    n = 3000
    d_a, d_b = rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 1.0, n)
    slope_a, slope_b = rng.normal(0, 1.5, n), rng.normal(0, 1.5, n)
    accel = rng.uniform(0.0, 4.0, n)
    ok = clearance_stays_positive(d_a, slope_a, d_b, slope_b, accel)
    low_a = d_a[:, None] + slope_a[:, None] * s - 0.5 * accel[:, None] * s**2
    low_b = d_b[:, None] - slope_b[:, None] * (1 - s) - 0.5 * accel[:, None] * (1 - s) ** 2
    lowest = np.maximum(low_a, low_b).min(axis=1)
    assert (lowest[ok] > -1e-12).all()
    # and it is exact up to sampling: when the lower envelope stays clearly positive it says so
    assert ok[lowest > 1e-6].all()
    assert 0.2 < ok.mean() < 0.9
    assert not clearance_stays_positive(np.array([0.0]), np.array([1.0]), np.array([1.0]),
                                        np.array([1.0]), 0.0)[0]

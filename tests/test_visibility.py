"""VisibilityChecker: soundness against dense sampling, grazing targets, paths, bad input."""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest

from dvc_pin.camera import PinholeCamera
from dvc_pin.certifier import Outcome
from dvc_pin.errors import (
    BadParameterError,
    BadTargetError,
    ConfigurationError,
    UnknownFrameError,
)
from dvc_pin.paper import paper_experiments
from dvc_pin.visibility import VisibilityChecker

CAMERA = PinholeCamera.paper()


@pytest.fixture(scope="module")
def checker(irb6600):
    return VisibilityChecker(irb6600, CAMERA)


@pytest.mark.parametrize(("name", "frame"), [("irb6600", "tool0"), ("ur5", "tool0"),
                                             ("panda", "panda_hand")])
def test_batch_kinematics_agree_with_pinocchio(name, frame, request):
    robot = request.getfixturevalue(name)
    chk = VisibilityChecker(robot, CAMERA, frame=frame)
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.lower, robot.upper, (40, robot.nq))
    target = np.array([0.7, -0.3, 0.9])
    batch = chk.target_in_camera_batch(qs, target)
    one = np.array([chk.target_in_camera(q, target) for q in qs])
    assert np.abs(batch - one).max() < 1e-12
    for q, p in zip(qs[:5], one[:5], strict=True):
        pose = robot.fk(q, frame)
        assert np.allclose(pose.rotation @ p + pose.translation, target)


def _tangent_graze(robot, frame_id, q, dq, face, rng, camera=CAMERA):
    """A target on frustum face ``face`` at q whose camera-frame velocity is along the face."""
    data = robot.model.createData()
    J = pin.computeFrameJacobian(robot.model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    pose = data.oMf[frame_id]
    R, c = pose.rotation, pose.translation
    V = R.T @ (J[:3] @ dq)
    W = R.T @ (J[3:] @ dq)
    n = camera.frustum.normals[face]
    corners = camera.corner_directions()
    u, w = corners[face], corners[(face + 1) % 4]
    m = np.cross(n, W)  # d/ds (n . p) = -n.V - p.(n x W)
    alpha = rng.uniform(0.3, 2.5)
    if abs(w @ m) < 1e-9:
        return None
    beta = (-(n @ V) - alpha * (u @ m)) / (w @ m)
    if not (0.0 < beta < 2.5):
        return None
    return c + R @ (alpha * u + beta * w), R @ n


def _cases(robot, checker, rng, n):
    """(q_a, q_b, target, kind) cases: targets in view, on a face, and tangent grazes."""
    frame_id = checker.chain.frame_id
    camera = checker.camera
    cases = []
    x0, x1, y0, y1 = camera.image_bounds
    while len(cases) < n:
        q_a = robot.random_configuration(rng)
        u = robot.random_configuration(rng)
        q_b = q_a + 10 ** rng.uniform(-2.0, -0.5) * (u - q_a)
        kind = len(cases) % 4
        s0 = rng.uniform(0.05, 0.95)
        q0 = q_a + s0 * (q_b - q_a)
        pose = robot.fk(q0, checker.frame)
        if kind <= 1:  # in view at s0
            p = camera.ray(0.6 * rng.uniform(x0, x1), 0.6 * rng.uniform(y0, y1)) * rng.uniform(0.5, 3.0)
            target = pose.rotation @ p + pose.translation
        elif kind == 2:  # on a face at s0, nudged by a tiny amount either way
            face = int(rng.integers(4))
            corners = camera.corner_directions()
            p = rng.uniform(0.3, 2.0) * corners[face] + rng.uniform(0.1, 2.0) * corners[(face + 1) % 4]
            delta = rng.choice([1e-3, 1e-5, 2e-6, 0.0, -1e-6, -1e-4])
            target = pose.rotation @ (p + delta * camera.frustum.normals[face]) + pose.translation
        else:  # tangent graze at s0
            found = _tangent_graze(robot, frame_id, q0, q_b - q_a, int(rng.integers(4)), rng, camera)
            if found is None:
                continue
            target, normal = found
            target = target + rng.choice([3e-5, 3e-6, 0.0, -3e-6]) * normal
        cases.append((q_a, q_b, target, kind, s0))
    return cases


DEPTH_CAMERA = PinholeCamera.paper(margin_px=8.0, near=0.4, far=2.5)


@pytest.mark.parametrize(
    ("name", "n", "seed", "derivative_test", "camera"),
    [
        ("irb6600", 300, 1, False, CAMERA),
        ("ur5", 200, 2, False, CAMERA),
        ("irb6600", 200, 3, True, CAMERA),
        ("ur5", 100, 4, True, DEPTH_CAMERA),
    ],
    ids=["irb6600", "ur5", "irb6600-derivative", "ur5-derivative-margin-near-far"],
)
def test_sound_against_dense_sampling_including_grazing(name, n, seed, derivative_test, camera,
                                                        request):
    robot = request.getfixturevalue(name)
    chk = VisibilityChecker(robot, camera, max_evaluations=20_000, derivative_test=derivative_test)
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, 2001)
    counts = {"visible": 0, "not visible": 0, "grazing": 0, "oracle outside": 0}
    for q_a, q_b, target, _kind, s0 in _cases(robot, chk, rng, n):
        result = chk.check(q_a, q_b, target)
        grid = np.append(s, s0)
        p = chk.target_in_camera_batch(q_a + grid[:, None] * (q_b - q_a), target)
        d = camera.frustum.clearance(p)
        outside = bool((d <= 0).any())
        if outside:
            counts["oracle outside"] += 1
            assert not result.visible, (q_a, q_b, target)
        if result.visible:
            assert (d > 0).all()
            assert result.min_sampled_clearance > chk.tolerance and result.witness is None
            # the certified lower bound holds at every dense sample
            assert 0.0 <= result.clearance_lower_bound <= d.min() + 1e-12
            assert result.clearance_lower_bound <= result.min_sampled_clearance
        else:
            assert np.isnan(result.clearance_lower_bound)
        if result.visible:
            counts["visible"] += 1
        else:
            counts["not visible"] += 1
            w = result.witness
            d_w = chk.clearance(w.q, target)
            assert np.allclose(w.q, q_a + w.s * (q_b - q_a))
            if result.outcome is Outcome.VIOLATION:
                assert d_w <= 0
            elif result.outcome in (Outcome.GRAZING, Outcome.ENDPOINT):
                assert d_w <= chk.tolerance
            if result.outcome is Outcome.ENDPOINT:
                assert w.s in (0.0, 1.0)
        if abs(d).min() < 1e-4:
            counts["grazing"] += 1
        assert result.kinematics_calls == result.certificate.samples
        assert (result.derivative_tests > 0) <= derivative_test
    assert counts["visible"] > n // 5 and counts["not visible"] > n // 5
    assert counts["grazing"] > n // 5
    assert counts["oracle outside"] > n // 10


def test_tight_and_paper_agree_and_tight_needs_fewer_evaluations(irb6600):
    paper = VisibilityChecker(irb6600, CAMERA, bound="paper")
    tight = VisibilityChecker(irb6600, CAMERA, bound="tight")
    rng = np.random.default_rng(4)
    fewer = 0
    for q_a, q_b, target, _, _ in _cases(irb6600, tight, rng, 60):
        rp, rt = paper.check(q_a, q_b, target), tight.check(q_a, q_b, target)
        if rp.outcome is not Outcome.CAP and rt.outcome is not Outcome.CAP:
            assert rp.visible == rt.visible or rp.outcome is Outcome.GRAZING \
                or rt.outcome is Outcome.GRAZING
        fewer += rt.evaluations <= rp.evaluations
    assert fewer >= 50


def test_derivative_test_is_counted_apart(irb6600, checker):
    plain_counts, extra_counts = [], []
    extra = VisibilityChecker(irb6600, CAMERA, derivative_test=True)
    for e in paper_experiments():
        plain = checker.check(e.q_start, e.q_end, e.target)
        both = extra.check(e.q_start, e.q_end, e.target)
        assert plain.visible == both.visible == e.paper_visible
        assert plain.derivative_tests == 0 and both.derivative_tests > 0
        assert both.derivative_tests == both.certificate.second_tests
        assert both.certificate.second_certified <= both.derivative_tests
        plain_counts.append(plain.evaluations)
        extra_counts.append(both.evaluations)
    assert all(b <= a for a, b in zip(plain_counts, extra_counts, strict=True))


def test_certifier_second_test_needs_a_provider_method():
    from dvc_pin.certifier import Provider, certify

    class OneChannel(Provider):
        n_channels = 1

        def channel_name(self, c):
            return "c"

        def evaluate(self, q, channels, s):
            return np.array([1.0]), None

        def bound(self, qa, pa, qb, pb, channels):
            return np.array([0.0])

    with pytest.raises(BadParameterError, match="second_test"):
        certify(OneChannel(), np.zeros(1), np.ones(1), second_test=True)
    cert = certify(OneChannel(), np.zeros(1), np.ones(1))
    assert cert.certified and cert.second_tests == 0


def test_result_fields_and_record(checker):
    e1, _, e3 = paper_experiments()
    r = checker.check(e1.q_start, e1.q_end, e1.target, record=True)
    assert r.visible and r.reason == "stays in view" and r.witness is None and r.face is None
    assert r.evaluations == r.certificate.evaluations
    assert len(r.certificate.tree) == r.evaluations
    r3 = checker.check(e3.q_start, e3.q_end, e3.target)
    assert not r3.visible and r3.reason == "left the view"
    assert 0 < r3.witness.s < 1 and r3.min_sampled_clearance <= 0
    assert r3.face.startswith("y_max")
    assert checker.image_point(r3.witness.q, e3.target)[1] >= 240


def test_evaluation_cap_is_inconclusive_not_visible(irb6600):
    e2 = paper_experiments()[1]
    chk = VisibilityChecker(irb6600, CAMERA, max_evaluations=3)
    r = chk.check(e2.q_start, e2.q_end, e2.target)
    assert not r.visible and r.outcome is Outcome.CAP
    assert "cap" in r.reason and r.evaluations <= 4


def test_grazing_target_ends_as_not_visible(irb6600, checker):
    # Experiment 2's closest approach is 0.5 px (≈0.9 mm from the face): with a
    # tolerance of 1 cm that counts as leaving, and the check still ends.
    e2 = paper_experiments()[1]
    coarse = VisibilityChecker(irb6600, CAMERA, tolerance=1e-2)
    r = coarse.check(e2.q_start, e2.q_end, e2.target)
    assert not r.visible and "tolerance" in r.reason
    # A target exactly on the border at q_start.
    pose = irb6600.fk(e2.q_start, "tool0")
    on_border = pose.rotation @ (CAMERA.ray(-320.0, 0.0) * 1.5) + pose.translation
    r = checker.check(e2.q_start, e2.q_end, on_border)
    assert not r.visible and r.outcome is Outcome.ENDPOINT and "tolerance" in r.reason


def test_margin_and_depth_range(irb6600):
    e2 = paper_experiments()[1]
    margin = VisibilityChecker(irb6600, PinholeCamera.paper(margin_px=1.0))
    r = margin.check(e2.q_start, e2.q_end, e2.target)
    assert not r.visible and "x_min" in r.face
    near = VisibilityChecker(irb6600, PinholeCamera.paper(far=1.0))
    r = near.check(e2.q_start, e2.q_end, e2.target)
    assert not r.visible and "far" in r.face


def test_check_path_reports_the_failing_segment(checker):
    e1, e2, e3 = paper_experiments()
    mid = 0.5 * (e3.q_start + e3.q_end)
    ok = checker.check_path([e2.q_start, 0.5 * (e2.q_start + e2.q_end), e2.q_end], e2.target)
    assert ok.visible and ok.failed_segment is None and len(ok.segments) == 2
    assert ok.evaluations == sum(s.evaluations for s in ok.segments)
    path = [e1.q_start, e1.q_end, e3.q_start, mid, e3.q_end]
    bad = checker.check_path(path, e3.target)
    assert not bad.visible and bad.failed_segment is not None
    assert len(bad.segments) == bad.failed_segment + 1
    assert bad.witness is bad.segments[-1].witness
    assert bad.reason == bad.segments[-1].reason
    with pytest.raises(ConfigurationError):
        checker.check_path([e1.q_start], e1.target)
    with pytest.raises(ConfigurationError):
        checker.check_path(np.zeros((3, 5)), e1.target)


def test_results_read_in_a_few_lines(checker):
    """``summary()`` states verdict, reason, counts, clearances and the witness; ``repr`` stays short."""
    e1, e2, e3 = paper_experiments()
    ok = checker.check(e1.q_start, e1.q_end, e1.target)
    text = ok.summary()
    assert text.splitlines()[0] == "visible: stays in view"
    assert f"{ok.evaluations} Eq. (1) tests, {ok.kinematics_calls} kinematics calls" in text
    assert f"certified clearance >= {ok.clearance_lower_bound:.4g} m" in text
    assert f"sampled minimum clearance {ok.min_sampled_clearance:.4g} m" in text
    assert repr(ok).startswith("VisibilityResult(visible=True, reason='stays in view'")
    bad = checker.check(e3.q_start, e3.q_end, e3.target)
    text = bad.summary()
    assert text.splitlines()[0] == "not visible: left the view" and "certified" not in text
    assert f"failed at s = {bad.witness.s:.4g}" in text and bad.face in text
    assert f"witness_s={bad.witness.s:.4g}" in repr(bad) and "array" not in repr(bad)

    long_path = np.linspace(e2.q_start, e2.q_end, 60)
    path = checker.check_path(long_path, e2.target)
    assert path.visible and len(path.segments) == 59
    text = path.summary()
    assert text.splitlines()[0] == "visible: stays in view (59 segments)"
    assert f"{path.evaluations} Eq. (1) tests" in text
    assert f"certified clearance >= {path.clearance_lower_bound:.4g} m" in text
    line = repr(path)
    assert line.startswith("PathVisibilityResult(visible=True") and "segments_checked=59" in line
    assert len(line) < 300 and line.count("VisibilityResult(") == 1
    failing = checker.check_path([e1.q_start, e1.q_end, e3.q_start, e3.q_end], e3.target)
    text = failing.summary()
    assert text.startswith(f"not visible: left the view (segment {failing.failed_segment}")
    assert f"failed at s = {failing.witness.s:.4g} of segment {failing.failed_segment}" in text
    assert f"failed_segment={failing.failed_segment}" in repr(failing)


def test_single_pose_queries(checker):
    e2 = paper_experiments()[1]
    x_i, y_i = checker.image_point(e2.q_start, e2.target)
    assert x_i == pytest.approx(-319.5, abs=0.1) and abs(y_i) < 1e-9
    assert checker.is_visible(e2.q_start, e2.target)
    assert 1e-3 < checker.clearance(e2.q_start, e2.target) < 1.2e-3  # 0.5 px at 1.34 m
    traj = checker.image_trajectory(e2.q_start, e2.q_end, e2.target, n=50)
    assert traj.shape == (50, 2) and np.allclose(traj[0], [x_i, y_i])


def test_target_behind_the_camera_is_not_visible_with_a_reason(irb6600, checker):
    e1 = paper_experiments()[0]
    pose = irb6600.fk(e1.q_start, "tool0")
    behind = pose.translation - 0.5 * pose.rotation[:, 2]
    r = checker.check(e1.q_start, e1.q_end, behind)
    assert not r.visible and r.outcome is Outcome.ENDPOINT
    assert "behind the camera" in r.reason
    assert np.isnan(checker.image_point(e1.q_start, behind)).all()


@pytest.mark.parametrize(
    ("target", "q_change", "error"),
    [
        ([np.nan, 0.0, 1.0], None, BadTargetError),
        ([1.0, 2.0], None, BadTargetError),
        ([[1.0, 2.0]], None, BadTargetError),  # (1, 3) is a point set now
        ("abc", None, BadTargetError),
        ([3.0, 0.0, 1.5], "short", ConfigurationError),
        ([3.0, 0.0, 1.5], "nan", ConfigurationError),
        ([3.0, 0.0, 1.5], "limits", ConfigurationError),
        ([10**400, 0.0, 1.0], None, BadTargetError),
        ([3.0, 0.0, 1.5], "huge", ConfigurationError),
        ([3.0, 0.0, 1.5], "ragged", ConfigurationError),
        ([3.0, 0.0, 1.5], "string", ConfigurationError),
    ],
)
def test_bad_input_raises_typed_errors(checker, target, q_change, error):
    e1 = paper_experiments()[0]
    q = e1.q_start.copy()
    if q_change == "short":
        q = q[:5]
    elif q_change == "nan":
        q[2] = np.nan
    elif q_change == "limits":
        q[1] = 2.0  # joint_2 upper limit is 1.396 rad
    elif q_change == "huge":
        q = [10**400] + list(q[1:])
    elif q_change == "ragged":
        q = [0.0, [1.0, 2.0], 0.0, 0.0, 0.0, 0.0]
    elif q_change == "string":
        q = "0 0 0 0 0 0"
    with pytest.raises(error):
        checker.check(q, e1.q_end, target)


def test_unit_mistakes_are_named(checker):
    e1 = paper_experiments()[0]
    with pytest.raises(BadTargetError, match="millimetres"):
        checker.check(e1.q_start, e1.q_end, [3000.0, 0.0, 1500.0])  # the paper's mm
    degrees = np.degrees(e1.q_start)
    with pytest.raises(ConfigurationError, match="radians"):
        checker.check(degrees, e1.q_end, e1.target)


def test_bad_options_raise(irb6600):
    with pytest.raises(UnknownFrameError, match="tool0"):
        VisibilityChecker(irb6600, CAMERA, frame="camera_link")
    for tol in (0.0, -1e-6, float("nan")):
        with pytest.raises(BadParameterError, match="tolerance"):
            VisibilityChecker(irb6600, CAMERA, tolerance=tol)
    with pytest.raises(BadParameterError, match="bound"):
        VisibilityChecker(irb6600, CAMERA, bound="exact")
    with pytest.raises(BadParameterError, match="max_evaluations"):
        VisibilityChecker(irb6600, CAMERA, max_evaluations=0)
    with pytest.raises(BadParameterError):
        VisibilityChecker(irb6600, "paper")
    for bad in ("no", 1, None):
        with pytest.raises(BadParameterError, match="derivative_test"):
            VisibilityChecker(irb6600, CAMERA, derivative_test=bad)
    for bad in ("1e-6", 10**400, None):
        with pytest.raises(BadParameterError, match="tolerance"):
            VisibilityChecker(irb6600, CAMERA, tolerance=bad)
    for bad in (2.5, "10", True):
        with pytest.raises(BadParameterError, match="max_evaluations"):
            VisibilityChecker(irb6600, CAMERA, max_evaluations=bad)


def test_panda_needs_its_hand_frame(panda):
    with pytest.raises(UnknownFrameError):
        VisibilityChecker(panda, CAMERA)
    chk = VisibilityChecker(panda, CAMERA, frame="panda_hand")
    q = np.clip(np.zeros(panda.nq), panda.lower, panda.upper)
    pose = panda.fk(q, "panda_hand")
    target = pose.translation + 0.6 * pose.rotation[:, 2]
    q_b = q.copy()
    q_b[6] += 0.3
    assert chk.check(q, q_b, target).visible


def test_checker_pickles(checker):
    e1 = paper_experiments()[0]
    clone = pickle.loads(pickle.dumps(checker))
    a = checker.check(e1.q_start, e1.q_end, e1.target)
    b = clone.check(e1.q_start, e1.q_end, e1.target)
    assert (a.visible, a.evaluations) == (b.visible, b.evaluations)


def test_one_checker_shared_by_threads_gives_the_serial_answers(ur5):
    """Per-check providers and per-thread Pinocchio Data: threads never share scratch state."""
    from concurrent.futures import ThreadPoolExecutor

    chk = VisibilityChecker(ur5, CAMERA, derivative_test=True)
    rng = np.random.default_rng(21)
    cases = [(q_a, q_b, target) for q_a, q_b, target, _kind, _s0 in _cases(ur5, chk, rng, 60)]

    def run(case):
        r = chk.check(*case)
        return (r.visible, r.evaluations, r.kinematics_calls, r.reason,
                None if r.witness is None else r.witness.s)

    serial = [run(c) for c in cases]
    with ThreadPoolExecutor(max_workers=4) as pool:
        for _ in range(3):
            assert list(pool.map(run, cases)) == serial
    assert 0 < sum(v[0] for v in serial) < len(serial)


_ONE_JOINT = """<robot name="one">
  <link name="base"/>
  <link name="arm"><collision><geometry><box size="0.1 0.1 0.5"/></geometry></collision></link>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="t" type="fixed"><parent link="arm"/><child link="tool0"/>
    <origin xyz="0.5 0 0.3" rpy="0 1.5708 0"/></joint>
</robot>"""


def test_a_one_joint_robot_is_checked_like_any_other(tmp_path):
    from dvc_pin import load_robot

    path = tmp_path / "one.urdf"
    path.write_text(_ONE_JOINT)
    robot = load_robot(path)
    chk = VisibilityChecker(robot, CAMERA)
    target = np.array([2.0, 0.3, 0.3])
    s = np.linspace(0.0, 1.0, 2001)
    verdicts = []
    for q_b in (0.05, 0.5, 2.0):
        result = chk.check(np.array([0.0]), np.array([q_b]), target)
        d = CAMERA.frustum.clearance(chk.target_in_camera_batch(s[:, None] * q_b, target))
        assert result.visible == bool((d > chk.tolerance).all()), q_b
        verdicts.append(result.visible)
    assert verdicts == [True, False, False]

"""Many segments certified at once (dvc_pin/collision/batch.py) against the per-segment check.

Without the cheap bounds (``skip=False``), for every segment the per-segment check
certifies, the batch must report the same verdict, Eq. (1) tests, distance queries and
clearance lower bound; for every other, "not certified". With them (``skip=True``, in
place of coal where clear of the failure level), the same verdicts, at least as many
Eq. (1) tests (a tree holding the engine's), far fewer queries, and clearance bounds
that pass a dense re-check on the checker's own geometry (as every certified segment
must); pieces :data:`~dvc_pin.collision.batch.CHEAP_DEPTH` halvings deep ask coal, and a
segment's row does not depend on the segments batched with it; capped segments get the
per-segment answer exactly; threads and ``check_segments`` give the same rows.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _dense import dense_min_distance
from _geometry import configurations_in_volume
from _threads import race

from dvc_pin import CollisionChecker, load_scene
from dvc_pin._resources import example_robot_data_share
from dvc_pin.collision import batch
from dvc_pin.collision.batch import SKIP_FROM, check_batch
from dvc_pin.collision.primitive_bounds import primitive_bounds
from dvc_pin.errors import BadParameterError, ConfigurationError
from dvc_pin.planning.parallel import check_segments

_NEAR_BIN_SPREAD = np.array([0.7, 0.5, 0.6, 1.5, 0.9, 1.5])  # [rad] about 'approach'


def _rows_one_by_one(checker, qa, qb):
    out = []
    for a, b in zip(qa, qb, strict=True):
        r = checker.check(a, b)
        out.append((r.collision_free, r.evaluations, r.distance_queries, r.clearance_lower_bound))
    return np.array(out, dtype=float)


def _bin_segments(n, seed):
    scene = load_scene("bin_picking")
    checker = CollisionChecker(scene.robot, scene)  # self-collision on: the default
    qs = configurations_in_volume(scene, checker, np.random.default_rng(seed), 2 * n, _NEAR_BIN_SPREAD)
    return scene, checker, qs[::2], qs[1::2]


def _free_segments(robot, checker, seed, n):
    """``n`` segments from random configurations to a nearby one (σ 0.5 rad), both ends free."""
    rng = np.random.default_rng(seed)
    qa, qb = [], []
    while len(qa) < n:
        a = robot.random_configuration(rng)
        b = np.clip(a + rng.normal(0, 0.5, robot.nq), robot.lower, robot.upper)
        if checker.is_valid(a) and checker.is_valid(b):
            qa.append(a)
            qb.append(b)
    return np.array(qa), np.array(qb)


def _ur5_segments(n, seed, geometry):
    scene = load_scene("ur5_boxes")
    robot = scene.robot
    checker = CollisionChecker(robot, scene, self_collision=True, geometry=geometry)
    return (scene, checker, *_free_segments(robot, checker, seed, n))


def _panda_segments(n, seed, folder):
    """The Panda with its primitive collision model (cylinders, spheres) among primitive obstacles."""
    robots = example_robot_data_share() / "example-robot-data" / "robots"
    urdf = robots / "panda_description" / "urdf" / "panda_collision.urdf"
    path = folder / "panda_primitives.yaml"
    path.write_text(f"""name: panda_primitives
robot: {urdf}
base: {{xyz: [0, 0, 0], rpy: [0, 0, 0]}}
obstacles:
  - {{name: floor, halfspace: {{normal: [0, 0, 1], offset: -0.15}}}}
  - {{name: crate, box: {{size: [0.3, 0.4, 0.3]}}, xyz: [0.55, 0.1, 0.15], rpy: [0, 0, 0.4]}}
  - {{name: pole, cylinder: {{radius: 0.05, length: 1.2}}, xyz: [-0.2, 0.5, 0.6]}}
  - {{name: rail, capsule: {{radius: 0.04, length: 0.8}}, xyz: [0.1, -0.5, 0.6], rpy: [1.5708, 0, 0.3]}}
  - {{name: ball, sphere: {{radius: 0.12}}, xyz: [0.3, 0.3, 0.9]}}
""")
    scene = load_scene(path)
    robot = scene.robot
    checker = CollisionChecker(robot, scene, self_collision=False)  # no SRDF for this model
    return (scene, checker, *_free_segments(robot, checker, seed, n))


def _dense_free(checker, q_a, q_b, n=2001):
    """No pair collides at ``n`` evenly spaced configurations (coal's exact test, own geometry)."""
    model, data, gm, gd = checker.model, checker.data, checker.geometry_model, checker.geometry_data
    return not any(pin.computeCollisions(model, data, gm, gd, q_a + s * (q_b - q_a), True)
                   for s in np.linspace(0.0, 1.0, n))




def _assert_same(batch, one):
    """Same verdicts; for the certified, same counts and the same clearance bound."""
    np.testing.assert_array_equal(batch[:, 0], one[:, 0])
    free = one[:, 0] == 1
    np.testing.assert_array_equal(batch[free, 1:3], one[free, 1:3])
    np.testing.assert_allclose(batch[free, 3], one[free, 3], rtol=0, atol=1e-9)
    assert np.isnan(batch[~free, 3]).all()
    return free


def _assert_agree(batch, one):
    """Same verdicts; for the certified, no fewer Eq. (1) tests and no more distance queries."""
    np.testing.assert_array_equal(batch[:, 0], one[:, 0])
    free = one[:, 0] == 1
    assert (batch[free, 1] >= one[free, 1]).all()  # the batch's tree holds the engine's
    assert batch[free, 2].sum() <= one[free, 2].sum()
    assert (batch[free, 3] > 0.0).all() and np.isnan(batch[~free, 3]).all()
    return free


@pytest.mark.parametrize(
    ("cell", "n", "n_dense"),
    [("bin", 200, 6), ("panda", 100, 5), ("ur5 mesh", 80, 3), ("ur5 hull", 120, 5)],
)
def test_the_batch_gives_the_per_segment_answers(cell, n, n_dense, tmp_path):
    if cell == "bin":
        _, checker, qa, qb = _bin_segments(n, 31)
    elif cell == "panda":
        _, checker, qa, qb = _panda_segments(n, 36, tmp_path)
    else:
        _, checker, qa, qb = _ur5_segments(n, 32, cell.split()[1])
    batch = check_batch(checker, qa, qb, skip=True)  # ends not yet known
    one = _rows_one_by_one(checker, qa, qb)
    free = _assert_agree(batch, one)
    _assert_same(check_batch(checker, qa, qb, skip=False), one)
    assert 0 < free.sum() < n, free.sum()  # both kinds of verdict occur
    if cell in ("bin", "panda"):  # primitives: the cheap bounds replace most queries at midpoints
        midpoints = one[free, 2] - 2 * checker.n_channels
        assert (one[free, 2] - batch[free, 2]).sum() > 0.8 * midpoints.sum()
    if primitive_bounds(checker) is None:  # meshes (the cascade): the same queries and bounds
        _assert_same(batch, one)
    np.testing.assert_array_equal(check_batch(checker, qa, qb, skip=True), batch)  # ends known: same rows
    small = check_batch(checker, qa[:10], qb[:10])  # a small batch does not skip: check's rows
    _assert_same(small, one[:10])
    for i in np.flatnonzero(free)[:n_dense]:
        if cell == "ur5 mesh":  # exact mesh distances cost ~0.3 ms a pair: coal's exact collision test
            assert _dense_free(checker, qa[i], qb[i]), (qa[i], qb[i])
        else:  # the certified clearance bound holds at every dense sample, hence distances > 0
            assert 0.0 < batch[i, 3] <= dense_min_distance(checker, qa[i], qb[i]) + 1e-12, (qa[i], qb[i])


@pytest.mark.parametrize(
    "options", [{"padding": 0.02}, {"try_tight": 0.5}, {"padding": 0.01, "tolerance": 1e-3}]
)
def test_the_batch_follows_the_checker_options(options):
    scene, _, qa, qb = _bin_segments(60, 40)
    checker = CollisionChecker(scene.robot, scene, **options)
    one = _rows_one_by_one(checker, qa, qb)
    free = _assert_agree(checker.check_many(qa, qb), one)
    assert free.any()
    if "padding" in options:  # the padding is kept along the certified motions
        assert (one[free, 3] > options["padding"]).all()


def test_a_collision_at_an_end_or_only_inside_is_not_certified():
    scene, checker, qa, qb = _bin_segments(40, 33)
    rng = np.random.default_rng(4)
    robot = scene.robot
    inside = None  # two free ends whose straight motion collides in between
    for a, b in zip(qa, qb, strict=True):
        result = checker.check(a, b)
        if result.reason == "collision" and checker.in_collision(result.witness.q):
            inside = (a, b)
            break
    assert inside is not None
    assert checker.is_valid(inside[0]) and checker.is_valid(inside[1])
    while True:  # a configuration in collision
        bad = np.clip(qa[0] + rng.normal(0, 1.0, robot.nq), robot.lower, robot.upper)
        if checker.in_collision(bad):
            break
    free = _rows_one_by_one(checker, qa[:6], qb[:6])
    A = np.array([inside[0], bad, qa[1], *qa[:6]])
    B = np.array([inside[1], qb[1], bad, *qb[:6]])
    rows = checker.check_many(A, B)
    assert (rows[:3, 0] == 0).all() and np.isnan(rows[:3, 3]).all()
    np.testing.assert_array_equal(rows[1:3, 1:3], [[0, 2 * checker.n_channels]] * 2)  # ended at an end
    _assert_agree(rows[3:], free)  # the other segments of the batch are not affected


def test_segments_at_the_cap_get_the_per_segment_answer_exactly():
    scene = load_scene("bin_picking")
    _, base, qa, qb = _bin_segments(40, 34)
    checker = CollisionChecker(scene.robot, scene, max_evaluations=150)
    one = _rows_one_by_one(checker, qa, qb)
    capped = np.array([checker.check(a, b).reason == "evaluation cap reached"
                       for a, b in zip(qa, qb, strict=True)])
    assert capped.sum() >= 3, capped.sum()
    batch = checker.check_many(qa, qb)
    _assert_agree(batch, one)
    np.testing.assert_array_equal(batch[capped], one[capped])
    tiny = CollisionChecker(scene.robot, scene, max_evaluations=1)  # every segment falls back
    np.testing.assert_array_equal(tiny.check_many(qa, qb), _rows_one_by_one(tiny, qa, qb))


def test_other_bounds_and_subclasses_are_checked_one_by_one():
    scene, _, qa, qb = _bin_segments(12, 35)
    for bound in ("independent", "exact"):
        checker = CollisionChecker(scene.robot, scene, bound=bound)
        _assert_agree(checker.check_many(qa, qb), _rows_one_by_one(checker, qa, qb))

    class Counting(CollisionChecker):
        calls = 0

        def check(self, q_a, q_b, *, record=False):
            type(self).calls += 1
            return super().check(q_a, q_b, record=record)

    counting = Counting(scene.robot, scene)
    counting.check_many(qa, qb)
    assert Counting.calls == len(qa)  # its own check was used
    patched = CollisionChecker(scene.robot, scene)
    calls = []
    check = patched.check
    patched.check = lambda q_a, q_b: calls.append(1) or check(q_a, q_b)
    _assert_agree(patched.check_many(qa, qb), _rows_one_by_one(counting, qa, qb))
    assert len(calls) == len(qa)  # the instance's check was used


def test_threads_give_the_serial_rows_and_check_segments_uses_the_batch():
    _, checker, qa, qb = _bin_segments(64, 36)  # halves of SKIP_FROM segments or more: same regime
    serial = CollisionChecker(checker.robot, checker.scene).check_many(qa, qb)
    got: dict[int, np.ndarray] = {}

    def work(k):
        got[k] = checker.check_many(qa[k::2], qb[k::2]) if k < 2 else checker.check_many(qa, qb)

    race(work, 4)
    np.testing.assert_array_equal(got[2], serial)
    np.testing.assert_array_equal(got[3], serial)
    np.testing.assert_array_equal(got[0], serial[0::2])
    np.testing.assert_array_equal(got[1], serial[1::2])
    np.testing.assert_array_equal(check_segments(checker, qa, qb), serial)


def test_deep_pieces_ask_coal_and_a_segment_keeps_its_row_whatever_beside_it(monkeypatch):
    _, checker, qa, qb = _bin_segments(96, 41)
    rows = check_batch(checker, qa, qb)
    order = np.random.default_rng(0).permutation(len(qa))
    for got, want in ((check_batch(checker, qa[order], qb[order]), rows[order]),
                      (check_batch(checker, qa[:SKIP_FROM + 3], qb[:SKIP_FROM + 3]), rows[:SKIP_FROM + 3])):
        np.testing.assert_array_equal(got[:, :3], want[:, :3])  # the bound's sums: ordered otherwise
        np.testing.assert_allclose(got[:, 3], want[:, 3], rtol=1e-12, atol=0)
    free = rows[:, 0] == 1
    assert 0 < free.sum() < len(qa)
    monkeypatch.setattr(batch, "CHEAP_DEPTH", 0)  # coal at every midpoint: the rows without cheap bounds
    coal_only = check_batch(checker, qa, qb, skip=False)
    np.testing.assert_array_equal(check_batch(checker, qa, qb, skip=True), coal_only)
    monkeypatch.setattr(batch, "CHEAP_DEPTH", 10**6)  # cheap bounds at every depth: fewer queries still
    everywhere = check_batch(checker, qa, qb)
    np.testing.assert_array_equal(everywhere[:, 0], rows[:, 0])
    assert everywhere[free, 2].sum() < rows[free, 2].sum()


def test_bad_batches_are_rejected_with_the_reason():
    _, checker, qa, qb = _bin_segments(3, 37)
    with pytest.raises(BadParameterError, match="as many configurations"):
        checker.check_many(qa, qb[:2])
    far = qb.copy()
    far[1, 0] = 100.0
    with pytest.raises(ConfigurationError, match=r"q_b\[1\]"):
        checker.check_many(qa, far)
    assert checker.check_many(qa[:0], qb[:0]).shape == (0, 4)


@pytest.mark.parametrize("cell", ["bin", "ur5 hull"])
def test_distances_at_many_configurations_are_those_at_each(cell):
    if cell == "bin":
        _, checker, qa, _ = _bin_segments(20, 38)
    else:
        _, checker, qa, _ = _ur5_segments(20, 39, "hull")
    distances = checker.pair_distances
    rng = np.random.default_rng(6)
    lists = [np.sort(rng.choice(checker.n_channels, int(rng.integers(1, checker.n_channels)),
                                replace=False)).tolist() for _ in qa]
    args = (checker.model, checker.data, checker.geometry_model, checker.geometry_data)
    many = distances.at_many(*args, qa, lists)
    each = np.concatenate([distances.at(*args, q, np.array(c)) for q, c in zip(qa, lists, strict=True)])
    np.testing.assert_array_equal(many, each)


def test_a_roadmap_build_keeps_the_edges_it_kept_one_by_one():
    """The build's chunks go through check_many: the same edges; certified clearance bounds."""
    from dvc_pin.planning import Roadmap

    class OneByOne(CollisionChecker):
        def check_many(self, q_a, q_b):
            return _rows_one_by_one(self, q_a, q_b)

    scene = load_scene("bin_picking")
    edges = {}
    for cls in (CollisionChecker, OneByOne):
        roadmap = Roadmap.build(scene.robot, scene, cls(scene.robot, scene), n_vertices=40,
                                k_neighbours=8, seed=3, progress=False, workers=1)
        edges[cls] = {(u, v): d for u, v, d in roadmap.graph.edges(data=True)}
    batch, one = edges[CollisionChecker], edges[OneByOne]
    assert batch.keys() == one.keys() and len(one) > 20
    for e, d in one.items():
        assert batch[e]["evaluations"] >= d["evaluations"]  # a tree holding the engine's
        assert batch[e]["clearance_lower_bound"] > 0.0
    queries = [(batch[e]["distance_queries"], d["distance_queries"]) for e, d in one.items()]
    assert sum(q for q, _ in queries) < sum(q for _, q in queries)  # the cheap bounds in place of coal

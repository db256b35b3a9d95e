"""The line-of-sight case of ``scenes/bin_picking_divider.yaml``, against a dense ray test.

From ``occluded_start`` to ``occluded_goal`` the straight move keeps the pick point in
the frustum and is collision-free (the frustum-only check certifies it), but half-way
the divider plate in the bin hides it; the occlusion-aware check rejects the move naming
the divider, and the occlusion-aware plan on a small roadmap avoids it. The ground truth
is written here: at 2001 configurations per segment, the sight segment (camera centre to
the target, less the checker's ``sight_clearance``) is intersected with every box
obstacle by the slab test and measured against every robot link that is an occluder by
coal's distance to its own (not hulled) geometry.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from dvc_pin import PinholeCamera, load_scene
from dvc_pin.cli._occlusion import sight_exclusions
from dvc_pin.collision import CollisionChecker
from dvc_pin.planning import Roadmap, SerialExecutor
from dvc_pin.visibility import VisibilityChecker

STEPS = 2001


@pytest.fixture(scope="module")
def cell():
    scene = load_scene("bin_picking_divider")
    camera = PinholeCamera.paper()
    plain = VisibilityChecker(scene.robot, camera, frame=scene.camera_frame)
    aware = VisibilityChecker(scene.robot, camera, frame=scene.camera_frame, scene=scene,
                              occlusion=True, sight_excluded_links=sight_exclusions(scene))
    return scene, plain, aware, CollisionChecker(scene.robot, scene)


def _segment_hits_box(p0, p1, half, placement) -> bool:
    """Slab test: does the segment p0–p1 (world) meet the box (half sides, placement)?"""
    a, b = placement.actInv(p0), placement.actInv(p1)
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if abs(a[k]) > half[k]:
                return False
            continue
        lo, hi = sorted(((-half[k] - a[k]) / d[k], (half[k] - a[k]) / d[k]))
        t0, t1 = max(t0, lo), min(t1, hi)
        if t0 > t1:
            return False
    return True


def blocked_steps(scene, checker, waypoints, target) -> dict[str, int]:
    """Per occluder, at how many of ``STEPS`` configurations per segment the sight is blocked."""
    robot, model = scene.robot, scene.robot.model
    data, gdata = model.createData(), pin.GeometryData(robot.collision_model)
    excluded = set(sight_exclusions(scene))
    links = [(i, g) for i, g in enumerate(robot.collision_model.geometryObjects)
             if model.frames[g.parentFrame].name not in excluded]
    boxes = [o for o in scene.obstacles if isinstance(o.geometry, coal.Box)]
    assert {o.name for o in boxes} >= {"divider", "bin/wall_x-"}
    counts: dict[str, int] = {}
    frame = robot.frame_id(scene.camera_frame)
    for q_a, q_b in zip(waypoints[:-1], waypoints[1:], strict=True):
        for s in np.linspace(0.0, 1.0, STEPS):
            q = q_a + s * (q_b - q_a)
            pin.framesForwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, robot.collision_model, gdata, q)
            c = data.oMf[frame].translation.copy()
            u = (c - target) / np.linalg.norm(c - target)
            start = target + checker.sight_clearance * u
            hit = [o.name for o in boxes if _segment_hits_box(
                start, c, o.geometry.halfSide, o.placement)]
            if min(start[2], c[2]) <= 0.0:
                hit.append("floor")
            length = float(np.linalg.norm(c - start))
            segment = coal.Capsule(0.0, length)
            R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), -u).matrix()
            tf = coal.Transform3s(R, 0.5 * (start + c))
            for i, g in links:
                result = coal.DistanceResult()
                M = gdata.oMg[i]
                coal.distance(segment, tf, g.geometry, coal.Transform3s(M.rotation, M.translation),
                              coal.DistanceRequest(), result)
                if result.min_distance <= 0.0:
                    hit.append(g.name)
            for name in hit:
                counts[name] = counts.get(name, 0) + 1
    return counts


def test_the_frustum_only_check_certifies_a_move_the_divider_hides(cell):
    scene, plain, aware, collision = cell
    P = scene.targets["pick"]
    q_a, q_b = scene.configurations["occluded_start"], scene.configurations["occluded_goal"]
    assert aware.is_visible(q_a, P) and aware.is_visible(q_b, P)
    assert plain.check(q_a, q_b, P).visible
    assert collision.check(q_a, q_b).collision_free
    rejected = aware.check(q_a, q_b, P)
    assert not rejected.visible and "occluded by divider" in rejected.reason
    assert rejected.witness is not None and 0.0 < rejected.witness.s < 1.0
    truth = blocked_steps(scene, aware, np.stack([q_a, q_b]), P)
    assert truth.get("divider", 0) > 0, truth


def test_the_occlusion_aware_plan_avoids_it(cell):
    scene, plain, aware, collision = cell
    P = scene.targets["pick"]
    q_a, q_b = scene.configurations["occluded_start"], scene.configurations["occluded_goal"]
    roadmap = Roadmap.build(scene.robot, scene, collision, n_vertices=100, k_neighbours=10, seed=0,
                            executor=SerialExecutor())
    plan = roadmap.plan(q_a, q_b, P, aware)
    assert plan.success, plan.reason
    np.testing.assert_allclose(plan.waypoints[0], q_a)
    np.testing.assert_allclose(plan.waypoints[-1], q_b)
    assert aware.check_path(plan.waypoints, P).visible
    assert all(r.collision_free for r in collision.check_path(plan.waypoints))
    assert blocked_steps(scene, aware, plan.waypoints, P) == {}


def test_binpick_occlusion_shows_the_case(tmp_path, capsys):
    from dvc_pin.cli import main

    code = main(["binpick", "--occlusion", "--vertices", "40", "--neighbours", "8", "--workers", "1",
                 "--no-progress", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code in (0, 1)
    assert "scene bin_picking_divider" in out
    assert "not occluders: the links camera, link_4, link_6, tool" in out
    assert "straight move, plain: visible=True" in out
    assert "straight move, aware: visible=False (occluded by divider, at s = " in out
    assert "straight move: collision_free=True" in out and "occlusion-aware plan: " in out
    assert (tmp_path / "sight_clearance.png").stat().st_size > 0

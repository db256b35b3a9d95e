"""``dvc-pin binpick --occlusion``: the case where the line of sight matters, plain vs aware.

A scene with the named configurations ``occluded_start`` and ``occluded_goal``
(``scenes/bin_picking_divider.yaml``) holds a move that the frustum-only check certifies
although something hides the target on the way. Between those two configurations this
module checks the straight move with the frustum-only checker and the occlusion-aware
one, plans with the occlusion-aware one on the roadmap, prints the verdicts (the
occluder named), the counts and times, and writes ``sight_clearance.png``: the sight
line's clearance along the straight move and along the plan.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from dvc_pin.visibility.occlusion import scene_exclusions

__all__ = ["CASE", "occlusion_case", "sight_exclusions"]

CASE = ("occluded_start", "occluded_goal")


def sight_exclusions(scene: Any) -> tuple[str, ...]:
    """The cell's links that are not occluders (:func:`~dvc_pin.visibility.occlusion.scene_exclusions`)."""
    return scene_exclusions(scene.robot, scene.camera_frame, scene)


def occlusion_case(scene: Any, roadmap: Any, target: np.ndarray, plain: Any, aware: Any,
                   collision: Any, out: Path) -> dict[str, Any] | None:
    """Check ``occluded_start`` → ``occluded_goal`` with both checkers, plan aware; print; plot.

    Returns:
        The straight move's verdicts, the aware plan and both paths (for the viewer and ``path.json``),
        or None when the scene has no such configurations.
    """
    if not all(name in scene.configurations for name in CASE):
        print(f"\nscene {scene.name!r} has no {CASE[0]!r}/{CASE[1]!r}: no plain-vs-aware case "
              "(scene bin_picking_divider has one)")
        return None
    q_a, q_b = (np.asarray(scene.configurations[name], dtype=float) for name in CASE)
    print(f"\nline of sight: {CASE[0]} -> {CASE[1]}")
    straight = {"plain": plain.check(q_a, q_b, target), "aware": aware.check(q_a, q_b, target)}
    for label, r in straight.items():
        where = f", at s = {r.witness.s:.3f}" if r.witness is not None else ""
        print(f"  straight move, {label:<5}: visible={r.visible} ({r.reason}{where}), "
              f"{r.evaluations} Eq. (1) tests")
    free = collision.check(q_a, q_b)
    print(f"  straight move: collision_free={free.collision_free} ({free.evaluations} Eq. (1) tests): "
          "the frustum-only check certifies it")
    t = time.perf_counter()
    plan = roadmap.plan(q_a, q_b, target, aware)
    elapsed = time.perf_counter() - t
    paths = {"plain": np.stack([q_a, q_b])}
    if plan.success:
        paths["aware"] = plan.waypoints
        sight = aware.check_path(plan.waypoints, target)
        print(f"  occlusion-aware plan: {len(plan.waypoints) - 1} segment(s), {plan.edges_rejected} "
              f"edges rejected, {plan.dynamic_vertices} vertices added, {elapsed * 1e3:.0f} ms; "
              f"line of sight along it: visible={sight.visible} ({sight.reason}, "
              f"{sum(r.evaluations for r in sight.segments)} Eq. (1) tests)")
    else:
        print(f"  occlusion-aware plan: failed ({plan.reason}), {elapsed * 1e3:.0f} ms")
    _figure(aware, paths, target, out / "sight_clearance.png")
    print(f"  wrote {out / 'sight_clearance.png'}")
    return {"straight": straight, "plan": plan, "paths": paths}


def _figure(aware: Any, paths: dict[str, np.ndarray], target: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from dvc_pin.plots import plot_sight_clearance
    from dvc_pin.viz.sight import sight_profile

    fig = Figure(figsize=(7.0, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    labels = {"plain": "straight move (frustum-only: certified)", "aware": "occlusion-aware plan"}
    for label, waypoints in paths.items():
        s, d, names = sight_profile(aware, waypoints, target)
        plot_sight_clearance(s / (len(waypoints) - 1), d, ax, occluders=names, label=labels[label])
    ax.set_xlabel("fraction of the path (by segment)")
    ax.set_title("Clearance of the line of sight, occluded_start -> occluded_goal")
    fig.tight_layout()
    fig.savefig(path, dpi=120)

"""``dvc-pin binpick``: the paper's bin-picking demo (§V-B, Figs. 8 and 9).

Builds (or loads) a roadmap of certified collision-free edges for the IRB6600 cell of
``scenes/bin_picking.yaml``, turns the pick command for the 10 cm tool into the goal
configuration by IK, and plans a path from the start above the bin along which the pick
point never leaves the camera's image (by default ``replan="lazy"``, shortcut; the paper's
scheme runs beside it). Prints the roadmap's statistics, the paper's scheme's Dijkstra
calls (the paper: 16) and trajectories (the paper: 3), the query's summary, every edge
checked with its certified verdicts, and timings; writes ``image_trajectory.png`` (Fig. 9: the
target's image trajectory, ending at the image centre because the tool lies on the
optical axis) and ``path.json`` into the output folder. With ``--occlusion`` (default
scene ``bin_picking_divider``) the line of sight is certified too, and the case
``occluded_start`` → ``occluded_goal`` is shown: the straight move the frustum-only check
certifies, the occlusion-aware verdict naming the occluder, the occlusion-aware plan, and
``sight_clearance.png``; ``--html``/``--view`` animate the straight move and the plan back
with the sight line red where it is blocked and the occluder marked.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from dvc_pin.cli._output import counted, json_text, output_file, output_folder
from dvc_pin.errors import BadParameterError, RoadmapFileError


def register(subparsers) -> None:
    """Add the ``binpick`` subcommand."""
    parser = subparsers.add_parser(
        "binpick",
        help="plan a collision-free, target-in-view path to a pick in the bin (paper §V-B)",
        description=__doc__.split("\n\n")[1],
    )
    parser.add_argument("--scene", default=None,
                        help="scene name or YAML file (default: bin_picking, with --occlusion "
                             "bin_picking_divider)")
    parser.add_argument("--vertices", type=int, default=1000, help="roadmap vertices (paper: 1000)")
    parser.add_argument(
        "--neighbours", type=int, default=100, help="nearest neighbours per vertex (paper: 100)"
    )
    parser.add_argument("--seed", type=int, default=0, help="sampling seed")
    parser.add_argument(
        "--lazy", action="store_true", help="certify edges on first use instead of at build time"
    )
    parser.add_argument(
        "--replan", choices=("lazy", "paper", "restart"), default="lazy",
        help="lazy: A* on the vertices that see the target, edges checked on use, dynamic "
             "sampling (default); paper: after a failing edge, Dijkstra again from its first "
             "vertex; restart: Dijkstra again from the start",
    )
    parser.add_argument("--no-shortcut", action="store_true",
                        help="keep the roadmap path as found (default: shortcut it, lazy only)")
    parser.add_argument("--sampler", choices=("joints", "poses", "view"), default="joints",
                        help="roadmap vertices: uniform joints (default), tool poses, or camera views")
    parser.add_argument("--start", default="start", help="named configuration of the scene")
    parser.add_argument("--target", default="pick", help="named target of the scene")
    parser.add_argument(
        "--workers", type=int, default=None, help="processes checking edges (default: all cores)"
    )
    parser.add_argument(
        "--roadmap", type=Path, default=None,
        help="roadmap file: loaded if it matches robot, scene and options, else built and saved",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("out/binpick"), help="output folder (default out/binpick)"
    )
    parser.add_argument(
        "--all-edges", action="store_true",
        help="also list each start/goal connection edge (default: a count per end)",
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (it is shown only on a terminal)"
    )
    parser.add_argument(
        "--occlusion", action="store_true",
        help="also certify the line of sight: no obstacle or robot link hides the target",
    )
    parser.add_argument(
        "--sight-exclude", action="append", default=None, metavar="LINK",
        help="with --occlusion, a robot link that is not an occluder (repeat; default: the "
             "camera's own body and its touch_links, link_4 and link_6 for the IRB6600)",
    )
    parser.add_argument("--view", action="store_true",
                        help="show the cell and the path in meshcat (a browser page), wait for Enter")
    parser.add_argument("--html", type=Path, default=None, metavar="OUT.html",
                        help="save the meshcat scene (cell, roadmap, animated path) as a page")
    parser.add_argument("--show-roadmap", action="store_true",
                        help="with --view/--html: show the roadmap's vertices (default: hidden, "
                             "a toggle in meshcat's controls)")
    parser.set_defaults(func=run)


def _pick_goal(scene, target: np.ndarray, q_start: np.ndarray):
    """The pick command (:meth:`~dvc_pin.scene.Scene.pick_pose`) solved by IK."""
    from dvc_pin.kinematics.ik import solve_ik

    q_init = scene.configurations.get("pick", q_start)
    return solve_ik(scene.robot, scene.tool_frame, scene.pick_pose(target), q_init, restarts=50, seed=0)


def _name(node: int) -> str:
    """A roadmap vertex's label: ``start``, ``goal`` or ``v<id>``."""
    return {-1: "start", -2: "goal"}.get(int(node), f"v{node}")


def _fmt_q(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:+.4f}" for x in q) + "]"


def run(args: argparse.Namespace) -> int:
    """Build or load the roadmap, plan, print, and write the figure and the path."""
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.cli._occlusion import occlusion_case, sight_exclusions
    from dvc_pin.collision import CollisionChecker
    from dvc_pin.planning import Query, Roadmap, SerialExecutor
    from dvc_pin.scene import load_scene
    from dvc_pin.visibility import VisibilityChecker

    t_all = time.perf_counter()
    if args.vertices < 2 or args.neighbours < 1:
        raise BadParameterError("--vertices must be >= 2 and --neighbours >= 1")
    if args.workers is not None and args.workers < 1:
        raise BadParameterError(f"--workers must be at least 1, got {args.workers}")
    output_folder(args.out)  # refused now, not after the roadmap is built
    if args.html is not None:
        output_file(args.html, "--html")
    if args.roadmap is not None:
        output_file(args.roadmap, "--roadmap")
    scene = load_scene(args.scene or ("bin_picking_divider" if args.occlusion else "bin_picking"))
    robot = scene.robot
    if args.start not in scene.configurations:
        raise BadParameterError(
            f"scene {scene.name!r} has no configuration {args.start!r}: "
            f"it has {', '.join(scene.configurations) or 'none'}"
        )
    if args.target not in scene.targets:
        raise BadParameterError(
            f"scene {scene.name!r} has no target {args.target!r}: it has {', '.join(scene.targets)}"
        )
    q_start = np.asarray(scene.configurations[args.start], dtype=float)
    target = np.asarray(scene.targets[args.target], dtype=float)
    camera = PinholeCamera.paper()
    visibility = VisibilityChecker(robot, camera, frame=scene.camera_frame,
                                   scene=scene if args.occlusion else None, occlusion=args.occlusion,
                                   sight_excluded_links=args.sight_exclude or (
                                       sight_exclusions(scene) if args.occlusion else None))
    collision = CollisionChecker(robot, scene)

    t = time.perf_counter()
    ik = _pick_goal(scene, target, q_start)
    t_ik = time.perf_counter() - t
    q_goal = ik.q
    print(f"scene {scene.name}: robot {robot.name}, camera frame {scene.camera_frame!r}, "
          f"tool frame {scene.tool_frame!r}")
    print(f"target {args.target!r} at {np.round(target, 4).tolist()} m (world)")
    if visibility.sight is not None:
        print(f"line of sight certified too; not occluders: the links "
              f"{', '.join(visibility.sight.excluded_links) or 'none'}")
    print(f"start {args.start!r}: {_fmt_q(q_start)} rad")
    print(f"goal by IK (tool tip {scene.pick_approach * 100:g} cm above the target, pointing down): "
          f"{_fmt_q(q_goal)} rad, "
          f"residual {ik.position_error:.1e} m / {ik.rotation_error:.1e} rad, "
          f"{ik.attempts} attempt(s), {t_ik * 1e3:.0f} ms")

    roadmap = None
    options = {"n_vertices": args.vertices, "k_neighbours": args.neighbours, "seed": args.seed,
               "lazy": bool(args.lazy), "sampler": args.sampler}
    if args.roadmap is not None and args.roadmap.is_file():
        try:
            roadmap = Roadmap.load(args.roadmap, robot, scene, collision_checker=collision)
            if any(roadmap.params.get(k) != v for k, v in options.items()):
                print(f"roadmap {args.roadmap} was built with other options; rebuilding")
                roadmap = None
            else:
                print(f"roadmap loaded from {args.roadmap}")
        except RoadmapFileError as exc:
            print(f"cannot use {args.roadmap}: {exc}; rebuilding")
            roadmap = None
    if roadmap is None:
        executor = SerialExecutor() if args.workers == 1 else None
        roadmap = Roadmap.build(
            robot, scene, collision, n_vertices=args.vertices, k_neighbours=args.neighbours,
            seed=args.seed, lazy=args.lazy, executor=executor, sampler=args.sampler,
            progress=not args.no_progress and sys.stderr.isatty(),
            workers=args.workers,
        )
        if args.roadmap is not None:
            roadmap.save(args.roadmap)
            print(f"roadmap saved to {args.roadmap}")
    print("roadmap:", roadmap)
    for line in roadmap.stats.summary().splitlines():
        print("  " + line)

    if args.replan != "paper":  # the paper's scheme beside it, on the roadmap as it is (only read)
        paper = Query(roadmap, q_start, q_goal, target, visibility, replan="paper").run()
        print(f"\npaper's scheme (replan='paper'): {'success' if paper.success else 'failed'}, "
              f"{counted(paper.dijkstra_calls, 'Dijkstra call')} (paper: 16), "
              f"{counted(paper.n_trajectories, 'trajectory', 'trajectories')} (paper: 3), "
              f"{paper.timings['total'] * 1e3:.0f} ms")
    options = {"shortcut": not args.no_shortcut} if args.replan == "lazy" else {}
    result = roadmap.plan(q_start, q_goal, target, visibility, replan=args.replan, **options)
    if result.dynamic_vertices and args.roadmap is not None:
        roadmap.save(args.roadmap)
        print(f"roadmap with {result.dynamic_vertices} vertices added by dynamic sampling saved to "
              f"{args.roadmap}")
    print(f"\nquery (replan={args.replan!r}):")
    for line in result.summary().splitlines():
        print("  " + line)
    if args.replan == "paper":
        print(f"  Dijkstra calls: {result.dijkstra_calls} (paper: 16)")
    connect = [v for v in result.checked if v.kind == "connect"]
    if connect:
        for end, label in ((Roadmap.START, "start"), (Roadmap.GOAL, "goal")):
            mine = [v for v in connect if v.u == end]
            print(f"  {label} joined to the roadmap by {sum(v.passed for v in mine)} of "
                  f"{len(mine)} nearest vertices (edges certified collision-free, "
                  f"{sum(v.evaluations for v in mine)} Eq. (1) tests)")
    others = [v for v in result.checked if args.all_edges or v.kind != "connect"]
    what = "edges" if args.all_edges else "path edges"
    print(f"  {what} checked ({len(others)}), in order:")
    for verdict in others:
        status = "certified" if verdict.passed else "REJECTED"
        extra = f" ({verdict.reason})" if verdict.reason else ""
        print(f"    {_name(verdict.u):>5} -> {_name(verdict.v):<5} {verdict.kind:<10} {status:<9} "
              f"{verdict.evaluations:>6} Eq. (1) tests{extra}")
    args.out.mkdir(parents=True, exist_ok=True)
    png = args.out / "image_trajectory.png"
    path_json = args.out / "path.json"
    payload = {
        "scene": scene.name, "robot": robot.name, "target": target.tolist(),
        "q_start": q_start.tolist(), "q_goal": q_goal.tolist(), "replan": args.replan,
        "success": result.success, "reason": result.reason,
        "dijkstra_calls": result.dijkstra_calls, "edges_rejected": result.edges_rejected,
        "path_length": result.path_length, "length_before_shortcut": (
            result.length_before_shortcut if np.isfinite(result.length_before_shortcut) else None),
        "dynamic_vertices": result.dynamic_vertices,
        "trajectories": result.n_trajectories, "nodes": list(result.nodes),
        "waypoints": result.waypoints.tolist(), "timings_s": result.timings,
        "roadmap": {**roadmap.params, "edges": roadmap.graph.number_of_edges(),
                    "build_time_s": roadmap.stats.time_total_s},
        "edges": [],
    }
    case = None
    if visibility.sight is not None:
        plain = VisibilityChecker(robot, camera, frame=scene.camera_frame)
        case = occlusion_case(scene, roadmap, target, plain, visibility, collision, args.out)
    if getattr(args, "view", False) or getattr(args, "html", None):
        _meshcat(args, scene, camera, roadmap, result, q_start, target, case, visibility)
    if not result.success:
        path_json.write_text(json_text(payload))
        print(f"\nno path: {result.reason}")
        print(f"wrote {path_json}")
        return 1

    print(f"\npath: {counted(result.n_trajectories, 'trajectory', 'trajectories')} (paper: 3), waypoints:")
    for n, q in zip(result.nodes, result.waypoints, strict=True):
        print(f"  {_name(n):>6} {_fmt_q(q)}")
    print("  edge          visibility (Eq. (1) tests, certified clearance >=)  "
          "collision (tests, queries, when)")
    trajectory = []
    for i, (vis, col) in enumerate(zip(result.edge_visibility, result.edge_collision, strict=True)):
        print(f"  {i:>2}: {i}->{i + 1}    visible={vis.visible} ({vis.evaluations}, "
              f"{vis.clearance_lower_bound:.4f} m)    collision_free={col.collision_free} "
              f"({col.evaluations}, {col.distance_queries}, {col.when})")
        payload["edges"].append({
            "visible": bool(vis.visible), "visibility_evaluations": int(vis.evaluations),
            "visibility_clearance_lower_bound_m": float(vis.clearance_lower_bound),
            "collision_free": bool(col.collision_free), "collision_evaluations": col.evaluations,
            "distance_queries": col.distance_queries, "collision_certified_at": col.when,
        })
        trajectory.append(visibility.image_trajectory(
            result.waypoints[i], result.waypoints[i + 1], target, n=200))
    end_px = trajectory[-1][-1]
    print(f"  target at the goal: image ({end_px[0]:+.2f}, {end_px[1]:+.2f}) px "
          "(the image centre is (0, 0))")
    timing = ", ".join(f"{k} {v:.3f} s" for k, v in result.timings.items())
    print(f"timings: {timing}")
    path_json.write_text(json_text(payload))
    _figure(np.concatenate(trajectory), [tr[0] for tr in trajectory] + [end_px], camera, result,
            png)
    print(f"wrote {png} and {path_json} ({time.perf_counter() - t_all:.1f} s in all)")
    return 0


def _figure(points: np.ndarray, waypoints_px, camera, result, path: Path) -> None:
    """Fig. 9: the target's image trajectory along the path, waypoints marked."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from dvc_pin.plots import plot_image_trajectory

    fig = Figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(1, 1, 1)
    plot_image_trajectory(
        points, camera, ax,
        title=(f"Target in the image: {counted(result.n_trajectories, 'trajectory', 'trajectories')}, "
               + counted(result.dijkstra_calls, "A* call" if result.replan == "lazy" else "Dijkstra call")),
    )
    wp = np.asarray(waypoints_px)
    ax.plot(wp[:, 0], wp[:, 1], "o", color="black", ms=4, label="waypoints", zorder=5)
    ax.plot(wp[-1, 0], wp[-1, 1], "*", color="tab:red", ms=12, label="goal (tool on target)",
            zorder=6)
    # The path ends at the goal, so the star stands for the trajectory's "end" marker too.
    handles, labels = ax.get_legend_handles_labels()
    keep = [i for i, label in enumerate(labels) if label != "end"]
    ax.legend([handles[i] for i in keep], [labels[i] for i in keep], loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _meshcat(args: argparse.Namespace, scene, camera, roadmap, result, q_start, target, case=None,
             sight=None) -> None:
    """``--view`` / ``--html``: the cell, the roadmap's tool positions and the path, animated.

    With the line-of-sight case, the straight move the frustum-only check certifies, then
    the occlusion-aware plan back: the sight line red where it is blocked, the occluder marked.
    """
    from dvc_pin.cli._present import present
    from dvc_pin.viz import Viewer

    viewer = Viewer(scene.robot, scene, camera)
    try:
        viewer.show(q_start)
        viewer.show_target(target)
        viewer.show_frustum()
        viewer.show_roadmap(roadmap, visible=args.show_roadmap)
        paths = case["paths"] if case else {}
        if "aware" in paths:  # the straight move there, the aware plan back
            path = np.vstack([paths["plain"], paths["aware"][::-1][1:]])
            viewer.show(path[0])
            viewer.animate_path(path, sight=sight)
            viewer.show_path_trace(path)
        elif result.success:
            viewer.animate_path(result.waypoints, visibility=result.edge_visibility)
            viewer.show_path_trace(result.waypoints)
        viewer.frame_all()
        present(viewer, view=args.view, html=args.html)
    finally:
        viewer.close()

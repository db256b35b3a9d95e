"""``dvc-pin check-collision SCENE Q_A Q_B``: certify one straight joint-space motion.

Each configuration is a named configuration of the scene (``start``), a JSON list
(``[0, 0.3, 0, 0, 1.2, 0]``) or a comma list (``0,0.3,0,0,1.2,0``), in radians (metres
for prismatic joints). Prints the verdict (certified collision-free or not, and why),
the Eq. (1) tests and distance queries spent, and, when not free, where: the segment
parameter, the configuration and the pair of geometries. Exit code 0 when free, 1 when
not, 2 on bad input.
"""

from __future__ import annotations

import argparse

import numpy as np

from dvc_pin.cli._output import json_text, parse_numbers


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``check-collision`` subcommand."""
    parser = subparsers.add_parser(
        "check-collision",
        help="certify that a straight joint-space motion touches nothing in a scene",
        description=__doc__.split("\n\n")[1],
    )
    parser.add_argument("scene", help="scene name (e.g. bin_picking) or YAML file")
    parser.add_argument("q_a", help="start: a named configuration, a JSON list or a comma list")
    parser.add_argument("q_b", help="end: a named configuration, a JSON list or a comma list")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--self-collision", dest="self_collision", action="store_true", default=True,
                       help="also check robot self pairs (the default; SRDF pairs and adjacent "
                            "links skipped)")
    group.add_argument("--no-self-collision", dest="self_collision", action="store_false",
                       help="check the robot against the obstacles only")
    parser.add_argument("--padding", type=float, default=0.0, help="clearance to keep [m]")
    parser.add_argument(
        "--bound",
        choices=("tight", "exact", "independent"),
        default="tight",
        help="travel bound (default tight)",
    )
    parser.add_argument("--tolerance", type=float, default=1e-6, help="grazing tolerance [m]")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(func=run)


def parse_configuration(text: str, configurations: dict, nq: int, name: str) -> np.ndarray:
    """A named configuration, a JSON list or a comma list, as an ``(nq,)`` array."""
    text = text.strip()
    if text in configurations:
        return np.asarray(configurations[text], dtype=float)
    return parse_numbers(text, nq, name, ", ".join(configurations) or "none")


def _json_number(value: float) -> float | None:
    """``value``, or None (JSON ``null``) when it is NaN or infinite: JSON has neither."""
    return float(value) if np.isfinite(value) else None


def run(args: argparse.Namespace) -> int:
    """Load the scene, check the motion, print the verdict."""
    from dvc_pin.collision import CollisionChecker
    from dvc_pin.scene import load_scene

    scene = load_scene(args.scene)
    robot = scene.robot
    q_a = parse_configuration(args.q_a, scene.configurations, robot.nq, "q_a")
    q_b = parse_configuration(args.q_b, scene.configurations, robot.nq, "q_b")
    checker = CollisionChecker(
        robot,
        scene,
        self_collision=args.self_collision,
        padding=args.padding,
        bound=args.bound,
        tolerance=args.tolerance,
    )
    result = checker.check(q_a, q_b)
    w = result.witness
    if args.json:
        out = {
            "scene": scene.name,
            "collision_free": result.collision_free,
            "reason": result.reason,
            "evaluations": result.evaluations,
            "distance_queries": result.distance_queries,
            "samples": result.certificate.samples,
            "clearance_lower_bound_m": _json_number(result.clearance_lower_bound),
            "min_sampled_clearance_m": _json_number(result.min_sampled_clearance),
            "witness": None
            if w is None
            else {"s": w.s, "q": w.q.tolist(), "pair": list(w.pair),
                  "clearance_m": _json_number(w.clearance)},
        }
        print(json_text(out))
    else:
        verdict = "certified collision-free" if result.collision_free else f"NOT free: {result.reason}"
        print(f"{scene.name}: {robot.name}, {checker.n_channels} pairs checked")
        print(f"verdict: {verdict}")
        print(
            f"Eq. (1) tests: {result.evaluations}, distance queries: {result.distance_queries}, "
            f"configurations: {result.certificate.samples}"
        )
        if result.collision_free:
            print(f"certified clearance along the motion >= {result.clearance_lower_bound:.6f} m "
                  f"(smallest at a sample: {result.min_sampled_clearance:.6f} m)")
        elif w is not None:
            np.set_printoptions(precision=5, suppress=True)
            print(f"where: s = {w.s:.6f}, pair {w.pair[0]} / {w.pair[1]}, clearance {w.clearance:.6f} m")
            print(f"  q = {w.q}")
    return 0 if result.collision_free else 1

"""``dvc-pin robots [NAME]``: list the loadable robots, or describe one."""

from __future__ import annotations

import argparse

import numpy as np

from dvc_pin.kinematics import known_robots, load_robot


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``robots`` subcommand."""
    parser = subparsers.add_parser(
        "robots", help="list the robots that can be loaded, or describe one"
    )
    parser.add_argument("name", nargs="?", help="a robot name or URDF path to describe")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """List or describe robots."""
    if not args.name:
        print("Robots dvc_pin can load (or pass the path of a URDF file):")
        for name in known_robots():
            try:
                robot = load_robot(name)
                print(f"  {name:<8} {robot.nq} joints, {robot.collision_model.ngeoms} collision geometries")
            except Exception as exc:  # noqa: BLE001 - show why one cannot load, list the rest
                print(f"  {name:<8} (cannot load: {exc})")
        return 0
    robot = load_robot(args.name)
    print(f"{robot.name}: {robot.nq} joints, from {robot.urdf_path}")
    print(f"{'joint':<22}{'type':<11}{'lower':>10}{'upper':>10}{'velocity':>10}")
    for i, joint in enumerate(robot.joint_names):
        kind = "revolute" if robot.revolute[i] else "prismatic"
        print(
            f"{joint:<22}{kind:<11}{robot.lower[i]:>10.4f}{robot.upper[i]:>10.4f}"
            f"{robot.velocity_limit[i]:>10.4f}"
        )
    print("units: rad and rad/s (revolute), m and m/s (prismatic)")
    print("frames:", ", ".join(robot.frame_names))
    last = robot.frame_names[-1]
    frame = "tool0" if "tool0" in robot.frame_names else last
    pose = robot.fk(np.zeros(robot.nq).clip(robot.lower, robot.upper), frame)
    np.set_printoptions(precision=4, suppress=True)
    print(f"{frame} at q = 0 (clipped to the limits), in the base frame:")
    print(f"  position [m]: {pose.translation}")
    print(f"  rotation (columns are the frame's x, y, z):\n{pose.rotation}")
    return 0

"""Helpers shared by the collision tests: points on geometries, random segments."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin


def fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    return np.c_[np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]


def surface_points(geometry, placement: pin.SE3) -> np.ndarray:
    """Points on the real geometry (box vertices, cylinder rims, capsule caps, hull vertices)."""
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide)
        local = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * h
    elif isinstance(geometry, coal.Cylinder):
        t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.c_[geometry.radius * np.cos(t), geometry.radius * np.sin(t)]
        h = geometry.halfLength
        local = np.r_[np.c_[ring, np.full(24, -h)], np.c_[ring, np.full(24, h)]]
    elif isinstance(geometry, coal.Capsule):
        cap = geometry.radius * fibonacci_sphere(40)
        local = np.r_[cap + [0, 0, geometry.halfLength], cap - [0, 0, geometry.halfLength]]
    elif isinstance(geometry, coal.Sphere):
        local = geometry.radius * fibonacci_sphere(40)
    elif isinstance(geometry, coal.ConvexBase):
        local = np.array(geometry.points())
    elif isinstance(geometry, coal.BVHModelBase):
        # a point's travel is convex in the point, so the hull's vertices (mesh vertices)
        # are the ones that travel farthest
        if geometry.convex is None:
            geometry.buildConvexHull(True, "Qt")
        local = np.array(geometry.convex.points())
    else:
        raise TypeError(type(geometry))
    return local @ placement.rotation.T + placement.translation


def random_segments(robot, rng, n):
    """Half over the whole joint range, half short ones."""
    out = []
    for i in range(n):
        q_a = robot.random_configuration(rng)
        if i % 2:
            q_b = robot.random_configuration(rng)
        else:
            q_b = np.clip(q_a + rng.normal(0, 0.25, robot.nq), robot.lower, robot.upper)
        out.append((q_a, q_b))
    return out


def relative_travel(trajectory, points, joint, ref):
    """Longest polyline path of ``points`` (fixed in ``joint``'s frame) seen from joint ``ref``.

    ``trajectory`` is a list of per-sample joint placements (``data.oMi`` copies).
    """
    rel = [points @ M.rotation.T + M.translation for M in (p[ref].actInv(p[joint]) for p in trajectory)]
    return np.linalg.norm(np.diff(np.array(rel), axis=0), axis=2).sum(0).max()


def configurations_in_volume(scene, checker, rng, n, spread):
    """``n`` collision-free configurations around the scene's ``approach`` configuration,
    each within ``spread`` [rad] per joint and with the tool in the sampling volume."""
    robot = scene.robot
    centre = scene.configurations["approach"]
    found = []
    while len(found) < n:
        q = np.clip(centre + rng.uniform(-1, 1, robot.nq) * spread, robot.lower, robot.upper)
        if scene.sampling_volume.contains(robot.fk(q, scene.tool_frame).translation) and checker.is_valid(q):
            found.append(q)
    return np.array(found)


def dyadic_piece(rng, depth_below, depth=None):
    """A random piece ``[k/2^depth, (k+1)/2^depth]`` of a segment, as the bisection makes them.

    ``depth`` is drawn in ``[0, depth_below)`` unless given. Returns ``(s0, s1)``.
    """
    if depth is None:
        depth = int(rng.integers(0, depth_below))
    k = int(rng.integers(0, 2**depth))
    return k / 2**depth, (k + 1) / 2**depth

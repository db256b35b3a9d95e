"""Steering in the seeing set: a joint-space interpolation projected so the target stays in view.

Between two configurations that see the target, the straight joint segment often loses
it (the camera swings away in the middle) and the roadmap may hold no seeing vertex
near one of them (an IK branch it does not cover, e.g. the arm reaching over its head).
:func:`steer` makes the waypoints of a path that keeps the target in view instead:

1. the straight segment sampled at ``s_i = i / m`` (``m`` = its length over ``step``);
2. where the target should be in the image at ``s_i``: normalised image coordinates
   ``x(s) = (1 − s) x_a + s x_b`` (those of the ends, so the path starts and ends where
   they are), pulled towards the image centre in the middle, ``x(s) · (1 − β 4 s (1 − s))``
   with ``β =`` :data:`CENTRE_PULL`, away from the borders the checker keeps a tolerance from;
3. each sample moved to the nearest configuration that puts the target there
   (:func:`project`: damped least squares on the ray's direction, two equations and the
   arm's six or more joints, so the minimum-norm correction moves the joints least, the
   wrist mostly), within the joint limits.

Nothing here is a verdict. The waypoints are candidates: a caller keeps those that see
the target (:func:`~dvc_pin.planning.search.seeing_mask`) and are collision-free, and
joins consecutive ones by edges the checkers certify like any other (a projection that
jumps, at a joint limit or where the nearest solution changes sheet, gives an edge the
checkers refuse, or none: :func:`steer` cuts the chain where two waypoints are further
apart than :data:`MAX_GAP` steps).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["CENTRE_PULL", "MAX_GAP", "project", "steer", "steer_many"]

CENTRE_PULL = 0.5  # β: the middle of a steered path has the target this much closer to the centre
MAX_GAP = 3.0  # a chain is cut where consecutive waypoints are further apart than this many steps
_ITERATIONS = 30
_MAX_STEP = 0.3  # [rad] norm of one damped least-squares step
_TOLERANCE = 1e-3  # unit-ray error a projection must reach to count as converged


def _skew_columns(d: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``d × J[:, :, k]`` for each column ``k`` (``d (N, 3)``, ``J (N, 3, m)``)."""
    x, y, z = (d[:, i, None] for i in range(3))  # numpy's cross, written out (no axis moves)
    return np.stack([y * J[:, 2] - z * J[:, 1], z * J[:, 0] - x * J[:, 2], x * J[:, 1] - y * J[:, 0]], axis=1)


def project(checker: Any, q0: np.ndarray, rays: np.ndarray,
            target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move each row of ``q0`` least so that the target lies along ``rays[i]`` in the camera frame.

    The target in the camera frame is ``p = Rᵀ (t − c)``, its direction ``u = p / |p|``;
    with the frame's world-aligned Jacobian ``(J_v, J_ω)``, ``dp = −Rᵀ (J_v − [t − c]× J_ω) dq``
    (from ``dRᵀ = −Rᵀ [ω]×``) and ``du = (I − u uᵀ) dp / |p|``. Each step is
    ``Δq = J_uᵀ (J_u J_uᵀ + λ I)⁻¹ e`` with ``e = r − u`` and ``λ = 10⁻⁶ + |e|²``, its norm capped
    at ``_MAX_STEP`` [rad], projected on the joint box; rows stop once ``|e| < 10⁻⁴``.

    Args:
        checker: a visibility checker with a ``chain`` (batched FK and Jacobians).
        q0: ``(N, nq)`` starting configurations.
        rays: ``(N, 3)`` unit directions in the camera frame.
        target: the point, world frame [m].

    Returns:
        ``(q (N, nq), converged (N,) bool)``.
    """
    chain = checker.chain
    robot = checker.robot
    idx = chain.q_index
    lower, upper = robot.lower[idx], robot.upper[idx]
    q = np.array(q0, dtype=float).reshape(-1, robot.nq)
    rays = np.asarray(rays, float).reshape(-1, 3)
    target = np.asarray(target, float)
    error = np.full(len(q), np.inf)
    active = np.arange(len(q))
    for _ in range(_ITERATIONS + 1):
        if len(active) == 0:
            break
        R, c, J = chain.poses_and_jacobians(q[active])
        d = target - c
        p = np.einsum("nji,nj->ni", R, d)
        norm = np.maximum(np.linalg.norm(p, axis=1), 1e-12)
        u = p / norm[:, None]
        e = rays[active] - u
        error[active] = np.linalg.norm(e, axis=1)
        keep = error[active] >= 1e-4
        active, R, d, J, u, e, norm = (x[keep] for x in (active, R, d, J, u, e, norm))
        if len(active) == 0:
            break
        dp = -np.einsum("nji,njk->nik", R, J[:, :3] - _skew_columns(d, J[:, 3:]))
        Ju = (np.eye(3) - u[:, :, None] * u[:, None, :]) @ dp / norm[:, None, None]
        lam = 1e-6 + np.einsum("ni,ni->n", e, e)
        A = Ju @ np.transpose(Ju, (0, 2, 1)) + lam[:, None, None] * np.eye(3)
        dq = np.einsum("nij,ni->nj", Ju, np.linalg.solve(A, e[:, :, None])[:, :, 0])
        step = np.linalg.norm(dq, axis=1)
        dq *= np.minimum(1.0, _MAX_STEP / np.maximum(step, 1e-300))[:, None]
        q[np.ix_(active, idx)] = np.clip(q[np.ix_(active, idx)] + dq, lower, upper)
    return q, error < _TOLERANCE


def steer(checker: Any, q_a: np.ndarray, q_b: np.ndarray, target: np.ndarray,
          step: float) -> list[np.ndarray]:
    """Waypoints from ``q_a`` to ``q_b`` keeping ``target`` in view, as chains (see the module).

    Args:
        checker: the visibility checker (``chain``, ``robot``, ``target_in_camera_batch``).
        q_a: the first end; it should see the target (in front of the camera).
        q_b: the other end, likewise.
        target: the point, world frame [m].
        step: joint-space spacing of the samples [rad].

    Returns:
        The chains: ``(k, nq)`` arrays of consecutive waypoints, the ends included (the
        first chain starts with ``q_a``, the last ends with ``q_b``; one chain when no
        cut was needed). Projections that did not converge are left out.
    """
    return steer_many(checker, [(q_a, q_b)], target, step)[0]


def steer_many(checker: Any, pairs: list[tuple[np.ndarray, np.ndarray]], target: np.ndarray,
               step: float) -> list[list[np.ndarray]]:
    """:func:`steer` for each pair ``(q_a, q_b)``, the samples of all pairs projected in one batch.

    A row's projection does not depend on the other rows of :func:`project` (each row
    iterates on its own and stops on its own), so this is :func:`steer` pair by pair at
    the cost of one batched projection instead of one per pair.
    """
    target = np.asarray(target, float)
    starts: list[np.ndarray] = []
    all_rays: list[np.ndarray] = []
    ends: list[tuple[np.ndarray, np.ndarray] | None] = []
    for q_a, q_b in pairs:
        q_a, q_b = np.asarray(q_a, float), np.asarray(q_b, float)
        m = max(2, int(np.ceil(np.linalg.norm(q_b - q_a) / float(step))))
        s = np.linspace(0.0, 1.0, m + 1)
        p = checker.target_in_camera_batch(np.array([q_a, q_b]), target)
        if np.any(p[:, 2] <= 0.0):
            ends.append(None)
            continue
        xy = p[:, :2] / p[:, 2:]
        pull = 1.0 - CENTRE_PULL * 4.0 * s * (1.0 - s)
        xy_s = ((1.0 - s)[:, None] * xy[0] + s[:, None] * xy[1]) * pull[:, None]
        rays = np.hstack([xy_s, np.ones((len(s), 1))])
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        starts.append(q_a + s[1:-1, None] * (q_b - q_a))
        all_rays.append(rays[1:-1])
        ends.append((q_a, q_b))
    out: list[list[np.ndarray]] = []
    if not starts:
        return [[] for _ in pairs]
    q, ok = project(checker, np.vstack(starts), np.vstack(all_rays), target)
    at, j = 0, 0  # the next row of the batch, the next pair's block of rows
    for pair in ends:
        if pair is None:
            out.append([])
            continue
        q_a, q_b = pair
        k = len(starts[j])
        rows, fine = q[at:at + k], ok[at:at + k]
        at, j = at + k, j + 1
        qs = np.vstack([q_a, rows[fine], q_b])
        gaps = np.linalg.norm(np.diff(qs, axis=0), axis=1)
        cuts = np.flatnonzero(gaps > MAX_GAP * float(step)) + 1
        out.append([chain for chain in np.split(qs, cuts) if len(chain)])
    return out

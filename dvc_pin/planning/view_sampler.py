"""``sampler="view"``: vertices whose camera looks into the scene's region of interest.

The paper names sampling "in areas with high visibility" as its future work; this is it.
A vertex is made in four steps (:func:`sample_views`):

1. a point ``P`` uniform in the region of interest (:func:`region_of_interest`: the inside
   of the scene's bin, else its sampling volume, or a box the caller gives);
2. where ``P`` should appear in the image: a pixel uniform in the image shrunk to
   :data:`IMAGE_FRACTION` of its size about the principal point, i.e. a ray ``r̂`` of the
   camera frame at an off-axis angle anywhere up to the field of view, not only the
   optical axis;
3. the camera's pose: a viewing direction ``u`` (camera → ``P``) within :data:`MAX_TILT` of
   straight down (the region is open upwards), a distance ``ρ`` uniform in the camera's
   useful depth range (``near``/``far`` of the camera when set, else :data:`DEPTH_RANGE`),
   the rotation ``R_0`` taking ``r̂`` to ``u`` (Rodrigues, the shortest rotation) followed
   by a roll ``φ ~ U(0, 2π)`` about ``u``; so ``R = Rot(u, φ) R_0``, ``c = P − ρ u``, and
   ``P = c + ρ R r̂`` lands on the chosen pixel;
4. IK for the camera frame (:func:`~dvc_pin.kinematics.ik.solve_ik_batch`, batched) to that pose, within
   the joint limits, started with probability :data:`RANDOM_INIT` from a uniform random
   configuration (new IK branches) and otherwise from an earlier view's solution (which
   converges three times as often as a random start on the bin cell: the arm is already
   above the region, camera down); a pose IK cannot reach gives no vertex. The roadmap
   then keeps the candidates that are collision-free.

Mixed with the joint sampler: :func:`sample_view_mix` (the registered ``"view"``) makes
``n · VIEW_FRACTION`` view draws, then draws uniform joint samples
(:func:`~dvc_pin.planning.samplers.sample_joints`) until as many joint candidates as view
candidates are in hand, ``(1 − VIEW_FRACTION) / VIEW_FRACTION`` per view (at most
:data:`MAX_JOINT_DRAWS` per draw asked), and returns them in a seeded random order: of
the candidates, :data:`VIEW_FRACTION` are views. Views put
vertices where the target is seen; uniform joint samples keep the roadmap connected
between those regions (a roadmap of views only is a set of islands, one per IK branch
and viewpoint). Every draw comes from the rng, so a roadmap depends on its seed only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.scene.loader import Scene

__all__ = ["DEPTH_RANGE", "IMAGE_FRACTION", "MAX_JOINT_DRAWS", "MAX_TILT", "RANDOM_INIT", "VIEW_FRACTION",
           "region_of_interest", "sample_view_mix", "sample_views", "view_pose", "view_poses"]

VIEW_FRACTION = 0.5  # of the candidates made by views, the rest uniform in joints
MAX_JOINT_DRAWS = 100  # joint draws per draw asked, at most, to match the views
DEPTH_RANGE = (0.5, 1.5)  # [m] camera-to-point distances when the camera has no near/far
IMAGE_FRACTION = 0.8  # the pixel is drawn in the image shrunk to this fraction of its size
MAX_TILT = np.deg2rad(50.0)  # [rad] largest angle of the viewing direction from straight down
RANDOM_INIT = 0.1  # IK starts from a random configuration this often, else from an earlier view's
IK_TOLERANCES = (1e-4, 1e-3)  # [m], [rad]: a view need not be exact, its vertex is what it is
IK_ITERATIONS = 40
FIRST_ROUND = 32  # view draws solved in the first round of batched IK


def region_of_interest(scene: Scene | None) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of the box the view sampler draws points in, world frame [m].

    The inside of the scene's bin (its ``*/wall_x±``, ``*/wall_y±`` and ``*/floor`` parts,
    axis-aligned boxes): between the walls' inner faces, from the floor's top to the
    walls' top. Without a bin, the scene's sampling volume.

    Raises:
        BadParameterError: neither a bin nor a sampling volume.
    """
    from dvc_pin.errors import BadParameterError

    if scene is not None:
        boxes: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for ob in scene.obstacles:
            part = ob.name.rsplit("/", 1)[-1]
            if ob.kind == "box" and part in ("wall_x-", "wall_x+", "wall_y-", "wall_y+", "floor"):
                half = np.abs(ob.placement.rotation) @ (np.asarray(ob.size["size"], float) / 2)
                centre = ob.placement.translation
                boxes[part] = (centre - half, centre + half)
        if len(boxes) >= 4 and all(k in boxes for k in ("wall_x-", "wall_x+", "wall_y-", "wall_y+")):
            lower = np.array([boxes["wall_x-"][1][0], boxes["wall_y-"][1][1],
                              boxes["floor"][1][2] if "floor" in boxes else boxes["wall_x-"][0][2]])
            upper = np.array([boxes["wall_x+"][0][0], boxes["wall_y+"][0][1], boxes["wall_x-"][1][2]])
            if np.all(lower < upper):
                return lower, upper
        if scene.sampling_volume is not None:
            return scene.sampling_volume.lower, scene.sampling_volume.upper
    raise BadParameterError("the 'view' sampler needs a scene with a bin or a sampling_volume")


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking unit ``a`` to unit ``b`` (Rodrigues)."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return pin.AngleAxis(np.pi, perp / np.linalg.norm(perp)).toRotationMatrix()
    return pin.AngleAxis(float(np.arctan2(s, c)), axis / s).toRotationMatrix()


def view_pose(camera: PinholeCamera, point: np.ndarray, rng: np.random.Generator,
              depth_range: tuple[float, float]) -> pin.SE3:
    """A camera pose ``T_world_camera`` from which ``point`` lands at a random pixel (steps 2–3)."""
    R, c = view_poses(camera, np.asarray(point, float)[None], rng, depth_range)
    return pin.SE3(R[0], c[0])


def _skew(v: np.ndarray) -> np.ndarray:
    """``(N, 3, 3)`` cross-product matrices of the rows of ``v``."""
    K = np.zeros((len(v), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return K


def view_poses(camera: PinholeCamera, points: np.ndarray, rng: np.random.Generator,
               depth_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Steps 2–3 for each row of ``points``: camera rotations ``(N, 3, 3)`` and origins ``(N, 3)``.

    Vectorised: ``R_0 = I + K + K² / (1 + r̂·u)`` with ``K = [r̂ × u]×`` (Rodrigues for the
    shortest rotation taking ``r̂`` to ``u``; :func:`_rotation_between` where ``r̂·u ≈ −1``),
    the roll ``I + sin φ [u]× + (1 − cos φ) [u]×²``.
    """
    points = np.asarray(points, float).reshape(-1, 3)
    n = len(points)
    x0, x1 = camera.x_range
    y0, y1 = camera.y_range
    ox, oy = camera.principal_point
    fx, fy = camera.focal_px
    f = IMAGE_FRACTION
    px = f * rng.uniform(x0 - ox, x1 - ox, size=n)
    py = f * rng.uniform(y0 - oy, y1 - oy, size=n)
    ray = np.stack([-px / fx, -py / fy, np.ones(n)], axis=1)  # PinholeCamera.ray
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    tilt = np.arccos(rng.uniform(np.cos(MAX_TILT), 1.0, size=n))  # uniform on the spherical cap
    azimuth = rng.uniform(0.0, 2 * np.pi, size=n)
    u = np.stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)], axis=1)
    phi = rng.uniform(0.0, 2 * np.pi, size=n)
    rho = rng.uniform(*depth_range, size=n)
    c = np.einsum("ni,ni->n", ray, u)
    K = _skew(np.cross(ray, u))
    opposite = c < -1.0 + 1e-9
    R0 = np.eye(3) + K + (K @ K) / np.where(opposite, 1.0, 1.0 + c)[:, None, None]
    for i in np.flatnonzero(opposite):
        R0[i] = _rotation_between(ray[i], u[i])
    U = _skew(u)
    roll = np.eye(3) + np.sin(phi)[:, None, None] * U + (1.0 - np.cos(phi))[:, None, None] * (U @ U)
    return roll @ R0, points - rho[:, None] * u


def sample_views(
    robot: Robot, scene: Scene | None, rng: np.random.Generator, n: int, *,
    camera: PinholeCamera | None = None, frame: str | None = None,
    region: tuple[Any, Any] | None = None, inits: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` view draws: the configurations IK found and the point each one looks at.

    The draws are made and solved in rounds of :data:`FIRST_ROUND`, then twice as many
    each round (batched IK, :func:`~dvc_pin.kinematics.ik.solve_ik_batch`), so that a
    round's starts can be earlier rounds' solutions (step 4); the order of the draws and
    of the answers depends on ``rng`` only.

    Args:
        robot: the robot.
        scene: the scene (its bin or sampling volume, its camera frame).
        rng: the only source of randomness.
        n: view draws to make.
        camera: the camera (default the paper's); its ``near``/``far`` set the depth range.
        frame: the camera frame (default the scene's ``camera_frame``).
        region: ``(lower, upper)`` of the points (default :func:`region_of_interest`).
        inits: ``(m, nq)`` IK starts to draw from (default: random configurations and
            earlier views' solutions, see step 4); e.g. configurations of one IK branch.

    Returns:
        ``(qs (m, nq), points (m, 3))`` with ``m <= n`` (a pose IK cannot reach is dropped).
    """
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.kinematics.ik import solve_ik_batch

    camera = camera or PinholeCamera.paper()
    frame = frame or (scene.camera_frame if scene is not None else "tool0")
    lower, upper = (np.asarray(r, float) for r in (region or region_of_interest(scene)))
    depth = (camera.near or DEPTH_RANGE[0], camera.far or DEPTH_RANGE[1])
    robot.frame_id(frame)  # UnknownFrameError before any work
    qs = np.empty((0, robot.nq))
    points = np.empty((0, 3))
    done, size = 0, FIRST_ROUND
    while done < int(n):
        m = min(size, int(n) - done)
        point = rng.uniform(lower, upper, size=(m, 3))
        R, c = view_poses(camera, point, rng, depth)
        if inits is not None:
            q_init = np.asarray(inits, float)[rng.integers(len(inits), size=m)]
        else:
            q_init = rng.uniform(robot.lower, robot.upper, size=(m, robot.nq))
            if len(qs):
                earlier = rng.uniform(size=m) >= RANDOM_INIT
                q_init[earlier] = qs[rng.integers(len(qs), size=int(earlier.sum()))]
        q, ok = solve_ik_batch(robot, frame, R, c, q_init, position_tolerance=IK_TOLERANCES[0],
                               rotation_tolerance=IK_TOLERANCES[1], max_iterations=IK_ITERATIONS)
        qs, points = np.vstack([qs, q[ok]]), np.vstack([points, point[ok]])
        done, size = done + m, 2 * size
    return qs, points


def sample_view_mix(
    robot: Robot, scene: Scene | None, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, int]:
    """The ``"view"`` sampler: :data:`VIEW_FRACTION` of the draws by views, the rest uniform in joints."""
    from dvc_pin.planning.samplers import sample_joints

    n_view = max(1, int(round(VIEW_FRACTION * n)))
    views, _ = sample_views(robot, scene, rng, n_view)
    wanted = int(np.ceil(len(views) * (1.0 - VIEW_FRACTION) / VIEW_FRACTION))
    joints: list[np.ndarray] = []
    drawn = n_view
    while sum(len(j) for j in joints) < wanted and drawn < MAX_JOINT_DRAWS * n:
        batch, k = sample_joints(robot, scene, rng, max(64, n))
        joints.append(batch)
        drawn += k
    joint = np.concatenate(joints)[:wanted] if joints else np.empty((0, robot.nq))
    candidates = np.concatenate([views, joint])
    return candidates[rng.permutation(len(candidates))], drawn

"""Where a roadmap's vertices come from: samplers behind one call signature.

Every sampler is a :class:`~dvc_pin.planning.protocols.Sampler`,
``(robot, scene, rng, n) -> (candidates (m, nq), drawn)``: the two built in here, by
name, and any callable a caller passes to :meth:`~dvc_pin.planning.Roadmap.build`. The
built-in ones read the tool frame from the scene (:func:`tool_frame_of`).

- :func:`sample_joints` (``"joints"``, the default): uniform in the joint box, kept when
  the tool frame lands in the scene's sampling volume.
- :func:`sample_poses` (``"poses"``): tool positions uniform in the volume with random
  orientations, solved by IK.
- :func:`sample_views` (``"view"``): camera poses looking into the scene's region of
  interest, solved by IK, mixed with joint samples (:mod:`dvc_pin.planning.view_sampler`).

Why joints. The default sampler (``sampler="joints"``) draws configurations uniformly in
the joint box and keeps those whose tool frame lands in the scene's sampling volume and
that are collision-free. It is chosen over sampling tool poses and solving IK
(``sampler="poses"``, also available) because (i) a PRM's edges are straight lines *in
joint space* and its neighbour graph is built there, so uniform density in joint space
is what keeps nearest-neighbour edges short and certifiable; (ii) it reaches every IK
branch (elbow up/down, wrist flips) in proportion to its joint-space volume, while IK
from random starts is biased towards the branches its basins favour; (iii) it needs no
orientation distribution, which for poses would have to be invented; (iv) it is cheap:
a rejected sample costs one forward-kinematics call (microseconds), against an IK solve.
It covers the volume wherever the arm can reach it; the pose sampler is kept for volumes
where joint sampling's acceptance rate is too low.

:func:`draw_vertices` draws batches until enough candidates are within the joint limits
and collision-free.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dvc_pin.errors import BadParameterError, IKError
from dvc_pin.planning.arguments import sampled_candidates
from dvc_pin.planning.protocols import CollisionChecking, Sampler

if TYPE_CHECKING:
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.scene.loader import Scene

__all__ = ["SAMPLERS", "draw_vertices", "resolve_sampler", "sample_joints", "sample_poses", "sample_views",
           "tool_frame_of"]

_DEFAULT_TOOL_FRAME = "tool0"


def tool_frame_of(scene: Scene | None) -> str:
    """The frame the samplers place in the sampling volume: the scene's tool frame, or ``tool0``."""
    frame = scene.tool_frame if scene is not None else None
    return frame or _DEFAULT_TOOL_FRAME


def _tool_position(robot: Robot, frame_id: int, q: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    pin.forwardKinematics(robot.model, robot.data, q)
    return np.array(pin.updateFramePlacement(robot.model, robot.data, frame_id).translation)


def sample_joints(
    robot: Robot, scene: Scene | None, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, int]:
    """Uniform joint samples whose tool lies in the sampling volume: (candidates, drawn).

    Without a scene or a sampling volume every draw is a candidate (the whole joint box).
    """
    from dvc_pin.kinematics.chain import camera_chain

    frame = tool_frame_of(scene)
    robot.frame_id(frame)  # UnknownFrameError
    q = rng.uniform(robot.lower, robot.upper, size=(n, robot.nq))
    volume = scene.sampling_volume if scene is not None else None
    if volume is None:
        return q, n  # no volume: the whole joint box
    try:
        _, tool = camera_chain(robot, frame).poses(q)  # batched FK
    except BadParameterError:  # a frame fixed to the base: one place for every draw
        tool = np.broadcast_to(_tool_position(robot, robot.frame_id(frame), q[0]), (n, 3))
    keep = np.all((tool >= volume.lower) & (tool <= volume.upper), axis=1)
    return q[keep], n


def sample_poses(
    robot: Robot, scene: Scene | None, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, int]:
    """Tool positions uniform in the volume, random orientations, solved by IK.

    A draw whose IK fails gives no candidate (it counts as outside the volume).

    Raises:
        BadParameterError: the scene has no sampling volume.
    """
    import pinocchio as pin

    from dvc_pin.kinematics.ik import solve_ik

    volume = scene.sampling_volume if scene is not None else None
    if volume is None:
        raise BadParameterError("the 'poses' sampler needs a scene with a sampling_volume")
    tool_frame = tool_frame_of(scene)
    positions = volume.sample(rng, n)
    found = []
    for p in positions:
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        rotation = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
        try:
            result = solve_ik(
                robot, tool_frame, pin.SE3(rotation, np.asarray(p, float)),
                robot.random_configuration(rng), restarts=3, seed=int(rng.integers(2**31)),
            )
        except IKError:
            continue
        found.append(result.q)
    return (np.array(found) if found else np.empty((0, robot.nq))), n


def sample_views(
    robot: Robot, scene: Scene | None, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, int]:
    """``"view"``: cameras looking into the region of interest, mixed with joint samples.

    See :mod:`dvc_pin.planning.view_sampler` (the mixing ratio is its ``VIEW_FRACTION``).
    """
    from dvc_pin.planning.view_sampler import sample_view_mix

    return sample_view_mix(robot, scene, rng, n)


SAMPLERS: dict[str, Sampler] = {"joints": sample_joints, "poses": sample_poses, "view": sample_views}


def resolve_sampler(sampler: str | Sampler) -> tuple[str, Sampler]:
    """The sampler's name (stored in the roadmap's params) and the callable.

    Raises:
        BadParameterError: an unknown name, or neither a name nor a callable.
    """
    if isinstance(sampler, str):
        if sampler not in SAMPLERS:
            raise BadParameterError(
                f"unknown sampler {sampler!r}: use one of {', '.join(SAMPLERS)} or a callable"
            )
        return sampler, SAMPLERS[sampler]
    if callable(sampler):
        # a functools.partial or a callable object has no __qualname__: its repr names it
        return getattr(sampler, "__qualname__", repr(sampler)), sampler
    raise BadParameterError(f"sampler must be a name or a callable, not {sampler!r}")


def draw_vertices(
    robot: Robot,
    scene: Scene | None,
    collision_checker: CollisionChecking,
    sample: Sampler,
    rng: np.random.Generator,
    n_vertices: int,
    *,
    max_samples: int,
    name: str,
) -> tuple[np.ndarray, dict[str, int]]:
    """Draw batches until ``n_vertices`` candidates are within the limits and collision-free.

    Args:
        robot: the robot.
        scene: the scene handed to the sampler.
        collision_checker: decides which candidates are valid (``is_valid``).
        sample: the sampler.
        rng: the only source of randomness.
        n_vertices: vertices to keep.
        max_samples: give up once this many candidates were drawn.
        name: the sampler's name, for the error message.

    Returns:
        The ``(n_vertices, nq)`` vertices and the counts ``drawn``, ``outside`` (missed
        the volume, failed IK or outside the joint limits) and ``in_collision``.

    Raises:
        BadParameterError: ``max_samples`` draws did not give enough vertices.
    """
    vertices: list[np.ndarray] = []
    drawn = outside = in_collision = 0
    batch = max(64, n_vertices)
    lower, upper = robot.lower, robot.upper
    while len(vertices) < n_vertices:
        if drawn >= max_samples:
            raise BadParameterError(
                f"the {name!r} sampler found only {len(vertices)} valid vertices of "
                f"{n_vertices} in {drawn} draws: is the sampling volume reachable and free?"
            )
        answer: Any = sample(robot, scene, rng, batch)
        if not (isinstance(answer, tuple) and len(answer) == 2):
            raise BadParameterError(
                f"the {name!r} sampler must return (candidates, drawn), got {type(answer).__name__}"
            )
        candidates, n_drawn = sampled_candidates(answer[0], answer[1], robot.nq, name)
        drawn += n_drawn
        outside += n_drawn - len(candidates)
        for q in candidates:
            if len(vertices) == n_vertices:
                break
            if np.any(q < lower) or np.any(q > upper):
                outside += 1
            elif collision_checker.is_valid(q):
                vertices.append(q)
            else:
                in_collision += 1
    counts = {"drawn": drawn, "outside": outside, "in_collision": in_collision}
    return np.array(vertices), counts

r"""Certified line of sight: the sight segment as a moving body (Eq. (1) on its distances).

**The sight segment.** Let ``c(s)`` be the camera centre along ``q(s) = q_a + s Δq``,
``P`` a target point fixed in the world, ``r = |c − P|`` and ``u = (c − P)/r``. The
last ``e`` metres next to the target are not checked (``e = sight_clearance + ρ``, with
ρ the target ball's radius, 0 for a point: the object the target sits on must not count
as an occluder), so the sight segment is

    S(s) = { P + t u(s) : t ∈ [e, r(s)] },

and the check asks that the capsule ``S(s) ⊕ B(R)`` (``R = ρ + sight_radius``) misses
every obstacle and every robot link that is not excluded. (For a ball target, every
sight line from ``c`` to a point ``x`` of the ball, ``c + λ (x − c)``, is within
``λ |x − P| <= ρ`` of the axis point ``c + λ (P − c)``; so the capsule around the
centre's cut segment holds every such line except the part whose axis point lies
within ``e`` of ``P``.)

**Pairing and travel.** Pair the points of ``S(s)`` and ``S(s')`` by the fraction
``λ ∈ [0, 1]`` of the way from ``P + e u`` to ``c``:

    X(λ, s) = (1 − λ) (P + e u(s)) + λ c(s),   ∂X/∂s = (1 − λ) e u̇ + λ ċ.

With ``u̇ = (ċ − (ċ·u) u)/r`` we have ``|u̇| <= |ċ|/r``, so while ``r >= e``,
``e |u̇| <= |ċ|`` and

    |∂X/∂s| <= (1 − λ) |ċ| + λ |ċ| = |ċ|:

every paired point travels at most as far as the camera centre, ``L_c``. (Writing
``X = P + t u`` with ``t = e + λ (r − e)`` shows the same: ``ṫ u ⊥ t u̇``, ``|ṫ| <=
λ |ṙ| <= |ċ_∥|`` and ``t |u̇| <= |ċ_⊥|``.) ``L_c`` is the arc-length bound of the camera
centre in the world, :class:`~dvc_pin.travel.body.MotionBounds` with the centre as a
one-point support set (segment radii from the joint placements at both ends of the
piece, the smaller of those and the configuration-independent radii).

**The condition r >= e** must hold on the whole piece. ``r`` changes no faster than
``c`` moves, so on a piece ``[a, b]`` ``r(s) >= (r_a + r_b − L_c)/2``; it is ``> e``
when ``(r_a − e) + (r_b − e) > L_c``. The channel's clearance is therefore
``min(d, r − e)`` with ``d`` the capsule's distance to the occluder: if it passes
Eq. (1) with ``ℓ >= L_c`` both the distance and the condition pass. A camera within
``e`` of the target is reported as not certified (never as visible).

**Eq. (1) for a sight channel.** For a static obstacle ``O``, the distance between
``S(s) ⊕ B(R)`` and ``O`` at the minimiser ``(λ*, y*)`` at ``s*`` gives
``d(a) <= d(s*) + ∫_a^{s*} |∂X(λ*, s)| ds`` and the same towards ``b``, so
``d(a) + d(b) <= 2 d(s*) + ℓ`` with ``ℓ = L_c``: the segment stays clear on ``[a, b]``
if ``d(a) + d(b) > ℓ`` (and ``d(s) >= (d(a) + d(b) − ℓ)/2``, the engine's clearance
lower bound). For a robot link ``B(s)`` the nearest point of the link moves too, by at
most the link's own travel bound ``L_B`` in the world (Schwarzer et al.,
:mod:`dvc_pin.travel.body`), so ``ℓ = L_c + L_B``.

**Distances** are coal's, between a capsule (radius ``R``, ``R = 0`` a segment) placed
per evaluation and the occluder, made lower bounds exactly as the collision check's
(:mod:`dvc_pin.collision.distances`: ``d − GJK_GAP / max(d, √GJK_GAP)`` for GJK pairs,
``d − ROUNDING`` for closed-form ones). Robot meshes are replaced by their convex
hulls, which enclose them (an unoccluded sight past the hull is unoccluded past the
mesh).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from dvc_pin._checks import as_bool, as_number
from dvc_pin.collision.distances import CLOSED_FORM, GJK_GAP, ROUNDING, SQRT_GJK_GAP, shape_kind
from dvc_pin.errors import BadParameterError, UnknownFrameError
from dvc_pin.kinematics.robot import Robot
from dvc_pin.travel.body import MotionBounds, SupportPoints, support_points

__all__ = [
    "SightModel", "SightSample", "check_sight_options", "default_excluded_links", "scene_exclusions",
    "sight_model",
]


def _link_of(model: pin.Model, geometry: pin.GeometryObject) -> str:
    return str(model.frames[int(geometry.parentFrame)].name)


def default_excluded_links(robot: Robot, frame: str) -> tuple[str, ...]:
    """The camera's own body: the links of every geometry on the camera frame's joint.

    Pinocchio merges links joined by fixed joints into one body moved by one joint; the
    camera is mounted on that body, so its geometry touches the sight line's start.
    """
    model = robot.model
    joint = int(model.frames[robot.frame_id(frame)].parentJoint)
    links = [_link_of(model, g) for g in robot.collision_model.geometryObjects
             if int(g.parentJoint) == joint]
    return tuple(dict.fromkeys(links))


def _distance_request() -> coal.DistanceRequest:
    """A request as :func:`~dvc_pin.collision.distances.configure_requests` sets them."""
    request = coal.DistanceRequest()
    request.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
    request.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
    request.gjk_tolerance = GJK_GAP
    request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        request.enable_cached_gjk_guess = False
    return request


def _rotation_to(u: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``u``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


class SightSample:
    """What one configuration gives the sight channels: the camera centre, radii ``D``.

    Attributes:
        centre: the camera centre in the world [m].
        radii: ``D`` of the link geometries and the camera point (:class:`MotionBounds`).
        transforms: the link geometries' coal placements at this configuration.
    """

    __slots__ = ("centre", "radii", "transforms")

    def __init__(self, centre: np.ndarray, radii: np.ndarray, transforms: list):
        self.centre = centre
        self.radii = radii
        self.transforms = transforms


class SightModel:
    """The occluders of a checker's line of sight and their travel bounds (read only).

    Args:
        robot: the robot; its collision geometry is the robot's occluders (meshes as
            convex hulls).
        frame: the camera frame.
        obstacles: the scene's obstacles (each an occluder).
        sight_clearance: the last stretch next to each target that is not checked [m].
        sight_radius: the sight segment's radius (a capsule; 0 is a ray) [m].
        excluded_links: names of robot links (or geometries) that are not occluders;
            None: :func:`default_excluded_links`.

    Raises:
        UnknownFrameError: an excluded name that is neither a link with geometry nor a
            geometry of the robot (the message lists those).
        BadParameterError: a robot geometry the travel bound cannot enclose.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str,
        obstacles: Sequence[Any],
        sight_clearance: float,
        sight_radius: float,
        excluded_links: Sequence[str] | None,
    ):
        model = robot.model
        self.model = model
        self.frame_id = robot.frame_id(frame)
        self.sight_clearance = float(sight_clearance)
        self.sight_radius = float(sight_radius)
        geometries = list(robot.collision_model.geometryObjects)
        links = [_link_of(model, g) for g in geometries]
        if excluded_links is None:
            excluded = set(default_excluded_links(robot, frame))
        else:
            if isinstance(excluded_links, str):
                excluded_links = (excluded_links,)
            known = set(links) | {g.name for g in geometries}
            excluded = set()
            for name in excluded_links:
                if not isinstance(name, str) or name not in known:
                    raise UnknownFrameError(str(name), sorted(set(links)) + [g.name for g in geometries])
                excluded.add(name)
        keep = [i for i, g in enumerate(geometries) if links[i] not in excluded and g.name not in excluded]
        self.excluded_links = tuple(sorted({links[i] for i in range(len(geometries)) if i not in keep}))
        gm = pin.GeometryModel()
        for i in keep:
            g = geometries[i].copy()
            if isinstance(g.geometry, coal.BVHModelBase):
                g.geometry.buildConvexHull(True, "Qt")
                g.geometry = g.geometry.convex
            gm.addGeometryObject(g)
        self.geometry_model = gm
        self.link_names = tuple(g.name for g in gm.geometryObjects)
        self.n_links = len(self.link_names)
        self.obstacle_names = tuple(o.name for o in obstacles)
        self.obstacle_geometries = [o.geometry for o in obstacles]
        self.obstacle_transforms = [
            coal.Transform3s(np.asarray(o.placement.rotation), np.asarray(o.placement.translation))
            for o in obstacles
        ]
        self.n_obstacles = len(obstacles)
        self.names = self.obstacle_names + self.link_names
        self.n_occluders = self.n_obstacles + self.n_links
        kinds = [shape_kind(g) for g in self.obstacle_geometries]
        kinds += [shape_kind(g.geometry) for g in gm.geometryObjects]
        closed = np.array([frozenset(("Capsule", k)) in CLOSED_FORM for k in kinds], dtype=bool)
        self._gaps = np.where(closed, 0.0, GJK_GAP).tolist()
        self._margins = np.where(closed, ROUNDING, 0.0).tolist()
        supports = []
        for g in gm.geometryObjects:
            points, radius = support_points(g.geometry, g.placement)
            supports.append(SupportPoints(int(g.parentJoint), points, radius))
        camera = model.frames[self.frame_id]
        supports.append(SupportPoints(int(camera.parentJoint),
                                      np.asarray(camera.placement.translation, dtype=float).reshape(1, 3),
                                      0.0))
        # directions: each link geometry in the world, then the camera centre in the world
        self.bounds = MotionBounds(model, supports, [(g, 0) for g in range(len(supports))])
        self._link_dirs = np.arange(self.n_links)
        self._camera_dir = np.array([self.n_links])
        self.request = _distance_request()

    def new_geometry_data(self) -> pin.GeometryData:
        """Scratch ``GeometryData`` for the calling thread."""
        return pin.GeometryData(self.geometry_model)

    # ------------------------------------------------------------- samples
    def sample(self, q: np.ndarray, data: pin.Data, geometry_data: pin.GeometryData) -> SightSample:
        """FK at ``q``: the camera centre, the radii ``D``, the link placements."""
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, geometry_data, q)
        centre = np.array(pin.updateFramePlacement(self.model, data, self.frame_id).translation)
        D = self.bounds.radii(data)
        transforms = [coal.Transform3s(M.rotation, M.translation) for M in geometry_data.oMg]
        return SightSample(centre, D, transforms)

    def distances(
        self, sample: SightSample, point: np.ndarray, radius: float, occluders: Sequence[int]
    ) -> list[float]:
        """Clearances ``min(d, r − e)`` of the sight capsule of ``point`` to ``occluders`` [m].

        ``e = sight_clearance + radius``, the capsule's radius ``radius + sight_radius``;
        ``d`` is coal's distance made a lower bound (see the module). When ``r <= e``
        every clearance is ``r − e <= 0`` (not certified).
        """
        cut = self.sight_clearance + radius
        rel = sample.centre - point
        r = float(np.linalg.norm(rel))
        room = r - cut
        if room <= 0.0:
            return [room] * len(occluders)
        u = rel / r
        capsule = coal.Capsule(radius + self.sight_radius, room)
        middle = point + (cut + 0.5 * room) * u
        tf = coal.Transform3s(_rotation_to(u), middle)
        request, result = self.request, coal.DistanceResult()
        n_obstacles = self.n_obstacles
        out = []
        floor = SQRT_GJK_GAP
        for j in occluders:
            result.clear()
            if j < n_obstacles:
                coal.distance(capsule, tf, self.obstacle_geometries[j], self.obstacle_transforms[j],
                              request, result)
            else:
                link = j - n_obstacles
                coal.distance(capsule, tf, self.geometry_model.geometryObjects[link].geometry,
                              sample.transforms[link], request, result)
            d = float(result.min_distance)
            d -= self._gaps[j] / (d if d > floor else floor) + self._margins[j]
            out.append(min(d, room))
        return out

    def range_limited(self, sample: SightSample, point: np.ndarray, radius: float, clearance: float) -> bool:
        """Whether a clearance at ``sample`` is the camera's distance beyond the cut (``r − e``)."""
        r = float(np.linalg.norm(sample.centre - point))
        return r - (self.sight_clearance + radius) <= clearance + 1e-12

    # -------------------------------------------------------------- bounds
    def travel(self, sample_a: SightSample, sample_b: SightSample, dq: np.ndarray) -> tuple[float, Any]:
        """``(L_c, L_B)``: the camera centre's and each link's travel bound in the world [m].

        From the radii at both ends of the piece (exact there) and the joint steps
        ``|Δq|`` of the piece (:meth:`MotionBounds.segment`).
        """
        steps = self.bounds.joint_steps(dq)
        dirs = np.arange(self.n_links + 1)
        ell = self.bounds.segment(sample_a.radii, sample_b.radii, steps, dirs)
        return float(ell[self.n_links]), ell[: self.n_links]


def check_sight_options(
    scene: Any, occlusion: Any, sight_clearance: Any, sight_radius: Any, excluded_links: Any
) -> tuple[Any, bool, float, float, Any]:
    """The checker's line-of-sight options, validated: ``(scene, occlusion, clearance, radius, excluded)``.

    Raises:
        BadParameterError: ``scene`` not a :class:`~dvc_pin.scene.Scene` (or None),
            ``occlusion`` not a bool or True without a scene, ``sight_clearance`` or
            ``sight_radius`` negative, not finite or more than 10 m.
    """
    from dvc_pin.scene.model import Scene

    if scene is not None and not isinstance(scene, Scene):
        raise BadParameterError(f"scene must be a dvc_pin Scene or None, not {type(scene).__name__}")
    occlusion = as_bool(occlusion, "occlusion")
    if occlusion and scene is None:
        raise BadParameterError("occlusion=True needs a scene (scene=...) with the occluders")
    clearance = as_number(sight_clearance, "sight_clearance", nonnegative=True, unit="m")
    radius = as_number(sight_radius, "sight_radius", nonnegative=True, unit="m")
    if clearance > 10.0 or radius > 10.0:
        raise BadParameterError(
            f"sight_clearance ({clearance:g} m) and sight_radius ({radius:g} m) must be at most 10 m"
        )
    if excluded_links is not None and not isinstance(excluded_links, str):
        excluded_links = tuple(excluded_links)
    return scene, occlusion, clearance, radius, excluded_links


def sight_model(checker: Any) -> SightModel | None:
    """A visibility checker's occluders and their travel data (None without occlusion).

    Built from the checker's robot, frame, scene and sight options; coal shapes, so it is
    rebuilt after unpickling rather than pickled.
    """
    if not checker.occlusion or checker.scene is None:
        return None
    excluded = checker.sight_excluded_links
    if excluded is None:
        excluded = scene_exclusions(checker.robot, checker.frame, checker.scene)
    return SightModel(checker.robot, checker.frame, checker.scene.obstacles, checker.sight_clearance,
                      checker.sight_radius, excluded)


def scene_exclusions(robot: Robot, frame: str, scene: Any) -> tuple[str, ...]:
    """The default non-occluders in a scene: the camera's own body and the links it may touch.

    The camera's body (:func:`default_excluded_links`: every geometry on the camera
    frame's joint, a scene's camera housing and tool included) and the links the
    camera's geometry may touch (``camera: touch_links:`` of the scene, in
    ``scene.allowed_contacts``): a link the housing may overlap encloses the camera
    centre, so it would hide everything (the IRB6600's ``link_4``, whose hull encloses
    the flange).
    """
    contacts = getattr(scene, "allowed_contacts", ())
    touch = sorted(next(iter(pair - {frame})) for pair in contacts if frame in pair)
    return tuple(dict.fromkeys((*default_excluded_links(robot, frame), *touch)))

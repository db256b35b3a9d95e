"""Dynamic visibility checking (paper §III): does a 3D target stay in the camera's view?

The target ``P`` is fixed in the robot's base frame; the camera rides on a frame of the
robot. Along the linear joint motion ``q(s) = q_a + s (q_b - q_a)`` the target's
position in the camera frame ``p(s)`` traces a curve; the target stays in view iff the
curve never leaves the frustum. :class:`VisibilityChecker` is a *provider* for the one
bisection engine :func:`dvc_pin.certifier.certify` with a single channel:

- clearance ``d(q) = min_k (n̂_k · p - c_k)``, the distance from ``p`` to the frustum's
  boundary (:class:`~dvc_pin.camera.Frustum`; ``<= 0`` outside);
- bound ``ℓ(q_a, q_b)`` on the arc length of ``p`` (:mod:`dvc_pin.travel.target`).

So the certificate's ``evaluations`` is the paper's count of Eq. (1) tests and its
``samples`` the number of kinematics calls (one Pinocchio FK, or FK + frame Jacobian
for the tight bound, per sample).

The guarantee: ``visible=True`` only if Eq. (1) held on every piece of a partition of
the segment, hence no configuration on it puts the target outside. Near the border a
sample with clearance ``<= tolerance`` counts as leaving (``reason`` says it grazes)
and an evaluation cap ends the check as inconclusive, never as visible.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dvc_pin._checks import as_array, as_bool, as_count, as_number
from dvc_pin.camera import PinholeCamera
from dvc_pin.certifier import Outcome, certify
from dvc_pin.certifier.reasons import IN_VIEW, visibility_reason
from dvc_pin.errors import BadParameterError, ConfigurationError
from dvc_pin.kinematics.chain import camera_chain
from dvc_pin.kinematics.robot import Robot
from dvc_pin.targets import MAX_TARGET_DISTANCE, TargetSet, as_target, check_point
from dvc_pin.travel.target import BOUNDS
from dvc_pin.visibility.identity import check_fingerprint, checker_fingerprint
from dvc_pin.visibility.occlusion import check_sight_options, sight_model
from dvc_pin.visibility.provider import FrustumProvider
from dvc_pin.visibility.results import PathVisibilityResult, VisibilityResult
from dvc_pin.visibility.view_check import run_view_check
from dvc_pin.visibility.view_provider import ViewProvider

if TYPE_CHECKING:
    from dvc_pin.scene.model import Scene

__all__ = ["DEFAULT_SIGHT_CLEARANCE", "MAX_TARGET_DISTANCE", "VisibilityChecker"]

_ONE = np.zeros(1, dtype=np.intp)
DEFAULT_SIGHT_CLEARANCE = 0.01  # [m] the sight segment stops this far from the target


class VisibilityChecker:
    """Certifies that a base-fixed target stays in a robot-mounted camera's view.

    Args:
        robot: the :class:`~dvc_pin.kinematics.Robot`.
        camera: the :class:`~dvc_pin.camera.PinholeCamera` (its frame's +z is the
            optical axis).
        frame: the robot frame the camera sits at (``"tool0"``; the paper: the camera
            frame coincides with the end-effector's). Mount a camera elsewhere with
            ``robot.add_frame`` first.
        bound: ``"tight"`` (default) or ``"paper"`` (Eq. (4) with compounded radii);
            see :mod:`dvc_pin.travel.target`.
        tolerance: a sample closer than this to the frustum's boundary counts as
            leaving [m], > 0; it is what makes a grazing check end.
        max_evaluations: cap on Eq. (1) tests per segment; reaching it returns not
            visible (inconclusive).
        derivative_test: off by default. When on, a piece Eq. (1) cannot close is also
            tried with a second-order test on each face's clearance
            (:func:`~dvc_pin.travel.target.clearance_stays_positive`) before it is split
            (counted in ``derivative_tests``; ``evaluations`` counts Eq. (1) tests only).
        scene: the :class:`~dvc_pin.scene.Scene` whose obstacles may hide the target
            (needed with ``occlusion=True``; unused otherwise).
        occlusion: also certify that the sight segment (camera centre to target) stays
            clear of every obstacle and non-excluded link, along the motion and at its
            ends (:mod:`dvc_pin.visibility.occlusion`); off: the paper's check.
        sight_clearance: the last stretch of the sight segment next to the target (or
            next to a ball target's surface) that is not checked, so that the object the
            target sits on is no occluder [m], ``>= 0``; default 0.01 m.
        sight_excluded_links: robot links (or geometry names) that are not occluders;
            default: the camera frame's joint's geometries. Links are convex hulls
            (sound): one that encloses the camera hides everything (IRB6600: ``link_4``).
        sight_radius: the radius of the sight capsule [m], ``>= 0`` (0: a ray).

    Raises:
        UnknownFrameError: ``frame`` is not a frame of the robot, or an excluded link
            is not a link (or geometry) of the robot.
        BadParameterError: a bad ``bound``, ``tolerance``, ``max_evaluations``,
            ``sight_clearance`` or ``sight_radius``; ``occlusion=True`` without a scene.
    """

    def __init__(
        self,
        robot: Robot,
        camera: PinholeCamera,
        frame: str = "tool0",
        bound: str = "tight",
        tolerance: float = 1e-6,
        max_evaluations: int = 100_000,
        derivative_test: bool = False,
        *,
        scene: Scene | None = None,
        occlusion: bool = False,
        sight_clearance: float = DEFAULT_SIGHT_CLEARANCE,
        sight_excluded_links: Sequence[str] | None = None,
        sight_radius: float = 0.0,
    ):
        if not isinstance(robot, Robot):
            raise BadParameterError(f"robot must be a dvc_pin Robot, not {type(robot).__name__}")
        if not isinstance(camera, PinholeCamera):
            raise BadParameterError(
                f"camera must be a PinholeCamera, not {type(camera).__name__}"
            )
        if not isinstance(bound, str) or bound not in BOUNDS:
            raise BadParameterError(f"bound must be one of {', '.join(BOUNDS)}, got {bound!r}")
        tolerance = as_number(tolerance, "tolerance", positive=True, unit="m")
        max_evaluations = as_count(max_evaluations, "max_evaluations", minimum=1)
        derivative_test = as_bool(derivative_test, "derivative_test")
        self.robot = robot
        self.camera = camera
        self.frame = frame
        self.chain = camera_chain(robot, frame)  # raises UnknownFrameError
        self.bound = bound
        self.tolerance = float(tolerance)
        self.max_evaluations = int(max_evaluations)
        self.derivative_test = bool(derivative_test)
        (self.scene, self.occlusion, self.sight_clearance, self.sight_radius,
         self.sight_excluded_links) = check_sight_options(
            scene, occlusion, sight_clearance, sight_radius, sight_excluded_links)
        self.sight = sight_model(self)
        self._local = threading.local()

    # ------------------------------------------------------------ threads, pickling
    def _data(self) -> pin.Data:
        """A Pinocchio ``Data`` of the calling thread (made once per thread).

        A ``Data`` is scratch memory every kinematics call writes into; one per thread
        is what makes the checker safe to share between threads. Everything else it
        holds is read-only after construction.
        """
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = self.robot.model.createData()
        return data

    def fingerprint(self) -> str:
        """sha256 (hex) of everything the verdicts depend on (:func:`checker_fingerprint`)."""
        return checker_fingerprint(self)

    def _sight_data(self) -> tuple[pin.Data, pin.GeometryData] | None:
        """This thread's scratch ``Data`` and ``GeometryData`` of the sight model."""
        if self.sight is None:
            return None
        pair = getattr(self._local, "sight", None)
        if pair is None:
            pair = self._local.sight = (self.robot.model.createData(), self.sight.new_geometry_data())
        return pair

    def __getstate__(self):
        state = self.__dict__.copy()
        del state["_local"]
        state["_fingerprint"] = self.fingerprint()
        state["sight"] = None
        return state

    def __setstate__(self, state):
        state = dict(state)
        shipped = state.pop("_fingerprint", None)
        self.__dict__.update(state)
        self.sight = sight_model(self)
        self._local = threading.local()
        if shipped is not None:
            check_fingerprint(self, shipped)

    def __repr__(self) -> str:
        return (
            f"VisibilityChecker({self.robot.name!r}, frame={self.frame!r}, bound={self.bound!r}, "
            f"tolerance={self.tolerance:g}" + (", occlusion=True" if self.occlusion else "") + ")"
        )

    # ---------------------------------------------------------- validation
    _check_target = staticmethod(check_point)

    def _target(self, target) -> TargetSet | np.ndarray:
        """A plain point (the frustum-only path, as the paper's) or a :class:`TargetSet`."""
        ts = as_target(target)
        if ts.kind == "point" and not self.occlusion:
            return ts.points[0]
        return ts

    # ------------------------------------------------------- single poses
    def target_in_camera(self, q, target) -> np.ndarray:
        """The target's coordinates in the camera frame at ``q`` [m]."""
        q = self.robot.check_q(q)
        P = self._check_target(target)
        data = self._data()
        pin.forwardKinematics(self.robot.model, data, q)
        pose = pin.updateFramePlacement(self.robot.model, data, self.chain.frame_id)
        return (P - pose.translation) @ pose.rotation

    def clearance(self, q, target) -> float:
        """``d``: distance from the target to the frustum's boundary at ``q`` (<= 0 outside) [m]."""
        return float(self.camera.frustum.clearance(self.target_in_camera(q, target)))

    def is_visible(self, q, target) -> bool:
        """True when the target is strictly inside the frustum at ``q`` (and, with occlusion, unhidden)."""
        P = self._target(target)
        if not isinstance(P, TargetSet):
            return self.clearance(q, P) > 0.0
        provider = self.provider(P)
        d, _ = provider.evaluate(self.robot.check_q(q), np.arange(provider.n_channels), 0.0)
        return bool(np.min(d) > 0.0)

    def image_point(self, q, target) -> np.ndarray:
        """``(x_i, y_i)`` [px] of the target at ``q`` (NaN when behind the camera)."""
        return self.camera.project(self.target_in_camera(q, target))

    # ---------------------------------------------------------- batches
    def target_in_camera_batch(self, qs, target) -> np.ndarray:
        """``(N, 3)`` the target in the camera frame at each row of ``qs`` ``(N, nq)``.

        Batched FK on the point (:meth:`~dvc_pin.kinematics.CameraChain.point_in_frame`,
        the inverse product of exponentials applied to the target, vectorised over the
        rows); it agrees with Pinocchio's FK to rounding and is what dense sampling uses.
        """
        qs = as_array(qs, "qs", shape=(None, self.robot.nq), error=ConfigurationError,
                      what="configurations")
        return self.chain.point_in_frame(qs, self._check_target(target))

    def image_trajectory(self, q_a, q_b, target, n: int = 200) -> np.ndarray:
        """``(n, 2)`` image points [px] at ``n`` evenly spaced ``s`` in [0, 1] (NaN behind)."""
        q_a = self.robot.check_q(q_a, name="q_a")
        q_b = self.robot.check_q(q_b, name="q_b")
        n = as_count(n, "n", minimum=2, maximum=10**7)
        s = np.linspace(0.0, 1.0, n)
        qs = q_a + s[:, None] * (q_b - q_a)
        return self.camera.project(self.target_in_camera_batch(qs, target))

    # ------------------------------------------------------------ checks
    def provider(self, target) -> FrustumProvider | ViewProvider:
        """A new provider for one check of ``target`` (for :func:`~dvc_pin.certifier.certify`).

        It carries its own per-check state and the calling thread's Pinocchio ``Data``;
        :meth:`check` makes one per call. Useful to inspect the bound on a piece. A plain
        point without occlusion gets the paper's one-channel
        :class:`~dvc_pin.visibility.provider.FrustumProvider`; a ball, a point set or
        occlusion a :class:`~dvc_pin.visibility.view_provider.ViewProvider` (channel 0
        is the first point's frustum channel in both).
        """
        P = self._target(target)
        if isinstance(P, TargetSet):
            return ViewProvider(self, P, self._data(), self.sight, self._sight_data())
        return FrustumProvider(self, P, self._data())

    def motion_bound(self, q_a, q_b, target) -> float:
        """The bound ℓ(q_a, q_b) this checker uses for a whole segment [m].

        An upper bound on the target's arc length in the camera frame along the
        segment (see :mod:`dvc_pin.travel.target`).
        """
        q_a = self.robot.check_q(q_a, within_limits=True, name="q_a")
        q_b = self.robot.check_q(q_b, within_limits=True, name="q_b")
        provider = self.provider(target)
        provider.set_direction(q_b - q_a)
        _, pa = provider.evaluate(q_a, _ONE, 0.0)
        _, pb = provider.evaluate(q_b, _ONE, 1.0)
        return float(provider.bound(q_a, pa, q_b, pb, _ONE)[0])

    def check(self, q_start, q_end, target, *, record: bool = False) -> VisibilityResult:
        """Certify that ``target`` stays in view along ``q_start → q_end`` (Eq. (1), bisection).

        Args:
            q_start: the segment's start, within the joint limits.
            q_end: its end.
            target: in the robot's base frame [m]: a point ``(3,)``, a
                :class:`~dvc_pin.targets.Sphere` (the whole ball in view) or a ``(k, 3)``
                array of points (all in view); see :mod:`dvc_pin.targets`.
            record: keep the bisection tree in ``result.certificate.tree``.

        With ``occlusion=True`` the line of sight to every point is certified too; a
        hidden target's ``reason`` says ``"occluded by <name>"`` and ``occluder`` names
        it (also at an endpoint).

        Raises:
            ConfigurationError: a configuration of the wrong shape, not finite, or
                outside the joint limits.
            BadTargetError: a target that is none of those (wrong shape, NaN, a
                negative radius).
        """
        q_a = self.robot.check_q(q_start, within_limits=True, name="q_start")
        q_b = self.robot.check_q(q_end, within_limits=True, name="q_end")
        return self._check(q_a, q_b, self._target(target), as_bool(record, "record"))

    def _check(self, q_a, q_b, P, record) -> VisibilityResult:
        if isinstance(P, TargetSet):
            return run_view_check(self, q_a, q_b, P, record)
        provider = self.provider(P)
        provider.set_direction(q_b - q_a)
        cert = certify(
            provider,
            q_a,
            q_b,
            tolerance=self.tolerance,
            max_evaluations=self.max_evaluations,
            record=record,
            second_test=self.derivative_test,
        )
        face = None
        reason = visibility_reason(cert.outcome)
        if cert.witness is not None:
            p = self.target_in_camera(cert.witness.q, P)
            frustum = self.camera.frustum
            face = frustum.names[int(np.argmin(frustum.face_distances(p)))]
            if cert.outcome is Outcome.ENDPOINT:
                where = "start" if cert.witness.s == 0.0 else "end"
                if p[2] <= 0.0:
                    reason = f"outside at an endpoint ({where}: behind the camera)"
                elif cert.witness.clearance > 0.0:
                    reason = f"outside at an endpoint ({where}: within tolerance of {face})"
                else:
                    reason = f"outside at an endpoint ({where}: beyond {face})"
        return VisibilityResult.from_certificate(cert, provider.calls, face, reason)

    def check_path(self, waypoints, target, *, record: bool = False) -> PathVisibilityResult:
        """Check a piecewise-linear path segment by segment, stopping at the first failure.

        Args:
            waypoints: ``(M, nq)`` configurations, ``M >= 2``, within the limits.
            target: the target in the base frame [m] (as :meth:`check` takes it).
            record: keep each segment's bisection tree.
        """
        wp = as_array(waypoints, "waypoints", shape=(None, self.robot.nq), error=ConfigurationError,
                      what="configurations")
        if wp.shape[0] < 2:
            raise ConfigurationError(
                f"waypoints must have shape (M, {self.robot.nq}) with M >= 2, got {wp.shape}"
            )
        qs = [self.robot.check_q(q, within_limits=True, name=f"waypoints[{i}]")
              for i, q in enumerate(wp)]
        P = self._target(target)
        record = as_bool(record, "record")
        results = []
        for i in range(len(qs) - 1):
            result = self._check(qs[i], qs[i + 1], P, record)
            results.append(result)
            if not result.visible:
                break
        failed = None if results[-1].visible else len(results) - 1
        return PathVisibilityResult(
            visible=failed is None,
            failed_segment=failed,
            segments=tuple(results),
            evaluations=sum(r.evaluations for r in results),
            kinematics_calls=sum(r.kinematics_calls for r in results),
            min_sampled_clearance=min(r.min_sampled_clearance for r in results),
            reason=results[-1].reason if failed is not None else IN_VIEW,
        )

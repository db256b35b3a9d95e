"""Robots: loading a URDF into Pinocchio, checking configurations, kinematics.

A :class:`Robot` wraps a Pinocchio ``Model`` with its collision and visual
``GeometryModel`` objects. Every configuration handed to it is checked (shape, finite,
and, where the call needs it, within the joint limits) so that a mistake is
reported as a :class:`~dvc_pin.errors.ConfigurationError` naming the joint, not as
a C++ exception or a silently wrong pose.

Conventions: metres and radians; poses are ``pinocchio.SE3`` giving the frame in
the robot's base (Pinocchio's world) frame, ``T_base_frame``.
"""

from __future__ import annotations

import copy
import hashlib
import threading
from dataclasses import dataclass
from math import isfinite
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import BadParameterError, BadUrdfError, ConfigurationError, UnknownFrameError
from dvc_pin.kinematics.axes import PRISMATIC, REVOLUTE, is_revolute, world_axes
from dvc_pin.shapes import (
    check_placement,
    geometry_model_from_spec,
    geometry_model_spec,
    geometry_objects_digest,
    placement_digest,
)

__all__ = ["JointAxes", "Robot"]



@dataclass(frozen=True)
class JointAxes:
    """The axes of a robot's actuated joints at one configuration, in the base frame.

    Attributes:
        names: joint names, in the order of the configuration vector.
        points: ``(n, 3)`` a point on each axis [m] (the joint frame's origin).
        directions: ``(n, 3)`` unit direction of each axis (the positive sense of q).
        revolute: ``(n,)`` True for a revolute joint, False for a prismatic one.
    """

    names: tuple[str, ...]
    points: np.ndarray
    directions: np.ndarray
    revolute: np.ndarray

    def __len__(self) -> int:
        return len(self.names)


class Robot:
    """A robot arm: Pinocchio model, collision and visual geometry, joint limits.

    Build one with :func:`load_robot`. Attributes:

    - ``name``: the robot's name; ``urdf_path``: the file it came from;
      ``srdf_path``: the SRDF listing pairs to ignore for self-collision, or None.
    - ``model``, ``data``: Pinocchio's ``Model`` and a ``Data`` for it.
    - ``collision_model``, ``visual_model``: Pinocchio ``GeometryModel`` objects.
    - ``nq``: number of joints; ``lower``, ``upper``: position limits [rad or m];
      ``velocity_limit``: [rad/s or m/s]; ``joint_names``.
    """

    def __init__(
        self,
        name: str,
        model: pin.Model,
        collision_model: pin.GeometryModel,
        visual_model: pin.GeometryModel,
        *,
        urdf_path: Path | None = None,
        srdf_path: Path | None = None,
        package_dirs: tuple[str, ...] = (),
    ):
        self.name = name
        self.model = model
        self.collision_model = collision_model
        self.visual_model = visual_model
        self.urdf_path = urdf_path
        self.srdf_path = srdf_path
        self.package_dirs = package_dirs
        self._check_joints()
        self._local = threading.local()
        self._model_version = 0
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self._revolute = np.array([is_revolute(model.joints[j]) for j in range(1, model.njoints)])

    # ------------------------------------------------------------------ model
    def _check_joints(self) -> None:
        model = self.model
        for j in range(1, model.njoints):
            kind = model.joints[j].shortname()
            name = model.names[j]
            if kind not in REVOLUTE | PRISMATIC:
                raise BadUrdfError(
                    f"{self.name}: joint {name!r} is a {kind}; dvc_pin supports bounded "
                    "revolute and prismatic joints only"
                )
        lower, upper = model.lowerPositionLimit, model.upperPositionLimit
        for i, name in enumerate(model.names[1:]):
            if not (np.isfinite(lower[i]) and np.isfinite(upper[i]) and lower[i] <= upper[i]):
                raise BadUrdfError(
                    f"{self.name}: joint {name!r} has no usable position limits "
                    f"(lower={lower[i]}, upper={upper[i]}); give it <limit lower= upper=>"
                )

    @property
    def data(self) -> pin.Data:
        """A Pinocchio ``Data`` for :attr:`model`, one per thread.

        ``Data`` is the scratch memory every kinematics call writes into; a thread of its
        own each makes :meth:`fk`, :meth:`joint_axes` and :func:`~dvc_pin.kinematics.solve_ik`
        safe to call from several threads at once. It is rebuilt after the model changes
        (:meth:`add_frame`, or assigning ``robot.data`` after editing ``robot.model``).
        """
        local = self._local
        if getattr(local, "version", -1) != self._model_version:
            local.data = self.model.createData()
            local.version = self._model_version
        return local.data

    @data.setter
    def data(self, value: pin.Data) -> None:
        # Assigning a Data (as code that edits the model does) means "the model changed":
        # every thread makes a new one for the edited model on its next use.
        self._model_version += 1

    @property
    def nq(self) -> int:
        """Number of configuration variables (one per actuated joint)."""
        return int(self.model.nq)

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits [rad or m], a copy."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits [rad or m], a copy."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint velocity limits [rad/s or m/s], a copy."""
        return np.array(self.model.velocityLimit, dtype=float)

    @property
    def revolute(self) -> np.ndarray:
        """``(nq,)`` True where the joint is revolute, False where prismatic."""
        return self._revolute.copy()

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model (links, joints, added frames)."""
        return [f.name for f in self.model.frames]

    def frame_id(self, frame: str) -> int:
        """Pinocchio's index of ``frame``.

        Raises:
            UnknownFrameError: listing the frames that exist.
        """
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise UnknownFrameError(str(frame), self.frame_names)
        return int(self.model.getFrameId(frame))

    def add_frame(self, name: str, parent_frame: str, placement: pin.SE3) -> int:
        """Add a fixed frame, e.g. a camera or tool mounted on the flange.

        Args:
            name: the new frame's name; must not exist yet.
            parent_frame: an existing frame it is rigidly attached to.
            placement: ``T_parent_new``, the new frame in the parent frame (the
                hand-eye transform for a camera).

        Returns:
            The new frame's index.

        Raises:
            BadParameterError: ``placement`` is not an ``SE3``, or ``name`` exists.
            GeometryError: ``placement`` is not finite or its rotation is not a rotation
                (scaled, sheared, mirrored).
            UnknownFrameError: ``parent_frame`` does not exist.
        """
        if not isinstance(placement, pin.SE3):
            raise BadParameterError(
                f"placement must be a pinocchio.SE3 (T_parent_new), not {type(placement).__name__}"
            )
        if not isinstance(name, str) or not name:
            raise BadParameterError(f"a frame's name must be a non-empty string, got {name!r}")
        check_placement(placement, f"frame {name!r} on {parent_frame!r}")  # a rigid motion
        if self.model.existFrame(name):
            raise BadParameterError(f"frame {name!r} exists already; choose another name")
        parent_id = self.frame_id(parent_frame)
        parent = self.model.frames[parent_id]
        frame = pin.Frame(
            name,
            parent.parentJoint,
            parent_id,
            parent.placement * placement,
            pin.FrameType.OP_FRAME,
        )
        frame_id = self.model.addFrame(frame, False)
        self._model_version += 1  # every thread's Data is rebuilt for the new frame
        return int(frame_id)

    # ----------------------------------------------------------- configurations
    def check_q(self, q: Any, *, within_limits: bool = False, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float array after checking it.

        Args:
            q: a configuration, length :attr:`nq`.
            within_limits: also require ``lower <= q <= upper`` (to 1e-9).
            name: what to call it in error messages.

        Raises:
            ConfigurationError: wrong shape, not finite, or outside the limits.
        """
        if isinstance(q, (str, bytes)):
            raise ConfigurationError(f"{name} must be a sequence of {self.nq} numbers, got {q!r}")
        try:
            arr = np.array(q, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ConfigurationError(f"{name} must be a sequence of {self.nq} numbers: {exc}") from None
        model = self.model
        if within_limits and arr.shape == (model.nq,):
            # The common case in a few float operations; anything else gets the checks
            # below, which name what is wrong.
            lower, upper = model.lowerPositionLimit.tolist(), model.upperPositionLimit.tolist()
            if all(isfinite(x) and lo - 1e-9 <= x <= up + 1e-9
                   for x, lo, up in zip(arr.tolist(), lower, upper, strict=True)):
                return arr
        if arr.shape != (self.nq,):
            raise ConfigurationError(
                f"{name} must have shape ({self.nq},) for {self.name} "
                f"(joints {', '.join(self.joint_names)}), got shape {arr.shape}"
            )
        bad = ~np.isfinite(arr)
        if bad.any():
            joints = [self.joint_names[i] for i in np.flatnonzero(bad)]
            raise ConfigurationError(f"{name} is not finite at joint(s) {', '.join(joints)}: {arr}")
        if within_limits:
            lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
            out = np.flatnonzero((arr < lower - 1e-9) | (arr > upper + 1e-9))
            if out.size:
                i = int(out[0])
                hint = ""
                if self._revolute[i] and abs(arr[i]) > 2 * np.pi:
                    hint = " (degrees? joint angles are in radians)"
                raise ConfigurationError(
                    f"{name} is outside the joint limits at {self.joint_names[i]}: "
                    f"{arr[i]:.6g} not in [{lower[i]:.6g}, {upper[i]:.6g}]{hint}"
                )
        return arr

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits."""
        if not isinstance(rng, np.random.Generator):
            raise BadParameterError(
                f"rng must be a numpy.random.Generator (numpy.random.default_rng(seed)), "
                f"not {type(rng).__name__}"
            )
        return rng.uniform(self.model.lowerPositionLimit, self.model.upperPositionLimit)

    # --------------------------------------------------------------- kinematics
    def fk(self, q: Any, frame: str) -> pin.SE3:
        """Pose of ``frame`` in the base frame at ``q`` (``T_base_frame``), a copy."""
        frame_id = self.frame_id(frame)
        q = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, frame_id))

    def joint_axes(self, q: Any) -> JointAxes:
        """Every actuated joint's axis at ``q``, in the base frame.

        For a revolute joint the point is the joint frame's origin, which Pinocchio
        puts on the rotation axis; for a prismatic joint any point will do and it
        is the same origin. The direction is the joint's motion subspace
        (angular part for revolute, linear part for prismatic) rotated into the
        base frame, so ``q`` increasing turns or slides in its positive sense.
        """
        q = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, q)
        points, directions = world_axes(self.model, self.data, range(1, self.model.njoints))
        return JointAxes(self.joint_names, points, directions, self._revolute.copy())

    def copy(self) -> Robot:
        """An independent copy (its own model, geometry and data)."""
        return copy.deepcopy(self)

    def __deepcopy__(self, memo: dict) -> Robot:
        return Robot(
            self.name,
            self.model.copy(),
            self.collision_model.copy(),
            self.visual_model.copy(),
            urdf_path=self.urdf_path,
            srdf_path=self.srdf_path,
            package_dirs=self.package_dirs,
        )

    def __reduce__(self):
        """Pickle compactly and exactly: the model, and geometry as shape specs.

        Meshes travel as vertex and triangle arrays (:func:`dvc_pin.shapes.shape_spec`),
        not as Pinocchio's serialisation of their bounding-volume trees: a UR5 pickles to
        a few MB instead of 186 MB, and the unpickled robot has the same
        :meth:`fingerprint`.
        """
        return (
            _rebuild_robot,
            (
                self.name,
                self.model,
                geometry_model_spec(self.collision_model),
                geometry_model_spec(self.visual_model),
                self.urdf_path,
                self.srdf_path,
                self.package_dirs,
            ),
        )

    def fingerprint(self) -> str:
        """sha256 (hex) of everything about the robot that a certified verdict depends on.

        The kinematic model as it is now (joint kinds, parents, placements — so a moved
        base counts —, position limits, every frame's placement — so an added camera
        frame counts), the collision geometry as loaded or edited (each object's name,
        parent, placement and shape, vertices included) and the SRDF's content. Visual
        geometry and names of files do not count: two robots with equal fingerprints
        give the same verdicts.
        """
        model = self.model
        h = hashlib.sha256(b"dvc_pin.robot/1")
        for j in range(1, model.njoints):
            h.update(f"{model.names[j]}|{model.joints[j].shortname()}|{int(model.parents[j])}".encode())
            h.update(placement_digest(model.jointPlacements[j]))
        h.update(np.ascontiguousarray(model.lowerPositionLimit, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(model.upperPositionLimit, dtype="<f8").tobytes())
        for frame in model.frames:
            h.update(f"{frame.name}|{int(frame.parentJoint)}|{int(frame.parentFrame)}".encode())
            h.update(placement_digest(frame.placement))
        geometry_objects_digest(h, self.collision_model.geometryObjects)
        if self.srdf_path is not None and Path(self.srdf_path).is_file():
            h.update(Path(self.srdf_path).read_bytes())
        return h.hexdigest()

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nq={self.nq}, joints={list(self.joint_names)}, "
            f"collision geometries={self.collision_model.ngeoms})"
        )


def _rebuild_robot(name, model, collision_spec, visual_spec, urdf_path, srdf_path, package_dirs):
    return Robot(
        name,
        model,
        geometry_model_from_spec(collision_spec),
        geometry_model_from_spec(visual_spec),
        urdf_path=urdf_path,
        srdf_path=srdf_path,
        package_dirs=package_dirs,
    )

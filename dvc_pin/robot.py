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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin._resources import data_dir, example_robot_data_share
from dvc_pin.errors import (
    BadParameterError,
    BadUrdfError,
    ConfigurationError,
    MissingPackageError,
    UnknownFrameError,
    UnknownRobotError,
)

__all__ = ["JointAxes", "Robot", "known_robots", "load_robot"]

# Robots of example-robot-data, by name: (URDF, SRDF) under its ``robots`` folder.
_EXAMPLE_ROBOTS: dict[str, tuple[str, str | None]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf"),
}

# Pinocchio joint models dvc_pin's bounds know: one degree of freedom each.
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


def _bundled_robots() -> dict[str, Path]:
    robots = data_dir("robots")
    found = {}
    for folder in sorted(p for p in robots.iterdir() if p.is_dir()):
        urdf = folder / f"{folder.name}.urdf"
        if urdf.is_file():
            found[folder.name] = urdf
    return found


def known_robots() -> list[str]:
    """Names :func:`load_robot` accepts: the bundled robots, then example-robot-data's."""
    return [*_bundled_robots(), *_EXAMPLE_ROBOTS]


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
        self.data = model.createData()
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self._revolute = np.array(
            [model.joints[j].shortname() in _REVOLUTE for j in range(1, model.njoints)]
        )

    # ------------------------------------------------------------------ model
    def _check_joints(self) -> None:
        model = self.model
        for j in range(1, model.njoints):
            kind = model.joints[j].shortname()
            name = model.names[j]
            if kind not in _REVOLUTE | _PRISMATIC:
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
        """
        if not isinstance(placement, pin.SE3):
            raise BadParameterError(
                f"placement must be a pinocchio.SE3 (T_parent_new), not {type(placement).__name__}"
            )
        if not np.all(np.isfinite(placement.homogeneous)):
            raise BadParameterError(f"placement of frame {name!r} is not finite")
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
        self.data = self.model.createData()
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
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"{name} must be a sequence of {self.nq} numbers: {exc}") from None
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
                raise ConfigurationError(
                    f"{name} is outside the joint limits at {self.joint_names[i]}: "
                    f"{arr[i]:.6g} not in [{lower[i]:.6g}, {upper[i]:.6g}]"
                )
        return arr

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits."""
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
        n = self.model.njoints - 1
        points = np.empty((n, 3))
        directions = np.empty((n, 3))
        for j in range(1, self.model.njoints):
            oMi = self.data.oMi[j]
            subspace = np.asarray(self.data.joints[j].S).reshape(6)
            local = subspace[3:] if self._revolute[j - 1] else subspace[:3]
            direction = oMi.rotation @ local
            points[j - 1] = oMi.translation
            directions[j - 1] = direction / np.linalg.norm(direction)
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

    def __reduce__(self):  # pickling, for process pools
        return (
            _rebuild_robot,
            (
                self.name,
                self.model,
                self.collision_model,
                self.visual_model,
                self.urdf_path,
                self.srdf_path,
                self.package_dirs,
            ),
        )

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nq={self.nq}, joints={list(self.joint_names)}, "
            f"collision geometries={self.collision_model.ngeoms})"
        )


def _rebuild_robot(name, model, collision_model, visual_model, urdf_path, srdf_path, package_dirs):
    return Robot(
        name,
        model,
        collision_model,
        visual_model,
        urdf_path=urdf_path,
        srdf_path=srdf_path,
        package_dirs=package_dirs,
    )


# --------------------------------------------------------------------- loading
def _resolve_mesh(filename: str, urdf_dir: Path, package_dirs: tuple[str, ...]) -> Path | None:
    """The file a URDF mesh reference points to, or None if none of the places has it."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        for base in package_dirs:
            candidate = Path(base) / rest
            if candidate.is_file():
                return candidate
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = Path(filename)
    if not path.is_absolute():
        path = urdf_dir / path
    return path if path.is_file() else None


def _validate_urdf(path: Path, package_dirs: tuple[str, ...]) -> None:
    """Parse with yourdfpy and report, by name, what Pinocchio would choke on."""
    try:
        import yourdfpy
    except ImportError:  # pragma: no cover - a declared dependency
        raise MissingPackageError("yourdfpy", "to validate URDF files") from None
    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # lxml and yourdfpy raise many kinds
        raise BadUrdfError(f"{path} is not a valid URDF file: {exc}") from None
    robot = urdf.robot
    if not robot.links:
        raise BadUrdfError(f"{path}: the URDF has no <link>")
    for joint in robot.joints:
        if joint.type in ("revolute", "prismatic"):
            limit = joint.limit
            if limit is None or limit.lower is None or limit.upper is None:
                raise BadUrdfError(
                    f"{path}: joint {joint.name!r} ({joint.type}) has no <limit lower= upper=>; "
                    "dvc_pin needs position limits on every moving joint"
                )
            if limit.lower > limit.upper:
                raise BadUrdfError(
                    f"{path}: joint {joint.name!r} has lower limit {limit.lower} > upper {limit.upper}"
                )
        elif joint.type == "continuous":
            raise BadUrdfError(
                f"{path}: joint {joint.name!r} is continuous (no position limits); "
                "make it revolute with <limit lower= upper=>"
            )
        elif joint.type not in ("fixed",):
            raise BadUrdfError(
                f"{path}: joint {joint.name!r} is {joint.type}; dvc_pin supports revolute, "
                "prismatic and fixed joints"
            )
    for link in robot.links:
        for kind, elements in (("collision", link.collisions), ("visual", link.visuals)):
            for element in elements:
                geometry = element.geometry
                mesh = getattr(geometry, "mesh", None) if geometry is not None else None
                if mesh is None:
                    continue
                if _resolve_mesh(mesh.filename, path.parent, package_dirs) is None:
                    raise BadUrdfError(
                        f"{path}: the {kind} mesh {mesh.filename!r} of link {link.name!r} cannot "
                        f"be found (package_dirs: {list(package_dirs) or 'none'})"
                    )


def load_robot(name_or_path: str | Path, *, package_dirs: list[str] | None = None) -> Robot:
    """Load a robot by name or from a URDF file.

    Args:
        name_or_path: ``"irb6600"`` (bundled), an example-robot-data arm
            (``"ur3"``, ``"ur5"``, ``"ur10"``, ``"panda"``), or the path of a URDF.
        package_dirs: folders in which ``package://`` URIs are resolved, in addition
            to example-robot-data's (when installed).

    Returns:
        The :class:`Robot`, with collision and visual geometry loaded.

    Raises:
        UnknownRobotError: a name that is none of the above and not a file.
        MissingPackageError: an example-robot-data arm without that package.
        BadUrdfError: a malformed URDF, a moving joint without limits, a mesh that
            cannot be found, or an unsupported joint type.
    """
    extra = tuple(str(Path(p)) for p in (package_dirs or ()))
    srdf: Path | None = None
    bundled = _bundled_robots()
    key = str(name_or_path)
    if isinstance(name_or_path, str) and key.lower() in bundled:
        urdf_path = bundled[key.lower()]
        name = key.lower()
        dirs = extra
    elif isinstance(name_or_path, str) and key.lower() in _EXAMPLE_ROBOTS:
        name = key.lower()
        share = example_robot_data_share()
        urdf_rel, srdf_rel = _EXAMPLE_ROBOTS[name]
        robots_dir = share / "example-robot-data" / "robots"
        urdf_path = robots_dir / urdf_rel
        srdf = robots_dir / srdf_rel if srdf_rel else None
        dirs = (*extra, str(share))
    else:
        urdf_path = Path(name_or_path).expanduser()
        if not urdf_path.exists():
            if urdf_path.suffix.lower() in (".urdf", ".xml") or len(urdf_path.parts) > 1:
                raise BadUrdfError(f"URDF file {str(urdf_path)!r} does not exist")
            raise UnknownRobotError(key, known_robots())
        if not urdf_path.is_file():
            raise BadUrdfError(f"{str(urdf_path)!r} is not a file")
        name = urdf_path.stem
        dirs = extra
        try:
            dirs = (*extra, str(example_robot_data_share()))
        except MissingPackageError:
            pass
        dirs = (*dirs, str(urdf_path.parent))
    _validate_urdf(urdf_path, dirs)
    try:
        model, collision_model, visual_model = pin.buildModelsFromUrdf(
            str(urdf_path), package_dirs=list(dirs)
        )
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
        raise BadUrdfError(f"Pinocchio cannot load {urdf_path}: {exc}") from None
    if model.nq == 0:
        raise BadUrdfError(f"{urdf_path}: the robot has no moving joint")
    return Robot(
        name,
        model,
        collision_model,
        visual_model,
        urdf_path=urdf_path,
        srdf_path=srdf,
        package_dirs=dirs,
    )

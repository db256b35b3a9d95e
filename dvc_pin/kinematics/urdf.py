"""Loading robots: the registry of known names, URDF validation, Pinocchio models.

:func:`load_robot` accepts a bundled robot (``robots/<name>/<name>.urdf``), an arm of
example-robot-data, or any URDF path. The file is parsed with yourdfpy first, so that
what Pinocchio would choke on (a joint without limits, a continuous joint, a missing
mesh) is reported by name as a :class:`~dvc_pin.errors.BadUrdfError`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin._resources import data_dir, example_robot_data_share
from dvc_pin.errors import (
    BadParameterError,
    BadUrdfError,
    GeometryError,
    MissingPackageError,
    UnknownRobotError,
)
from dvc_pin.kinematics.robot import Robot
from dvc_pin.meshes import checked_mesh
from dvc_pin.shapes import check_shape

__all__ = ["known_robots", "load_robot"]

# Robots of example-robot-data, by name: (URDF, SRDF) under its ``robots`` folder.
_EXAMPLE_ROBOTS: dict[str, tuple[str, str | None]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf"),
}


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
                _check_urdf_primitive(path, link.name, kind, geometry)
                mesh = getattr(geometry, "mesh", None) if geometry is not None else None
                if mesh is None:
                    continue
                scale = np.atleast_1d(np.asarray(mesh.scale if mesh.scale is not None else 1.0,
                                                 dtype=float))
                if not (np.all(np.isfinite(scale)) and np.all(scale != 0.0)):
                    raise BadUrdfError(
                        f"{path}: the {kind} mesh {mesh.filename!r} of link {link.name!r} has scale "
                        f"{scale.tolist()}; every factor must be finite and non-zero"
                    )
                if _resolve_mesh(mesh.filename, path.parent, package_dirs) is None:
                    raise BadUrdfError(
                        f"{path}: the {kind} mesh {mesh.filename!r} of link {link.name!r} cannot "
                        f"be found (package_dirs: {list(package_dirs) or 'none'})"
                    )


def _check_urdf_primitive(path: Path, link: str, kind: str, geometry: Any) -> None:
    """Box sizes, radii and lengths must be positive: coal takes a negative size as given."""
    if geometry is None:
        return
    sizes: dict[str, Any] = {}
    if getattr(geometry, "box", None) is not None:
        sizes = {"box size": geometry.box.size}
    elif getattr(geometry, "cylinder", None) is not None:
        sizes = {"cylinder radius": geometry.cylinder.radius, "cylinder length": geometry.cylinder.length}
    elif getattr(geometry, "sphere", None) is not None:
        sizes = {"sphere radius": geometry.sphere.radius}
    for what, value in sizes.items():
        arr = np.atleast_1d(np.asarray(value if value is not None else np.nan, dtype=float))
        if not (np.all(np.isfinite(arr)) and np.all(arr > 0.0)):
            raise BadUrdfError(
                f"{path}: the {kind} {what} of link {link!r} is {arr.tolist()}; sizes, radii and "
                "lengths must be positive and finite [m]"
            )


def _check_loaded_geometry(path: Path, model: pin.Model, geometry_model: pin.GeometryModel,
                           kind: str) -> None:
    """Every shape Pinocchio built must be a valid coal shape (e.g. no NaN vertices)."""
    for g in geometry_model.geometryObjects:
        link = model.frames[g.parentFrame].name if g.parentFrame < len(model.frames) else "?"
        try:
            check_shape(g.geometry, f"{path}: the {kind} geometry {g.name!r} of link {link!r}")
        except GeometryError as exc:
            raise BadUrdfError(str(exc)) from None


def _check_collision_meshes(path: Path, model: pin.Model, geometry_model: pin.GeometryModel) -> None:
    """Replace each collision mesh whose coal triangles are not its file's (see :mod:`dvc_pin.meshes`).

    Raises:
        BadUrdfError: a collision mesh file trimesh cannot read (its triangles cannot
            be confirmed), naming the link and the file.
    """
    import coal

    for g in geometry_model.geometryObjects:
        if not g.meshPath or not isinstance(g.geometry, coal.BVHModelBase):
            continue
        link = model.frames[g.parentFrame].name if g.parentFrame < len(model.frames) else "?"
        where = f"{path}: the collision mesh {Path(g.meshPath).name!r} of link {link!r}"
        try:
            g.geometry, _ = checked_mesh(g.geometry, g.meshPath, np.asarray(g.meshScale), where)
        except GeometryError as exc:
            raise BadUrdfError(str(exc)) from None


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
            cannot be found, a collision mesh trimesh cannot read, or an unsupported
            joint type.

    Collision meshes are checked against their files (:func:`dvc_pin.meshes.checked_mesh`):
    where coal's triangles are not the file's (coal 3.0 misnumbers the second and later
    meshes of a Collada node), the mesh is rebuilt from the file's triangles.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise BadParameterError(
            f"a robot is a name ({', '.join(known_robots())}) or the path of a URDF file, "
            f"not {type(name_or_path).__name__}"
        )
    if isinstance(package_dirs, (str, os.PathLike)) or not all(
        isinstance(p, (str, os.PathLike)) for p in (package_dirs or ())
    ):
        raise BadParameterError(f"package_dirs must be a list of folders, got {package_dirs!r}")
    extra = tuple(str(Path(p)) for p in (package_dirs or ()))
    srdf: Path | None = None
    bundled = _bundled_robots()
    key = str(name_or_path)
    if isinstance(name_or_path, str) and key.lower() in bundled:
        urdf_path = bundled[key.lower()]
        name = key.lower()
        dirs = extra
        own_srdf = urdf_path.with_suffix(".srdf")  # robots/<name>/<name>.srdf, when there is one
        srdf = own_srdf if own_srdf.is_file() else None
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
    _check_loaded_geometry(urdf_path, model, collision_model, "collision")
    _check_collision_meshes(urdf_path, model, collision_model)
    _check_loaded_geometry(urdf_path, model, visual_model, "visual")
    return Robot(
        name,
        model,
        collision_model,
        visual_model,
        urdf_path=urdf_path,
        srdf_path=srdf,
        package_dirs=dirs,
    )

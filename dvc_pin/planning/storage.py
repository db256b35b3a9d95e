"""A roadmap on disk: checksums, and atomic ``.npz`` files that refuse the wrong cell.

A file holds the vertices, the edges with their certificates' figures (as
:mod:`dvc_pin.planning.graph` lays them out), and a JSON
``meta`` record: the format, the roadmap's checksum (robot fingerprint, scene checksum
and build parameters, including the collision checker's settings), and the sha256 of the
whole payload. :func:`read_roadmap_file` refuses a truncated or corrupt file;
:func:`check_built_for` one built for another robot or scene: a certified edge is
certified for the cell it was checked in only.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dvc_pin.errors import RoadmapFileError

if TYPE_CHECKING:
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.planning.protocols import CollisionChecking
    from dvc_pin.scene.loader import Scene

__all__ = [
    "CHECKER_SETTINGS",
    "FORMAT",
    "check_built_for",
    "checker_for_file",
    "checker_settings",
    "checksum",
    "read_roadmap_file",
    "robot_fingerprint",
    "scene_checksum",
    "write_roadmap_file",
]

FORMAT = "dvc_pin.planning/2"  # 2: per-edge clearance_lower_bound (was a sampled minimum)
# the collision checker's options that decide its verdicts, as CollisionChecker names them
CHECKER_SETTINGS = (
    "self_collision", "srdf", "padding", "bound", "tolerance", "max_evaluations", "convex_hulls",
)


# ---------------------------------------------------------------------- checksums
def robot_fingerprint(robot: Robot) -> str:
    """sha256 of the robot's name, URDF file, joint limits and joint names."""
    h = hashlib.sha256()
    h.update(str(robot.name).encode())
    urdf = robot.urdf_path
    if urdf is not None and Path(urdf).is_file():
        h.update(Path(urdf).read_bytes())
    h.update(np.ascontiguousarray(robot.lower, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(robot.upper, dtype="<f8").tobytes())
    h.update(",".join(robot.joint_names).encode())
    return h.hexdigest()


def scene_checksum(scene: Scene | None) -> str:
    """The scene's checksum (``""`` without a scene)."""
    return str(scene.checksum) if scene is not None else ""


def checker_settings(checker: object) -> dict[str, Any]:
    """The collision checker's settings that decide its verdicts (stored, compared on load).

    The checker's type name, and each of :data:`CHECKER_SETTINGS` the checker has as a
    plain value (a checker without one, e.g. a test double, simply has fewer).
    """
    settings: dict[str, Any] = {"type": type(checker).__name__}
    for name in CHECKER_SETTINGS:
        value = getattr(checker, name, None)  # a setting a checker may not have
        if callable(value):
            continue  # a method of that name, not a setting
        if isinstance(value, os.PathLike):
            value = str(value)
        if isinstance(value, (bool, int, float, str)) or value is None:
            settings[name] = value
        else:
            settings[name] = repr(value)
    return settings


def checksum(robot_fp: str, scene_sum: str, params: dict[str, Any]) -> str:
    """The roadmap's checksum: robot fingerprint, scene checksum and build parameters."""
    blob = json.dumps({"robot": robot_fp, "scene": scene_sum, "params": params}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _payload_hash(arrays: dict[str, np.ndarray], meta_without_hash: dict[str, Any]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(json.dumps(meta_without_hash, sort_keys=True).encode())
    return h.hexdigest()


# ---------------------------------------------------------------------------- files
def write_roadmap_file(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> Path:
    """Write ``arrays`` and ``meta`` (plus the payload's sha256) to ``path``, atomically.

    The data go to a temporary file beside ``path``, flushed to disk, then moved onto
    it with ``os.replace``: an interrupted save leaves the previous file intact and no
    temporary file behind.
    """
    meta = {**meta, "payload_sha256": _payload_hash(arrays, meta)}
    payload: dict[str, Any] = {"meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays}
    buffer = io.BytesIO()
    np.savez(buffer, **payload)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(buffer.getvalue())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


# what zipfile, zlib, numpy and json raise on a damaged file: a flipped bit in the zip
# directory can claim another zip version (NotImplementedError), encryption
# (RuntimeError), a bad compressed stream (zlib.error) or a bad header (struct.error)
_CORRUPT_FILE_ERRORS = (
    zipfile.BadZipFile, zlib.error, struct.error, OSError, ValueError, KeyError, EOFError,
    NotImplementedError, RuntimeError, RecursionError, OverflowError, MemoryError,
)


def read_roadmap_file(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The arrays and the ``meta`` record (without its payload hash) of a roadmap file.

    Raises:
        RoadmapFileError: missing, truncated or corrupt file, or another format.
    """
    if not path.is_file():
        raise RoadmapFileError(f"roadmap file {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: np.array(data[name]) for name in data.files if name != "meta"}
            meta = json.loads(bytes(data["meta"]).decode())
    except _CORRUPT_FILE_ERRORS as exc:
        raise RoadmapFileError(
            f"roadmap file {str(path)!r} is truncated or corrupt ({type(exc).__name__}: {exc}); "
            "rebuild it"
        ) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise RoadmapFileError(
            f"{str(path)!r} is not a dvc_pin roadmap of format {FORMAT!r} "
            f"(found {meta.get('format') if isinstance(meta, dict) else type(meta).__name__!r})"
        )
    stored_hash = meta.pop("payload_sha256", None)
    if stored_hash != _payload_hash(arrays, meta):
        raise RoadmapFileError(f"roadmap file {str(path)!r} is corrupt (checksum mismatch); rebuild it")
    return arrays, meta


def check_built_for(meta: dict[str, Any], path: Path, robot: Robot, scene: Scene | None) -> None:
    """Refuse a roadmap file built for another robot (model or limits) or another scene.

    Raises:
        RoadmapFileError: naming what differs.
    """
    if meta["robot_fingerprint"] != robot_fingerprint(robot):
        raise RoadmapFileError(
            f"roadmap {str(path)!r} was built for robot {meta['robot']!r}, not for this "
            f"{robot.name!r} (its model or joint limits differ); rebuild it for this robot"
        )
    scene_sum = scene_checksum(scene)
    if meta["scene_checksum"] != scene_sum:
        raise RoadmapFileError(
            f"roadmap {str(path)!r} was built for scene {meta['scene']!r} "
            f"(checksum {meta['scene_checksum'][:12]}), not for scene "
            f"{scene.name if scene is not None else '?'!r} (checksum {scene_sum[:12]}); rebuild it"
        )


def checker_for_file(
    path: Path,
    params: dict[str, Any],
    robot: Robot,
    scene: Scene | None,
    collision_checker: CollisionChecking | None,
) -> CollisionChecking:
    """The collision checker for a loaded roadmap, refused unless its settings are those stored.

    Args:
        path: the file (for messages).
        params: the roadmap's stored build parameters (``params["checker"]``: the settings).
        robot: the robot.
        scene: the scene.
        collision_checker: the caller's checker; None: a
            :class:`~dvc_pin.collision.CollisionChecker` with the stored settings.

    Raises:
        RoadmapFileError: the checker's settings differ from those the edges were
            certified with.
    """
    if collision_checker is None:
        from dvc_pin.collision import CollisionChecker

        settings = {k: v for k, v in params["checker"].items()
                    if k in CHECKER_SETTINGS and v is not None}
        collision_checker = CollisionChecker(robot, scene, **settings)
    if checker_settings(collision_checker) != params["checker"]:
        raise RoadmapFileError(
            f"roadmap {str(path)!r} was certified with collision checker settings "
            f"{params['checker']}, not {checker_settings(collision_checker)}"
        )
    return collision_checker

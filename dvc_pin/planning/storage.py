"""A roadmap on disk: fingerprints, and atomic ``.npz`` files that refuse the wrong cell.

A file holds the vertices, the edges with their certificates' figures (as
:mod:`dvc_pin.planning.graph` lays them out), and a JSON ``meta`` record: the format, the
fingerprints of the model the edges were certified on, the roadmap's checksum (those
fingerprints and the build parameters, including the collision checker's settings), and
the sha256 of the whole payload.

The fingerprints (format 3) are computed from content, never from file names:

- the robot's (:meth:`~dvc_pin.kinematics.Robot.fingerprint`: joints, limits, joint and
  frame placements, so a moved base counts, collision geometry as loaded or edited in code,
  the SRDF's content), with four partial digests that name what differs;
- the scene's (:meth:`~dvc_pin.scene.Scene.fingerprint`: the robot, the base placement,
  every obstacle's name, placement and shape, mesh vertices as loaded), with one digest per
  obstacle; a scene built in code has one like any other;
- the collision checker's (:meth:`~dvc_pin.collision.CollisionChecker.fingerprint`: the
  geometry it checks, its pairs and settings), when it has one.

:func:`read_roadmap_file` refuses a truncated or corrupt file, and a file of format 2
(whose checksums covered the scene file's text and the URDF only); :func:`check_built_for`
and :func:`checker_for_file` refuse one built for another robot, scene or checker, naming
what differs: a certified edge is certified for the model it was checked on only.

The payload's sha256 detects corruption (a truncated download, flipped bits), not
tampering: anyone can rewrite a file and its hash. To trust a file from elsewhere,
re-certify its edges (``Roadmap.load(..., verify=True)``, :func:`verify_edges`).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import numbers
import os
import struct
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dvc_pin.errors import BadParameterError, RoadmapFileError
from dvc_pin.shapes import geometry_objects_digest, placement_digest

if TYPE_CHECKING:
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.planning.protocols import CollisionChecking
    from dvc_pin.scene.loader import Scene

__all__ = [
    "CHECKER_SETTINGS",
    "FORMAT",
    "check_built_for",
    "checker_fingerprint",
    "checker_for_file",
    "checker_settings",
    "checksum",
    "model_meta",
    "read_roadmap_file",
    "robot_fingerprint",
    "scene_fingerprint",
    "verify_edges",
    "write_roadmap_file",
]

FORMAT = "dvc_pin.planning/3"  # 3: content fingerprints of robot, scene and checker (2: file checksums)
# the collision checker's options that decide its verdicts, as CollisionChecker names them
CHECKER_SETTINGS = (
    "self_collision", "srdf", "padding", "bound", "tolerance", "max_evaluations", "convex_hulls",
    "geometry", "try_tight",
)
_ROBOT_PARTS = {  # partial digest -> what it covers, for messages
    "joints": "its joints or joint limits",
    "placements": "its joint or frame placements (a moved base, an added or moved frame)",
    "collision_geometry": "its collision geometry (an object added, removed, moved or reshaped)",
    "srdf": "its SRDF's content",
}


# ---------------------------------------------------------------------- fingerprints
def robot_fingerprint(robot: Robot) -> str:
    """The robot's :meth:`~dvc_pin.kinematics.Robot.fingerprint`."""
    return robot.fingerprint()


def scene_fingerprint(scene: Scene | None) -> str:
    """The scene's :meth:`~dvc_pin.scene.Scene.fingerprint` (``""`` without a scene)."""
    return scene.fingerprint() if scene is not None else ""


def checker_fingerprint(checker: object) -> str:
    """The collision checker's ``fingerprint()``, or ``""`` for one without (a test double)."""
    fingerprint = getattr(checker, "fingerprint", None)
    return str(fingerprint()) if callable(fingerprint) else ""


def _robot_parts(robot: Robot) -> dict[str, str]:
    """Partial digests of the robot, one per entry of :data:`_ROBOT_PARTS`."""
    model = robot.model
    joints = hashlib.sha256()
    placements = hashlib.sha256()
    for j in range(1, model.njoints):
        joints.update(f"{model.names[j]}|{model.joints[j].shortname()}|{int(model.parents[j])}".encode())
        placements.update(placement_digest(model.jointPlacements[j]))
    joints.update(np.ascontiguousarray(model.lowerPositionLimit, dtype="<f8").tobytes())
    joints.update(np.ascontiguousarray(model.upperPositionLimit, dtype="<f8").tobytes())
    for frame in model.frames:
        placements.update(f"{frame.name}|{int(frame.parentJoint)}|{int(frame.parentFrame)}".encode())
        placements.update(placement_digest(frame.placement))
    geometry = hashlib.sha256()
    geometry_objects_digest(geometry, robot.collision_model.geometryObjects)
    srdf = hashlib.sha256()
    if robot.srdf_path is not None and Path(robot.srdf_path).is_file():
        srdf.update(Path(robot.srdf_path).read_bytes())
    return {"joints": joints.hexdigest(), "placements": placements.hexdigest(),
            "collision_geometry": geometry.hexdigest(), "srdf": srdf.hexdigest()}


def _scene_parts(scene: Scene | None) -> dict[str, Any]:
    """The scene's base placement digest and one digest per obstacle, by name, in order."""
    if scene is None:
        return {"base_placement": "", "obstacles": []}
    return {"base_placement": placement_digest(scene.base_placement).hex(),
            "obstacles": [[o.name, o.digest()] for o in scene.obstacles]}


def model_meta(robot: Robot, scene: Scene | None, checker: object) -> dict[str, Any]:
    """The ``meta`` entries that fingerprint the model a roadmap's edges were certified on."""
    return {
        "robot": robot.name,
        "robot_fingerprint": robot_fingerprint(robot),
        "robot_parts": _robot_parts(robot),
        "scene": scene.name if scene is not None else "",
        "scene_fingerprint": scene_fingerprint(scene),
        "scene_parts": _scene_parts(scene),
        "checker_fingerprint": checker_fingerprint(checker),
    }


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


def checksum(robot_fp: str, scene_fp: str, params: dict[str, Any]) -> str:
    """The roadmap's checksum: robot fingerprint, scene fingerprint and build parameters."""
    blob = json.dumps({"robot": robot_fp, "scene": scene_fp, "params": params}, sort_keys=True)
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

    Raises:
        RoadmapFileError: the file cannot be written (the OS's reason in the message).
    """
    meta = {**meta, "payload_sha256": _payload_hash(arrays, meta)}
    payload: dict[str, Any] = {"meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays}
    buffer = io.BytesIO()
    np.savez(buffer, **payload)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(buffer.getvalue())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        raise RoadmapFileError(f"cannot save the roadmap to {str(path)!r}: {exc}") from None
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
    if isinstance(meta, dict) and meta.get("format") == "dvc_pin.planning/2":
        raise RoadmapFileError(
            f"{str(path)!r} is a roadmap of the older format 'dvc_pin.planning/2', whose checksums "
            "covered the scene file's text and the URDF only (not the collision geometry as "
            "loaded, scenes built in code, or mesh files): it cannot be checked against this "
            f"cell; rebuild it (Roadmap.build(...).save(...) writes format {FORMAT!r})"
        )
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise RoadmapFileError(
            f"{str(path)!r} is not a dvc_pin roadmap of format {FORMAT!r} "
            f"(found {meta.get('format') if isinstance(meta, dict) else type(meta).__name__!r})"
        )
    stored_hash = meta.pop("payload_sha256", None)
    if stored_hash != _payload_hash(arrays, meta):
        raise RoadmapFileError(f"roadmap file {str(path)!r} is corrupt (checksum mismatch); rebuild it")
    return arrays, meta


def _differing_obstacles(stored: list[list[str]], now: list[list[str]]) -> str:
    """``"added 'plate'; removed 'crate'; changed 'bin/floor'"`` between two obstacle lists."""
    before: dict[str, str] = {name: digest for name, digest in stored}
    after: dict[str, str] = {name: digest for name, digest in now}
    words = []
    for label, names in (
        ("added", [n for n in after if n not in before]),
        ("removed", [n for n in before if n not in after]),
        ("changed (shape or placement)", [n for n in after if n in before and after[n] != before[n]]),
    ):
        if names:
            words.append(f"{label} {', '.join(map(repr, names))}")
    if not words and list(before) != list(after):
        words.append("reordered")
    return "; ".join(words)


def check_built_for(meta: dict[str, Any], path: Path, robot: Robot, scene: Scene | None) -> None:
    """Refuse a roadmap file built for another robot model or another scene.

    The robot's and the scene's fingerprints must be those stored (see the module's
    docstring for what they cover); the message names what differs: which of the
    robot's joints, placements, collision geometry or SRDF, whether the base was moved,
    which obstacles were added, removed or changed.

    Raises:
        RoadmapFileError: naming what differs.
    """
    where = f"roadmap {str(path)!r}"
    if meta["robot_fingerprint"] != robot_fingerprint(robot):
        parts, stored = _robot_parts(robot), meta.get("robot_parts", {})
        what = [text for key, text in _ROBOT_PARTS.items() if stored.get(key) != parts[key]]
        raise RoadmapFileError(
            f"{where} was built for robot {meta['robot']!r} with another model than this "
            f"{robot.name!r}: {'; '.join(what) or 'its model'} differ(s); rebuild it for this robot"
        )
    if meta["scene_fingerprint"] != scene_fingerprint(scene):
        stored_parts, now = meta.get("scene_parts", {}), _scene_parts(scene)
        name = scene.name if scene is not None else None
        built = f"in scene {meta['scene']!r}" if meta["scene_fingerprint"] else "without a scene"
        loaded = f"into scene {name!r}" if scene is not None else "without one"
        what = [f"it was built {built} and is loaded {loaded}"]
        if scene is not None and meta["scene_fingerprint"]:
            what = []
            if stored_parts.get("base_placement") != now["base_placement"]:
                what.append("the base placement differs")
            obstacles = _differing_obstacles(stored_parts.get("obstacles", []), now["obstacles"])
            if obstacles:
                what.append(f"obstacles {obstacles}")
        detail = "; ".join(what) or "its content differs"
        raise RoadmapFileError(
            f"{where} was built for scene {meta['scene']!r} (fingerprint "
            f"{meta['scene_fingerprint'][:12] or 'none'}), not for scene {name!r} (fingerprint "
            f"{scene_fingerprint(scene)[:12] or 'none'}): {detail}; rebuild it for this scene"
        )


def checker_for_file(
    path: Path,
    meta: dict[str, Any],
    robot: Robot,
    scene: Scene | None,
    collision_checker: CollisionChecking | None,
) -> CollisionChecking:
    """The collision checker for a loaded roadmap, refused unless it is the one the edges had.

    Its settings must be those stored, and, when it and the file have a fingerprint, its
    fingerprint too: a checker built on other obstacles or another robot than the
    ``scene`` and ``robot`` passed is refused as well.

    Args:
        path: the file (for messages).
        meta: the file's ``meta`` record (``meta["params"]["checker"]``: the settings;
            ``meta["checker_fingerprint"]``).
        robot: the robot.
        scene: the scene.
        collision_checker: the caller's checker; None: a
            :class:`~dvc_pin.collision.CollisionChecker` with the stored settings.

    Raises:
        RoadmapFileError: the checker's settings or model differ from those the edges were
            certified with.
    """
    params = meta["params"]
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
    stored, mine = meta.get("checker_fingerprint", ""), checker_fingerprint(collision_checker)
    if stored and mine and stored != mine:
        raise RoadmapFileError(
            f"roadmap {str(path)!r} was certified by a collision checker with fingerprint "
            f"{stored[:12]}, and the one given has {mine[:12]}: it checks other geometry than "
            "the robot and scene the file was built for (other obstacles, or a robot edited "
            "after the checker was built); pass a checker built on this robot and scene"
        )
    return collision_checker


def _edges_to_verify(n: int, verify: Any, seed: int) -> np.ndarray:
    """Indices (sorted) of the ``n`` certified edges that ``verify`` asks to re-certify."""
    if verify is None or verify is False:
        return np.zeros(0, dtype=np.intp)
    if verify is True or (isinstance(verify, str) and verify == "all"):
        return np.arange(n)
    if isinstance(verify, numbers.Integral) and not isinstance(verify, bool) and int(verify) >= 0:
        count = min(int(verify), n)
    elif (isinstance(verify, numbers.Real) and not isinstance(verify, numbers.Integral)
          and 0.0 < float(verify) <= 1.0):
        count = min(n, math.ceil(float(verify) * n))
    else:
        raise BadParameterError(
            f"verify must be None/False (no re-check), True or 'all' (every edge), a count "
            f"n >= 0 or a fraction in (0, 1] of the edges to re-certify, got {verify!r}"
        )
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n, size=count, replace=False))


def verify_edges(
    path: Path, arrays: dict[str, np.ndarray], checker: CollisionChecking, verify: Any, seed: int
) -> int:
    """Re-certify the stored certified edges ``verify`` selects; refuse the file if one fails.

    Args:
        path: the file (for messages).
        arrays: its arrays (``vertices``, ``edges``, ``certified``).
        checker: the collision checker the roadmap is loaded with.
        verify: None or False (nothing), True or ``"all"`` (every certified edge), an int
            ``n`` (a sample of ``n`` edges) or a float in (0, 1] (that fraction, rounded up).
        seed: seed of the sample's ``numpy.random.default_rng``.

    Returns:
        How many edges were re-certified.

    Raises:
        RoadmapFileError: an edge stored as certified is not certified collision-free
            by ``checker`` (the file was altered, or it was built for another model).
        BadParameterError: a ``verify`` of another kind.
    """
    from dvc_pin.planning.parallel import SerialExecutor, certify_edges

    certified = np.flatnonzero(arrays["certified"])
    chosen = certified[_edges_to_verify(len(certified), verify, seed)]
    if chosen.size == 0:
        return 0
    pairs = arrays["edges"][chosen]
    verdicts, _ = certify_edges(checker, arrays["vertices"], pairs, SerialExecutor(), progress=False)
    failed = np.flatnonzero(verdicts[:, 0] < 0.5)
    if failed.size:
        u, v = (int(x) for x in pairs[failed[0]])
        raise RoadmapFileError(
            f"roadmap {str(path)!r}: {failed.size} of the {len(pairs)} edges re-certified are "
            f"not collision-free (first: {u}-{v}) although the file stores them as certified; "
            "it was altered or built for another model: rebuild it"
        )
    return int(len(pairs))

"""The planner's arguments, checked in one place before any work is done.

:meth:`Roadmap.build <dvc_pin.planning.Roadmap.build>`, :meth:`Roadmap.save
<dvc_pin.planning.Roadmap.save>` and a :class:`~dvc_pin.planning.Query` hand what the
caller gave them to the functions here, which return the values in their canonical
types or raise the :class:`~dvc_pin.errors.DvcPinError` subclass that says what was
wrong and what is allowed. So no argument reaches numpy, scipy, networkx or a worker
pool in a form they would reject with their own exceptions, and nothing is read
loosely: ``k_connect=0`` is refused (not "the default"), ``lazy="no"`` is refused (not
truthy), ``executor=object()`` is refused before a chunk is submitted.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dvc_pin._checks import as_array, as_bool, as_count, shown
from dvc_pin.errors import BadParameterError, BadTargetError, RoadmapFileError

if TYPE_CHECKING:
    from dvc_pin.kinematics.robot import Robot

__all__ = [
    "MAX_VERTICES",
    "REPLAN",
    "BuildArguments",
    "QueryArguments",
    "check_checker",
    "check_load_arguments",
    "check_robot",
    "check_scene",
    "check_save_path",
    "sampled_candidates",
]

MAX_VERTICES = 10_000_000  # a roadmap's vertices (a 10⁷-vertex roadmap of 6 joints is 480 MB)
REPLAN = ("lazy", "paper", "restart")
_NEEDS = {
    "collision_checker": ("check", "is_valid"),
    "visibility_checker": ("check", "is_visible"),
}


def check_robot(robot: Any) -> Robot:
    """``robot`` if it is a :class:`~dvc_pin.kinematics.Robot`.

    Raises:
        BadParameterError: anything else.
    """
    from dvc_pin.kinematics.robot import Robot

    if not isinstance(robot, Robot):
        raise BadParameterError(
            f"robot must be a dvc_pin Robot (load_robot or scene.robot), not {type(robot).__name__}"
        )
    return robot


def check_scene(scene: Any) -> Any:
    """``scene`` if it is None, a :class:`~dvc_pin.scene.Scene` or has what the planner reads.

    Raises:
        BadParameterError: anything else.
    """
    from dvc_pin.scene.model import Scene

    if scene is not None and not isinstance(scene, Scene):
        missing = [a for a in ("tool_frame", "sampling_volume", "checksum") if not hasattr(scene, a)]
        if missing:
            raise BadParameterError(
                f"scene must be a dvc_pin Scene (load_scene) or None, not {type(scene).__name__} "
                f"(it has no {', '.join(missing)})"
            )
    return scene


def check_checker(checker: Any, name: str) -> Any:
    """``checker`` if it has the methods the planner calls (see :mod:`~dvc_pin.planning.protocols`).

    Args:
        checker: the object given.
        name: ``"collision_checker"`` or ``"visibility_checker"``.

    Raises:
        BadParameterError: None, or an object without those methods.
    """
    needed = _NEEDS[name]
    missing = [m for m in needed if not callable(getattr(checker, m, None))]
    if missing:
        kind = "CollisionChecker" if name == "collision_checker" else "VisibilityChecker"
        raise BadParameterError(
            f"{name} must be a {kind} (or an object with methods {', '.join(needed)}), "
            f"got {type(checker).__name__}" + ("" if checker is None else f" without {', '.join(missing)}")
        )
    return checker


def _optional_count(value: Any, name: str, *, minimum: int, maximum: int | None = None) -> int | None:
    return None if value is None else as_count(value, name, minimum=minimum, maximum=maximum)


@dataclass(frozen=True)
class BuildArguments:
    """The checked arguments of :meth:`Roadmap.build <dvc_pin.planning.Roadmap.build>`.

    Build one with :meth:`check`; the attributes are those of ``build``, in canonical
    types (``max_samples`` resolved to its default).
    """

    n_vertices: int
    k_neighbours: int
    seed: int
    lazy: bool
    executor: cf.Executor | None
    progress: bool
    max_samples: int
    workers: int | None

    @classmethod
    def check(
        cls,
        robot: Any,
        scene: Any,
        collision_checker: Any,
        *,
        n_vertices: Any,
        k_neighbours: Any,
        seed: Any,
        lazy: Any,
        executor: Any,
        progress: Any,
        max_samples: Any,
        workers: Any,
    ) -> BuildArguments:
        """Check every argument of a build (the sampler is resolved by the samplers module).

        Raises:
            BadParameterError: a count that is not an integer in its range, a flag that
                is not a bool, an executor that is not a ``concurrent.futures.Executor``,
                a robot, scene or checker of the wrong kind.
        """
        check_robot(robot)
        check_scene(scene)
        check_checker(collision_checker, "collision_checker")
        n = as_count(n_vertices, "n_vertices", minimum=2, maximum=MAX_VERTICES)
        if executor is not None and not isinstance(executor, cf.Executor):
            raise BadParameterError(
                "executor must be None (a process pool), a concurrent.futures.Executor "
                "(e.g. SerialExecutor(), ThreadPoolExecutor, a dask client's get_executor()), "
                f"not {type(executor).__name__}"
            )
        max_samples_ = _optional_count(max_samples, "max_samples", minimum=1)
        return cls(
            n_vertices=n,
            k_neighbours=as_count(k_neighbours, "k_neighbours", minimum=1),
            seed=as_count(seed, "seed", minimum=0),
            lazy=as_bool(lazy, "lazy"),
            executor=executor,
            progress=as_bool(progress, "progress"),
            max_samples=max(1000 * n, 10**6) if max_samples_ is None else max_samples_,
            workers=_optional_count(workers, "workers", minimum=1, maximum=4096),
        )


@dataclass(frozen=True)
class QueryArguments:
    """The checked arguments of a :class:`~dvc_pin.planning.Query` (see ``Roadmap.plan``)."""

    target: np.ndarray
    replan: str
    k_connect: int
    max_dijkstra_calls: int | None

    @classmethod
    def check(
        cls,
        target: Any,
        visibility_checker: Any,
        *,
        replan: Any,
        k_connect: Any,
        max_dijkstra_calls: Any,
        k_default: int,
    ) -> QueryArguments:
        """Check a query's target, checker and options (``k_connect=None``: ``k_default``).

        Raises:
            BadTargetError: a target that is not 3 finite numbers.
            BadParameterError: no visibility checker, an unknown ``replan``, or a count
                that is not a positive integer (``k_connect=0`` included).
        """
        target_ = as_array(target, "target", shape=(3,), error=BadTargetError,
                           what="3 coordinates (x, y, z) in the world frame [m]")
        check_checker(visibility_checker, "visibility_checker")
        if not isinstance(replan, str) or replan not in REPLAN:
            raise BadParameterError(f"replan must be 'lazy', 'paper' or 'restart', got {shown(replan)}")
        k = k_default if k_connect is None else as_count(k_connect, "k_connect", minimum=1)
        return cls(
            target=target_,
            replan=replan,
            k_connect=k,
            max_dijkstra_calls=_optional_count(max_dijkstra_calls, "max_dijkstra_calls", minimum=1),
        )


def check_save_path(path: Any) -> Path:
    """The file a roadmap is saved to: a path, not a folder, in a folder that can be made.

    Raises:
        RoadmapFileError: not a path, an existing folder, or below an existing file.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise RoadmapFileError(f"a roadmap is saved to a file path, not {type(path).__name__}")
    target = Path(os.fspath(path))
    if not str(target) or target.is_dir():
        raise RoadmapFileError(
            f"cannot save the roadmap to {str(target)!r}: it is a folder; give a file name "
            "(e.g. roadmap.npz)"
        )
    for parent in target.parents:
        if parent.exists() and not parent.is_dir():
            raise RoadmapFileError(
                f"cannot save the roadmap to {str(target)!r}: {str(parent)!r} is a file, not a folder"
            )
    return target


def check_load_arguments(path: Any, robot: Any, scene: Any, collision_checker: Any) -> Path:
    """The file of :meth:`Roadmap.load <dvc_pin.planning.Roadmap.load>`, its other arguments checked.

    Raises:
        RoadmapFileError: ``path`` is not a path.
        BadParameterError: a robot, scene or collision checker of the wrong kind.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise RoadmapFileError(f"a roadmap is loaded from a file path, not {type(path).__name__}")
    check_robot(robot)
    check_scene(scene)
    if collision_checker is not None:
        check_checker(collision_checker, "collision_checker")
    return Path(os.fspath(path))


def sampled_candidates(raw: Any, drawn: Any, nq: int, name: str) -> tuple[np.ndarray, int]:
    """A sampler's answer as ``(m, nq)`` finite candidates and the number of draws.

    Rows that are not finite are dropped (they count as outside, as rows outside the
    joint limits do).

    Raises:
        BadParameterError: not an array of configurations of ``nq`` numbers, or a draw
            count that is not an integer >= the number of candidates.
    """
    candidates = as_array(np.empty((0, nq)) if _is_empty(raw) else raw,
                          f"the {name!r} sampler's candidates", shape=None, finite=False)
    if candidates.ndim == 1 and candidates.size == nq:
        candidates = candidates[None]
    if candidates.ndim != 2 or candidates.shape[1] != nq:
        raise BadParameterError(
            f"the {name!r} sampler must return candidates of shape (m, {nq}), got shape "
            f"{candidates.shape}"
        )
    n_drawn = as_count(drawn, f"the {name!r} sampler's draw count", minimum=len(candidates))
    finite = np.all(np.isfinite(candidates), axis=1)
    return candidates[finite], n_drawn


def _is_empty(raw: Any) -> bool:
    return isinstance(raw, (list, tuple)) and len(raw) == 0

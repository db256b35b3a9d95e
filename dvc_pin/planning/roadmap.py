"""A probabilistic roadmap of certified collision-free edges, queried for target visibility.

This is the planner of the paper's §IV: a PRM whose edges are certified collision-free by
dynamic collision checking, searched with Dijkstra's algorithm; each edge of the path
found is checked with dynamic visibility checking for the target, a failing edge gets an
infinite weight (it is hidden) and Dijkstra runs again *from that edge's first vertex*,
the new path appended to the part already certified (``replan="paper"``). Because that
scheme is greedy it can dead-end (the vertex it restarts from may have no other way on);
``replan="restart"`` searches again from the start each time, which is complete over the
roadmap: it fails only if no path of the roadmap keeps the target in view.

Vertices. The default sampler (``sampler="joints"``) draws configurations uniformly in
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

Edges. Each vertex is joined to its ``k_neighbours`` nearest vertices in joint space
(a ``scipy.spatial.cKDTree`` query, O(N k log N)); the undirected candidate edges are
sorted, and each kept only if the collision checker certifies the straight segment.
Weights are ``‖v_i − v_j‖`` (the paper). Checks run through a
``concurrent.futures.Executor`` in fixed-size chunks; the results are put back in edge
order, so the roadmap depends on the seed only, never on the executor or the workers.
``lazy=True`` adds the candidate edges unchecked and certifies them on first use at query
time (LazyPRM), which makes a build a matter of sampling and one k-d tree query.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import io
import json
import os
import pickle
import threading
import time
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from dvc_pin.errors import (
    BadParameterError,
    BadTargetError,
    IKError,
    RoadmapFileError,
)

__all__ = [
    "BuildStats",
    "EdgeCollision",
    "EdgeVerdict",
    "PlanResult",
    "Roadmap",
    "SerialExecutor",
]

_FORMAT = "dvc_pin.planning/1"
_CHUNK = 64  # edges per task: fixed, so chunking never depends on the worker count
_CHECKER_SETTINGS = (
    "self_collision", "srdf", "padding", "bound", "tolerance", "max_evaluations", "convex_hulls",
)


# ---------------------------------------------------------------------- executors
class SerialExecutor(cf.Executor):
    """An Executor that runs every task at once in the calling process (no pool)."""

    def submit(self, fn, /, *args, **kwargs):  # noqa: D102 - Executor's own contract
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed back through the future
            future.set_exception(exc)
        return future


_WORKER_CHECKER: Any = None


def _init_worker(checker) -> None:
    """Process-pool initializer: unpickle the collision checker once per worker."""
    global _WORKER_CHECKER
    _WORKER_CHECKER = checker


def _check_segments(checker, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Certify segments ``q_a[i] → q_b[i]``; rows (collision_free, evaluations, queries, clearance)."""
    out = np.empty((len(q_a), 4))
    for i in range(len(q_a)):
        result = checker.check(q_a[i], q_b[i])
        out[i] = (
            bool(result.collision_free),
            getattr(result, "evaluations", 0),
            getattr(result, "distance_queries", 0),
            _min_clearance(result),
        )
    return out


def _check_chunk_in_worker(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    return _check_segments(_WORKER_CHECKER, q_a, q_b)


_CHECKER_CACHE: dict[tuple[str, int], Any] = {}


def _check_chunk_cached(token: str, blob: bytes, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """For a caller's executor: unpickle the checker once per worker process and thread."""
    key = (token, threading.get_ident())
    checker = _CHECKER_CACHE.get(key)
    if checker is None:
        checker = _CHECKER_CACHE[key] = pickle.loads(blob)
    return _check_segments(checker, q_a, q_b)


def _min_clearance(result) -> float:
    value = getattr(result, "min_clearance", None)
    if value is None and getattr(result, "certificate", None) is not None:
        value = result.certificate.min_clearance
    return float(value) if value is not None else float("nan")


# ------------------------------------------------------------------------ results
@dataclass(frozen=True)
class BuildStats:
    """What a roadmap build did and how long it took.

    Attributes:
        n_vertices: vertices kept.
        samples_drawn: candidate configurations drawn by the sampler.
        rejected_outside_volume: candidates whose tool missed the sampling volume
            (or, for the pose sampler, whose IK failed).
        rejected_in_collision: candidates in collision.
        edges_tried: candidate edges (unique undirected pairs of k-nearest neighbours).
        edges_kept: edges in the roadmap (certified, or unchecked when lazy).
        checks: Eq. (1) evaluations spent certifying edges.
        distance_queries: distance queries spent certifying edges.
        time_sampling_s, time_neighbours_s, time_edges_s, time_total_s: wall times [s].
        workers: processes (or threads) that checked edges.
        lazy: edges left unchecked for query time.
    """

    n_vertices: int
    samples_drawn: int
    rejected_outside_volume: int
    rejected_in_collision: int
    edges_tried: int
    edges_kept: int
    checks: int
    distance_queries: int
    time_sampling_s: float
    time_neighbours_s: float
    time_edges_s: float
    time_total_s: float
    workers: int
    lazy: bool

    @property
    def edges_per_second(self) -> float:
        """Edges certified per second of edge-certification wall time."""
        if self.lazy or self.time_edges_s <= 0:
            return float("nan")
        return self.edges_tried / self.time_edges_s

    def summary(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"vertices {self.n_vertices} (drawn {self.samples_drawn}: "
            f"{self.rejected_outside_volume} outside the volume, "
            f"{self.rejected_in_collision} in collision)",
            f"edges kept {self.edges_kept} of {self.edges_tried} tried"
            + (" (lazy: unchecked)" if self.lazy else f", {self.checks} Eq. (1) checks, "
               f"{self.distance_queries} distance queries"),
            f"time {self.time_total_s:.2f} s: sampling {self.time_sampling_s:.2f} s, "
            f"neighbours {self.time_neighbours_s:.2f} s, edges {self.time_edges_s:.2f} s "
            f"on {self.workers} worker(s)"
            + ("" if self.lazy else f", {self.edges_per_second:.0f} edges/s"),
        ]
        return "\n".join(lines)


@dataclass(frozen=True)
class EdgeCollision:
    """The collision verdict of one path edge.

    Attributes:
        collision_free: certified collision-free.
        evaluations: Eq. (1) tests of its certificate.
        distance_queries: distance queries of its certificate.
        min_clearance: smallest clearance sampled [m] (nan if unknown).
        when: ``"build"`` (certified while building) or ``"query"`` (lazily, at query time).
        result: the checker's full result when it was checked during this query, else None.
    """

    collision_free: bool
    evaluations: int
    distance_queries: int
    min_clearance: float
    when: str
    result: Any = None


@dataclass(frozen=True)
class EdgeVerdict:
    """One edge checked during a query, in the order checked.

    Attributes:
        u, v: roadmap vertex ids (``Roadmap.START``/``Roadmap.GOAL`` for the query's ends),
            in the direction travelled.
        kind: ``"visibility"``, ``"collision"`` (a lazy edge certified on use) or
            ``"connect"`` (an edge joining the start or goal, certified collision-free
            when they are connected to an eager roadmap).
        passed: certified.
        evaluations: Eq. (1) tests spent.
        reason: the checker's reason when it failed, else ``""``.
    """

    u: int
    v: int
    kind: str
    passed: bool
    evaluations: int
    reason: str = ""


@dataclass(frozen=True)
class PlanResult:
    """What :meth:`Roadmap.plan` found. Never None: on failure ``reason`` says why.

    Attributes:
        success: a path was found whose every edge is certified collision-free and
            keeps the target in view.
        waypoints: ``(M, nq)`` configurations from start to goal (empty on failure).
        nodes: vertex ids of the waypoints (``Roadmap.START``, roadmap ids, ``Roadmap.GOAL``).
        edge_visibility: the visibility checker's result of each path edge.
        edge_collision: the :class:`EdgeCollision` of each path edge.
        checked: every edge checked during the query, with its verdict.
        dijkstra_calls: Dijkstra searches run (the paper's bin-picking run: 16).
        edges_rejected: edges hidden because they failed visibility or collision.
        timings: wall times [s]: ``connect``, ``dijkstra``, ``visibility``, ``collision``,
            ``total``.
        reason: why it failed (``""`` on success).
        replan: the replanning scheme used.
    """

    success: bool
    waypoints: np.ndarray
    nodes: tuple[int, ...]
    edge_visibility: tuple
    edge_collision: tuple[EdgeCollision, ...]
    checked: tuple[EdgeVerdict, ...]
    dijkstra_calls: int
    edges_rejected: int
    timings: dict = field(default_factory=dict)
    reason: str = ""
    replan: str = "paper"

    @property
    def n_trajectories(self) -> int:
        """Straight joint-space segments in the path (the paper's Fig. 9: 3)."""
        return max(len(self.waypoints) - 1, 0)

    def __bool__(self) -> bool:
        return self.success


# ----------------------------------------------------------------------- sampling
def _tool_position(robot, frame_id: int, q: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    pin.forwardKinematics(robot.model, robot.data, q)
    return np.array(pin.updateFramePlacement(robot.model, robot.data, frame_id).translation)


def _sample_joints(robot, scene, rng, n, tool_frame):
    """Uniform joint samples whose tool lies in the sampling volume: (candidates, drawn)."""
    frame_id = robot.frame_id(tool_frame)
    q = rng.uniform(robot.lower, robot.upper, size=(n, robot.nq))
    if getattr(scene, "sampling_volume", None) is None:
        return q, n  # no volume: the whole joint box
    keep = np.array([scene.sampling_volume.contains(_tool_position(robot, frame_id, qi)) for qi in q])
    return q[keep], n


def _sample_poses(robot, scene, rng, n, tool_frame):
    """Tool positions uniform in the volume, random orientations, solved by IK."""
    import pinocchio as pin

    from dvc_pin.kinematics.ik import solve_ik

    if getattr(scene, "sampling_volume", None) is None:
        raise BadParameterError("the 'poses' sampler needs a scene with a sampling_volume")
    positions = scene.sampling_volume.sample(rng, n)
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


_SAMPLERS: dict[str, Callable] = {"joints": _sample_joints, "poses": _sample_poses}


def _is_valid(checker, q: np.ndarray) -> bool:
    if hasattr(checker, "is_valid"):
        return bool(checker.is_valid(q))
    return bool(checker.check(q, q).collision_free)


# ---------------------------------------------------------------------- checksums
def _robot_fingerprint(robot) -> str:
    h = hashlib.sha256()
    h.update(str(robot.name).encode())
    urdf = getattr(robot, "urdf_path", None)
    if urdf is not None and Path(urdf).is_file():
        h.update(Path(urdf).read_bytes())
    h.update(np.ascontiguousarray(robot.lower, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(robot.upper, dtype="<f8").tobytes())
    h.update(",".join(robot.joint_names).encode())
    return h.hexdigest()


def _checker_settings(checker) -> dict:
    """The collision checker's settings that decide its verdicts (stored, compared on load)."""
    settings: dict[str, Any] = {"type": type(checker).__name__}
    for name in _CHECKER_SETTINGS:
        value = getattr(checker, name, None)
        if callable(value):
            continue  # a method of that name, not a setting
        if isinstance(value, os.PathLike):
            value = str(value)
        if isinstance(value, (bool, int, float, str)) or value is None:
            settings[name] = value
        else:
            settings[name] = repr(value)
    return settings


def _checksum(robot_fp: str, scene_checksum: str, params: dict) -> str:
    blob = json.dumps(
        {"robot": robot_fp, "scene": scene_checksum, "params": params}, sort_keys=True
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def _payload_hash(arrays: dict[str, np.ndarray], meta_without_hash: dict) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(json.dumps(meta_without_hash, sort_keys=True).encode())
    return h.hexdigest()


# ------------------------------------------------------------------------ roadmap
class Roadmap:
    """A PRM on networkx: ``graph`` nodes are vertex ids ``0..N-1`` (rows of ``vertices``).

    Each edge has ``weight`` (‖v_i − v_j‖), ``certified`` (False only for a lazy edge not
    yet checked), ``evaluations``, ``distance_queries`` and ``min_clearance`` of its
    collision certificate. Build with :meth:`build` or :meth:`load`; query with :meth:`plan`.
    """

    START = -1
    GOAL = -2

    def __init__(
        self, robot, scene, collision_checker, vertices, graph, stats, params, checksum=None
    ):
        if checksum is None:
            checksum = _checksum(
                _robot_fingerprint(robot), str(getattr(scene, "checksum", "")), params
            )
        self.robot = robot
        self.scene = scene
        self.collision_checker = collision_checker
        self.vertices = vertices
        self.graph = graph
        self.stats = stats
        self.params = params
        self.checksum = checksum
        self._tree = cKDTree(vertices) if len(vertices) else None

    def __repr__(self) -> str:
        return (
            f"Roadmap({self.robot.name!r} in {getattr(self.scene, 'name', '?')!r}: "
            f"{self.graph.number_of_nodes()} vertices, {self.graph.number_of_edges()} edges"
            f"{', lazy' if self.params.get('lazy') else ''})"
        )

    @property
    def lazy(self) -> bool:
        """True if the edges were added unchecked (certified on first use)."""
        return bool(self.params.get("lazy"))

    # ---------------------------------------------------------------- build
    @classmethod
    def build(
        cls,
        robot,
        scene,
        collision_checker,
        *,
        n_vertices: int = 1000,
        k_neighbours: int = 100,
        seed: int = 0,
        sampler: str | Callable = "joints",
        lazy: bool = False,
        executor: cf.Executor | None = None,
        progress: bool = True,
        max_samples: int | None = None,
        workers: int | None = None,
    ) -> Roadmap:
        """Sample vertices, connect k nearest neighbours, certify edges.

        Args:
            robot: the robot (the scene's, with its tool frame).
            scene: a :class:`~dvc_pin.scene.Scene` (``sampling_volume``, ``tool_frame``,
                ``checksum``).
            collision_checker: any object with ``check(q_a, q_b)`` returning a result with
                ``collision_free`` (and ``is_valid(q)``); must be picklable for a process
                pool.
            n_vertices: vertices to keep.
            k_neighbours: nearest neighbours each vertex is joined to (at most).
            seed: seed of ``numpy.random.default_rng``; the roadmap depends on it only.
            sampler: ``"joints"`` (default, see the module docstring), ``"poses"``, or a
                callable ``(robot, scene, rng, n) -> (candidates (m, nq), drawn)``.
            lazy: add edges unchecked, certified on first use by :meth:`plan`.
            executor: where edge checks run; default a process pool over
                ``os.cpu_count()`` workers (each unpickles the checker once). Any
                ``concurrent.futures.Executor`` works (e.g. a dask client's
                ``get_executor()``); the checker is then pickled once, shipped with each
                chunk as bytes and unpickled once per worker process (and thread).
                :class:`SerialExecutor` checks in this process.
            progress: show a tqdm progress bar while checking edges.
            max_samples: give up after drawing this many candidates (default
                ``max(1000 * n_vertices, 10**6)``).
            workers: processes of the default pool (default ``os.cpu_count()``; 1 checks
                in this process). Ignored when ``executor`` is given.

        Returns:
            The roadmap.

        Raises:
            BadParameterError: bad counts, an unknown sampler, or a volume the sampler
                cannot fill with valid vertices.
        """
        t0 = time.perf_counter()
        n_vertices = int(n_vertices)
        k_neighbours = int(k_neighbours)
        if n_vertices < 2:
            raise BadParameterError(f"n_vertices must be at least 2, got {n_vertices}")
        if k_neighbours < 1:
            raise BadParameterError(f"k_neighbours must be at least 1, got {k_neighbours}")
        if isinstance(sampler, str):
            if sampler not in _SAMPLERS:
                raise BadParameterError(
                    f"unknown sampler {sampler!r}: use one of {', '.join(_SAMPLERS)} or a callable"
                )
            sampler_name, sample = sampler, _SAMPLERS[sampler]
        elif callable(sampler):
            sampler_name = getattr(sampler, "__qualname__", repr(sampler))
            sample = sampler
        else:
            raise BadParameterError(f"sampler must be a name or a callable, not {sampler!r}")
        if max_samples is None:
            max_samples = max(1000 * n_vertices, 10**6)
        tool_frame = getattr(scene, "tool_frame", None) or "tool0"
        rng = np.random.default_rng(seed)

        # 1. vertices
        vertices: list[np.ndarray] = []
        drawn = outside = in_collision = 0
        batch = max(64, n_vertices)
        while len(vertices) < n_vertices:
            if drawn >= max_samples:
                raise BadParameterError(
                    f"the {sampler_name!r} sampler found only {len(vertices)} valid vertices of "
                    f"{n_vertices} in {drawn} draws: is the sampling volume reachable and free?"
                )
            if sample in (_sample_joints, _sample_poses):
                candidates, n_drawn = sample(robot, scene, rng, batch, tool_frame)
            else:
                candidates, n_drawn = sample(robot, scene, rng, batch)
            candidates = np.asarray(candidates, dtype=float).reshape(-1, robot.nq)
            drawn += int(n_drawn)
            outside += int(n_drawn) - len(candidates)
            for q in candidates:
                if len(vertices) == n_vertices:
                    break
                if np.any(q < robot.lower) or np.any(q > robot.upper):
                    outside += 1
                elif _is_valid(collision_checker, q):
                    vertices.append(q)
                else:
                    in_collision += 1
        V = np.array(vertices)
        t1 = time.perf_counter()

        # 2. neighbours: unique undirected pairs, sorted
        k = min(k_neighbours, n_vertices - 1)
        tree = cKDTree(V)
        _, idx = tree.query(V, k=k + 1)
        rows = np.repeat(np.arange(n_vertices), k + 1)
        cols = idx.reshape(-1)
        mask = (cols != rows) & (cols < n_vertices)
        pairs = np.stack([np.minimum(rows, cols), np.maximum(rows, cols)], axis=1)[mask]
        pairs = np.unique(pairs, axis=0)  # sorted lexicographically
        t2 = time.perf_counter()

        # 3. edges
        weights = np.linalg.norm(V[pairs[:, 0]] - V[pairs[:, 1]], axis=1)
        if lazy:
            workers = 0
            verdicts = np.zeros((len(pairs), 4))
            verdicts[:, 0] = 1.0
            verdicts[:, 3] = np.nan
        else:
            if workers is not None and int(workers) < 1:
                raise BadParameterError(f"workers must be at least 1, got {workers!r}")
            verdicts, workers = _check_all(
                collision_checker, V, pairs, executor, progress, workers
            )
        t3 = time.perf_counter()

        graph = nx.Graph()
        graph.add_nodes_from(range(n_vertices))
        keep = verdicts[:, 0] > 0.5
        for (i, j), w, row in zip(pairs[keep], weights[keep], verdicts[keep], strict=True):
            graph.add_edge(
                int(i), int(j), weight=float(w), certified=not lazy,
                evaluations=int(row[1]), distance_queries=int(row[2]), min_clearance=float(row[3]),
            )
        stats = BuildStats(
            n_vertices=n_vertices,
            samples_drawn=drawn,
            rejected_outside_volume=outside,
            rejected_in_collision=in_collision,
            edges_tried=int(len(pairs)),
            edges_kept=int(graph.number_of_edges()),
            checks=int(verdicts[:, 1].sum()) if not lazy else 0,
            distance_queries=int(verdicts[:, 2].sum()) if not lazy else 0,
            time_sampling_s=t1 - t0,
            time_neighbours_s=t2 - t1,
            time_edges_s=t3 - t2,
            time_total_s=time.perf_counter() - t0,
            workers=workers,
            lazy=bool(lazy),
        )
        params = {
            "n_vertices": n_vertices,
            "k_neighbours": k_neighbours,
            "seed": int(seed),
            "sampler": sampler_name,
            "lazy": bool(lazy),
            "tool_frame": tool_frame,
            "checker": _checker_settings(collision_checker),
        }
        checksum = _checksum(_robot_fingerprint(robot), str(getattr(scene, "checksum", "")), params)
        return cls(robot, scene, collision_checker, V, graph, stats, params, checksum)

    # -------------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike) -> Path:
        """Write the roadmap to ``path`` (a ``.npz`` file), atomically.

        The data go to a temporary file beside ``path``, flushed to disk, then moved
        onto it with ``os.replace``: an interrupted save leaves the previous file intact.

        Returns:
            The path written.
        """
        path = Path(path)
        edges = sorted((min(u, v), max(u, v), d) for u, v, d in self.graph.edges(data=True))
        arrays = {
            "vertices": np.ascontiguousarray(self.vertices, dtype="<f8"),
            "edges": np.array([(u, v) for u, v, _ in edges], dtype="<i8").reshape(-1, 2),
            "weights": np.array([d["weight"] for *_, d in edges], dtype="<f8"),
            "certified": np.array([d["certified"] for *_, d in edges], dtype=bool),
            "evaluations": np.array([d["evaluations"] for *_, d in edges], dtype="<i8"),
            "distance_queries": np.array([d["distance_queries"] for *_, d in edges], dtype="<i8"),
            "min_clearance": np.array([d["min_clearance"] for *_, d in edges], dtype="<f8"),
        }
        meta = {
            "format": _FORMAT,
            "checksum": self.checksum,
            "robot": self.robot.name,
            "robot_fingerprint": _robot_fingerprint(self.robot),
            "scene": str(getattr(self.scene, "name", "")),
            "scene_checksum": str(getattr(self.scene, "checksum", "")),
            "params": self.params,
            "stats": asdict(self.stats),
        }
        meta["payload_sha256"] = _payload_hash(arrays, meta)
        buffer = io.BytesIO()
        np.savez(buffer, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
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

    @classmethod
    def load(cls, path: str | os.PathLike, robot, scene, collision_checker=None) -> Roadmap:
        """Read a roadmap written by :meth:`save`, for this robot and scene only.

        Args:
            path: the file.
            robot: the robot it must have been built for.
            scene: the scene it must have been built for.
            collision_checker: the checker for start/goal connections and lazy edges;
                default ``CollisionChecker(robot, scene)`` with the settings it was built
                with. Its settings must match those stored.

        Raises:
            RoadmapFileError: missing, truncated or corrupt file; or built for another
                robot, scene, or collision-checker setting.
        """
        path = Path(path)
        if not path.is_file():
            raise RoadmapFileError(f"roadmap file {str(path)!r} does not exist")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: np.array(data[name]) for name in data.files if name != "meta"}
                meta = json.loads(bytes(data["meta"]).decode())
        except (zipfile.BadZipFile, OSError, ValueError, KeyError, EOFError, UnicodeDecodeError) as exc:
            raise RoadmapFileError(
                f"roadmap file {str(path)!r} is truncated or corrupt ({type(exc).__name__}: {exc}); "
                "rebuild it"
            ) from None
        if meta.get("format") != _FORMAT:
            raise RoadmapFileError(
                f"{str(path)!r} is not a dvc_pin roadmap of format {_FORMAT!r} "
                f"(found {meta.get('format')!r})"
            )
        stored_hash = meta.pop("payload_sha256", None)
        if stored_hash != _payload_hash(arrays, meta):
            raise RoadmapFileError(f"roadmap file {str(path)!r} is corrupt (checksum mismatch); rebuild it")
        robot_fp = _robot_fingerprint(robot)
        if meta["robot_fingerprint"] != robot_fp:
            raise RoadmapFileError(
                f"roadmap {str(path)!r} was built for robot {meta['robot']!r}, not for this "
                f"{robot.name!r} (its model or joint limits differ); rebuild it for this robot"
            )
        scene_checksum = str(getattr(scene, "checksum", ""))
        if meta["scene_checksum"] != scene_checksum:
            raise RoadmapFileError(
                f"roadmap {str(path)!r} was built for scene {meta['scene']!r} "
                f"(checksum {meta['scene_checksum'][:12]}), not for scene "
                f"{getattr(scene, 'name', '?')!r} (checksum {scene_checksum[:12]}); rebuild it"
            )
        params = meta["params"]
        if collision_checker is None:
            from dvc_pin.collision import CollisionChecker

            settings = {k: v for k, v in params["checker"].items() if k in _CHECKER_SETTINGS}
            settings = {k: v for k, v in settings.items() if v is not None}
            collision_checker = CollisionChecker(robot, scene, **settings)
        if _checker_settings(collision_checker) != params["checker"]:
            raise RoadmapFileError(
                f"roadmap {str(path)!r} was certified with collision checker settings "
                f"{params['checker']}, not {_checker_settings(collision_checker)}"
            )
        if _checksum(robot_fp, scene_checksum, params) != meta["checksum"]:
            raise RoadmapFileError(f"roadmap file {str(path)!r} has an inconsistent checksum")
        graph = nx.Graph()
        graph.add_nodes_from(range(len(arrays["vertices"])))
        for (u, v), w, c, e, dq, mc in zip(
            arrays["edges"], arrays["weights"], arrays["certified"], arrays["evaluations"],
            arrays["distance_queries"], arrays["min_clearance"], strict=True,
        ):
            graph.add_edge(
                int(u), int(v), weight=float(w), certified=bool(c), evaluations=int(e),
                distance_queries=int(dq), min_clearance=float(mc),
            )
        stats = BuildStats(**meta["stats"])
        return cls(
            robot, scene, collision_checker, arrays["vertices"], graph, stats, params, meta["checksum"]
        )

    # ------------------------------------------------------------------ query
    def plan(
        self,
        q_start: Any,
        q_goal: Any,
        target: Any,
        visibility_checker,
        *,
        replan: str = "paper",
        k_connect: int | None = None,
        max_dijkstra_calls: int | None = None,
    ) -> PlanResult:
        """A path from ``q_start`` to ``q_goal`` that is collision-free and keeps ``target`` in view.

        Start and goal are joined to their ``k_connect`` nearest vertices by edges
        certified collision-free (at once for an eager roadmap, on first use for a lazy
        one). Then Dijkstra on the weights; each edge of the path, in order, is checked
        with ``visibility_checker.check(q_u, q_v, target)`` (and, if not yet certified,
        with the collision checker). A failing edge is hidden (infinite weight) and:

        - ``replan="paper"``: Dijkstra runs again from the failing edge's first vertex,
          the new path appended to the certified part (the paper's §IV). The new search
          may not revisit the certified part's earlier vertices, so the path stays simple
          (never retraces its steps); this is why the scheme is greedy and can dead-end:
          the vertex it restarts from may have no other way to the goal.
        - ``replan="restart"``: Dijkstra runs again from the start, keeping what was
          learnt (edges checked stay checked): complete over the roadmap.

        Args:
            q_start: the start configuration, within the joint limits.
            q_goal: the goal configuration, within the joint limits.
            target: the 3D point to keep in view, world frame [m].
            visibility_checker: a :class:`~dvc_pin.visibility.VisibilityChecker`.
            replan: ``"paper"`` or ``"restart"``.
            k_connect: neighbours start and goal are joined to (default ``k_neighbours``).
            max_dijkstra_calls: give up after this many searches (default: no limit; the
                search ends anyway, as every failure hides an edge).

        Returns:
            A :class:`PlanResult`; when no path exists, or the start or goal is in
            collision or does not see the target, ``success`` is False with a ``reason``.

        Raises:
            ConfigurationError: a start or goal of the wrong shape, not finite, or outside
                the joint limits.
            BadTargetError: a target that is not a finite 3-vector.
            BadParameterError: an unknown ``replan`` or a bad count.
        """
        t0 = time.perf_counter()
        robot = self.robot
        q_start = robot.check_q(q_start, within_limits=True, name="q_start")
        q_goal = robot.check_q(q_goal, within_limits=True, name="q_goal")
        target = np.asarray(target, dtype=float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise BadTargetError(f"target must be a finite 3-vector [m] in the world frame, got {target!r}")
        if replan not in ("paper", "restart"):
            raise BadParameterError(f"replan must be 'paper' or 'restart', got {replan!r}")
        k_connect = int(k_connect or self.params.get("k_neighbours", 10))
        if k_connect < 1:
            raise BadParameterError(f"k_connect must be at least 1, got {k_connect}")
        limit = np.inf if max_dijkstra_calls is None else int(max_dijkstra_calls)
        timings = {"connect": 0.0, "dijkstra": 0.0, "visibility": 0.0, "collision": 0.0}
        checker = self.collision_checker

        def fail(reason: str, **kw) -> PlanResult:
            timings["total"] = time.perf_counter() - t0
            base = {
                "success": False, "waypoints": np.empty((0, robot.nq)), "nodes": (),
                "edge_visibility": (), "edge_collision": (), "checked": (), "dijkstra_calls": 0,
                "edges_rejected": 0, "timings": timings, "reason": reason, "replan": replan,
            }
            base.update(kw)
            return PlanResult(**base)

        for name, q in (("start", q_start), ("goal", q_goal)):
            if not _is_valid(checker, q):
                detail = ""
                if hasattr(checker, "clearance"):
                    try:
                        distance, pair = checker.clearance(q)
                        detail = f" ({' / '.join(map(str, pair))}, distance {distance:.4g} m)"
                    except Exception:  # noqa: BLE001 - the detail is optional
                        detail = ""
                return fail(f"the {name} configuration is in collision{detail}")
            if not visibility_checker.is_visible(q, target):
                return fail(
                    f"the target {np.round(target, 4).tolist()} is not visible at the {name} "
                    "configuration (behind the camera or outside the image)"
                )

        q_of = {self.START: q_start, self.GOAL: q_goal}
        graph = self.graph
        checked: list[EdgeVerdict] = []
        visibility_cache: dict[tuple[int, int], Any] = {}
        query_collision: dict[tuple[int, int], Any] = {}
        rejected: set[tuple[int, int]] = set()

        def key(u: int, v: int) -> tuple[int, int]:
            return (u, v) if u <= v else (v, u)

        def q_node(n: int) -> np.ndarray:
            return q_of[n] if n < 0 else self.vertices[n]

        def certify_collision(u: int, v: int, kind: str = "collision") -> bool:
            t = time.perf_counter()
            result = checker.check(q_node(u), q_node(v))
            timings["collision"] += time.perf_counter() - t
            ok = bool(result.collision_free)
            query_collision[key(u, v)] = result
            checked.append(EdgeVerdict(u, v, kind, ok, int(getattr(result, "evaluations", 0)),
                                       "" if ok else str(getattr(result, "reason", ""))))
            return ok

        # connect start and goal
        t = time.perf_counter()
        try:
            for end in (self.START, self.GOAL):
                _, idx = self._tree.query(q_of[end], k=min(k_connect, len(self.vertices)))
                for n in np.atleast_1d(idx):
                    n = int(n)
                    if self.lazy:
                        ok, certified = True, False
                    else:
                        ok, certified = certify_collision(end, n, "connect"), True
                    if ok:
                        w = float(np.linalg.norm(q_of[end] - self.vertices[n]))
                        graph.add_edge(end, n, weight=w, certified=certified, evaluations=0,
                                       distance_queries=0, min_clearance=float("nan"))
            timings["connect"] = time.perf_counter() - t
            return self._search(
                q_node, key, certify_collision, checked, visibility_cache, query_collision,
                rejected, target, visibility_checker, replan, limit, timings, t0, fail,
            )
        finally:
            for end in (self.START, self.GOAL):
                if graph.has_node(end):
                    graph.remove_node(end)

    def _search(self, q_node, key, certify_collision, checked, visibility_cache, query_collision,
                rejected, target, visibility_checker, replan, limit, timings, t0, fail):
        graph = self.graph
        robot = self.robot
        calls = 0
        START, GOAL = self.START, self.GOAL

        # replan="paper": the certified prefix is kept, so the search from its last vertex
        # may not pass through the prefix's other vertices (the path stays simple).
        blocked: set[int] = set()

        def weight(u, v, d):
            if key(u, v) in rejected or u in blocked or v in blocked:
                return None
            return d["weight"]

        prefix: list[int] = [START]
        current = START
        while True:
            if calls >= limit:
                return fail(f"gave up after {calls} Dijkstra calls (max_dijkstra_calls)",
                            dijkstra_calls=calls, edges_rejected=len(rejected), checked=tuple(checked))
            t = time.perf_counter()
            calls += 1
            try:
                path = nx.dijkstra_path(graph, current, GOAL, weight=weight)
            except nx.NetworkXNoPath:
                timings["dijkstra"] += time.perf_counter() - t
                if current == START:
                    why = (f"no path of the roadmap is collision-free and keeps the target in view "
                           f"({len(rejected)} edges rejected)")
                else:
                    why = (f"dead end at roadmap vertex {current}: no path from it to the goal "
                           f"avoids the {len(rejected)} rejected edges (replan='paper' restarts "
                           "from the failing edge's first vertex; replan='restart' is complete)")
                return fail(why, dijkstra_calls=calls, edges_rejected=len(rejected),
                            checked=tuple(checked))
            timings["dijkstra"] += time.perf_counter() - t
            failed_at = None
            for u, v in zip(path[:-1], path[1:], strict=True):
                k = key(u, v)
                if k not in visibility_cache:
                    t = time.perf_counter()
                    result = visibility_checker.check(q_node(u), q_node(v), target)
                    timings["visibility"] += time.perf_counter() - t
                    visibility_cache[k] = result
                    checked.append(EdgeVerdict(u, v, "visibility", bool(result.visible),
                                               int(getattr(result, "evaluations", 0)),
                                               "" if result.visible else str(getattr(result, "reason", ""))))
                ok = bool(visibility_cache[k].visible)
                if ok and not graph.edges[u, v]["certified"]:
                    ok = certify_collision(u, v)
                    if ok:
                        graph.edges[u, v]["certified"] = True
                        r = query_collision[k]
                        graph.edges[u, v]["evaluations"] = int(getattr(r, "evaluations", 0))
                        graph.edges[u, v]["distance_queries"] = int(getattr(r, "distance_queries", 0))
                        graph.edges[u, v]["min_clearance"] = _min_clearance(r)
                    elif u >= 0 and v >= 0:
                        graph.remove_edge(u, v)  # LazyPRM: a colliding edge leaves the roadmap
                if not ok:
                    rejected.add(k)
                    failed_at = u
                    break
            if failed_at is None:
                if replan == "paper":
                    nodes = prefix[:-1] + path
                else:
                    nodes = path
                break
            if replan == "paper":
                cut = path.index(failed_at)
                prefix = prefix[:-1] + path[: cut + 1]
                blocked = set(prefix[:-1])
                current = failed_at
            # restart: current stays START
        edges = list(zip(nodes[:-1], nodes[1:], strict=True))
        edge_collision = []
        for u, v in edges:
            k = key(u, v)
            if k in query_collision:
                r = query_collision[k]
                edge_collision.append(EdgeCollision(
                    True, int(getattr(r, "evaluations", 0)), int(getattr(r, "distance_queries", 0)),
                    _min_clearance(r), "query", r))
            else:
                d = graph.edges[u, v]
                edge_collision.append(EdgeCollision(True, d["evaluations"], d["distance_queries"],
                                                    d["min_clearance"], "build"))
        timings["total"] = time.perf_counter() - t0
        return PlanResult(
            success=True,
            waypoints=np.array([q_node(n) for n in nodes]).reshape(-1, robot.nq),
            nodes=tuple(int(n) for n in nodes),
            edge_visibility=tuple(visibility_cache[key(u, v)] for u, v in edges),
            edge_collision=tuple(edge_collision),
            checked=tuple(checked),
            dijkstra_calls=calls,
            edges_rejected=len(rejected),
            timings=timings,
            reason="",
            replan=replan,
        )


def _check_all(checker, V: np.ndarray, pairs: np.ndarray, executor, progress: bool, workers=None):
    """Certify every candidate edge; rows in edge order. Returns (verdicts, workers)."""
    n = len(pairs)
    verdicts = np.zeros((n, 4))
    if n == 0:
        return verdicts, 0
    chunks = [(s, min(s + _CHUNK, n)) for s in range(0, n, _CHUNK)]
    own_pool = executor is None
    if own_pool:
        workers = int(workers or os.cpu_count() or 1)
        if workers > 1:
            executor = cf.ProcessPoolExecutor(
                max_workers=workers, initializer=_init_worker, initargs=(checker,)
            )
        else:
            executor = SerialExecutor()
    else:
        workers = getattr(executor, "_max_workers", 1) or 1
    from tqdm.auto import tqdm

    blob = token = None
    try:
        futures = {}
        for s, e in chunks:
            qa, qb = V[pairs[s:e, 0]], V[pairs[s:e, 1]]
            if own_pool and isinstance(executor, cf.ProcessPoolExecutor):
                future = executor.submit(_check_chunk_in_worker, qa, qb)
            elif isinstance(executor, SerialExecutor):
                future = executor.submit(_check_segments, checker, qa, qb)
            else:  # a caller's executor: ship the pickled checker, unpickled once per worker
                if blob is None:
                    blob = pickle.dumps(checker, protocol=pickle.HIGHEST_PROTOCOL)
                    token = hashlib.sha256(blob).hexdigest()[:16]
                future = executor.submit(_check_chunk_cached, token, blob, qa, qb)
            futures[future] = (s, e)
        with tqdm(total=n, desc="certifying edges", unit="edge", disable=not progress,
                  leave=False) as bar:
            for future in cf.as_completed(futures):
                s, e = futures[future]
                verdicts[s:e] = future.result()
                bar.update(e - s)
    finally:
        if own_pool:
            executor.shutdown(wait=True, cancel_futures=True)
    return verdicts, int(workers)


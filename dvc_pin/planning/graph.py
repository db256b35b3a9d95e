"""The roadmap's graph: candidate edges, the networkx graph of kept edges, its arrays.

Nodes are vertex ids ``0..N-1`` (rows of the vertex array). Each edge carries
``weight`` (‖v_i − v_j‖), ``certified`` (False only for a lazy edge not yet checked),
and its collision certificate's ``evaluations``, ``distance_queries`` and
``clearance_lower_bound`` [m] (nan when unknown).
"""

from __future__ import annotations

from collections.abc import Mapping

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from dvc_pin.planning.protocols import SegmentCollision, clearance_lower_bound

__all__ = [
    "candidate_pairs",
    "edge_graph",
    "graph_from_arrays",
    "graph_to_arrays",
    "settle_lazy_edges",
    "unchecked_verdicts",
]


def candidate_pairs(vertices: np.ndarray, k_neighbours: int) -> np.ndarray:
    """Unique undirected pairs ``(i < j)`` of k-nearest neighbours, sorted lexicographically."""
    n = len(vertices)
    k = min(k_neighbours, n - 1)
    _, idx = cKDTree(vertices).query(vertices, k=k + 1)
    rows = np.repeat(np.arange(n), k + 1)
    cols = idx.reshape(-1)
    mask = (cols != rows) & (cols < n)
    rows, cols = rows[mask], cols[mask]
    # one integer key per pair, i n + j: its order is the pairs' lexicographic one
    keys = np.unique(np.minimum(rows, cols) * n + np.maximum(rows, cols))
    return np.stack(np.divmod(keys, n), axis=1)


def unchecked_verdicts(n_edges: int) -> np.ndarray:
    """Verdict rows for edges left to be checked on first use (lazy): kept, no figures."""
    verdicts = np.zeros((n_edges, 4))
    verdicts[:, 0] = 1.0
    verdicts[:, 3] = np.nan
    return verdicts


def edge_graph(
    n_vertices: int, pairs: np.ndarray, weights: np.ndarray, verdicts: np.ndarray, *, certified: bool
) -> nx.Graph:
    """The graph of the candidate edges whose verdict row says kept, in ``pairs`` order.

    Args:
        n_vertices: nodes ``0..n_vertices-1``.
        pairs: ``(E, 2)`` candidate edges.
        weights: ``(E,)`` their lengths.
        verdicts: ``(E, 4)`` rows (kept as 0/1, evaluations, distance queries, min clearance),
            as :func:`dvc_pin.planning.parallel.certify_edges` returns them.
        certified: whether the kept edges are certified (False for a lazy roadmap).
    """
    graph = nx.Graph()
    graph.add_nodes_from(range(n_vertices))
    keep = verdicts[:, 0] > 0.5
    rows = verdicts[keep]
    _add_edges(graph, pairs[keep], weights[keep], np.full(len(rows), certified), rows[:, 1], rows[:, 2],
               rows[:, 3])
    return graph


def graph_to_arrays(vertices: np.ndarray, graph: nx.Graph) -> dict[str, np.ndarray]:
    """The vertices and the edges (sorted, ``u < v``) with their attributes, as arrays."""
    edges = sorted((min(u, v), max(u, v), d) for u, v, d in graph.edges(data=True))
    return {
        "vertices": np.ascontiguousarray(vertices, dtype="<f8"),
        "edges": np.array([(u, v) for u, v, _ in edges], dtype="<i8").reshape(-1, 2),
        "weights": np.array([d["weight"] for *_, d in edges], dtype="<f8"),
        "certified": np.array([d["certified"] for *_, d in edges], dtype=bool),
        "evaluations": np.array([d["evaluations"] for *_, d in edges], dtype="<i8"),
        "distance_queries": np.array([d["distance_queries"] for *_, d in edges], dtype="<i8"),
        "clearance_lower_bound": np.array([d["clearance_lower_bound"] for *_, d in edges], dtype="<f8"),
    }


def weighted_edges(graph: nx.Graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The graph's edges as arrays ``(u, v, weight)``, remembered in ``graph.graph``.

    Recomputed when the node or edge count differs from the remembered one, and dropped
    by the planner's own changes to the graph (:func:`settle_lazy_edges`,
    :func:`~dvc_pin.planning.dynamic.commit_vertices`), so it is the graph's as it is.
    """
    counts = (graph.number_of_nodes(), graph.number_of_edges())
    have = graph.graph.get("_weighted_edges")
    if have is None or have[0] != counts:
        n = counts[1]
        uvw = np.fromiter(((u, v, d["weight"]) for u, v, d in graph.edges(data=True)),
                          dtype=np.dtype((float, 3)), count=n).reshape(n, 3)
        have = graph.graph["_weighted_edges"] = (
            counts, (uvw[:, 0].astype(np.int64), uvw[:, 1].astype(np.int64), uvw[:, 2].copy()))
    return have[1]


def graph_from_arrays(arrays: dict[str, np.ndarray]) -> nx.Graph:
    """The graph :func:`graph_to_arrays` wrote: nodes ``0..N-1``, edges in file order."""
    graph = nx.Graph()
    graph.add_nodes_from(range(len(arrays["vertices"])))
    _add_edges(graph, arrays["edges"], arrays["weights"], arrays["certified"], arrays["evaluations"],
               arrays["distance_queries"], arrays["clearance_lower_bound"])
    return graph


def _add_edges(graph: nx.Graph, ends, weights, certified, evaluations, queries, clearances) -> None:
    """Edges ``ends[k]`` with their attributes (plain Python values), in order, in one call."""
    ends = np.asarray(ends, dtype=np.int64).reshape(-1, 2)
    columns = (ends[:, 0].tolist(), ends[:, 1].tolist(), np.asarray(weights, float).tolist(),
               np.asarray(certified, bool).tolist(), np.asarray(evaluations).astype(np.int64).tolist(),
               np.asarray(queries).astype(np.int64).tolist(), np.asarray(clearances, float).tolist())
    graph.add_edges_from(
        (u, v, {"weight": w, "certified": c, "evaluations": e, "distance_queries": q,
                "clearance_lower_bound": m})
        for u, v, w, c, e, q, m in zip(*columns, strict=True)
    )


def settle_lazy_edges(graph: nx.Graph, verdicts: Mapping[tuple[int, int], SegmentCollision]) -> None:
    """Mark unchecked edges certified, or remove them, by their collision verdicts.

    Only edges of ``graph`` with ``certified`` False are touched (see
    :meth:`~dvc_pin.planning.Roadmap.commit_lazy_edges`, which holds the lock). The
    remembered :func:`weighted_edges` arrays are dropped only when an edge is removed:
    marking an edge certified changes neither its ends nor its weight.
    """
    for (u, v), verdict in verdicts.items():
        if u < 0 or v < 0 or not graph.has_edge(u, v):
            continue
        data = graph.edges[u, v]
        if data["certified"]:
            continue
        if verdict.collision_free:
            data["certified"] = True
            data["evaluations"] = int(verdict.evaluations)
            data["distance_queries"] = int(verdict.distance_queries)
            data["clearance_lower_bound"] = clearance_lower_bound(verdict)
        else:
            graph.graph.pop("_weighted_edges", None)
            graph.remove_edge(u, v)  # LazyPRM: a colliding edge leaves the roadmap

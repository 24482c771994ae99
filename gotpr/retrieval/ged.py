"""Graph edit distance baseline.

Scores a text graph against map graphs with networkx's exact GED search
(``networkx.graph_edit_distance``) cut off by a per-pair timeout. Costs:

- node substitution ``1 - sim`` (clipped to [0, 1]), 0 for equal normalised
  labels; the observer substitutes only for the observer (0), anything else
  costs 1;
- edge substitution 0 for the same relation, 0.5 when either is ``near``,
  1 otherwise; node and edge insertion and deletion 1.

Edges are stored in a directed graph in one canonical orientation
(``south``/``west`` flipped to ``north``/``east`` of the other node), so "A
north of B" and "B south of A" are the same edge. A ``near`` edge keeps its
given orientation: matched against a directional edge pointing the other way
it costs a deletion and an insertion (a limit of edge costs that see no node
mapping).

Before the search a bipartite upper bound (Riesen and Bunke: optimal node
assignment, then the exact cost of the edges it implies) is computed; it
prunes the search and is the answer when the timeout strikes before the
search finds anything better. networkx starts its clock only after building its
cost matrices, so that set-up time is estimated and taken off the budget
(and the search skipped when the set-up alone would eat most of it): one pair
stays within about the timeout.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import networkx as nx
import numpy as np
from scipy.optimize import linear_sum_assignment

from gotpr import cancel
from gotpr.labels.normalize import normalize_label
from gotpr.scene.geometry import NEAR, OPPOSITE
from gotpr.scene.graph import SceneGraph

SimFn = Callable[[Sequence[str], Sequence[str]], np.ndarray]

#: Cost of substituting an edge of one relation by one of another.
_NEAR_SUBST_COST = 0.5

#: Seconds per cost-matrix element networkx spends before its timeout clock starts.
_SETUP_S_PER_CELL = 150e-9

_CANONICAL = {"south": "north", "west": "east"}


def exact_similarity(labels_a: Sequence[str], labels_b: Sequence[str]) -> np.ndarray:
    """1 where normalised labels are equal, else 0; a model-free ``sim_fn``."""
    na = np.array([normalize_label(s) for s in labels_a], dtype=object)
    nb = np.array([normalize_label(s) for s in labels_b], dtype=object)
    return (na[:, None] == nb[None, :]).astype(np.float32)


def canonical_edges(graph: SceneGraph) -> dict[tuple[int, int], str]:
    """Edges in canonical orientation, one per node pair (a direction beats near)."""
    out: dict[tuple[int, int], str] = {}
    for src, dst, rel in graph.edges:
        if src == dst:
            continue
        if rel in _CANONICAL:
            src, dst, rel = dst, src, OPPOSITE[rel]
        existing = (src, dst) if (src, dst) in out else (dst, src) if (dst, src) in out else None
        if existing is not None:
            if out[existing] != NEAR or rel == NEAR:
                continue  # keep the first direction; a direction beats near
            del out[existing]
        out[(src, dst)] = rel
    return out


def _to_networkx(graph: SceneGraph) -> nx.DiGraph:
    """The graph as a DiGraph: node attr ``i`` (position), edge attr ``relation``."""
    g = nx.DiGraph()
    g.add_nodes_from((i, {"i": i}) for i in range(graph.n_nodes))
    g.add_edges_from((s, d, {"relation": r}) for (s, d), r in canonical_edges(graph).items())
    return g


def _edge_cost(rel_a: str, rel_b: str) -> float:
    """Substitution cost of an edge with relation ``rel_a`` by one with ``rel_b``."""
    if rel_a == rel_b:
        return 0.0
    if NEAR in (rel_a, rel_b):
        return _NEAR_SUBST_COST
    return 1.0


def node_costs(text_graph: SceneGraph, map_graph: SceneGraph, sim: np.ndarray) -> np.ndarray:
    """Node substitution costs ``(n_text, n_map)`` from a similarity matrix."""
    cost = np.clip(1.0 - np.asarray(sim, dtype=np.float64), 0.0, 1.0)
    same = exact_similarity(text_graph.labels, map_graph.labels) > 0
    cost[same] = 0.0
    obs_a = np.zeros(text_graph.n_nodes, dtype=bool)
    obs_b = np.zeros(map_graph.n_nodes, dtype=bool)
    if text_graph.observer is not None:
        obs_a[text_graph.observer] = True
    if map_graph.observer is not None:
        obs_b[map_graph.observer] = True
    cost[obs_a[:, None] != obs_b[None, :]] = 1.0
    cost[obs_a[:, None] & obs_b[None, :]] = 0.0
    return cost


def bipartite_distance(
    node_cost: np.ndarray,
    edges_a: dict[tuple[int, int], str],
    edges_b: dict[tuple[int, int], str],
) -> float:
    """Edit cost of the node mapping that is optimal on node costs alone.

    An upper bound on the exact distance (a valid edit path's cost).
    """
    n, m = node_cost.shape
    big = 1e6
    c = np.zeros((n + m, n + m))
    c[:n, :m] = node_cost
    c[:n, m:] = big
    c[n:, :m] = big
    c[np.arange(n), m + np.arange(n)] = 1.0  # delete text node
    c[n + np.arange(m), np.arange(m)] = 1.0  # insert map node
    rows, cols = linear_sum_assignment(c)
    mapping = {int(r): int(q) for r, q in zip(rows, cols, strict=True) if r < n and q < m}
    total = float(c[rows, cols].sum())
    matched_b: set[tuple[int, int]] = set()
    for (s, d), rel in edges_a.items():
        key = (mapping.get(s, -1), mapping.get(d, -1))
        if key in edges_b:
            total += _edge_cost(rel, edges_b[key])
            matched_b.add(key)
        else:
            total += 1.0
    return total + (len(edges_b) - len(matched_b))


def _setup_estimate_s(n1: int, n2: int, e1: int, e2: int) -> float:
    """Seconds networkx spends building its cost matrices (before its clock runs).

    Its set-up fills ``(n1 + n2)**2`` and ``(e1 + e2)**2`` matrices element by
    element in Python; :data:`_SETUP_S_PER_CELL` is a conservative per-element
    time.
    """
    return _SETUP_S_PER_CELL * ((n1 + n2) ** 2 + (e1 + e2) ** 2)


def ged_distance(
    text_graph: SceneGraph,
    map_graph: SceneGraph,
    sim: np.ndarray,
    timeout_s: float = 0.05,
) -> float:
    """Graph edit distance under the module's costs, best found within the timeout.

    Parameters
    ----------
    text_graph, map_graph
        The two graphs.
    sim
        Label similarity ``(text_graph.n_nodes, map_graph.n_nodes)``.
    timeout_s
        Search budget in seconds; ``<= 0`` returns the bipartite bound alone.
    """
    start = time.perf_counter()
    cost = node_costs(text_graph, map_graph, sim)
    ea, eb = canonical_edges(text_graph), canonical_edges(map_graph)
    bound = bipartite_distance(cost, ea, eb)
    if timeout_s <= 0 or bound == 0.0:
        return bound
    setup_s = _setup_estimate_s(cost.shape[0], cost.shape[1], len(ea), len(eb))
    budget = timeout_s - (time.perf_counter() - start) - setup_s
    if budget < timeout_s / 4:
        return bound  # networkx's set-up alone would eat the budget
    g1, g2 = _to_networkx(text_graph), _to_networkx(map_graph)
    found = nx.graph_edit_distance(
        g1,
        g2,
        node_subst_cost=lambda a, b: cost[a["i"], b["i"]],
        edge_subst_cost=lambda a, b: _edge_cost(a["relation"], b["relation"]),
        upper_bound=bound + 1e-9,
        timeout=budget,
    )
    return bound if found is None else min(float(found), bound)


def _max_distance(text_graph: SceneGraph, map_graph: SceneGraph) -> float:
    """Cost of deleting one graph entirely and inserting the other."""
    return float(
        text_graph.n_nodes + len(canonical_edges(text_graph))
        + map_graph.n_nodes + len(canonical_edges(map_graph))
    )


def ged_score(
    text_graph: SceneGraph,
    map_graph: SceneGraph,
    sim_fn: SimFn | None = None,
    timeout_s: float = 0.05,
) -> float:
    """Similarity score from the edit distance: ``1 - distance / max_distance``.

    Parameters
    ----------
    text_graph, map_graph
        The two graphs.
    sim_fn
        ``sim_fn(labels_a, labels_b) -> (n, m)`` similarity matrix, for
        instance a :class:`gotpr.labels.similarity.Similarity`; default
        :func:`exact_similarity`.
    timeout_s
        Per-pair search budget in seconds.

    Returns
    -------
    float
        In [0, 1], higher is better, 1 for identical graphs.
    """
    sim_fn = sim_fn or exact_similarity
    sim = sim_fn(text_graph.labels, map_graph.labels)
    dist = ged_distance(text_graph, map_graph, sim, timeout_s)
    return 1.0 - dist / max(_max_distance(text_graph, map_graph), 1.0)


def rank_ged(
    text_graph: SceneGraph,
    map_graphs: Sequence[SceneGraph],
    sim_fn: SimFn | None = None,
    timeout_s: float = 0.05,
    k: int | None = None,
) -> tuple[list, np.ndarray]:
    """Rank map graphs by :func:`ged_score` against one text graph.

    The similarity of the text labels to every distinct map label is computed
    in one ``sim_fn`` call.

    Returns
    -------
    keys, scores
        Map graph keys and scores, best first (ties in input order), at most
        ``k`` of them.
    """
    sim_fn = sim_fn or exact_similarity
    distinct = list(dict.fromkeys(lab for g in map_graphs for lab in g.labels))
    column = {lab: j for j, lab in enumerate(distinct)}
    sim_all = np.asarray(sim_fn(text_graph.labels, distinct)) if distinct else None
    scores = np.empty(len(map_graphs), dtype=np.float64)
    for idx, g in enumerate(map_graphs):
        cancel.check()  # a request's budget or its client's hang-up stops it between pairs
        if sim_all is None or not g.labels:
            sim = np.zeros((text_graph.n_nodes, g.n_nodes))
        else:
            sim = sim_all[:, [column[lab] for lab in g.labels]]
        dist = ged_distance(text_graph, g, sim, timeout_s)
        scores[idx] = 1.0 - dist / max(_max_distance(text_graph, g), 1.0)
    order = np.argsort(-scores, kind="stable")
    if k is not None:
        order = order[:k]
    return [map_graphs[i].key for i in order], scores[order]


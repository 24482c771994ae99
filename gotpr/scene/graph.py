"""The in-memory scene graph shared by map cells and parsed text.

Edge convention, for map and text alike: an edge ``(src, dst, relation)``
reads "src is <relation> of dst" ("the parking (src) is north of the school
(dst)"). ``near`` is undirected. A graph may hold one observer node (the
person describing the scene, or the cell's reference point on the map side);
its edges read "node is <relation> of the observer".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

OBSERVER_LABEL = "observer"


@dataclass(frozen=True)
class FineRelation:
    """A relation finer than the edges' vocabulary (:data:`gotpr.scene.geometry.FINE_RELATIONS`).

    ``figure`` is <kind> of ``grounds``: "across" (one ground: a street lies between
    them), "corner" (one or two grounds: where two streets meet, or an object's corner),
    "between" (one ground with several members, "between the houses", or two). ``via``
    is the line crossed when the text names it ("the pool is across Schaanerstrasse":
    figure pool, grounds the observer, via the street). The same pairs are in the
    graph's edges as ``near``.
    """

    kind: str
    figure: int
    grounds: tuple[int, ...]
    via: int | None = None

    def to_json(self) -> dict:
        return {"kind": self.kind, "figure": self.figure, "grounds": list(self.grounds),
                "via": self.via}


@dataclass
class SceneGraph:
    """Labels and relation edges of one scene.

    Attributes
    ----------
    labels
        One label per node, node ids are list positions.
    edges
        ``(src, dst, relation)`` triples, "src is <relation> of dst".
    observer
        Index of the observer node in ``labels``, or None.
    key
        The cell id or query id the graph belongs to.
    distances
        Distances from the observer the text states, by node id.
    """

    labels: list[str]
    edges: list[tuple[int, int, str]] = field(default_factory=list)
    observer: int | None = None
    key: object = None
    #: Stated distances from the observer, by node id ("about 30 m north": 30.0).
    distances: dict[int, float] = field(default_factory=dict)
    #: Relations finer than the edges' vocabulary, each also in ``edges`` as ``near``.
    fine: list[FineRelation] = field(default_factory=list)

    @property
    def n_nodes(self) -> int:
        return len(self.labels)

    def object_labels(self) -> list[str]:
        """Labels of all nodes but the observer."""
        return [lab for i, lab in enumerate(self.labels) if i != self.observer]

    def to_json(self) -> dict:
        """``{"nodes": [{id, label, observer}], "edges": [{src, dst, relation}],
        "fine": [{kind, figure, grounds, via}]}`` (CLI, HTTP)."""
        return {
            "nodes": [{"id": i, "label": lab, "observer": i == self.observer}
                      for i, lab in enumerate(self.labels)],
            "edges": [{"src": s, "dst": d, "relation": r} for s, d, r in self.edges],
            "fine": [f.to_json() for f in self.fine],
        }


def text_graphs_from_tables(nodes, edges) -> dict[str, SceneGraph]:
    """Rebuild parsed text graphs from ``text_nodes`` / ``text_edges`` rows, by query id."""
    graphs: dict[str, SceneGraph] = {}
    for qid, g in nodes.sort_values(["query_id", "node_id"]).groupby("query_id", sort=False):
        observer = g.index[g["is_observer"].to_numpy()]
        obs = int(g.loc[observer[0], "node_id"]) if len(observer) else None
        dist = {}
        if "dist_m" in g.columns:
            known = g[g["dist_m"].notna()]
            dist = dict(zip(known["node_id"].astype(int), known["dist_m"].astype(float),
                            strict=True))
        graphs[qid] = SceneGraph(labels=g["label"].tolist(), observer=obs, key=qid,
                                 distances=dist)
    for qid, g in edges.groupby("query_id", sort=False):
        if qid in graphs:
            graphs[qid].edges = list(zip(g["src"].tolist(), g["dst"].tolist(),
                                         g["relation"].tolist(), strict=True))
    return graphs


def graphs_to_tables(city: str, query_ids: Sequence[str], results: Sequence
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Flatten parsed graphs into the ``text_nodes`` and ``text_edges`` tables.

    The inverse of :func:`text_graphs_from_tables`.

    Parameters
    ----------
    city
        City the descriptions belong to.
    query_ids
        One query id per result.
    results
        Parse results (anything with a ``graph`` attribute, such as
        :class:`gotpr.text.parse.ParseResult`) or bare :class:`SceneGraph`,
        aligned with ``query_ids``.

    Returns
    -------
    (text_nodes, text_edges)
        DataFrames with exactly the columns of :data:`gotpr.store.schema.TEXT_NODES`
        and :data:`gotpr.store.schema.TEXT_EDGES`, in that order.
    """
    import pandas as pd

    from gotpr.store.schema import TEXT_EDGES, TEXT_NODES

    if len(query_ids) != len(results):
        raise ValueError(f"{len(query_ids)} query ids for {len(results)} results")
    node_rows: list[tuple] = []
    edge_rows: list[tuple] = []
    for qid, res in zip(query_ids, results, strict=True):
        graph = res if isinstance(res, SceneGraph) else res.graph
        for node_id, label in enumerate(graph.labels):
            node_rows.append((city, str(qid), node_id, label, node_id == graph.observer,
                              graph.distances.get(node_id)))
        for src, dst, rel in graph.edges:
            edge_rows.append((city, str(qid), src, dst, rel))
    nodes = pd.DataFrame(node_rows, columns=TEXT_NODES.names)
    edges = pd.DataFrame(edge_rows, columns=TEXT_EDGES.names)
    nodes = nodes.astype({"city": object, "query_id": object, "node_id": "int32",
                          "label": object, "is_observer": bool, "dist_m": "float32"})
    edges = edges.astype({"city": object, "query_id": object, "src": "int32",
                          "dst": "int32", "relation": object})
    return nodes, edges

"""The in-memory scene graph shared by map cells and parsed text.

Edge convention, for map and text alike: an edge ``(src, dst, relation)``
reads "src is <relation> of dst" ("the parking (src) is north of the school
(dst)"). ``near`` is undirected. A graph may hold one observer node (the
person describing the scene, or the cell's reference point on the map side);
its edges read "node is <relation> of the observer".
"""

from __future__ import annotations

from dataclasses import dataclass, field

OBSERVER_LABEL = "observer"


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

    @property
    def n_nodes(self) -> int:
        return len(self.labels)

    def object_labels(self) -> list[str]:
        """Labels of all nodes but the observer."""
        return [lab for i, lab in enumerate(self.labels) if i != self.observer]

    def to_json(self) -> dict:
        """``{"nodes": [{id, label, observer}], "edges": [{src, dst, relation}]}`` (CLI, HTTP)."""
        return {
            "nodes": [{"id": i, "label": lab, "observer": i == self.observer}
                      for i, lab in enumerate(self.labels)],
            "edges": [{"src": s, "dst": d, "relation": r} for s, d, r in self.edges],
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

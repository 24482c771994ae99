"""Parse quality: how well text scene graphs recover the generator's truth.

Each ``descriptions`` row carries the ground truth the text was rendered
from: ``truth_nodes`` (JSON list of ``{"id", "label", "surface"}``, where
``surface`` is the phrase written in the text) and ``truth_edges`` (JSON list
of ``{"src", "dst", "relation"}``, id -1 being the observer).

Matching, per description:

* Labels: a parsed object label matches a truth node when, after
  normalisation (case-folded, accents and punctuation removed, articles
  dropped), it equals the node's surface phrase or one is a contiguous token
  run of the other ("Westpac branch" ~ "branch"). The node's map label is
  used when it has no surface. Pairs are assigned greedily one-to-one,
  exact matches first, then in text order.
* Relations: a parsed edge ``(src, dst, rel)`` matches a truth edge when both
  endpoints map to the truth nodes matched above (the parsed observer maps to
  -1) and the relation is equal, or the edge is the reverse one with the
  opposite relation (``near`` is its own opposite, so it is undirected).

Scores are micro-averaged over a tier's descriptions (total matches over
total parsed or total truth items); a score with a zero denominator is NaN.
"""

from __future__ import annotations

import json
import re
import unicodedata
from collections.abc import Sequence

import pandas as pd

from gotpr.scene.geometry import NEAR, OPPOSITE
from gotpr.scene.graph import SceneGraph

COLUMNS = [
    "tier",
    "n_descriptions",
    "label_precision",
    "label_recall",
    "relation_precision",
    "relation_recall",
    "empty_graphs",
]

#: Articles dropped before labels are compared (here and in label normalisation).
ARTICLES = frozenset({"a", "an", "the"})
_NON_WORD = re.compile(r"[^\w]+")
_OBSERVER_ID = -1


def parse_quality(descriptions_df: pd.DataFrame, results: Sequence) -> pd.DataFrame:
    """Label and relation precision/recall of parsed graphs, per tier.

    Parameters
    ----------
    descriptions_df
        Rows of the ``descriptions`` table (needs ``tier``, ``truth_nodes``,
        ``truth_edges``), in the same order as ``results``.
    results
        One :class:`gotpr.text.parse.ParseResult` or :class:`SceneGraph` per row.

    Returns
    -------
    pandas.DataFrame
        One row per tier (sorted) with the columns in :data:`COLUMNS`.
        ``empty_graphs`` counts descriptions whose graph has no object node.
    """
    if len(descriptions_df) != len(results):
        raise ValueError(f"{len(descriptions_df)} descriptions for {len(results)} results")
    totals: dict[str, dict[str, int]] = {}
    for row, res in zip(descriptions_df.itertuples(index=False), results, strict=True):
        graph = res if isinstance(res, SceneGraph) else res.graph
        counts = _score_one(graph, _load(row.truth_nodes), _load(row.truth_edges))
        tier_totals = totals.setdefault(str(row.tier), dict.fromkeys(counts, 0) | {"n": 0})
        tier_totals["n"] += 1
        for key, value in counts.items():
            tier_totals[key] += value
    rows = []
    for tier in sorted(totals):
        t = totals[tier]
        rows.append(
            {
                "tier": tier,
                "n_descriptions": t["n"],
                "label_precision": _ratio(t["label_hits"], t["parsed_labels"]),
                "label_recall": _ratio(t["label_hits"], t["truth_labels"]),
                "relation_precision": _ratio(t["edge_hits"], t["parsed_edges"]),
                "relation_recall": _ratio(t["edge_hits"], t["truth_edges"]),
                "empty_graphs": t["empty"],
            }
        )
    return pd.DataFrame(rows, columns=COLUMNS)


def _score_one(graph: SceneGraph, truth_nodes: list[dict], truth_edges: list[dict]) -> dict:
    """Match counts for one description (the terms of the tier sums)."""
    objects = [i for i in range(graph.n_nodes) if i != graph.observer]
    mapping = match_labels(
        [graph.labels[i] for i in objects],
        [(n.get("surface") or n.get("label") or "") for n in truth_nodes],
    )
    node_map = {objects[p]: int(truth_nodes[t]["id"]) for p, t in mapping.items()}
    if graph.observer is not None:
        node_map[graph.observer] = _OBSERVER_ID

    truth = {_canonical(int(e["src"]), int(e["dst"]), e["relation"]) for e in truth_edges}
    parsed = {_canonical(s, d, r) for s, d, r in graph.edges}
    hits = 0
    for s, d, r in parsed:
        if s in node_map and d in node_map:
            # The canonical form already folds the reversed/opposite edge.
            if _canonical(node_map[s], node_map[d], r) in truth:
                hits += 1
    return {
        "parsed_labels": len(objects),
        "truth_labels": len(truth_nodes),
        "label_hits": len(mapping),
        "parsed_edges": len(parsed),
        "truth_edges": len(truth),
        "edge_hits": hits,
        "empty": int(not objects),
    }


def match_labels(parsed: Sequence[str], truth: Sequence[str]) -> dict[int, int]:
    """Greedy one-to-one label matching.

    Returns
    -------
    dict
        Parsed index -> truth index for each matched pair.
    """
    p_norm = [normalise(x).split() for x in parsed]
    t_norm = [normalise(x).split() for x in truth]
    pairs = []
    for i, p in enumerate(p_norm):
        for j, t in enumerate(t_norm):
            if not p or not t:
                continue
            if p == t:
                pairs.append((0, i, j))
            elif _contains(p, t) or _contains(t, p):
                pairs.append((1, i, j))
    pairs.sort()
    used_p: set[int] = set()
    used_t: set[int] = set()
    out: dict[int, int] = {}
    for _, i, j in pairs:
        if i not in used_p and j not in used_t:
            out[i] = j
            used_p.add(i)
            used_t.add(j)
    return out


def normalise(text: str) -> str:
    """Case-fold, strip accents and punctuation, drop articles."""
    text = unicodedata.normalize("NFKD", str(text).casefold())
    text = "".join(ch for ch in text if not unicodedata.combining(ch))
    words = _NON_WORD.sub(" ", text).replace("_", " ").split()
    return " ".join(w for w in words if w not in ARTICLES)


def _contains(small: list[str], big: list[str]) -> bool:
    n = len(small)
    return n <= len(big) and any(big[k : k + n] == small for k in range(len(big) - n + 1))


def _canonical(src: int, dst: int, rel: str) -> tuple[int, int, str]:
    # One form per edge and its reverse: "A south of B" == "B north of A",
    # and near edges are unordered.
    if rel == NEAR:
        return (min(src, dst), max(src, dst), NEAR)
    if rel in ("south", "west"):
        return (dst, src, OPPOSITE[rel])
    return (src, dst, rel)


def _ratio(num: int, den: int) -> float:
    return num / den if den else float("nan")


def _load(value) -> list[dict]:
    if value is None or (isinstance(value, float) and value != value):
        return []
    if isinstance(value, str):
        return json.loads(value) if value.strip() else []
    return list(value)

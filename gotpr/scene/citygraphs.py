"""A city's map graphs in memory, laid out for fast scoring.

Nodes are padded into a dense ``(n_cells, max_nodes)`` layout of label ids and
positions, so a query can be scored against every cell with a few numpy ops.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from gotpr.scene.geometry import NEXT_TO_MAP_M, direction
from gotpr.scene.graph import OBSERVER_LABEL, SceneGraph
from gotpr.scene.layout import Layout, own_layout, ring_layout
from gotpr.store import warehouse

#: The learned model and GED see a cell's nearest objects only (node ids are ordered by
#: distance): dense cells hold 200+ features within 50 m, attention over all of them
#: costs many times more, and people describe what is close to them.
_MODEL_MAX_NODES = 32


@dataclass
class CityGraphs:
    """Cells of one city with their nodes, edges and distinct labels.

    Attributes
    ----------
    cell_ids, lat, lon, split
        One entry per cell, in ``cells`` order.
    labels
        Distinct node labels of the city.
    label_idx
        ``(n_cells, max_nodes)`` int32 index into ``labels``; -1 pads.
    pos
        ``(n_cells, max_nodes, 2)`` float32 east/north metres; 0 pads.
    df
        Number of cells holding each label (for IDF weights).
    terms, term_idx, term_df
        Every descriptor a node can be called by (its label, names, kinds; see
        :mod:`gotpr.scene.terms`), ``(n_cells, max_nodes, max_terms)`` indices into
        ``terms`` (-1 pads) and the number of cells holding each term. Without a
        ``scene_node_terms`` table (an older warehouse) a node's only term is its label.
    term_is_name
        Per term, whether it is only ever a name (some object's name, brand or operator,
        and no object's kind word): "Deliberi" is, "Parking" is not when some car park's
        kind word is "parking".
    """

    city: str
    cell_ids: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    split: np.ndarray
    labels: list[str]
    label_idx: np.ndarray
    pos: np.ndarray
    df: np.ndarray
    nodes: pd.DataFrame
    edges: pd.DataFrame
    terms: list[str]
    term_idx: np.ndarray
    term_df: np.ndarray
    term_is_name: np.ndarray | None = None
    _combos: tuple | None = field(default=None, repr=False)
    _layouts: dict = field(default_factory=dict, repr=False)
    _edge_groups: dict | None = field(default=None, repr=False)
    _line_pos: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def from_tables(cls, city: str, cells: pd.DataFrame, nodes: pd.DataFrame,
                    edges: pd.DataFrame, terms: pd.DataFrame | None = None) -> CityGraphs:
        cells = cells.sort_values("cell_id").reset_index(drop=True)
        nodes = nodes.sort_values(["cell_id", "node_id"]).reset_index(drop=True)
        labels, codes = np.unique(nodes["label"].to_numpy(dtype=object), return_inverse=True)
        row_of_cell = pd.Series(np.arange(len(cells)), index=cells["cell_id"].to_numpy())
        rows = row_of_cell.loc[nodes["cell_id"].to_numpy()].to_numpy()
        cols = nodes["node_id"].to_numpy()
        width = int(cols.max()) + 1 if len(cols) else 1
        label_idx = np.full((len(cells), width), -1, dtype=np.int32)
        label_idx[rows, cols] = codes
        pos = np.zeros((len(cells), width, 2), dtype=np.float32)
        pos[rows, cols, 0] = nodes["east_m"].to_numpy()
        pos[rows, cols, 1] = nodes["north_m"].to_numpy()
        pairs = pd.DataFrame({"cell": rows, "label": codes}).drop_duplicates()
        df = np.bincount(pairs["label"], minlength=len(labels)).astype(np.float32)
        term_list, term_idx, term_df, is_name = _term_layout(nodes, rows, cols, width,
                                                             len(cells), terms)
        return cls(
            city=city, cell_ids=cells["cell_id"].to_numpy(np.int64),
            lat=cells["lat"].to_numpy(float), lon=cells["lon"].to_numpy(float),
            split=cells["split"].to_numpy(dtype=object), labels=list(labels),
            label_idx=label_idx, pos=pos, df=df, nodes=nodes, edges=edges,
            terms=term_list, term_idx=term_idx, term_df=term_df, term_is_name=is_name,
        )

    @classmethod
    def load(cls, city: str, root: Path | None = None) -> CityGraphs:
        terms = (warehouse.read_table("scene_node_terms", city, root)
                 if warehouse.has_table("scene_node_terms", city, root) else None)
        return cls.from_tables(
            city,
            warehouse.read_table("cells", city, root),
            warehouse.read_table("scene_nodes", city, root),
            warehouse.read_table("scene_edges", city, root),
            terms,
        )

    def __len__(self) -> int:
        return len(self.cell_ids)

    def row_of(self, cell_ids) -> np.ndarray:
        """Rows of ``cell_ids`` (``cell_ids`` is sorted, so a binary search; on every query)."""
        ids = np.asarray(cell_ids)
        rows = np.searchsorted(self.cell_ids, ids)
        rows = np.minimum(rows, len(self.cell_ids) - 1)
        if not np.array_equal(self.cell_ids[rows], ids):
            missing = ids[self.cell_ids[rows] != ids][:5]
            raise KeyError(f"cell ids not in city {self.city!r}: {missing}")
        return rows

    def term_combos(self) -> tuple[np.ndarray, np.ndarray]:
        """Distinct descriptor sets ``(U, K)`` and each node's set ``(n_cells, max_nodes)``.

        Most nodes share a handful of sets ("building", "house"), so a query takes
        the best descriptor once per set and gathers once, instead of once per slot.
        Pad nodes point at a set of -1 only.
        """
        if self._combos is None:
            self._combos = _distinct_rows(self.term_idx.reshape(-1, self.term_idx.shape[2]))
            self._combos = (self._combos[0],
                            self._combos[1].reshape(self.term_idx.shape[:2]))
        return self._combos

    def layout(self, max_nodes: int | None, ring_m: float | None = None,
               inner_m: float = 50.0) -> Layout:
        """What each cell is matched on (:mod:`gotpr.scene.layout`): its first
        ``max_nodes`` nodes, and with ``ring_m`` the things of other cells' scenes between
        ``inner_m`` and ``ring_m`` from its point (up to ``max_nodes`` columns in all).
        Cached per arguments."""
        key = (max_nodes, ring_m, inner_m if ring_m is not None else None)
        if key not in self._layouts:
            combo_of = self.term_combos()[1]
            real = self.term_idx[:, :, 0] >= 0
            if ring_m is None:
                made = own_layout(combo_of, self.pos, real, max_nodes)
            else:
                made = ring_layout(combo_of, self.pos, real, self.lat, self.lon,
                                   self._elements(), max_nodes=max_nodes, inner_m=inner_m,
                                   outer_m=ring_m)
            self._layouts[key] = made
        return self._layouts[key]

    def _elements(self) -> np.ndarray | None:
        """``(n_cells, max_nodes)`` one id per map element (the same where cells share a
        feature), -1 pads; None without ``osm_type, osm_id`` columns."""
        if not {"osm_type", "osm_id"} <= set(self.nodes.columns):
            return None
        out = np.full(self.label_idx.shape, -1, np.int64)
        rows = self.row_of(self.nodes["cell_id"].to_numpy())
        out[rows, self.nodes["node_id"].to_numpy()] = self.nodes.groupby(
            ["osm_type", "osm_id"], sort=False).ngroup().to_numpy()
        return out

    def line_positions(self) -> np.ndarray:
        """``pos`` with each piece of a named line (the ways of one street, river or
        railway in a cell's scene) at the position of the line's nearest piece; cached.

        A street is where its nearest stretch is: "the street is just southwest" is about
        that stretch, not about another way of the same street lying southwest.
        """
        if self._line_pos is None:
            pos = self.pos.copy()
            n = self.nodes
            if len(n) and {"name", "osm_type", "tag_key"} <= set(n.columns):
                line = (n["name"].notna().to_numpy() & (n["osm_type"].to_numpy() != "node")
                        & n["tag_key"].isin(_LINE_KEYS).to_numpy())
                sub = n[line]
                rows = self.row_of(sub["cell_id"].to_numpy())
                cols = sub["node_id"].to_numpy()
                key = pd.DataFrame({"row": rows, "col": cols,
                                    "name": sub["name"].to_numpy(dtype=object)})
                # columns are ordered by distance: a name's first column is its nearest piece
                key = key.sort_values(["row", "col"], kind="stable")
                first = key.groupby(["row", "name"], sort=False)["col"].transform("first")
                pos[key["row"].to_numpy(), key["col"].to_numpy()] = \
                    self.pos[key["row"].to_numpy(), first.to_numpy()]
            self._line_pos = pos
        return self._line_pos

    def graph(self, row: int, with_observer: bool = True,
              max_nodes: int | None = _MODEL_MAX_NODES, *,
              with_terms: bool = True) -> SceneGraph:
        """The map scene graph of the cell at ``row``.

        With ``with_observer`` the cell's reference point is an extra node, and
        each object gets an edge "object is <direction> of observer" from its
        bearing, so observer-centric text ("a bakery to my north") can match.
        Without ``with_terms`` the graph's ``terms`` are None (node features of
        version 1 read labels only, so a query side with such a model skips them).
        """
        valid = self.label_idx[row] >= 0
        if max_nodes is not None:
            valid[max_nodes:] = False
        labels = [self.labels[i] for i in self.label_idx[row][valid]]
        # each node's descriptors but its label (slot 0 is the label; -1 pads)
        terms = [tuple(self.terms[t] for t in slots[1:] if t >= 0)
                 for slots in self.term_idx[row][valid]] if with_terms else None
        cell_id = int(self.cell_ids[row])
        if self._edge_groups is None:
            self._edge_groups = dict(tuple(self.edges.groupby("cell_id")))
        sub = self._edge_groups.get(cell_id)
        if sub is not None and max_nodes is not None:
            sub = sub[(sub["src"] < max_nodes) & (sub["dst"] < max_nodes)]
        edges = [] if sub is None else list(
            zip(sub["src"].tolist(), sub["dst"].tolist(), sub["relation"].tolist(), strict=True))
        observer = None
        if with_observer:
            observer = len(labels)
            labels.append(OBSERVER_LABEL)
            if terms is not None:
                terms.append(())
            for i, (e, n) in enumerate(self.pos[row][valid]):
                edges.append((i, observer, direction(float(e), float(n))))
                if e * e + n * n <= NEXT_TO_MAP_M**2:  # "I'm standing next to ..."
                    edges.append((i, observer, "near"))
        return SceneGraph(labels=labels, edges=edges, observer=observer, key=cell_id,
                          terms=terms)

    def graphs(self, rows=None, with_observer: bool = True,
               max_nodes: int | None = _MODEL_MAX_NODES, *,
               with_terms: bool = True) -> list[SceneGraph]:
        rows = range(len(self)) if rows is None else rows
        return [self.graph(int(r), with_observer, max_nodes, with_terms=with_terms)
                for r in rows]


def _distinct_rows(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(flat, axis=0, return_inverse=True)`` for the term layout, cheaper.

    ``np.unique`` over rows sorts a structured view of every node slot; here only the
    rows of real nodes are sorted (``lexsort``, a minority of the slots), and every row
    whose first slot is -1 is the all -1 row (slots fill in order), which sorts first.
    Same distinct rows, same order, same inverse.
    """
    flat = np.ascontiguousarray(flat)
    inverse = np.zeros(len(flat), np.int32)
    real = np.flatnonzero(flat[:, 0] >= 0)
    sub = flat[real]
    pad = len(real) < len(flat)
    if not len(real):
        return flat[:1].copy(), inverse
    order = np.lexsort(sub.T[::-1])
    sorted_rows = sub[order]
    new = np.r_[True, np.any(sorted_rows[1:] != sorted_rows[:-1], axis=1)]
    group = np.cumsum(new) - 1 + int(pad)
    inverse[real[order]] = group
    combos = sorted_rows[new]
    if pad:
        combos = np.concatenate([np.full((1, flat.shape[1]), -1, flat.dtype), combos])
    return combos, inverse


#: Term kinds of :mod:`gotpr.scene.terms` that name one object rather than say what it is.
_NAME_KINDS = ("name", "brand", "operator")
#: Tag keys of the ways whose pieces :meth:`CityGraphs.line_positions` joins by name.
_LINE_KEYS = ("highway", "waterway", "railway")

#: A node keeps at most this many descriptors for matching (label first, then names,
#: then kinds in the order :func:`gotpr.scene.terms.element_terms` gives them).
_MAX_TERMS = 8


def _term_layout(nodes: pd.DataFrame, rows: np.ndarray, cols: np.ndarray, width: int,
                 n_cells: int, terms: pd.DataFrame | None):
    """Distinct terms, the ``(cells, nodes, terms)`` index array, per-term cell counts and
    whether each term is only ever a name (see :class:`CityGraphs`)."""
    label = nodes["label"].to_numpy(object)
    named = nodes["name"].to_numpy(object) == label if "name" in nodes.columns else \
        np.zeros(len(nodes), bool)
    long = pd.DataFrame({"row": rows, "col": cols, "term": label, "order": 0,
                         "is_name": named.astype(bool)})
    if terms is not None and len(terms):
        t = terms[["osm_type", "osm_id", "term"]].copy()
        t["is_name"] = (terms["kind"].isin(_NAME_KINDS).to_numpy() if "kind" in terms.columns
                        else False)
        t["order"] = t.groupby(["osm_type", "osm_id"]).cumcount() + 1
        keyed = pd.DataFrame({"row": rows, "col": cols, "osm_type": nodes["osm_type"].to_numpy(),
                              "osm_id": nodes["osm_id"].to_numpy()})
        extra = keyed.merge(t, on=["osm_type", "osm_id"], how="inner")
        long = pd.concat([long, extra[["row", "col", "term", "order", "is_name"]]],
                         ignore_index=True)
    # One spelling per term: "Church" and "church" are the same descriptor.
    long["key"] = long["term"].astype(str).str.strip().str.lower()
    long = long[long["key"] != ""]
    # a name is a name where every object holding it calls itself so (before the cut below)
    only_name = long.groupby("key")["is_name"].all()
    long = long.sort_values(["row", "col", "order"], kind="stable")
    long = long.drop_duplicates(["row", "col", "key"])
    long["slot"] = long.groupby(["row", "col"]).cumcount()
    long = long[long["slot"] < _MAX_TERMS]
    keys, first = np.unique(long["key"].to_numpy(object), return_index=True)
    codes = np.searchsorted(keys, long["key"].to_numpy(object))
    term_list = long["term"].to_numpy(object)[first].tolist()
    k = int(long["slot"].max()) + 1 if len(long) else 1
    idx = np.full((n_cells, width, k), -1, dtype=np.int32)
    idx[long["row"].to_numpy(), long["col"].to_numpy(), long["slot"].to_numpy()] = codes
    pairs = pd.DataFrame({"cell": long["row"].to_numpy(), "term": codes}).drop_duplicates()
    df = np.bincount(pairs["term"], minlength=len(term_list)).astype(np.float32)
    is_name = only_name.reindex(keys).fillna(False).to_numpy(bool)
    return [str(t) for t in term_list], idx, df, is_name

"""Training pairs from the warehouse tables of the training cities.

A training city (``role = "train"`` or ``"both"`` in the cities file) is built by the
same assets as every other city; its pairs are the parsed text graph of each
description of a train- or val-split cell, paired with that cell's map graph. The
text side is therefore exactly what a query looks like at run time (parsed text),
not a copy of the map subgraph, and no second pipeline rebuilds cells or parses
beside the assets.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from gotpr.errors import NotBuiltError
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph, text_graphs_from_tables

Pair = tuple[SceneGraph, SceneGraph, str]

#: The tables a training city must have built, in the order :func:`region_pairs` takes them.
TRAINING_TABLES = ("cells", "scene_nodes", "scene_edges", "descriptions", "text_nodes",
                   "text_edges")


@dataclass
class RegionPairs:
    """The pairs of one training city, split by geographic block."""

    region: str
    train: list[Pair]
    val: list[Pair]
    n_cells: int


def region_pairs(city: str, tables: dict[str, pd.DataFrame], *, per_cell: int = 1,
                 max_cells: int = 2000, seed: int = 0,
                 log: Callable[[str], None] = print) -> RegionPairs:
    """Pairs (parsed text graph, map graph, ``"city:cell_id"``) of one training city.

    Parameters
    ----------
    tables
        The city's :data:`TRAINING_TABLES` as read from the warehouse.
    per_cell
        Descriptions per cell and tier to use (the first ones the generator wrote).
    max_cells
        At most this many train/val cells (a seeded sample), so that a large region
        (Liechtenstein has ~13,700 cells at 50 m) does not swamp the others or the
        training budget.
    """
    missing = [t for t in TRAINING_TABLES if t not in tables]
    if missing:
        raise NotBuiltError(f"training city {city!r} is not built: no {', '.join(missing)} "
                            f"(run: gotpr build {city})")
    cells = tables["cells"]
    graphs = CityGraphs.from_tables(city, cells, tables["scene_nodes"], tables["scene_edges"])
    chosen = cells[cells["split"].isin(["train", "val"])]
    if len(chosen) > max_cells:
        chosen = chosen.sample(n=max_cells, random_state=seed)
    desc = tables["descriptions"]
    desc = desc[desc["cell_id"].isin(chosen["cell_id"])]
    # query ids are "<cell_id>-<tier>-<k>": k counts the descriptions of a cell and tier
    desc = desc[desc["query_id"].str.rsplit("-", n=1).str[1].astype(int) < per_cell]
    desc = desc.sort_values("query_id")
    texts = text_graphs_from_tables(tables["text_nodes"], tables["text_edges"])
    map_graphs = dict(zip(graphs.cell_ids.tolist(), graphs.graphs(), strict=True))
    out: dict[str, list[Pair]] = {"train": [], "val": []}
    for row in desc.itertuples():
        text = texts.get(row.query_id)
        if text is None or text.n_nodes == 0:
            continue
        out[row.split].append((text, map_graphs[int(row.cell_id)], f"{city}:{row.cell_id}"))
    log(f"{city}: {len(graphs)} cells, {len(desc)} descriptions, "
        f"{len(out['train'])} train / {len(out['val'])} val pairs")
    return RegionPairs(city, out["train"], out["val"], len(graphs))

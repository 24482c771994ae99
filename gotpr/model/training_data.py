"""Training pairs from regions that are not target cities.

For each training region (a shared extract): cells and scene graphs at 50 m,
seeded descriptions of every tier, parsed by the real parser, paired with
the cell's map graph. The text side is therefore exactly what a query looks
like at run time (parsed text), not a copy of the map subgraph.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from gotpr import settings
from gotpr.cities import City
from gotpr.osm.extract import read_extract
from gotpr.retrieval.citygraphs import CityGraphs
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.graph import SceneGraph
from gotpr.text.describe import generate_descriptions
from gotpr.text.parse import load_nlp, parse_many

#: Training regions in ``$GOTPR_SHARED/osm``; the target cities (Karlsruhe,
#: Sydney, Toronto) are never among them.
TRAIN_REGIONS: tuple[str, ...] = (
    "liechtenstein-2013.osm.pbf",
    "andorra.osm.pbf",
    "krems.osm.gz",
    "helsinki.osm.pbf",
    "bayreuth-north.osm.gz",
)
TARGET_MARKERS = ("karlsruhe", "sydney", "toronto")

Pair = tuple[SceneGraph, SceneGraph, str]


@dataclass
class RegionPairs:
    region: str
    train: list[Pair]
    val: list[Pair]
    n_cells: int


def region_pairs(path: Path, *, per_cell: int = 1, seed: int = 0, max_cells: int = 2000,
                 tiers: Sequence[str] = ("paper", "jittered", "paraphrased"),
                 nlp=None, log: Callable[[str], None] = print) -> RegionPairs:
    """Pairs (parsed text graph, map graph, cell key) of one region, split by block.

    At most ``max_cells`` train/val cells are described (a seeded sample), so a
    large region (Liechtenstein has ~13,700 cells at 50 m) does not swamp the others
    or the 10-minute training budget.
    """
    name = Path(path).name.split(".")[0]
    if any(m in name.lower() for m in TARGET_MARKERS):
        raise ValueError(f"{name} is a target city; it must never be trained on")
    features = read_extract(path)
    b = features.total_bounds
    city = City(name=name, source=str(path), spacing_m=50)
    cells, nodes, edges, fs = build_scene_tables(city, features, (b[1], b[0], b[3], b[2]),
                                                 seed=seed)
    graphs = CityGraphs.from_tables(name, cells, nodes, edges)
    cells = cells[cells["split"].isin(["train", "val"])]
    if len(cells) > max_cells:
        cells = cells.sample(n=max_cells, random_state=seed).sort_values("cell_id")
    desc = generate_descriptions(name, cells, nodes, fs.view, k=per_cell, tiers=tiers,
                                 seed=seed, edge_m=city.edge_m)
    results = parse_many(desc["text"].tolist(), nlp=nlp or load_nlp())
    map_graphs = dict(zip(graphs.cell_ids.tolist(), graphs.graphs(), strict=True))
    out: dict[str, list[Pair]] = {"train": [], "val": []}
    for row, res in zip(desc.itertuples(), results, strict=True):
        if res.graph.n_nodes == 0:
            continue
        out[row.split].append((res.graph, map_graphs[int(row.cell_id)], f"{name}:{row.cell_id}"))
    log(f"{name}: {len(graphs)} cells, {len(desc)} descriptions, "
        f"{len(out['train'])} train / {len(out['val'])} val pairs")
    return RegionPairs(name, out["train"], out["val"], len(graphs))


def training_pairs(regions: Sequence[str] = TRAIN_REGIONS, **kwargs) -> list[RegionPairs]:
    """:func:`region_pairs` for every region found in ``$GOTPR_SHARED/osm``."""
    base = settings.shared_dir() / "osm"
    return [region_pairs(base / r if not Path(r).exists() else Path(r), **kwargs)
            for r in regions]

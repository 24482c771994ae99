"""Steps 4-5: generated descriptions, their parsed text graphs, and parse quality."""

import time

import dagster as dg
import numpy as np

from gotpr.report.markdown import markdown_table
from gotpr.scene.build import FeatureSet
from gotpr.store import warehouse
from gotpr.text.describe import generate_descriptions
from gotpr.text.parse import graphs_to_tables, load_nlp, parse_many
from gotpr.text.parse_quality import parse_quality
from pipelines.partitions import city_partitions
from pipelines.resources import TextResource, WarehouseResource

TEXT_GROUP = "text"


@dg.asset(
    partitions_def=city_partitions, group_name=TEXT_GROUP, deps=["cells", "scene_nodes"],
    kinds={"parquet"},
    description="Seeded descriptions per cell in three tiers, with their ground truth.",
)
def descriptions(context: dg.AssetExecutionContext, store: WarehouseResource,
                 text: TextResource) -> dg.MaterializeResult:
    city = store.city(context.partition_key)
    cells = warehouse.read_table("cells", city.name, store.path())
    nodes = warehouse.read_table("scene_nodes", city.name, store.path())
    features = FeatureSet(warehouse.read_table("osm_features", city.name, store.path()))
    frame = generate_descriptions(city.name, cells, nodes, features.view, k=text.per_cell,
                                  seed=text.seed, edge_m=city.edge_m)
    path = warehouse.write_table("descriptions", city.name, frame, store.path())
    samples = frame.groupby("tier").head(2)[["tier", "cell_id", "text"]]
    return dg.MaterializeResult(metadata={
        "dagster/row_count": len(frame),
        "bytes": path.stat().st_size,
        "per_tier": dg.MetadataValue.json(frame["tier"].value_counts().to_dict()),
        "samples": dg.MetadataValue.md(markdown_table(samples)),
    })


@dg.multi_asset(
    specs=[
        dg.AssetSpec("text_nodes", deps=["descriptions"], group_name=TEXT_GROUP,
                     kinds={"parquet"}, description="Parsed text-graph nodes per description."),
        dg.AssetSpec("text_edges", deps=["descriptions"], group_name=TEXT_GROUP,
                     kinds={"parquet"}, description="Parsed text-graph relation edges."),
        dg.AssetSpec("parse_quality", deps=["descriptions"], group_name=TEXT_GROUP,
                     kinds={"parquet"},
                     description="Label and relation precision/recall of the parser per tier."),
    ],
    partitions_def=city_partitions,
)
def text_graphs(context: dg.AssetExecutionContext, store: WarehouseResource):
    city = store.city(context.partition_key)
    frame = warehouse.read_table("descriptions", city.name, store.path())
    nlp = load_nlp()
    started = time.perf_counter()
    results = parse_many(frame["text"].tolist(), nlp=nlp)
    per_ms = (time.perf_counter() - started) * 1000 / max(len(frame), 1)
    context.log.info(f"parsed {len(frame)} descriptions, {per_ms:.2f} ms each (batched)")
    t_nodes, t_edges = graphs_to_tables(city.name, frame["query_id"].tolist(), results)
    quality = parse_quality(frame, results)
    quality.insert(0, "city", city.name)
    paths = {name: warehouse.write_table(name, city.name, df, store.path())
             for name, df in (("text_nodes", t_nodes), ("text_edges", t_edges),
                              ("parse_quality", quality))}
    empty = int(sum(1 for r in results if r.graph.n_nodes == 0))
    yield dg.MaterializeResult(asset_key="text_nodes", metadata={
        "dagster/row_count": len(t_nodes), "bytes": paths["text_nodes"].stat().st_size,
        "empty_graphs": empty, "ms_per_description": float(np.round(per_ms, 3)),
    })
    yield dg.MaterializeResult(asset_key="text_edges", metadata={
        "dagster/row_count": len(t_edges), "bytes": paths["text_edges"].stat().st_size,
    })
    yield dg.MaterializeResult(asset_key="parse_quality", metadata={
        "dagster/row_count": len(quality),
        "table": dg.MetadataValue.md(markdown_table(quality.drop(columns="city"))),
    })

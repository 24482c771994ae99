"""Steps 4-5: generated descriptions, their parsed text graphs, and parse quality."""

import time

import dagster as dg
import numpy as np
import pandas as pd

from assets.groups import TEXT_GROUP
from assets.resources import TextResource, WarehouseResource
from gotpr.report.markdown import markdown_table
from gotpr.scene.build import FeatureSet
from gotpr.scene.graph import graphs_to_tables
from gotpr.text.describe import generate_descriptions
from gotpr.text.parse import load_nlp, parse_many
from gotpr.text.parse_quality import parse_quality


def _descriptions(context: dg.AssetExecutionContext, text: TextResource,
                  store: WarehouseResource, cells: pd.DataFrame, scene_nodes: pd.DataFrame,
                  osm_features: pd.DataFrame):
    city = store.city(context.partition_key)
    features = FeatureSet(osm_features)
    frame = generate_descriptions(city.name, cells, scene_nodes, features.view, k=text.per_cell,
                                  seed=text.seed, edge_m=city.edge_m)
    samples = frame.groupby("tier").head(2)[["tier", "cell_id", "text"]]
    return dg.Output(frame, metadata={
        "per_tier": dg.MetadataValue.json(frame["tier"].value_counts().to_dict()),
        "samples": dg.MetadataValue.md(markdown_table(samples)),
    })


def _text_graphs(context: dg.AssetExecutionContext, store: WarehouseResource,
                 descriptions: pd.DataFrame):
    city = store.city(context.partition_key)
    frame = descriptions
    nlp = load_nlp()
    started = time.perf_counter()
    results = parse_many(frame["text"].tolist(), nlp=nlp)
    per_ms = (time.perf_counter() - started) * 1000 / max(len(frame), 1)
    context.log.info(f"parsed {len(frame)} descriptions, {per_ms:.2f} ms each (batched)")
    t_nodes, t_edges = graphs_to_tables(city.name, frame["query_id"].tolist(), results)
    quality = parse_quality(frame, results)
    quality.insert(0, "city", city.name)
    empty = int(sum(1 for r in results if r.graph.n_nodes == 0))
    yield dg.Output(t_nodes, output_name="text_nodes", metadata={
        "empty_graphs": empty, "ms_per_description": float(np.round(per_ms, 3)),
    })
    yield dg.Output(t_edges, output_name="text_edges")
    yield dg.Output(quality, output_name="parse_quality", metadata={
        "table": dg.MetadataValue.md(markdown_table(quality.drop(columns="city"))),
    })


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """``descriptions`` and the ``text_graphs`` multi-asset (text nodes, edges, parse quality)."""
    descriptions = dg.asset(
        name="descriptions", partitions_def=partitions, group_name=TEXT_GROUP,
        kinds={"parquet"},
        description="Seeded descriptions per cell in three tiers, with their ground truth.",
    )(_descriptions)
    text_graphs = dg.multi_asset(
        name="text_graphs",
        outs={
            "text_nodes": dg.AssetOut(group_name=TEXT_GROUP, kinds={"parquet"},
                                      description="Parsed text-graph nodes per description."),
            "text_edges": dg.AssetOut(group_name=TEXT_GROUP, kinds={"parquet"},
                                      description="Parsed text-graph relation edges."),
            "parse_quality": dg.AssetOut(
                group_name=TEXT_GROUP, kinds={"parquet"},
                description="Label and relation precision/recall of the parser per tier."),
        },
        partitions_def=partitions,
    )(_text_graphs)
    return [descriptions, text_graphs]

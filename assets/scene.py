"""Steps 2-3: cells, scene-graph nodes and edges, with their asset checks."""


import dagster as dg
import pandas as pd

from assets.groups import WAREHOUSE_GROUP
from assets.resources import WarehouseResource
from gotpr.osm.sources import city_bbox
from gotpr.position.geoms import node_geometries
from gotpr.report import plots
from gotpr.report.markdown import markdown_table
from gotpr.scene import checks
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.terms import TERMS_VERSION, node_terms
from gotpr.store import warehouse


def _label_histogram(nodes, top: int = 15) -> str:
    counts = nodes["label"].value_counts().head(top)
    return markdown_table(pd.DataFrame({"label": counts.index, "nodes": counts.to_numpy()}))


def _outs() -> dict[str, dg.AssetOut]:
    return {
        "cells": dg.AssetOut(group_name=WAREHOUSE_GROUP, code_version="1", kinds={"parquet"},
                             description="Grid cells with >= min_nodes features."),
        "scene_nodes": dg.AssetOut(group_name=WAREHOUSE_GROUP, code_version="1", kinds={"parquet"},
                                   description="Scene-graph nodes: label, position."),
        "scene_edges": dg.AssetOut(group_name=WAREHOUSE_GROUP, code_version="1", kinds={"parquet"},
                                   description="Relation edges between close nodes."),
        "scene_node_terms": dg.AssetOut(
            group_name=WAREHOUSE_GROUP, code_version=TERMS_VERSION, kinds={"parquet"},
            description="Every name and kind of each scene-node element "
                        "(name, brand, operator, class values, cuisine, religion, "
                        "sport...), joined to scene_nodes on osm_type, osm_id."),
    }


def _scene_graphs(context: dg.AssetExecutionContext, store: WarehouseResource,
                  osm_features: pd.DataFrame):
    city = store.city(context.partition_key)
    features = osm_features
    cells, nodes, edges, _ = build_scene_tables(city, features, city_bbox(city))
    terms = node_terms(features, zip(nodes["osm_type"], nodes["osm_id"], strict=True))
    terms.insert(0, "city", city.name)
    context.log.info(f"{city.name}: {len(cells)} cells, {len(nodes)} nodes, {len(edges)} edges, "
                     f"{len(terms)} node terms")
    png = plots.cell_map(
        cells, features, warehouse.artifact_dir(city.name, store.path()) / "cells.png",
        title=f"{city.name}: {len(cells)} cells",
    )
    splits = cells["split"].value_counts().to_dict()
    yield dg.Output(cells, output_name="cells", metadata={
        "splits": dg.MetadataValue.json({k: int(v) for k, v in splits.items()}),
        "mean_nodes": float(cells["n_nodes"].mean()),
        "map": dg.MetadataValue.md(plots.png_markdown(png, f"{city.name} cells")),
        "map_path": dg.MetadataValue.path(str(png)),
    })
    yield dg.Output(nodes, output_name="scene_nodes", metadata={
        "distinct_labels": int(nodes["label"].nunique()),
        "label_histogram": dg.MetadataValue.md(_label_histogram(nodes)),
    })
    kinds = terms["kind"].value_counts().to_dict()
    yield dg.Output(terms, output_name="scene_node_terms", metadata={
        "kinds": dg.MetadataValue.json({k: int(v) for k, v in kinds.items()}),
        "distinct_terms": int(terms["term"].str.lower().nunique()),
    })
    rel = edges["relation"].value_counts().to_dict()
    yield dg.Output(edges, output_name="scene_edges", metadata={
        "relations": dg.MetadataValue.json({k: int(v) for k, v in rel.items()}),
    })


def _scene_node_geoms(context: dg.AssetExecutionContext, store: WarehouseResource,
                      osm_features: pd.DataFrame, scene_nodes: pd.DataFrame) -> dg.Output:
    city = store.city(context.partition_key)
    geoms = node_geometries(osm_features, scene_nodes, city.name)
    kinds = geoms["kind"].value_counts().to_dict()
    context.log.info(f"{city.name}: {len(geoms)} node geometries {kinds}")
    return dg.Output(geoms, metadata={
        "kinds": dg.MetadataValue.json({k: int(v) for k, v in kinds.items()}),
    })


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """The ``scene_graphs`` multi-asset (cells, scene nodes, edges, node terms) and
    ``scene_node_geoms`` beside it."""
    geoms = dg.asset(
        name="scene_node_geoms", group_name=WAREHOUSE_GROUP, code_version="1", kinds={"parquet"},
        partitions_def=partitions,
        description="Each scene node's geometry (point, line, polygon) once per element, "
                    "WKB lon/lat; joins scene_nodes on (city, osm_type, osm_id). Read by "
                    "the query side to place the observer within a cell.")(_scene_node_geoms)
    return [dg.multi_asset(name="scene_graphs", outs=_outs(), partitions_def=partitions)(
        _scene_graphs), geoms]


def _result(n_bad: int, message: str) -> dg.AssetCheckResult:
    return dg.AssetCheckResult(passed=n_bad == 0, metadata={"bad_rows": n_bad, "detail": message})


def _scene(context, store: WarehouseResource):
    city = store.city(context.partition_key)
    return (
        city,
        warehouse.read_table("cells", city.name, store.path()),
        warehouse.read_table("scene_nodes", city.name, store.path()),
        warehouse.read_table("scene_edges", city.name, store.path()),
    )


@dg.asset_check(asset="cells", blocking=True,
                description="Every cell has at least min_nodes nodes.")
def cells_min_nodes(context: dg.AssetCheckExecutionContext, store: WarehouseResource):
    city, cells, nodes, _ = _scene(context, store)
    return _result(*checks.cells_have_min_nodes(cells, nodes, city.min_nodes))


@dg.asset_check(asset="scene_edges", blocking=True,
                description="Every edge joins two nodes of its own cell.")
def edges_in_own_cell(context: dg.AssetCheckExecutionContext, store: WarehouseResource):
    _, _, nodes, edges = _scene(context, store)
    return _result(*checks.edges_within_cell(nodes, edges))


@dg.asset_check(asset="scene_edges", blocking=True,
                description="Relations agree with the node positions.")
def relations_agree(context: dg.AssetCheckExecutionContext, store: WarehouseResource):
    _, _, nodes, edges = _scene(context, store)
    return _result(*checks.relations_match_positions(nodes, edges))


@dg.asset_check(asset="scene_nodes", blocking=True,
                description="No NaN or infinite node position.")
def positions_finite(context: dg.AssetCheckExecutionContext, store: WarehouseResource):
    _, _, nodes, _ = _scene(context, store)
    return _result(*checks.positions_finite(nodes))


@dg.asset_check(asset="scene_nodes", blocking=True,
                description="Every node lies within the cell radius.")
def positions_in_radius(context: dg.AssetCheckExecutionContext, store: WarehouseResource):
    city, _, nodes, _ = _scene(context, store)
    return _result(*checks.positions_within_radius(nodes, city.radius_m))


scene_checks = [cells_min_nodes, edges_in_own_cell, relations_agree, positions_finite,
                positions_in_radius]

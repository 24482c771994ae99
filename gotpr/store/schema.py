"""Column contracts of the warehouse tables.

Every table is Parquet under ``<warehouse>/parquet/<table>/city=<city>/`` and
carries ``city``. These lists are the single place the columns are named;
writers select exactly these columns in this order and readers may rely on them.
"""

from __future__ import annotations

import pyarrow as pa

_OSM_FEATURES = pa.schema(
    [
        ("city", pa.string()),
        ("osm_type", pa.string()),  # node | way | relation
        ("osm_id", pa.int64()),
        ("name", pa.string()),  # null when the element has no name
        ("tags", pa.string()),  # JSON object of the element's tags
        ("geometry", pa.binary()),  # WKB, EPSG:4326 (GeoParquet metadata added on write)
    ]
)

CELLS = pa.schema(
    [
        ("city", pa.string()),
        ("cell_id", pa.int32()),
        ("lat", pa.float64()),
        ("lon", pa.float64()),
        ("n_nodes", pa.int32()),
        ("split", pa.string()),  # train | val | test
    ]
)

_SCENE_NODES = pa.schema(
    [
        ("city", pa.string()),
        ("cell_id", pa.int32()),
        ("node_id", pa.int32()),  # 0..n_nodes-1 within the cell
        ("osm_type", pa.string()),
        ("osm_id", pa.int64()),
        ("label", pa.string()),
        ("name", pa.string()),  # OSM name or null
        ("tag_key", pa.string()),
        ("tag_value", pa.string()),
        ("east_m", pa.float32()),  # nearest point of the geometry, metres east of the cell point
        ("north_m", pa.float32()),
        ("dist_m", pa.float32()),  # distance from the cell point
        ("bearing", pa.float32()),  # compass bearing from the cell point, degrees
    ]
)

_SCENE_NODE_TERMS = pa.schema(
    [
        ("city", pa.string()),
        ("osm_type", pa.string()),  # joins scene_nodes on (city, osm_type, osm_id)
        ("osm_id", pa.int64()),
        ("term", pa.string()),  # "St. Michael", "church", "catholic church", "italian"
        ("kind", pa.string()),  # name | brand | operator | class | detail
    ]
)

_SCENE_NODE_GEOMS = pa.schema(
    [
        ("city", pa.string()),
        ("osm_type", pa.string()),  # joins scene_nodes on (city, osm_type, osm_id); one row
        ("osm_id", pa.int64()),  # per element, however many cells see it
        ("kind", pa.string()),  # point | line | polygon | mixed
        ("geometry", pa.binary()),  # WKB, EPSG:4326 lon/lat
        ("coords", pa.list_(pa.float64())),  # the same: lon, lat of every part in order
        ("parts", pa.list_(pa.int32())),  # coordinates per part (an area's parts: its rings)
    ]
)

_SCENE_EDGES = pa.schema(
    [
        ("city", pa.string()),
        ("cell_id", pa.int32()),
        ("src", pa.int32()),
        ("dst", pa.int32()),
        ("relation", pa.string()),  # "src is <relation> of dst"
        ("dist_m", pa.float32()),
    ]
)

DESCRIPTIONS = pa.schema(
    [
        ("city", pa.string()),
        ("query_id", pa.string()),  # "<cell_id>-<tier>-<k>"
        ("cell_id", pa.int32()),
        ("split", pa.string()),
        ("tier", pa.string()),  # paper | jittered | paraphrased
        ("text", pa.string()),
        ("lat", pa.float64()),  # query point
        ("lon", pa.float64()),
        ("seed", pa.int64()),
        ("truth_nodes", pa.string()),  # JSON list of {"id", "label", "surface"}
        ("truth_edges", pa.string()),  # JSON list of {"src", "dst", "relation"}; -1 = observer
    ]
)

TEXT_NODES = pa.schema(
    [
        ("city", pa.string()),
        ("query_id", pa.string()),
        ("node_id", pa.int32()),
        ("label", pa.string()),
        ("is_observer", pa.bool_()),
        ("dist_m", pa.float32()),  # distance from the observer the text states, or null
    ]
)

TEXT_EDGES = pa.schema(
    [
        ("city", pa.string()),
        ("query_id", pa.string()),
        ("src", pa.int32()),
        ("dst", pa.int32()),
        ("relation", pa.string()),
    ]
)

TABLES: dict[str, pa.Schema] = {
    "osm_features": _OSM_FEATURES,
    "cells": CELLS,
    "scene_nodes": _SCENE_NODES,
    "scene_edges": _SCENE_EDGES,
    "scene_node_terms": _SCENE_NODE_TERMS,
    "scene_node_geoms": _SCENE_NODE_GEOMS,
    "descriptions": DESCRIPTIONS,
    "text_nodes": TEXT_NODES,
    "text_edges": TEXT_EDGES,
}

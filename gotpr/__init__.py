"""GOTPR: text-based place recognition on OpenStreetMap scene graphs.

Given an English description of what someone sees ("a bakery to my north, a tram
stop next to me"), rank a city's map cells by how well they fit it. The library is
organised by pipeline stage; the Dagster assets (``assets/``) and the ``gotpr``
command (``pipelines/cli.py``) call it, never the other way round.

Sub-packages
------------
osm
    OpenStreetMap in: local extracts (``.osm.pbf``/``.osm.bz2``) and the Overpass
    API, one features table per city.
scene
    Map scene graphs: the cell grid, nodes, relation edges, node terms, the local
    tangent-plane geometry they share, and a city's graphs loaded for scoring.
text
    Text in: seeded generated descriptions in tiers (``text.describe``) and the
    parser that turns a description into a scene graph (``text.parse``).
labels
    Label normalisation, label vectors (the packaged MiniLM in numpy), lexical
    scores and the per-city label similarity.
retrieval
    The query side: :class:`Retriever`, one module per method
    (``retrieval.methods``), the candidate index (FAISS, optional Milvus), its
    building, and :class:`Locator`.
model
    The graph-transformer embedder: featurisation, dense batching, modules,
    training and checkpoint I/O.
evaluate
    Recall, latency and throughput on generated tiers and hand-written sets.
report
    Tables and pictures for Dagster metadata and reports.
store
    The warehouse: Parquet partitions, DuckDB views, snapshots, locks and atomic
    writes.

Top-level modules: ``cities`` (the configured cities and their roles), ``settings``
(paths and constants), ``numeric`` (numpy network functions), ``errors``
(:class:`GotprError` and its subclasses), ``serve`` (the HTTP app of ``gotpr serve``),
``cancel`` (cooperative stop).

Public API
----------
The names in ``__all__`` below, importable from ``gotpr`` directly. They load on
first use (module ``__getattr__``), so ``import gotpr`` costs almost nothing and a
one-off ``gotpr locate`` imports only what its query needs.

Examples
--------
>>> import gotpr
>>> loc = gotpr.Locator.open("kitti")                       # doctest: +SKIP
>>> loc.locate("a church to my north", top_k=3).results[0]  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    # errors
    "GotprError": "gotpr.errors",
    "NotBuiltError": "gotpr.errors",
    "UnknownCityError": "gotpr.errors",
    "CheckpointError": "gotpr.errors",
    "MissingExtraError": "gotpr.errors",
    # cities
    "City": "gotpr.cities",
    "get_city": "gotpr.cities",
    "load_cities": "gotpr.cities",
    # scene graphs and text
    "SceneGraph": "gotpr.scene.graph",
    "parse_description": "gotpr.text.parse",
    "generate_descriptions": "gotpr.text.describe",
    # retrieval
    "METHODS": "gotpr.retrieval.methods.registry",
    "Retriever": "gotpr.retrieval.retriever",
    "Locator": "gotpr.locate.locator",
    "Answer": "gotpr.locate.locator",
    "CellIndex": "gotpr.retrieval.faiss_index",
    "MilvusCellIndex": "gotpr.retrieval.milvus_index",
    "open_index": "gotpr.retrieval.index",
    # model
    "GraphEmbedder": "gotpr.model.modules",
    "load_checkpoint": "gotpr.model.checkpoint",
    "save_checkpoint": "gotpr.model.checkpoint",
    # warehouse
    "read_table": "gotpr.store.warehouse",
    "write_table": "gotpr.store.warehouse",
    "query": "gotpr.store.sql",
}

__all__ = [
    "Answer", "CellIndex", "CheckpointError", "City", "GotprError", "GraphEmbedder", "Locator",
    "METHODS", "MilvusCellIndex", "MissingExtraError", "NotBuiltError", "Retriever",
    "SceneGraph", "UnknownCityError", "generate_descriptions", "get_city", "load_checkpoint",
    "load_cities", "open_index", "parse_description", "query", "read_table", "save_checkpoint",
    "write_table",
]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names load lazily
    from gotpr.cities import City, get_city, load_cities
    from gotpr.errors import (
        CheckpointError,
        GotprError,
        MissingExtraError,
        NotBuiltError,
        UnknownCityError,
    )
    from gotpr.locate.locator import Answer, Locator
    from gotpr.model.checkpoint import load_checkpoint, save_checkpoint
    from gotpr.model.modules import GraphEmbedder
    from gotpr.retrieval.faiss_index import CellIndex
    from gotpr.retrieval.index import open_index
    from gotpr.retrieval.methods.registry import METHODS
    from gotpr.retrieval.milvus_index import MilvusCellIndex
    from gotpr.retrieval.retriever import Retriever
    from gotpr.scene.graph import SceneGraph
    from gotpr.store.sql import query
    from gotpr.store.warehouse import read_table, write_table
    from gotpr.text.describe import generate_descriptions
    from gotpr.text.parse import parse_description


def __getattr__(name: str) -> Any:
    """Import a public name's module on first access and cache the name here."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gotpr' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

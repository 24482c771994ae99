"""Steps 6-8: label vectors, the embedder, and the per-city candidate index."""

import time
from pathlib import Path

import dagster as dg
import pandas as pd

from gotpr import settings
from gotpr.retrieval.labels import LabelVectors
from gotpr.retrieval.methods import build_cell_index, checkpoint_path, label_vectors_path
from pipelines.io_manager import ALLOW_MISSING
from pipelines.resources import ModelResource, WarehouseResource

RETRIEVAL_GROUP = "retrieval"


def _label_vectors(context: dg.AssetExecutionContext, store: WarehouseResource,
                   scene_nodes: pd.DataFrame, scene_node_terms: pd.DataFrame | None,
                   text_nodes: pd.DataFrame | None):
    city = store.city(context.partition_key)
    labels = set(scene_nodes["label"])
    if scene_node_terms is not None:
        labels |= set(scene_node_terms["term"])
    if text_nodes is not None:
        labels |= set(text_nodes["label"])
    # The label cache is its own file (gotpr.retrieval.labels), not an IO-managed table.
    path = label_vectors_path(city.name, store.path())
    vectors = LabelVectors(path)
    before = len(vectors)
    started = time.perf_counter()
    vectors.vectors(sorted(labels))
    vectors.save()
    return dg.MaterializeResult(metadata={
        "dagster/row_count": len(vectors), "new_labels": len(vectors) - before,
        "seconds": round(time.perf_counter() - started, 2),
        "bytes": path.stat().st_size if path.exists() else 0,
    })


@dg.asset(group_name=RETRIEVAL_GROUP, kinds={"pytorch"},
          description="The graph-transformer embedder: the committed checkpoint, or trained "
                      "on the training regions (never the target cities).")
def embedder(context: dg.AssetExecutionContext, model: ModelResource):
    from gotpr.model.checkpoint import load_checkpoint
    from gotpr.model.modules import n_parameters

    if model.train:
        from gotpr.model.embedder import train_default

        out = settings.warehouse_dir() / "models" / "gotpr-embedder.pt"
        out.parent.mkdir(parents=True, exist_ok=True)
        options = {"epochs": model.epochs} if model.epochs else {}
        train_default(out, seed=model.seed, log=context.log.info, **options)
    else:
        out = checkpoint_path(model.checkpoint or None)
    net, meta = load_checkpoint(out)
    card = Path(out).with_suffix(".md")
    return dg.MaterializeResult(metadata={
        "checkpoint": dg.MetadataValue.path(str(out)),
        "bytes": Path(out).stat().st_size,
        "parameters": n_parameters(net),
        "train_seconds": meta.get("train_seconds", float("nan")),
        "regions": dg.MetadataValue.json(meta.get("regions", [])),
        "model_card": dg.MetadataValue.md(card.read_text() if card.exists() else "(none)"),
    })


def _cell_index(context: dg.AssetExecutionContext, store: WarehouseResource,
                model: ModelResource):
    city = store.city(context.partition_key)
    started = time.perf_counter()
    meta = build_cell_index(city.name, store.path(), model.checkpoint or None)
    return dg.MaterializeResult(metadata={
        "dagster/row_count": meta["cells"], "kind": meta["kind"], "dim": meta["dim"],
        "bytes": meta["bytes"], "seconds": round(time.perf_counter() - started, 2),
        "path": dg.MetadataValue.path(meta["path"]),
    })


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """``label_vectors``, ``embedder`` (not partitioned) and ``cell_index``."""
    optional = {ALLOW_MISSING: True}
    label_vectors = dg.asset(
        name="label_vectors", partitions_def=partitions, group_name=RETRIEVAL_GROUP,
        kinds={"parquet"},
        # Either table may be absent (a build selecting retrieval without text): skip it.
        ins={"scene_node_terms": dg.AssetIn(metadata=optional),
             "text_nodes": dg.AssetIn(metadata=optional)},
        description="A vector for every distinct map label, node term and text label of the "
                    "city (MiniLM), cached.",
    )(_label_vectors)
    cell_index = dg.asset(
        name="cell_index", partitions_def=partitions, group_name=RETRIEVAL_GROUP,
        # build_cell_index reads the scene tables and the label cache itself.
        deps=["cells", "scene_nodes", "scene_edges", label_vectors, embedder],
        kinds={"faiss"},
        description="One L2-normalised vector per cell in a FAISS index, with its id mapping.",
    )(_cell_index)
    return [label_vectors, embedder, cell_index]

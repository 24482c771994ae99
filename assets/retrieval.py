"""Steps 6-8: label vectors, the embedder, and the per-city candidate index."""

import time
from pathlib import Path

import dagster as dg

from gotpr import settings
from gotpr.retrieval.labels import LabelVectors
from gotpr.retrieval.methods import build_cell_index, checkpoint_path, label_vectors_path
from gotpr.store import warehouse
from pipelines.partitions import city_partitions
from pipelines.resources import ModelResource, WarehouseResource

RETRIEVAL_GROUP = "retrieval"


@dg.asset(
    partitions_def=city_partitions, group_name=RETRIEVAL_GROUP,
    deps=["scene_nodes", "scene_node_terms", "text_nodes"], kinds={"parquet"},
    description="A vector for every distinct map label, node term and text label of the "
                "city (MiniLM), cached.",
)
def label_vectors(context: dg.AssetExecutionContext, store: WarehouseResource):
    city = store.city(context.partition_key)
    labels = set(warehouse.read_table("scene_nodes", city.name, store.path())["label"])
    if warehouse.has_table("scene_node_terms", city.name, store.path()):
        labels |= set(warehouse.read_table("scene_node_terms", city.name, store.path())["term"])
    if warehouse.has_table("text_nodes", city.name, store.path()):
        labels |= set(warehouse.read_table("text_nodes", city.name, store.path())["label"])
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


@dg.asset(
    partitions_def=city_partitions, group_name=RETRIEVAL_GROUP,
    deps=["cells", "scene_nodes", "scene_edges", "label_vectors", "embedder"],
    kinds={"faiss"},
    description="One L2-normalised vector per cell in a FAISS index, with its id mapping.",
)
def cell_index(context: dg.AssetExecutionContext, store: WarehouseResource,
               model: ModelResource):
    city = store.city(context.partition_key)
    started = time.perf_counter()
    meta = build_cell_index(city.name, store.path(), model.checkpoint or None)
    return dg.MaterializeResult(metadata={
        "dagster/row_count": meta["cells"], "kind": meta["kind"], "dim": meta["dim"],
        "bytes": meta["bytes"], "seconds": round(time.perf_counter() - started, 2),
        "path": dg.MetadataValue.path(meta["path"]),
    })

"""Steps 6-8: label vectors, the embedder, and the per-city candidate index."""

import time
from pathlib import Path

import dagster as dg
import pandas as pd

from assets.checkpoint_io import CHECKPOINT_IO
from assets.groups import RETRIEVAL_GROUP
from assets.io_manager import ALLOW_MISSING
from assets.resources import ModelResource, WarehouseResource
from gotpr.errors import CityConfigError
from gotpr.labels.vectors import LabelVectors
from gotpr.model.checkpoint import load_checkpoint
from gotpr.retrieval.build_index import build_cell_index
from gotpr.retrieval.paths import checkpoint_path, label_vectors_path
from gotpr.store import generations, warehouse
from gotpr.threads import single_thread_inference


def _label_vectors(context: dg.AssetExecutionContext, store: WarehouseResource,
                   scene_nodes: pd.DataFrame, scene_node_terms: pd.DataFrame | None,
                   text_nodes: pd.DataFrame | None):
    city = store.city(context.partition_key)
    labels = set(scene_nodes["label"])
    if scene_node_terms is not None:
        labels |= set(scene_node_terms["term"])
    if text_nodes is not None:
        labels |= set(text_nodes["label"])
    # The label cache is its own file (gotpr.labels.vectors), not an IO-managed table.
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


def _embedder(context: dg.AssetExecutionContext, model: ModelResource,
              store: WarehouseResource):
    """The committed (or named) checkpoint, or a model trained on the training cities."""
    if not model.train:
        path = checkpoint_path(model.checkpoint or None)
        meta = load_checkpoint(path)[1]
        context.add_output_metadata(_model_metadata(meta))
        return path
    from gotpr.model.embedder import train_from_pairs
    from gotpr.model.training_data import TRAINING_TABLES, region_pairs

    started = time.perf_counter()
    data = []
    for city in store.training_cities(model.regions):
        tables = {t: warehouse.read_table(t, city.name, store.path()) for t in TRAINING_TABLES
                  if warehouse.has_table(t, city.name, store.path())}
        data.append(region_pairs(city.name, tables, per_cell=model.per_cell,
                                 max_cells=model.max_cells, seed=model.seed,
                                 log=context.log.info))
    if not data:
        raise CityConfigError("no training city: give a city role = 'train' or 'both' in "
                              "the cities file")
    vectors = LabelVectors(store.path() / "cache" / "label_vectors_train.parquet")
    options = {"epochs": model.epochs} if model.epochs else {}
    trained = train_from_pairs(data, vectors, seed=model.seed, per_cell=model.per_cell,
                               data_seconds=time.perf_counter() - started,
                               log=context.log.info, validate=_tune_recall(context, model, store),
                               lr=model.lr or None, **options)
    context.add_output_metadata(_model_metadata(trained.meta))
    return trained


def _tune_recall(context: dg.AssetExecutionContext, model: ModelResource,
                 store: WarehouseResource):
    """The per-epoch recall on the hand-written set's tune half, where its cities are built."""
    if not model.tune_recall:
        return None
    from gotpr.evaluate.dev_recall import TuneRecall

    tune = TuneRecall(store.path(), cities=model.tune_cities or None, log=context.log.info)
    if not tune:
        context.log.info("no development city is built in this warehouse: training without "
                         "tune recall (bench/bench_human.py builds them)")
        return None
    return tune


def _model_metadata(meta: dict) -> dict:
    out = {
        "parameters": int(meta.get("parameters", 0)),
        "train_seconds": meta.get("train_seconds", float("nan")),
        "regions": dg.MetadataValue.json(meta.get("regions", [])),
    }
    history = meta.get("history") or []
    if history:
        last = history[-1]
        out["epochs_run"] = len([h for h in history if h.get("epoch", 0) > 0])
        out["final_loss"] = float(last.get("loss", float("nan")))
        for key in ("val_recall@1", "tune_named_R@10", "tune_name_free_R@10"):
            if key in last:
                out[f"final_{key}"] = float(last[key])
    return out


def _cell_index(context: dg.AssetExecutionContext, store: WarehouseResource, embedder: Path):
    city = store.city(context.partition_key)
    started = time.perf_counter()
    # One thread, as queries run: the stored cell vectors do not depend on the core count.
    single_thread_inference()
    meta = build_cell_index(city.name, store.path(), str(embedder))
    return dg.MaterializeResult(metadata={
        "dagster/row_count": meta["cells"], "kind": meta["kind"], "dim": meta["dim"],
        "bytes": meta["bytes"], "seconds": round(time.perf_counter() - started, 2),
        "path": dg.MetadataValue.path(str(generations.published_path(meta["path"]))),
    })


def build_assets(partitions: dg.PartitionsDefinition,
                 training: list[str]) -> list[dg.AssetsDefinition]:
    """``label_vectors``, ``embedder`` (not partitioned) and ``cell_index``.

    ``training`` names the training cities, whose tables a retraining ``embedder`` reads.
    """
    optional = {ALLOW_MISSING: True}
    from_training = dg.SpecificPartitionsPartitionMapping(training)
    embedder = dg.asset(
        name="embedder", group_name=RETRIEVAL_GROUP, kinds={"pytorch"},
        io_manager_key=CHECKPOINT_IO,
        # Read only when retraining (ModelResource.train), so they are dependencies, not
        # inputs: a default build never loads the training cities' tables.
        deps=[dg.AssetDep(table, partition_mapping=from_training) for table in
              ("cells", "scene_nodes", "scene_edges", "descriptions", "text_nodes",
               "text_edges")],
        description="The graph-transformer embedder: the committed checkpoint, or trained on "
                    "the train/val cells of the training cities (role train or both; never "
                    "the target cities).",
    )(_embedder)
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
        deps=["cells", "scene_nodes", "scene_edges", label_vectors],
        ins={"embedder": dg.AssetIn()},
        kinds={"faiss"},
        description="One L2-normalised vector per cell in a FAISS index, with its id mapping.",
    )(_cell_index)
    return [label_vectors, embedder, cell_index]

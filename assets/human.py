"""Recall on hand-written descriptions: the spots of the human set that lie in this city."""

from pathlib import Path

import dagster as dg
import pandas as pd

from gotpr.evaluate import human
from gotpr.report.markdown import markdown_table
from gotpr.retrieval.retriever import Retriever
from gotpr.text.parse import load_nlp
from gotpr.threads import single_thread_inference
from pipelines.resources import HumanSetResource, WarehouseResource

#: The default method, its parts, the paper's method and the two keyword baselines.
HUMAN_METHODS = ("hybrid", "match", "rerank", "bm25", "bm25_dir")


def _human_dev_recall(context: dg.AssetExecutionContext, store: WarehouseResource,
                     human_set: HumanSetResource, embedder: Path):
    city = store.city(context.partition_key)
    queries = human.load_set(human_set.path or None)
    single_thread_inference()  # ranks as `gotpr locate` does
    retriever = Retriever.open(city.name, store.path(), checkpoint=str(embedder))
    rows = human.rows_in_city(queries, retriever.city.lat, retriever.city.lon)
    if rows.empty:
        recall = human.recall_table(pd.DataFrame())
        context.log.info(f"{city.name}: no hand-written description has its spot here")
    else:
        recall, per_query = human.evaluate(retriever, rows, HUMAN_METHODS, nlp=load_nlp())
        context.log.info(f"{city.name}: {len(rows)} hand-written descriptions evaluated")
    recall.insert(0, "city", city.name)
    metadata = {"descriptions": len(rows)}
    if not rows.empty:
        table = human.wide(recall).reset_index()
        metadata["recall"] = dg.MetadataValue.md(markdown_table(table))
        free = per_query[(per_query["method"] == "hybrid") & ~per_query["named"]]
        if len(free):
            metadata["hybrid_r1_name_free"] = float(free["hit@1"].mean())
    return dg.Output(recall, metadata=metadata)


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """``human_dev_recall`` partitioned by ``partitions``."""
    return [dg.asset(
        name="human_dev_recall", partitions_def=partitions, group_name="evaluation",
        kinds={"parquet"},
        # The retriever opens the city's index, node terms and scene tables itself.
        deps=["cell_index", "scene_node_terms"],
        ins={"embedder": dg.AssetIn()},
        description="Recall@1/5/10 within 40 m on the hand-written descriptions whose spot "
                    "lies in this city, per method, named vs name-free, tune vs check.",
    )(_human_dev_recall)]

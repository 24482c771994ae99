"""Recall on hand-written descriptions: the spots of the human sets that lie in this city."""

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


def _sets(human_set: HumanSetResource) -> list[tuple[str, Path | None]]:
    """The sets to evaluate: the resource's file alone (set ``custom``), else the clean
    and the hurried development sets side by side."""
    if human_set.path:
        return [("custom", Path(human_set.path))]
    return [("clean", None), ("hurried", human.set_path("hurried"))]


def _human_dev_recall(context: dg.AssetExecutionContext, store: WarehouseResource,
                     human_set: HumanSetResource, embedder: Path):
    city = store.city(context.partition_key)
    single_thread_inference()  # ranks as `gotpr locate` does
    retriever = Retriever.open(city.name, store.path(), checkpoint=str(embedder))
    tables, metadata, nlp = [], {}, None
    for set_name, path in _sets(human_set):
        queries = human.load_set(path)
        rows = human.rows_in_city(queries, retriever.city.lat, retriever.city.lon)
        suffix = "" if set_name in ("clean", "custom") else f"_{set_name}"
        metadata[f"descriptions{suffix}"] = len(rows)
        if rows.empty:
            context.log.info(f"{city.name}: no {set_name} description has its spot here")
            continue
        nlp = nlp or load_nlp()
        recall, per_query = human.evaluate(retriever, rows, HUMAN_METHODS, nlp=nlp,
                                           set_name=set_name)
        context.log.info(f"{city.name}: {len(rows)} {set_name} descriptions evaluated")
        tables.append(recall)
        table = human.wide(recall.drop(columns="set")).reset_index()
        metadata[f"recall{suffix}"] = dg.MetadataValue.md(markdown_table(table))
        free = per_query[(per_query["method"] == "hybrid") & ~per_query["named"]]
        if len(free):
            metadata[f"hybrid_r1_name_free{suffix}"] = float(free["hit@1"].mean())
    recall = pd.concat(tables, ignore_index=True) if tables else \
        human.recall_table(pd.DataFrame(columns=["set"]))
    recall.insert(0, "city", city.name)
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
                    "lies in this city, per method, named vs name-free, tune vs check, for "
                    "the clean and the hurried set (column set).",
    )(_human_dev_recall)]

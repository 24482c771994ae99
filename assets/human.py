"""Recall and positions on hand-written descriptions: the spots of the human set in this city."""

from pathlib import Path

import dagster as dg
import pandas as pd

from gotpr.evaluate import human, positions
from gotpr.position.calibration import default_path
from gotpr.report import plots
from gotpr.report.markdown import markdown_table
from gotpr.retrieval.retriever import Retriever
from gotpr.store import warehouse
from gotpr.text.parse import load_nlp
from gotpr.threads import single_thread_inference
from pipelines.resources import HumanSetResource, WarehouseResource

#: The default method, its parts, the paper's method and the two keyword baselines.
HUMAN_METHODS = ("hybrid", "match", "rerank", "bm25", "bm25_dir")
#: The method ``gotpr locate`` answers with: its answers' positions are measured.
POSITION_METHOD = "hybrid"


def human_table(recall: pd.DataFrame, per_position: pd.DataFrame) -> pd.DataFrame:
    """One row per split, names and method: R@1/5/10 within 40 m and, on the default
    method's rows, the position and confidence columns (:mod:`gotpr.evaluate.positions`)."""
    table = human.wide(recall).reset_index()
    if per_position.empty:
        for col in (*(f"R@{k}" for k in human.KS), *positions.MEASURE_COLUMNS):
            if col not in table:
                table[col] = pd.Series(dtype=float)
        return table
    return positions.merge_recall(table, positions.position_table(per_position),
                                  POSITION_METHOD)


def _human_dev_recall(context: dg.AssetExecutionContext, store: WarehouseResource,
                     human_set: HumanSetResource, embedder: Path):
    city = store.city(context.partition_key)
    queries = human.load_set(human_set.path or None)
    single_thread_inference()  # ranks as `gotpr locate` does
    retriever = Retriever.open(city.name, store.path(), checkpoint=str(embedder))
    rows = human.rows_in_city(queries, retriever.city.lat, retriever.city.lon)
    metadata = {"descriptions": len(rows)}
    if rows.empty:
        table = human_table(human.recall_table(pd.DataFrame()), pd.DataFrame())
        context.log.info(f"{city.name}: no hand-written description has its spot here")
        table.insert(0, "city", city.name)
        return dg.Output(table, metadata=metadata)
    nlp = load_nlp()
    recall, per_query = human.evaluate(retriever, rows, HUMAN_METHODS, nlp=nlp)
    locator = positions.open_locator(retriever, root=store.path(), nlp=nlp)
    calibrator = locator.calibrator
    per_position = positions.locate_rows(locator, rows, method=POSITION_METHOD)
    context.log.info(f"{city.name}: {len(rows)} hand-written descriptions evaluated")
    table = human_table(recall, per_position)
    metadata["recall"] = dg.MetadataValue.md(markdown_table(
        table[["split", "names", "method", "R@1", "R@5", "R@10", "n"]]))
    pos = positions.position_table(per_position)
    metadata["positions"] = dg.MetadataValue.md(markdown_table(pos.round(3)))
    free = per_query[(per_query["method"] == "hybrid") & ~per_query["named"]]
    if len(free):
        metadata["hybrid_r1_name_free"] = float(free["hit@1"].mean())
    if calibrator is not None:
        png = reliability_png(per_position, warehouse.artifact_dir(city.name, store.path())
                              / "reliability.png", title=city.name)
        metadata["reliability"] = dg.MetadataValue.md(plots.png_markdown(png, "reliability"))
        all_rows = pos[pos["names"] == "all"].set_index("split")
        for split in all_rows.index:
            metadata[f"ece_{split}"] = float(all_rows.loc[split, "ece"])
    else:
        context.log.info(f"no confidence calibrator at {default_path()}: confidence not scored")
    metadata.update(_asking_metadata(locator, rows))
    table.insert(0, "city", city.name)
    return dg.Output(table, metadata=metadata)


#: Questions a simulated caller answers per description in the asset (issue 18).
ASK_ROUNDS = 3


def _asking_metadata(locator, rows: pd.DataFrame) -> dict:
    """Asking back on this city's descriptions: the simulated caller's table, markdown."""
    from gotpr.evaluate import ask

    if locator.questioner() is None:
        return {}
    per_query = ask.evaluate_asking(locator, rows, max_answers=ASK_ROUNDS)
    table = ask.asking_table(per_query)
    out = {"asking": dg.MetadataValue.md(markdown_table(ask.wide(table).reset_index()))}
    for (split, names), g in table.groupby(["split", "names"]):
        two = g[(g["error_rate"] == 0) & (g["answers"] == 2)]
        if len(two) and names != "all":
            out[f"ask2_within25_{split}_{names}"] = float(two["within_25"].iloc[0])
    return out


def reliability_png(per_position: pd.DataFrame, path: Path, title: str = "") -> Path:
    """The reliability diagram of the top answers' confidence, one panel per split."""
    groups = {}
    for split, g in per_position.groupby("split"):
        hit = g["err_m"] <= positions.HIT_M
        ece = positions.expected_calibration_error(g["confidence"], hit)
        groups[f"{split} (n={len(g)}, ECE {ece:.3f})"] = positions.reliability(
            g["confidence"], hit)
    return plots.reliability_diagram(groups, path, title=title)


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """``human_dev_recall`` partitioned by ``partitions``."""
    return [dg.asset(
        name="human_dev_recall", partitions_def=partitions, group_name="evaluation",
        kinds={"parquet"},
        # The retriever opens the city's index, node terms and scene tables itself.
        deps=["cell_index", "scene_node_terms"],
        ins={"embedder": dg.AssetIn()},
        description="Recall@1/5/10 within 40 m on the hand-written descriptions whose spot "
                    "lies in this city, per method, named vs name-free, tune vs check; on "
                    "the default method's rows the top answer's error (within 10/25/40 m, "
                    "median), any of the top 5 within 25 m, and the confidence's ECE and "
                    "accuracy / coverage at >= 0.8, beside the cell-centre figures; the "
                    "reliability diagram in the metadata; asking back (a simulated caller "
                    "answering up to 3 questions, truthful and 10 % wrong) in 'asking'.",
    )(_human_dev_recall)]

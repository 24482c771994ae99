"""Recall and positions on hand-written descriptions: the spots of the human sets in this city."""

from pathlib import Path

import dagster as dg
import pandas as pd

from assets.groups import EVALUATION_GROUP
from assets.resources import HumanSetResource, WarehouseResource
from gotpr.evaluate import human, positions
from gotpr.position.calibration import default_path
from gotpr.report import plots
from gotpr.report.markdown import markdown_table
from gotpr.retrieval.retriever import Retriever
from gotpr.store import warehouse
from gotpr.text.parse import load_nlp
from gotpr.threads import single_thread_inference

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
    tables, metadata, nlp, locator = [], {}, None, None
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
        locator = locator or positions.open_locator(retriever, root=store.path(), nlp=nlp)
        per_position = positions.locate_rows(locator, rows, method=POSITION_METHOD)
        context.log.info(f"{city.name}: {len(rows)} {set_name} descriptions evaluated")
        table = human_table(recall.drop(columns="set"), per_position)
        table.insert(0, "set", set_name)
        tables.append(table)
        metadata[f"recall{suffix}"] = dg.MetadataValue.md(markdown_table(
            table[["split", "names", "method", "R@1", "R@5", "R@10", "n"]]))
        pos = positions.position_table(per_position)
        metadata[f"positions{suffix}"] = dg.MetadataValue.md(markdown_table(pos.round(3)))
        free = per_query[(per_query["method"] == "hybrid") & ~per_query["named"]]
        if len(free):
            metadata[f"hybrid_r1_name_free{suffix}"] = float(free["hit@1"].mean())
        if locator.calibrator is None:
            context.log.info(f"no confidence calibrator at {default_path()}: confidence "
                             f"not scored")
        elif not suffix:
            png = reliability_png(per_position, warehouse.artifact_dir(city.name, store.path())
                                  / "reliability.png", title=city.name)
            metadata["reliability"] = dg.MetadataValue.md(plots.png_markdown(png,
                                                                              "reliability"))
            all_rows = pos[pos["names"] == "all"].set_index("split")
            for split in all_rows.index:
                metadata[f"ece_{split}"] = float(all_rows.loc[split, "ece"])
        if not suffix:  # asking back on the careful set only: three simulated callers each
            metadata.update(_asking_metadata(locator, rows))
    if tables:
        table = pd.concat(tables, ignore_index=True)
    else:
        table = human_table(human.recall_table(pd.DataFrame()), pd.DataFrame())
        table.insert(0, "set", pd.Series(dtype=str))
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
        name="human_dev_recall", partitions_def=partitions, group_name=EVALUATION_GROUP,
        kinds={"parquet"},
        # The retriever opens the city's index, node terms and scene tables itself.
        deps=["cell_index", "scene_node_terms"],
        ins={"embedder": dg.AssetIn()},
        description="Recall@1/5/10 within 40 m on the hand-written descriptions whose spot "
                    "lies in this city, per method, named vs name-free, tune vs check, for "
                    "the clean and the hurried set (column set); on the default method's "
                    "rows the top answer's error (within 10/25/40 m, median), any of the "
                    "top 5 within 25 m, and the confidence's ECE and accuracy / coverage at "
                    ">= 0.8, beside the cell-centre figures; the reliability diagram in the "
                    "metadata; asking back (a simulated caller answering up to 3 questions, "
                    "truthful and 10 % wrong) in 'asking'.",
    )(_human_dev_recall)]

"""Step 9: recall, timings and sizes per city, and the cross-city report.

The ``evaluation`` asset runs the quick plan by default (what ``gotpr build``
materializes: a fixed sample of 100 queries per tier, every method but GED);
``full_evaluation_job`` and ``gotpr evaluate CITY --full`` run it with
``mode: full`` (every query, GED on a sample).
"""

import time
from pathlib import Path

import dagster as dg
import pandas as pd

from assets.groups import EVALUATION_GROUP
from assets.io_manager import ALLOW_MISSING, TABLE
from assets.resources import TextResource, WarehouseResource
from gotpr.evaluate.positions import open_locator, tier_positions
from gotpr.evaluate.tiers import PAPER, EvalPlan, evaluate_city, recall_markdown, sample_per_tier
from gotpr.labels.lexicon import TERM_LEXICAL_FILE
from gotpr.model.query_encoder import FILE_NAME as QUERY_ENCODER_FILE
from gotpr.report import plots
from gotpr.report.markdown import markdown_table
from gotpr.retrieval.paths import index_dir
from gotpr.retrieval.retriever import Retriever
from gotpr.scene.graph import text_graphs_from_tables
from gotpr.store import warehouse
from gotpr.text.parse import load_nlp
from gotpr.threads import single_thread_inference

#: Jittered-tier queries answered through the locator (refined positions) per plan.
_JITTERED_POSITIONS = {"quick": 30, "full": 100}


class EvaluationConfig(dg.Config):
    """Which evaluation plan to run (see :class:`gotpr.evaluate.tiers.EvalPlan`)."""

    mode: str = "quick"  # "quick": 100 queries per tier, no GED; "full": every query
    progress: bool = False  # a progress bar on stderr (the CLI turns it on)


def query_cells(city, cells: pd.DataFrame) -> pd.DataFrame:
    """The cells a city's evaluation queries come from: test-split cells of a city that is
    trained on (its role in the cities file), every cell otherwise."""
    split = city.query_split
    return cells[cells["split"] == split] if split else cells


def city_sizes(city: str, root: Path, checkpoint: Path) -> pd.DataFrame:
    n_cells = len(warehouse.read_table("cells", city, root))
    rows = [(t, warehouse.partition_bytes(t, city, root))
            for t in ("cells", "scene_nodes", "scene_edges", "osm_features", "label_vectors")]
    idx = index_dir(city, root)
    files = {p.name: p.stat().st_size for p in idx.iterdir()} if idx.exists() else {}
    # The index folder also carries model weights and a lexical cache for the query side;
    # they are not per-cell index data, so they are counted on their own rows.
    attached = {QUERY_ENCODER_FILE: "query_encoder", TERM_LEXICAL_FILE: "term_lexicon"}
    rows.append(("cell_index", sum(b for name, b in files.items() if name not in attached)))
    rows.extend((artifact, files.get(name, 0)) for name, artifact in attached.items())
    rows.append(("embedder", checkpoint.stat().st_size if checkpoint.exists() else 0))
    frame = pd.DataFrame(rows, columns=["artifact", "bytes"])
    graphs_index = frame[frame["artifact"].isin(["cells", "scene_nodes", "scene_edges",
                                                 "cell_index"])]["bytes"].sum()
    frame = pd.concat([frame, pd.DataFrame([("graphs+index", graphs_index)],
                                           columns=["artifact", "bytes"])])
    frame.insert(0, "city", city)
    frame["n_cells"] = n_cells
    frame["mb_per_1000_cells"] = frame["bytes"] / 1e6 / max(n_cells, 1) * 1000
    return frame.reset_index(drop=True)


def _evaluation(context: dg.AssetExecutionContext, config: EvaluationConfig,
                store: WarehouseResource, text: TextResource, embedder: Path,
                descriptions: pd.DataFrame, cells: pd.DataFrame, text_nodes: pd.DataFrame,
                text_edges: pd.DataFrame):
    plan = EvalPlan.named(config.mode)
    city = store.city(context.partition_key)
    root = store.path()
    started = time.perf_counter()
    single_thread_inference()  # latency is timed as `gotpr locate` runs a query
    retriever = Retriever.open(city.name, root, checkpoint=str(embedder))
    desc = descriptions
    cells = query_cells(city, cells)
    queries = sample_per_tier(desc[desc["cell_id"].isin(cells["cell_id"])], plan.per_tier)
    # The text graphs were parsed at build time (nlp.pipe in batches): read, not re-parsed.
    graphs = text_graphs_from_tables(text_nodes, text_edges)
    context.log.info(f"{plan.mode} evaluation of {city.name}: {len(queries)} queries, "
                     f"methods {', '.join(plan.methods)}")
    with ProgressBar(config.progress, f"{city.name} ({plan.mode})") as progress:
        recall, timings = evaluate_city(
            retriever, queries, graphs, plan.methods, max_queries=plan.sampled,
            latency_queries=plan.latency_queries, nlp=load_nlp(), mode=plan.mode,
            progress=progress, log=context.log.info)
    # Positions on the tier whose observer stands off the cell point (issue 16).
    jittered = tier_positions(open_locator(retriever, root=root, nlp=load_nlp()), queries,
                              n=_JITTERED_POSITIONS[plan.mode])
    seconds = time.perf_counter() - started
    sizes = city_sizes(city.name, root, embedder)
    png = plots.recall_curve(recall, warehouse.artifact_dir(city.name, root) / "recall.png",
                             title=city.name)
    yield dg.Output(recall, output_name="recall", metadata={
        "recall_exact_cell": dg.MetadataValue.md(recall_markdown(recall)),
        "recall_within_25m": dg.MetadataValue.md(recall_markdown(recall, within=True)),
        "plot": dg.MetadataValue.md(plots.png_markdown(png, "recall@k")),
        "n_queries": len(queries), "n_cells": len(retriever.city), "mode": plan.mode,
        "seconds": round(seconds, 1),
        **({"jittered_positions": dg.MetadataValue.md(markdown_table(
            pd.DataFrame([jittered]).round(3)))} if jittered["n"] else {}),
        **{f"jittered_{k}": round(v, 3) for k, v in jittered.items()
           if k.startswith(("within", "cell_within"))},
    })
    yield dg.Output(timings, output_name="timings", metadata={
        "table": dg.MetadataValue.md(markdown_table(timings.drop(columns=["city"]))),
        "mode": plan.mode,
    })
    yield dg.Output(sizes, output_name="sizes", metadata={
        "table": dg.MetadataValue.md(markdown_table(sizes.drop(columns=["city"]))),
    })


class ProgressBar:
    """A rich progress bar on stderr, one task per method; a no-op when off."""

    def __init__(self, enabled: bool, title: str):
        self.enabled, self.title = enabled, title
        self.tasks: dict[str, int] = {}

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self.bar = Progress(TextColumn(f"{self.title} [bold]{{task.description}}"), BarColumn(),
                            MofNCompleteColumn(), TimeElapsedColumn(),
                            console=Console(stderr=True))
        self.bar.__enter__()
        return self.update

    def update(self, method: str, done: int, total: int) -> None:
        if method not in self.tasks:
            self.tasks[method] = self.bar.add_task(method, total=total)
        self.bar.update(self.tasks[method], completed=done, total=total)

    def __exit__(self, *exc):
        if self.enabled:
            self.bar.__exit__(*exc)


def _evaluation_report(context: dg.AssetExecutionContext, recall: dict, timings: dict,
                       sizes: dict):
    # Each input is {city: frame} of the cities that have the table (see the IO manager).
    if not recall:
        raise dg.Failure("no city has a recall table yet; materialize 'recall' for a city")
    frames = {"recall": list(recall.values()), "timings": list(timings.values()),
              "sizes": list(sizes.values())}
    recall = pd.concat(frames["recall"])
    wide = recall.pivot_table(index=["city", "tier", "method"], columns="k",
                              values="recall_cell").reset_index()
    wide.columns = [f"R@{c}" if isinstance(c, int) else c for c in wide.columns]
    paper = pd.DataFrame([{"city": f"paper:{c}", "tier": "paper", "method": "GOTPR",
                           "R@1": v["r1"], "R@3": v["r3"], "R@5": v["r5"]}
                          for c, v in PAPER.items()])
    report = pd.concat([wide, paper], ignore_index=True)
    # Written by the IO manager as table "report", partition "all".
    return dg.Output(report, metadata={
        "recall": dg.MetadataValue.md(markdown_table(report)),
        "timings": dg.MetadataValue.md(markdown_table(pd.concat(frames["timings"]))),
        "sizes": dg.MetadataValue.md(markdown_table(pd.concat(frames["sizes"]))),
    })


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """The per-city ``evaluation`` multi-asset (recall, timings, sizes) and the report."""
    evaluation = dg.multi_asset(
        name="evaluation",
        outs={
            "recall": dg.AssetOut(
                group_name=EVALUATION_GROUP, kinds={"parquet"},
                description="Recall@1/3/5/10 (exact cell, within 25 m) per method, tier."),
            "timings": dg.AssetOut(
                group_name=EVALUATION_GROUP, kinds={"parquet"},
                description="Latency p50/p95 per query (parse in/excluded), pairs/s."),
            "sizes": dg.AssetOut(
                group_name=EVALUATION_GROUP, kinds={"parquet"},
                description="Bytes of graph tables, index and model, per 1000 cells."),
        },
        # The retriever opens the city's index, label cache and scene tables itself.
        deps=["cell_index"],
        partitions_def=partitions,
    )(_evaluation)
    # Every city's tables; a city not evaluated yet is left out.
    every_city = dg.AssetIn(metadata={ALLOW_MISSING: True})
    report = dg.asset(
        name="evaluation_report", group_name=EVALUATION_GROUP, kinds={"parquet"},
        metadata={TABLE: "report"},
        ins={"recall": every_city, "timings": every_city, "sizes": every_city},
        description="Every built city's recall, latency and size beside the paper's figures.",
    )(_evaluation_report)
    return [evaluation, report]

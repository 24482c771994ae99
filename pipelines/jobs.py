"""Per-city jobs: the quick first build, and the full evaluation on its own.

``city_build_job`` is what ``gotpr build CITY`` materializes (warehouse, text,
label vectors, cell index and the quick evaluation); ``full_evaluation_job``
re-runs only the evaluation assets with ``mode: full``, as
``gotpr evaluate CITY --full`` does in-process.
"""

from __future__ import annotations

import time

import dagster as dg

#: The per-city evaluation assets (one multi-asset, op ``evaluation``).
EVALUATION_ASSETS = ("recall", "timings", "sizes")


def evaluation_run_config(mode: str, progress: bool = False) -> dict:
    """Run config selecting the evaluation plan of the ``evaluation`` op."""
    return {"ops": {"evaluation": {"config": {"mode": mode, "progress": progress}}}}


city_build_job = dg.define_asset_job(
    "city_build_job",
    selection=dg.AssetSelection.groups("city_warehouse", "text", "retrieval", "evaluation")
    - dg.AssetSelection.assets("embedder", "evaluation_report"),
    description="One city end to end with the quick evaluation (100 queries per tier, no GED).",
)

full_evaluation_job = dg.define_asset_job(
    "full_evaluation_job",
    selection=dg.AssetSelection.assets(*EVALUATION_ASSETS),
    config=evaluation_run_config("full"),
    description="Every query of one city with every method (GED and re-rank-all on samples).",
)


def run_evaluation(city_name: str, *, mode: str = "full", cities_file: str | None = None,
                   progress: bool = True, summary: bool = True):
    """Materialize one city's evaluation assets in-process; returns the Dagster result.

    Dagster's console log is silenced (a failure is raised as itself) so the
    progress bar stays readable; the run's events are in the result (and in
    ``dagster dev`` with DAGSTER_HOME).

    Raises
    ------
    GotprError
        An unknown city or mode, or a city not built up to its cell index
        (:class:`NotBuiltError`, naming what to build).
    """
    from gotpr.cities import get_city
    from gotpr.errors import GotprError
    from gotpr.evaluate.tiers import EvalPlan

    get_city(city_name, cities_file)  # an unknown city fails here, with the list of known ones
    EvalPlan.named(mode)  # an unknown mode too, before Dagster starts
    from gotpr.retrieval.paths import require_cell_index

    require_cell_index(city_name)
    from pipelines.build import dagster_instance
    from pipelines.definitions import build_definitions, materialize

    config = evaluation_run_config(mode, progress)
    config["loggers"] = {"console": {"config": {"log_level": "CRITICAL"}}}
    started = time.perf_counter()
    try:
        result = materialize(
            build_definitions(cities_file),
            selection=dg.AssetSelection.assets(*EVALUATION_ASSETS),
            partition_key=city_name,
            instance=dagster_instance(),
            run_config=config,
            raise_on_error=True,
        )
    except dg.DagsterUserCodeExecutionError as exc:
        # A NotBuiltError inside the step reads best as itself, not as a Dagster trace.
        if isinstance(exc.user_exception, GotprError):
            raise exc.user_exception from None
        raise
    if summary:
        _print_summary(city_name, mode, time.perf_counter() - started)
    return result


def _print_summary(city: str, mode: str, elapsed: float) -> None:
    from rich.console import Console
    from rich.table import Table

    from gotpr.store import warehouse

    recall = warehouse.read_table("recall", city)
    timings = warehouse.read_table("timings", city).set_index("method")
    wide = recall[recall["k"].isin([1, 5])].pivot_table(
        index="method", columns=["tier", "k"], values="recall_cell", sort=False)
    table = Table(title=f"{city}: {mode} evaluation in {elapsed:.1f} s (recall of the exact "
                        f"cell, R@1 / R@5)")
    table.add_column("method")
    tiers = sorted({t for t, _ in wide.columns})
    for tier in tiers:
        table.add_column(tier, justify="right")
    for col in ("queries", "queries/s", "p50 ms"):
        table.add_column(col, justify="right")
    for method, row in wide.iterrows():
        t = timings.loc[method]
        table.add_row(method, *(f"{row[(tier, 1)]:.3f} / {row[(tier, 5)]:.3f}" for tier in tiers),
                      f"{int(t['n_queries']):,}", f"{t['queries_per_s']:.1f}",
                      f"{t['p50_ms']:.1f}")
    Console(stderr=True).print(table)

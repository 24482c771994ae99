"""``gotpr build``: materialize one city's assets in-process through Dagster."""

import os
import time

import dagster as dg

from gotpr import warehouse
from gotpr.cities import get_city

GROUPS = {
    "warehouse": "city_warehouse",
    "text": "text",
    "retrieval": "retrieval",
    "evaluation": "evaluation",
}


def _instance() -> dg.DagsterInstance:
    # With DAGSTER_HOME set the run shows up in `dagster dev`; otherwise keep nothing.
    if os.environ.get("DAGSTER_HOME"):
        return dg.DagsterInstance.get()
    return dg.DagsterInstance.ephemeral()


def build_city(city_name: str, *, cities_file: str | None = None, select: str = "all"):
    """Materialize the selected asset groups of ``city_name``; returns the Dagster result."""
    if cities_file:
        os.environ["GOTPR_CITIES"] = str(cities_file)
    get_city(city_name)  # an unknown city fails here, with the list of known ones
    from pipelines import definitions

    groups = list(GROUPS) if select == "all" else [g.strip() for g in select.split(",")]
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        raise ValueError(f"unknown group(s) {unknown}; choose from {', '.join(GROUPS)}")
    # The embedder and the cross-city report are not per city: they are loaded or
    # materialized on their own (``dagster asset materialize --select embedder``).
    selection = dg.AssetSelection.groups(*(GROUPS[g] for g in groups)) - dg.AssetSelection.assets(
        "embedder", "evaluation_report")
    started = time.perf_counter()
    result = dg.materialize(
        [*definitions.ALL_ASSETS, *definitions.ALL_CHECKS],
        selection=selection,
        partition_key=city_name,
        resources=definitions.default_resources(),
        instance=_instance(),
        raise_on_error=True,
    )
    elapsed = time.perf_counter() - started
    _summary(city_name, elapsed)
    return result


def _summary(city: str, elapsed: float) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{city}: built in {elapsed:.1f} s")
    table.add_column("table")
    table.add_column("rows", justify="right")
    table.add_column("bytes", justify="right")
    import pyarrow.parquet as pq

    for name in warehouse.tables():
        path = warehouse.partition_dir(name, city) / "part-0.parquet"
        if path.exists():
            rows = pq.ParquetFile(path).metadata.num_rows
            table.add_row(name, f"{rows:,}", f"{path.stat().st_size:,}")
    Console(stderr=True).print(table)

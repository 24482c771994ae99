"""The Dagster code location: ``dagster dev`` in the repo root loads :data:`defs`.

:func:`build_definitions` is the one way to get the pipeline for a cities file
and a warehouse: the city partitions, assets, checks, jobs, schedule and
resources all come from its two arguments. ``gotpr build``, the tests and the
benchmarks call it; :data:`defs` is its result for the settings at load
(``$GOTPR_CITIES``, ``$GOTPR_WAREHOUSE``).
"""

from __future__ import annotations

from pathlib import Path

import dagster as dg

from assets import evaluation, human, osm, retrieval, scene, text
from assets.checkpoint_io import CHECKPOINT_IO, CheckpointIOManager
from assets.io_manager import WarehouseIOManager
from assets.partitions import city_partitions
from assets.resources import (
    PUBLISH_ASSET,
    HumanSetResource,
    ModelResource,
    OverpassResource,
    TextResource,
    WarehouseResource,
)
from gotpr import settings
from gotpr.cities import load_cities, training_cities
from gotpr.store import generations
from pipelines.jobs import city_build_job, full_evaluation_job
from pipelines.schedules import city_warehouse_job, weekly_city_refresh

#: The blocking scene checks; a failing one abandons the city's build.
ALL_CHECKS = osm.with_rollback([*scene.scene_checks])


def build_assets(partitions: dg.PartitionsDefinition,
                 training: list[str]) -> list[dg.AssetsDefinition]:
    """Every asset, the city ones partitioned by ``partitions``; ``training`` names the
    training cities (the embedder's sources when it retrains)."""
    osm_features, snapshot = osm.build_assets(partitions)
    # A failing step of a city's build (a blocking check included) abandons the build.
    return osm.with_rollback([
        osm_features, *scene.build_assets(partitions), snapshot,
        *text.build_assets(partitions),
        *retrieval.build_assets(partitions, training),
        *evaluation.build_assets(partitions),
        *human.build_assets(partitions),
    ])


def default_resources(cities_file: Path | str | None = None,
                      warehouse: Path | str | None = None) -> dict:
    """The resources, the ``store`` and the IO manager on one warehouse root.

    Empty or None values fall back to the settings when a step runs
    (``$GOTPR_CITIES``, ``$GOTPR_WAREHOUSE``).
    """
    root = str(warehouse or "")
    return {
        "store": WarehouseResource(root=root, cities_file=str(cities_file or "")),
        "io_manager": WarehouseIOManager(root=root),
        CHECKPOINT_IO: CheckpointIOManager(root=root),
        "overpass": OverpassResource(),
        "model": ModelResource(),
        "text": TextResource(),
        "human_set": HumanSetResource(),
    }


def build_definitions(cities_file: Path | str | None = None,
                      warehouse: Path | str | None = None) -> dg.Definitions:
    """The whole pipeline for the cities of ``cities_file`` and the warehouse ``warehouse``.

    Parameters
    ----------
    cities_file
        TOML file adding or overriding cities; None for the settings default
        (``$GOTPR_CITIES``, else the shipped cities only), resolved here once.
    warehouse
        Warehouse root; None for ``$GOTPR_WAREHOUSE`` (read when a step runs).
    """
    cities_file = cities_file or settings.cities_file()
    partitions = city_partitions(cities_file)
    training = [c.name for c in training_cities(load_cities(cities_file))]
    return dg.Definitions(
        assets=build_assets(partitions, training),
        asset_checks=ALL_CHECKS,
        jobs=[city_warehouse_job, city_build_job, full_evaluation_job],
        schedules=[weekly_city_refresh(partitions)],
        resources=default_resources(cities_file, warehouse),
    )


def materialize(definitions: dg.Definitions, selection, partition_key: str | None = None,
                **kwargs) -> dg.ExecuteInProcessResult:
    """:func:`dagster.materialize` of ``selection`` with the assets, checks and resources of
    ``definitions`` (``resources=`` in ``kwargs`` adds to or replaces some of them).

    A city's run also materializes ``snapshots``, the step that publishes the run's
    generation (:mod:`gotpr.store.generations`), whatever else ``selection`` names.
    """
    resources = dict(definitions.resources or {}) | kwargs.pop("resources", {})
    if partition_key is not None and selection is not None:
        selection = (dg.AssetSelection.from_coercible(selection)
                     | dg.AssetSelection.assets(PUBLISH_ASSET))
    try:
        return dg.materialize([*definitions.assets, *definitions.asset_checks],
                              selection=selection, partition_key=partition_key,
                              resources=resources, **kwargs)
    finally:
        store = resources.get("store")
        if partition_key is not None and isinstance(store, WarehouseResource):
            # The run ran in this process: a claim it left (a run that skipped its
            # publish, the city being unchanged) must not hold the city for this
            # process's next run.
            generations.release(store.path(), partition_key)


defs = build_definitions()

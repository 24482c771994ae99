"""The Dagster code location: ``dagster dev`` in the repo root loads this module."""


import dagster as dg

from assets import evaluation, human, osm, retrieval, scene, text
from pipelines.jobs import city_build_job, full_evaluation_job
from pipelines.resources import (
    HumanSetResource,
    ModelResource,
    OverpassResource,
    TextResource,
    WarehouseResource,
)
from pipelines.schedules import city_warehouse_job, weekly_city_refresh

# A failing step of a refresh (a blocking check included) rolls the city's tables back.
ALL_ASSETS = [
    *osm.with_rollback([osm.osm_features, scene.scene_graphs, osm.city_snapshot]),
    text.descriptions, text.text_graphs,
    retrieval.label_vectors, retrieval.embedder, retrieval.cell_index, evaluation.evaluation,
    evaluation.evaluation_report, human.human_dev_recall,
]
ALL_CHECKS = osm.with_rollback([*scene.scene_checks])


def default_resources() -> dict:
    return {
        "store": WarehouseResource(),
        "overpass": OverpassResource(),
        "model": ModelResource(),
        "text": TextResource(),
        "human_set": HumanSetResource(),
    }


defs = dg.Definitions(
    assets=ALL_ASSETS,
    asset_checks=ALL_CHECKS,
    jobs=[city_warehouse_job, city_build_job, full_evaluation_job],
    schedules=[weekly_city_refresh],
    resources=default_resources(),
)

"""Per-city jobs: the quick first build, and the full evaluation on its own.

``city_build_job`` is what ``gotpr build CITY`` materializes (warehouse, text,
label vectors, cell index and the quick evaluation); ``full_evaluation_job``
re-runs only the evaluation assets with ``mode: full``, as
``gotpr evaluate CITY --full`` does in-process.
"""

from __future__ import annotations

import dagster as dg

from assets.groups import EVALUATION_GROUP, RETRIEVAL_GROUP, TEXT_GROUP, WAREHOUSE_GROUP

#: The per-city evaluation assets (one multi-asset, op ``evaluation``).
EVALUATION_ASSETS = ("recall", "timings", "sizes")


def evaluation_run_config(mode: str, progress: bool = False) -> dict:
    """Run config selecting the evaluation plan of the ``evaluation`` op."""
    return {"ops": {"evaluation": {"config": {"mode": mode, "progress": progress}}}}


city_build_job = dg.define_asset_job(
    "city_build_job",
    selection=dg.AssetSelection.groups(WAREHOUSE_GROUP, TEXT_GROUP, RETRIEVAL_GROUP,
                                       EVALUATION_GROUP)
    - dg.AssetSelection.assets("embedder", "evaluation_report"),
    description="One city end to end with the quick evaluation (100 queries per tier, no GED).",
)

full_evaluation_job = dg.define_asset_job(
    "full_evaluation_job",
    # ``snapshots`` publishes the city's generation with the new evaluation tables.
    selection=dg.AssetSelection.assets(*EVALUATION_ASSETS, "snapshots"),
    config=evaluation_run_config("full"),
    description="Every query of one city with every method (GED and re-rank-all on samples).",
)

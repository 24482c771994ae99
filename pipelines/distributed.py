"""A code location whose city jobs run their steps on a Dask cluster.

Needs the ``[distributed]`` extra (``dagster-dask``). The assets, checks and
resources are those of :mod:`pipelines.definitions`; only the executor differs:
each step is submitted to a Dask scheduler and runs in a worker process, which
loads this module again. Point it at a scheduler with run config::

    execution:
      config:
        cluster:
          existing: {address: "tcp://127.0.0.1:8786"}

and run ``dagster job execute -m pipelines.distributed -j city_warehouse_dask_job
-c dask.yaml --tags '{"dagster/partition": "kitti"}'``. The run's instance must
be persistent (``DAGSTER_HOME``): workers report their events to it.
"""

import dagster as dg
from dagster_dask import dask_executor

from pipelines import definitions

city_warehouse_dask_job = dg.define_asset_job(
    "city_warehouse_dask_job",
    selection=dg.AssetSelection.groups("city_warehouse"),
    executor_def=dask_executor,
    description="The city warehouse (OSM features, scene tables, checks, snapshot) on Dask.",
)


def dask_run_config(address: str, warehouse_root: str | None = None) -> dict:
    """Run config sending the steps to the Dask scheduler at ``address``."""
    config: dict = {"execution": {"config": {"cluster": {"existing": {"address": address}}}}}
    if warehouse_root:
        config["resources"] = {"store": {"config": {"root": warehouse_root}}}
    return config


defs = dg.Definitions(
    assets=definitions.ALL_ASSETS,
    asset_checks=definitions.ALL_CHECKS,
    jobs=[city_warehouse_dask_job],
    resources=definitions.default_resources(),
)


def dask_job() -> dg.JobDefinition:
    """The resolved job, for :func:`dagster.reconstructable` (workers rebuild it by name)."""
    return defs.resolve_job_def("city_warehouse_dask_job")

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
be persistent (``DAGSTER_HOME``): workers report their events to it. From code,
:func:`reconstructable_dask_job` names a cities file that the workers rebuild
the job with.
"""

import dagster as dg
from dagster_dask import dask_executor

from assets.groups import WAREHOUSE_GROUP
from pipelines import definitions

city_warehouse_dask_job = dg.define_asset_job(
    "city_warehouse_dask_job",
    selection=dg.AssetSelection.groups(WAREHOUSE_GROUP),
    executor_def=dask_executor,
    description="The city warehouse (OSM features, scene tables, checks, snapshot) on Dask.",
)


def dask_run_config(address: str, warehouse_root: str | None = None) -> dict:
    """Run config sending the steps to the Dask scheduler at ``address``."""
    config: dict = {"execution": {"config": {"cluster": {"existing": {"address": address}}}}}
    if warehouse_root:
        # The store resource and the IO manager must name the same root.
        config["resources"] = {key: {"config": {"root": warehouse_root}}
                               for key in ("store", "io_manager")}
    return config


def dask_definitions(cities_file: str | None = None) -> dg.Definitions:
    """The assets, checks and resources of :func:`build_definitions`, the Dask job."""
    base = definitions.build_definitions(cities_file)
    return dg.Definitions(assets=base.assets, asset_checks=base.asset_checks,
                          jobs=[city_warehouse_dask_job], resources=base.resources)


defs = dask_definitions()


def dask_job(cities_file: str | None = None) -> dg.JobDefinition:
    """The resolved job for ``cities_file`` (None: the settings default); workers call it
    again with the same argument to rebuild the job."""
    return dask_definitions(cities_file).resolve_job_def("city_warehouse_dask_job")


def reconstructable_dask_job(cities_file: str | None = None):
    """:func:`dask_job` for ``cities_file``, in a form the Dask workers can rebuild."""
    return dg.build_reconstructable_job("pipelines.distributed", "dask_job",
                                        reconstructable_args=(cities_file,))

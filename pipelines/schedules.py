"""Weekly refresh of every configured city: one run request per partition."""


import dagster as dg

from assets.groups import WAREHOUSE_GROUP

city_warehouse_job = dg.define_asset_job(
    "city_warehouse_job",
    selection=dg.AssetSelection.groups(WAREHOUSE_GROUP),
    description="OSM features, cells, scene nodes and edges for one city.",
)


def weekly_city_refresh(partitions: dg.PartitionsDefinition) -> dg.ScheduleDefinition:
    """The ``weekly_city_refresh`` schedule over the cities of ``partitions``."""

    @dg.schedule(
        name="weekly_city_refresh",
        cron_schedule="0 3 * * 1",
        job=city_warehouse_job,
        execution_timezone="UTC",
        description="Every Monday 03:00 UTC: refetch and rebuild every configured city.",
    )
    def _refresh(context: dg.ScheduleEvaluationContext):
        when = context.scheduled_execution_time
        stamp = when.strftime("%Y-%m-%d") if when else "manual"
        for city in partitions.get_partition_keys():
            yield dg.RunRequest(run_key=f"{city}-{stamp}", partition_key=city)

    return _refresh

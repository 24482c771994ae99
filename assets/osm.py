"""Step 1: the city's OSM features."""


import dagster as dg

from gotpr import warehouse
from gotpr.sources import load_features
from pipelines.partitions import city_partitions
from pipelines.resources import OverpassResource, WarehouseResource


@dg.asset(
    partitions_def=city_partitions,
    group_name="city_warehouse",
    kinds={"python", "parquet"},
    description="Every OSM element with a queried tag key or a name (GeoParquet).",
)
def osm_features(
    context: dg.AssetExecutionContext, store: WarehouseResource, overpass: OverpassResource
) -> dg.MaterializeResult:
    city = store.city(context.partition_key)
    context.log.info(f"reading {city.name} from {city.source}")
    features = load_features(
        city, store.path(), endpoint=overpass.endpoint, max_retries=overpass.max_retries,
        backoff_s=overpass.backoff_s, timeout_s=overpass.timeout_s,
    )
    path = warehouse.write_table("osm_features", city.name, features, store.path())
    by_type = features["osm_type"].value_counts().to_dict()
    return dg.MaterializeResult(
        metadata={
            "dagster/row_count": len(features),
            "bytes": path.stat().st_size,
            "by_type": dg.MetadataValue.json({k: int(v) for k, v in by_type.items()}),
            "source": city.source,
            "path": dg.MetadataValue.path(str(path)),
        }
    )

"""One entry point for a city's OSM features, whatever its source."""

from __future__ import annotations

from pathlib import Path

import geopandas as gpd

from gotpr.cities import City
from gotpr.errors import EmptyAreaError
from gotpr.store import warehouse


def city_bbox(city: City) -> tuple[float, float, float, float]:
    """The city's configured bbox, or the bounds of its extract."""
    if city.bbox is not None:
        return city.bbox
    from gotpr.osm.extract import extract_bounds

    return extract_bounds(Path(city.source))


def load_features(
    city: City,
    warehouse_root: Path | None = None,
    *,
    endpoint: str | None = None,
    max_retries: int = 3,
    backoff_s: float = 2.0,
    timeout_s: float = 180.0,
) -> gpd.GeoDataFrame:
    """The city's ``osm_features`` (with ``city``), from Overpass or its extract.

    Raises
    ------
    EmptyAreaError
        When the area holds no feature with a queried tag or a name.
    """
    if city.is_live:
        from gotpr.osm.overpass import fetch_overpass

        cache = warehouse.root(warehouse_root) / "cache" / "overpass"
        features = fetch_overpass(
            city.bbox, cache, endpoint=endpoint or None, max_retries=max_retries,
            backoff_s=backoff_s, timeout_s=timeout_s,
        )
    else:
        from gotpr.osm.extract import read_extract

        features = read_extract(Path(city.source), bbox=city.bbox)
    if len(features) == 0:
        raise EmptyAreaError(f"city {city.name!r}: no OSM features in {city_bbox(city)}")
    features = features.copy()
    features.insert(0, "city", city.name)
    return features

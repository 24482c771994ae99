"""Survey tool for writing the hand-written development set: what OSM has around a spot.

Reads a shared extract (never the project's generator, lexicon or scene tables), caches
its features once per region, and prints the features within a radius of a point with
their raw tags, distance and compass bearing, so that a person can describe the place
as if standing there.

    python bench/osm_around.py krems --spots 40          # candidate spots with many features
    python bench/osm_around.py krems 48.4101 15.6012     # what is around one spot
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import geopandas as gpd
import numpy as np
import shapely

from gotpr.evaluate.human import DEV_REGIONS

REGIONS = {region: extract for region, (extract, _) in DEV_REGIONS.items()}
DEV_BOXES = {region: box for region, (_, box) in DEV_REGIONS.items()}
CACHE = Path(os.environ.get("GOTPR_SURVEY_CACHE", "/tmp/gotpr_survey"))
COMPASS = ["N", "NE", "E", "SE", "S", "SW", "W", "NW"]
SKIP_KEYS = {"source", "created_by", "note", "fixme", "wikidata", "wikipedia", "ref:at:gkz"}


def features(region: str) -> gpd.GeoDataFrame:
    from gotpr import settings
    from gotpr.osm.extract import read_extract

    cached = CACHE / f"{region}.parquet"
    if cached.exists():
        return gpd.read_parquet(cached)
    frame = read_extract(settings.shared_dir() / "osm" / REGIONS[region])
    CACHE.mkdir(parents=True, exist_ok=True)
    frame.to_parquet(cached)
    return frame


def _plane(lat0: float, lon0: float):
    from pyproj import Transformer

    return Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +units=m", always_xy=True)


def around(region: str, lat: float, lon: float, radius: float) -> list[dict]:
    frame = features(region)
    tr = _plane(lat, lon)
    geoms = shapely.transform(np.asarray(frame.geometry.values),
                              lambda xy: np.column_stack(tr.transform(xy[:, 0], xy[:, 1])))
    origin = shapely.Point(0, 0)
    dist = shapely.distance(geoms, origin)
    rows = []
    for i in np.flatnonzero(dist <= radius):
        line = shapely.shortest_line(geoms[i], origin)
        x, y = line.coords[0]
        bearing = math.degrees(math.atan2(x, y)) % 360
        tags = {k: v for k, v in json.loads(frame["tags"].iloc[i]).items()
                if k not in SKIP_KEYS and not k.startswith(("source:", "ref:", "addr:country"))}
        rows.append({"dist_m": round(float(dist[i]), 1),
                     "dir": COMPASS[int((bearing + 22.5) // 45) % 8],
                     "bearing": round(bearing), "east_m": round(x, 1), "north_m": round(y, 1),
                     "osm": f"{frame['osm_type'].iloc[i]}/{frame['osm_id'].iloc[i]}",
                     "tags": tags})
    return sorted(rows, key=lambda r: r["dist_m"])


def spots(region: str, n: int, seed: int, min_features: int, radius: float) -> list[tuple]:
    """Points (on named or amenity-ish features) with many features around them."""
    frame = features(region)
    rng = np.random.default_rng(seed)
    tags = frame["tags"].map(json.loads)
    interesting = tags.map(lambda t: any(k in t for k in (
        "amenity", "shop", "tourism", "historic", "leisure", "office")))
    s, w, n_, e = DEV_BOXES[region]
    inside = frame.geometry.intersects(shapely.box(w, s, e, n_))
    pool = frame[interesting & inside]
    order = rng.permutation(len(pool))
    out = []
    for i in order:
        c = pool.geometry.iloc[i].centroid
        # step 15-35 m away so the spot is not on top of the feature itself
        ang, r = rng.uniform(0, 2 * math.pi), rng.uniform(15, 35)
        lat = c.y + r * math.cos(ang) / 111_320
        lon = c.x + r * math.sin(ang) / (111_320 * math.cos(math.radians(c.y)))
        k = len(around(region, lat, lon, radius))
        if k >= min_features:
            out.append((round(lat, 6), round(lon, 6), k))
        if len(out) >= n:
            break
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("region", choices=sorted(REGIONS))
    ap.add_argument("lat", nargs="?", type=float)
    ap.add_argument("lon", nargs="?", type=float)
    ap.add_argument("--radius", type=float, default=60.0)
    ap.add_argument("--spots", type=int, default=0, help="list N candidate spots")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-features", type=int, default=8)
    args = ap.parse_args()
    if args.spots:
        for lat, lon, k in spots(args.region, args.spots, args.seed, args.min_features,
                                 args.radius):
            print(f"{lat} {lon}  ({k} features within {args.radius:.0f} m)")
        return
    if args.lat is None or args.lon is None:
        ap.error("give LAT LON, or --spots N")
    for r in around(args.region, args.lat, args.lon, args.radius):
        tags = ", ".join(f"{k}={v}" for k, v in sorted(r["tags"].items()))
        print(f"{r['dist_m']:5.1f} m {r['dir']:>2} ({r['bearing']:3d} deg)  {r['osm']:<16} {tags}")


if __name__ == "__main__":
    main()

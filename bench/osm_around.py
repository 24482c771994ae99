"""Survey tool for writing the hand-written development set: what OSM has around a spot.

Reads a shared extract (never the project's generator, lexicon or scene tables), caches
its features once per region, and prints the features within a radius of a point with
their raw tags, distance and compass bearing, so that a person can describe the place
as if standing there.

    python bench/osm_around.py krems --spots 40          # candidate spots with many features
    python bench/osm_around.py krems 48.4101 15.6012     # what is around one spot
    python bench/osm_around.py krems --free-spots 17     # spread spots away from the sets
    python bench/osm_around.py krems --free-spots 40 --in-city --away-from clean hurried more \
        --away-m 150 --gap-m 75 --cell-m 40 --min-features 2   # human_fresh's candidates

``--free-spots`` is how ``bench/data/human_more`` chose its spots (away from the clean and
hurried sets, the default) and ``bench/data/human_fresh`` its own (away from all three,
the command above): it reads the built dev city's cell points (``GOTPR_WAREHOUSE``) and the
named sets, nothing else.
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

from gotpr.evaluate.human import DEV_REGIONS, SETS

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


def free_spots(region: str, n: int, *, away_m: float = 155.0, gap_m: float = 90.0,
               min_features: int = 3, cell_m: float = 30.0, step_m: float = 30.0,
               in_city: bool = False, away_from: tuple[str, ...] = ("clean", "hurried")
               ) -> list[tuple]:
    """Up to ``n`` spots spread over the region, away from the spots of the sets ``away_from``.

    Grid points ``step_m`` apart over the region's box (``in_city``: the dev city's area,
    the box plus ``MARGIN_DEG``, kept 0.0005 deg inside its edge) are kept when they lie
    ``away_m`` or more from every spot of those sets (names of
    :data:`gotpr.evaluate.human.SETS`), within ``cell_m`` of a cell point of the built
    city and with ``min_features`` mapped features (boundaries and land use left out)
    within 50 m. The first spot is the most feature-rich; each next
    one maximises its distance to those taken (counted up to 300 m) plus 8 m a feature
    (up to 20), never nearer than ``gap_m``.
    """
    from gotpr.evaluate import human
    from gotpr.scene.geometry import haversine_m
    from gotpr.store import warehouse

    s, w, n_, e = DEV_BOXES[region]
    if in_city:
        m = human.MARGIN_DEG - 0.0005
        s, w, n_, e = s - m, w - m, n_ + m, e + m
    old = [human.load_set(human.set_path(name)) for name in away_from]
    old = [q[q["region"] == region] for q in old]
    old_lat = np.concatenate([q["lat"].to_numpy() for q in old])
    old_lon = np.concatenate([q["lon"].to_numpy() for q in old])
    cells = warehouse.read_table("cells", human.DEV_CITY_PREFIX + region)
    frame = features(region)
    tags = frame["tags"].map(json.loads)
    frame = frame[tags.map(lambda t: not ("boundary" in t or "landuse" in t
                                          or "admin_level" in t))]
    mlat = 111_320.0
    mlon = mlat * math.cos(math.radians((s + n_) / 2))
    tree = shapely.STRtree(shapely.transform(
        np.asarray(frame.geometry.values),
        lambda xy: np.column_stack(((xy[:, 0] - w) * mlon, (xy[:, 1] - s) * mlat))))
    pool = []
    for lat in np.arange(s + 0.0003, n_ - 0.0003, step_m / mlat):
        for lon in np.arange(w + 0.0003, e - 0.0003, step_m / mlon):
            if haversine_m(lat, lon, old_lat, old_lon).min() < away_m:
                continue
            if haversine_m(lat, lon, cells["lat"].to_numpy(),
                           cells["lon"].to_numpy()).min() > cell_m:
                continue
            point = shapely.Point((lon - w) * mlon, (lat - s) * mlat)
            k = len(tree.query(point, predicate="dwithin", distance=50))
            if k >= min_features:
                pool.append((lat, lon, k))
    if not pool:
        return []
    lat, lon, k = (np.asarray(col) for col in zip(*pool, strict=True))
    chosen = [int(np.argmax(k))]
    dist = haversine_m(lat[chosen[0]], lon[chosen[0]], lat, lon)
    while len(chosen) < n:
        score = np.where(dist >= gap_m, np.minimum(dist, 300) + 8 * np.minimum(k, 20), -1)
        i = int(np.argmax(score))
        if score[i] < 0:
            break
        chosen.append(i)
        dist = np.minimum(dist, haversine_m(lat[i], lon[i], lat, lon))
    return [(round(float(lat[i]), 6), round(float(lon[i]), 6), int(k[i])) for i in chosen]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("region", choices=sorted(REGIONS))
    ap.add_argument("lat", nargs="?", type=float)
    ap.add_argument("lon", nargs="?", type=float)
    ap.add_argument("--radius", type=float, default=60.0)
    ap.add_argument("--spots", type=int, default=0, help="list N candidate spots")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-features", type=int, default=None,
                    help="features within the radius a spot needs (default 8; with "
                         "--free-spots 3 within 50 m)")
    ap.add_argument("--free-spots", type=int, default=0,
                    help="list N spread spots 155 m or more from every spot of the "
                         "--away-from sets (reads the built dev city's cells)")
    ap.add_argument("--away-from", nargs="+", default=["clean", "hurried"],
                    choices=sorted(SETS), metavar="SET",
                    help="with --free-spots: the hand-written sets whose spots to keep away "
                         "from (default clean hurried, as for human_more; human_fresh used "
                         "clean hurried more)")
    ap.add_argument("--away-m", type=float, default=155.0,
                    help="with --free-spots: least distance to those sets' spots")
    ap.add_argument("--gap-m", type=float, default=90.0,
                    help="with --free-spots: least distance between the spots listed")
    ap.add_argument("--cell-m", type=float, default=30.0,
                    help="with --free-spots: a cell point of the built city this near")
    ap.add_argument("--in-city", action="store_true",
                    help="with --free-spots: search the dev city's area, not only its box")
    args = ap.parse_args()
    if args.free_spots:
        for lat, lon, k in free_spots(args.region, args.free_spots, in_city=args.in_city,
                                      away_from=tuple(args.away_from), away_m=args.away_m,
                                      gap_m=args.gap_m, cell_m=args.cell_m,
                                      min_features=3 if args.min_features is None
                                      else args.min_features):
            print(f"{lat:.6f} {lon:.6f}  ({k} features within 50 m)")
        return
    if args.min_features is None:
        args.min_features = 8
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

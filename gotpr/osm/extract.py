"""Read local OSM extracts (``.osm``, ``.osm.bz2``, ``.osm.gz``, ``.osm.pbf``) into features.

The output is one row per OSM element that carries a queried tag key or a
``name``, in the ``osm_features`` schema (see :data:`FEATURE_COLUMNS`):
nodes become Points, open ways LineStrings, closed ways Polygons when their
tags make them areas, and multipolygon/boundary relations (Multi)Polygons
assembled by libosmium's area code. :mod:`gotpr.osm.overpass` produces the same
columns from the live Overpass API, so later steps never know the source.

Elements whose geometry cannot be built (a way in a clipped extract whose
nodes are missing, a relation whose rings do not close, a route relation)
are skipped and counted in ``gdf.attrs["skipped"]``.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path

import geopandas as gpd
import numpy as np
import osmium
import pandas as pd
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

from gotpr import settings
from gotpr.errors import ExtractError, GotprError

log = logging.getLogger(__name__)

#: Columns of the features frame, in order (``city`` is added when the table is written).
FEATURE_COLUMNS: tuple[str, ...] = ("osm_type", "osm_id", "name", "tags", "geometry")

#: File suffix -> osmium format string. Explicit so that ``x.pbf`` or ``x.osm.xz`` fail
#: with a clear message instead of an osmium guess.
_SUFFIX_FORMATS: dict[str, str] = {
    ".osm": "osm",
    ".osm.bz2": "osm.bz2",
    ".osm.gz": "osm.gz",
    ".osm.pbf": "pbf",
}

_TYPE_ORDER = {"node": 0, "way": 1, "relation": 2}

# Which closed ways are areas. OSM has no explicit area flag, so this follows the
# community convention (the OSM wiki "Overpass turbo/Polygon Features" list):
# some keys always denote areas, some only for certain values, some except for
# values that are linear features even when the way happens to be closed.
_AREA_ALWAYS = frozenset(
    {
        "amenity",
        "area:highway",
        "boundary",
        "building",
        "building:part",
        "craft",
        "golf",
        "healthcare",
        "historic",
        "indoor",
        "landuse",
        "leisure",
        "military",
        "office",
        "place",
        "public_transport",
        "ruins",
        "shop",
        "tourism",
    }
)
_AREA_ONLY_VALUES: dict[str, frozenset[str]] = {
    "barrier": frozenset({"city_wall", "ditch", "hedge", "retaining_wall", "spikes"}),
    "highway": frozenset({"elevator", "escape", "rest_area", "services"}),
    "power": frozenset({"generator", "plant", "substation", "transformer"}),
    "railway": frozenset({"platform", "roundhouse", "station", "turntable"}),
    "waterway": frozenset({"boatyard", "dam", "dock", "riverbank"}),
}
_AREA_EXCEPT_VALUES: dict[str, frozenset[str]] = {
    "aeroway": frozenset({"taxiway"}),
    "man_made": frozenset({"cutline", "embankment", "pipeline"}),
    "natural": frozenset({"arete", "cliff", "coastline", "ridge", "tree_row"}),
}
# Relation types libosmium assembles into areas; other relations (routes, sites)
# have no area geometry and are counted as skipped.
_AREA_RELATION_TYPES = frozenset({"multipolygon", "boundary"})


def is_area(tags: dict[str, str]) -> bool:
    """Whether a closed way with these tags is an area (Polygon) rather than a line.

    Parameters
    ----------
    tags
        The way's tags.

    Returns
    -------
    bool
        ``area=yes`` forces an area and ``area=no`` a line; otherwise the key rules decide.
    """
    area = tags.get("area")
    if area == "yes":
        return True
    if area == "no":
        return False
    for key, value in tags.items():
        if key in _AREA_ALWAYS:
            return True
        if key in _AREA_ONLY_VALUES and value in _AREA_ONLY_VALUES[key]:
            return True
        if key in _AREA_EXCEPT_VALUES and value not in _AREA_EXCEPT_VALUES[key]:
            return True
    return False


def tags_json(tags: dict[str, str]) -> str:
    """Tags as a JSON object string with sorted keys (stable across sources and runs)."""
    return json.dumps(tags, sort_keys=True, ensure_ascii=False, separators=(",", ":"))


def features_frame(
    osm_type: Sequence[str],
    osm_id: Sequence[int],
    name: Sequence[str | None],
    tags: Sequence[str],
    geometry: Iterable,
) -> gpd.GeoDataFrame:
    """Assemble the features frame in the shared column order, sorted by type then id.

    Parameters
    ----------
    osm_type, osm_id, name, tags, geometry
        Equal-length columns; ``geometry`` holds shapely geometries in lon/lat.

    Returns
    -------
    geopandas.GeoDataFrame
        Columns :data:`FEATURE_COLUMNS`, CRS EPSG:4326, a fresh RangeIndex.
    """
    frame = gpd.GeoDataFrame(
        {
            "osm_type": pd.Series(list(osm_type), dtype=object),
            "osm_id": pd.Series(np.asarray(osm_id, dtype=np.int64)),
            "name": pd.Series(list(name), dtype=object),
            "tags": pd.Series(list(tags), dtype=object),
        },
        geometry=gpd.GeoSeries(list(geometry), crs="EPSG:4326"),
        crs="EPSG:4326",
    )
    if len(frame):
        rank = frame["osm_type"].map(_TYPE_ORDER)
        order = np.lexsort((frame["osm_id"].to_numpy(), rank.to_numpy()))
        frame = frame.iloc[order].reset_index(drop=True)
    return frame[list(FEATURE_COLUMNS)]


def _osmium_file(path: str | Path) -> tuple[Path, osmium.io.File]:
    """Check that ``path`` exists and has a supported suffix; return it and an osmium File."""
    path = Path(path)
    if not path.exists():
        raise ExtractError(f"OSM extract {path} does not exist")
    if not path.is_file():
        raise ExtractError(f"OSM extract {path} is not a file")
    name = path.name.lower()
    # longest suffix first so that ".osm.bz2" is not taken for ".osm"
    for suffix in sorted(_SUFFIX_FORMATS, key=len, reverse=True):
        if name.endswith(suffix):
            return path, osmium.io.File(str(path), _SUFFIX_FORMATS[suffix])
    supported = ", ".join(_SUFFIX_FORMATS)
    raise ExtractError(
        f"OSM extract {path} has an unsupported suffix (expected one of {supported})"
    )


def check_bbox(
    bbox: Sequence[float], error: type[GotprError] = ExtractError
) -> tuple[float, float, float, float]:
    """Validate a ``(south, west, north, east)`` box in degrees.

    Parameters
    ----------
    bbox
        Four numbers; south < north and west < east (boxes across the antimeridian
        are not supported).
    error
        Error class raised when the box is malformed.

    Returns
    -------
    tuple of float
        The box as floats.
    """
    try:
        south, west, north, east = (float(v) for v in bbox)
    except (TypeError, ValueError) as exc:
        raise error(f"bbox must be (south, west, north, east), got {bbox!r}") from exc
    if not (-90 <= south < north <= 90 and -180 <= west < east <= 180):
        raise error(
            f"bbox {bbox!r} is not (south, west, north, east) with south < north, west < east"
        )
    return south, west, north, east


def _corrupt(path: Path, exc: Exception) -> ExtractError:
    return ExtractError(f"OSM extract {path} is truncated, corrupt or not OSM data: {exc}")


def read_extract(
    path: str | Path,
    bbox: Sequence[float] | None = None,
    tag_keys: Sequence[str] = settings.TAG_KEYS,
) -> gpd.GeoDataFrame:
    """Read the features of a local OSM extract.

    Parameters
    ----------
    path
        An ``.osm``, ``.osm.bz2``, ``.osm.gz`` or ``.osm.pbf`` file.
    bbox
        Optional ``(south, west, north, east)`` in degrees; only features whose
        geometry intersects the box are kept.
    tag_keys
        An element is kept when it has one of these keys or a ``name``.

    Returns
    -------
    geopandas.GeoDataFrame
        Columns :data:`FEATURE_COLUMNS` in EPSG:4326, sorted by type (node, way,
        relation) then id; possibly empty. ``attrs["skipped"]`` maps a reason to
        the number of kept-by-tag elements dropped for lack of a geometry.

    Raises
    ------
    ExtractError
        The file is missing, has an unsupported suffix, is truncated or corrupt,
        or is not OSM data; or ``bbox`` is malformed.
    """
    path, osm_file = _osmium_file(path)
    clip = box(*(check_bbox(bbox)[i] for i in (1, 0, 3, 2))) if bbox is not None else None
    keys = sorted({*tag_keys, "name"})
    try:
        collected = _collect(osm_file, keys)
    except (RuntimeError, osmium.InvalidLocationError) as exc:
        raise _corrupt(path, exc) from exc
    if not collected.total and not _has_any_object(osm_file, path):
        raise ExtractError(f"OSM extract {path} contains no OSM nodes, ways or relations")

    frame = features_frame(
        collected.types, collected.ids, collected.names, collected.tags, collected.geoms
    )
    if clip is not None and len(frame):
        frame = frame[frame.intersects(clip)].reset_index(drop=True)
    frame.attrs["skipped"] = dict(collected.skipped)
    if collected.skipped:
        log.info("%s: skipped elements without geometry: %s", path.name, dict(collected.skipped))
    return frame


class _Collected:
    """Columns gathered while streaming one file (plain lists: cheap appends)."""

    def __init__(self) -> None:
        self.types: list[str] = []
        self.ids: list[int] = []
        self.names: list[str | None] = []
        self.tags: list[str] = []
        self.geoms: list = []
        self.skipped: Counter[str] = Counter()
        self.total = 0

    def add(self, osm_type: str, osm_id: int, tags: dict[str, str], geom) -> None:
        self.types.append(osm_type)
        self.ids.append(osm_id)
        self.names.append(tags.get("name") or None)
        self.tags.append(tags_json(tags))
        self.geoms.append(geom)


def _collect(osm_file: osmium.io.File, keys: Sequence[str]) -> _Collected:
    """Stream the file once (twice internally for areas) and gather kept elements."""
    out = _Collected()
    wkb = osmium.geom.WKBFactory()
    # The key filter runs in C++ so only candidate elements reach Python; the
    # location cache and area assembler still see every node and way.
    processor = (
        osmium.FileProcessor(osm_file).with_areas().with_filter(osmium.filter.KeyFilter(*keys))
    )
    relations: dict[int, dict[str, str]] = {}
    relation_areas: dict[int, object] = {}
    node_lonlat: list[tuple[float, float]] = []
    node_rows: list[tuple[int, dict[str, str]]] = []
    way_rows: list[tuple[int, dict[str, str], str, bool]] = []

    for obj in processor:
        out.total += 1
        if isinstance(obj, osmium.osm.Area):
            # closed ways get their polygon from their own nodes below; only
            # relations need libosmium's ring assembly
            if not obj.from_way():
                try:
                    relation_areas[obj.orig_id()] = shapely.from_wkb(wkb.create_multipolygon(obj))
                except RuntimeError:
                    pass  # counted below as an unassembled relation
            continue
        tags = {tag.k: tag.v for tag in obj.tags}
        if isinstance(obj, osmium.osm.Node):
            if not obj.location.valid():
                out.skipped["node_without_location"] += 1
                continue
            node_rows.append((obj.id, tags))
            node_lonlat.append((obj.location.lon, obj.location.lat))
        elif isinstance(obj, osmium.osm.Way):
            try:
                line = wkb.create_linestring(obj)
            except osmium.InvalidLocationError:
                out.skipped["way_missing_nodes"] += 1
                continue
            except RuntimeError:
                # fewer than two distinct points
                out.skipped["way_degenerate"] += 1
                continue
            way_rows.append((obj.id, tags, line, obj.is_closed() and is_area(tags)))
        elif isinstance(obj, osmium.osm.Relation):
            relations[obj.id] = tags

    if node_rows:
        points = shapely.points(np.asarray(node_lonlat, dtype=float))
        for (osm_id, tags), point in zip(node_rows, points, strict=True):
            out.add("node", osm_id, tags, point)
    if way_rows:
        lines = shapely.from_wkb([row[2] for row in way_rows])
        for (osm_id, tags, _, area), line in zip(way_rows, lines, strict=True):
            out.add("way", osm_id, tags, _way_polygon(line) if area else line)
    for osm_id, tags in relations.items():
        geom = relation_areas.get(osm_id)
        if geom is None or geom.is_empty:
            assemblable = tags.get("type") in _AREA_RELATION_TYPES
            out.skipped["area_relation_unassembled" if assemblable else "relation_not_area"] += 1
            continue
        if isinstance(geom, MultiPolygon) and len(geom.geoms) == 1:
            geom = geom.geoms[0]
        out.add("relation", osm_id, tags, geom)
    return out


def _way_polygon(line: shapely.LineString):
    """Polygon of a closed way's ring, repaired if it self-intersects; the line if arealess."""
    coords = shapely.get_coordinates(line)
    if len(coords) < 4:
        # a closed way of two distinct nodes has no interior
        return line
    polygon = Polygon(coords)
    if polygon.is_valid:
        return polygon
    # downstream nearest-point queries fail on invalid rings (bow-tie buildings);
    # repairing may also yield stray lines, of which only the polygonal parts are kept
    repaired = shapely.make_valid(polygon)
    parts = [p for p in shapely.get_parts(repaired) if isinstance(p, Polygon) and not p.is_empty]
    if not parts:
        return line
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def _has_any_object(osm_file: osmium.io.File, path: Path) -> bool:
    """Whether the file holds at least one OSM object (tells 'no features' from 'no data')."""
    try:
        for _ in osmium.FileProcessor(osm_file):
            return True
    except RuntimeError as exc:
        raise _corrupt(path, exc) from exc
    return False


def extract_bounds(path: str | Path) -> tuple[float, float, float, float]:
    """Bounding box of an extract as ``(south, west, north, east)``.

    Parameters
    ----------
    path
        A supported OSM extract.

    Returns
    -------
    tuple of float
        The header's bounds when the file declares them, else the extent of its nodes.

    Raises
    ------
    ExtractError
        The file is missing, unsupported, unreadable, or has neither bounds nor nodes.
    """
    path, osm_file = _osmium_file(path)
    try:
        with osmium.io.Reader(osm_file, osmium.osm.NOTHING) as reader:
            header_box = reader.header().box()
        if header_box.valid():
            low, high = header_box.bottom_left, header_box.top_right
            return (low.lat, low.lon, high.lat, high.lon)
        lons: list[float] = []
        lats: list[float] = []
        for node in osmium.FileProcessor(osm_file, osmium.osm.NODE):
            if node.location.valid():
                lons.append(node.location.lon)
                lats.append(node.location.lat)
    except RuntimeError as exc:
        raise _corrupt(path, exc) from exc
    if not lons:
        raise ExtractError(f"OSM extract {path} declares no bounds and has no node locations")
    return (min(lats), min(lons), max(lats), max(lons))

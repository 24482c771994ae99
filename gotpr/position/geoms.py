"""Each map node's geometry, stored per city and loaded with it for query-time relations.

The table ``scene_node_geoms`` holds one row per OSM element that is a node of some
cell (``scene_nodes`` repeats an element in every cell that sees it): its kind
(point, line or polygon) and its geometry as WKB in lon/lat (EPSG:4326), as
``osm_features`` stores it. Lon/lat rather than metres: the table stays readable by
any GIS tool and by the map drawing without knowing an origin, and the one
conversion the query side needs (to a local plane about the city) is an
equirectangular scaling done with numpy at load, so the query path imports no pyproj.

Beside the WKB, each row carries the same coordinates as plain lists (``coords``: lon,
lat pairs of every part in order; ``parts``: the coordinate count of each part, an
area's parts being its rings), which the query side reads straight from Arrow: no
shapely (nearly half a second to import) on the path of a one-off ``gotpr locate``.
At load (:meth:`CityGeometry.load`) every geometry becomes segments on that plane (a
point is a zero-length segment, an area its rings) with, per element, its segment
range, so distances, nearest points and point-in-polygon tests run vectorized over a
lattice of observer positions (:mod:`gotpr.position.lattice`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from gotpr.scene.geometry import EARTH_RADIUS_M
from gotpr.store import warehouse

TABLE = "scene_node_geoms"

#: shapely geometry type -> the table's ``kind``.
_KIND = {"Point": "point", "MultiPoint": "point", "LineString": "line",
         "MultiLineString": "line", "LinearRing": "line", "Polygon": "polygon",
         "MultiPolygon": "polygon"}


def node_geometries(features, nodes: pd.DataFrame, city: str) -> pd.DataFrame:
    """The ``scene_node_geoms`` rows of ``city``: one per element of ``nodes``.

    Parameters
    ----------
    features
        The ``osm_features`` GeoDataFrame (EPSG:4326).
    nodes
        The ``scene_nodes`` table (any columns beyond ``osm_type, osm_id`` ignored).
    """
    import shapely

    keys = nodes[["osm_type", "osm_id"]].drop_duplicates()
    feats = pd.DataFrame({"osm_type": features["osm_type"].to_numpy(),
                          "osm_id": features["osm_id"].to_numpy().astype(np.int64),
                          "geom": np.asarray(features.geometry.values)})
    # An element is one feature; should an extract repeat one, its first geometry counts.
    feats = feats.drop_duplicates(["osm_type", "osm_id"])
    rows = keys.merge(feats, on=["osm_type", "osm_id"], how="inner")
    rows = rows.sort_values(["osm_type", "osm_id"], kind="stable").reset_index(drop=True)
    geoms = rows["geom"].to_numpy()
    kinds = np.array([_KIND.get(g.geom_type, "mixed") for g in geoms], dtype=object)
    coords, parts = coordinate_lists(geoms, kinds == "polygon")
    return pd.DataFrame({
        "city": city,
        "osm_type": rows["osm_type"].astype(str),
        "osm_id": rows["osm_id"].astype(np.int64),
        "kind": kinds,
        "geometry": shapely.to_wkb(geoms),
        "coords": coords,
        "parts": parts,
    })


def coordinate_lists(geoms: np.ndarray, polygon: np.ndarray) -> tuple[list, list]:
    """Per geometry its lon/lat pairs flattened and the coordinate count of each part
    (an area's parts are its rings: its boundary)."""
    import shapely

    pieces_of = np.array(geoms, dtype=object)
    if polygon.any():
        pieces_of[polygon] = shapely.boundary(geoms[polygon])
    owner = np.repeat(np.arange(len(geoms)), shapely.get_num_geometries(pieces_of))
    pieces = shapely.get_parts(pieces_of)
    xy, idx = shapely.get_coordinates(pieces, return_index=True)
    sizes = np.bincount(idx, minlength=len(pieces)).astype(np.int32)
    c_end = np.cumsum(np.bincount(owner[idx], minlength=len(geoms)))
    p_end = np.cumsum(np.bincount(owner, minlength=len(geoms)))
    coords = np.split(xy.ravel(), 2 * c_end[:-1])
    parts = np.split(sizes, p_end[:-1])
    return coords, parts


@dataclass
class CityGeometry:
    """A city's node geometries as segments on a local plane (metres east/north of
    ``lat0, lon0``, equirectangular).

    Attributes
    ----------
    keys
        ``(osm_type, osm_id)`` of each element, in element order.
    kind
        ``point | line | polygon | mixed`` per element.
    seg_a, seg_b
        ``(S, 2)`` segment ends; a point is a segment of length 0.
    seg_elem
        ``(S,)`` element of each segment (sorted: an element's segments are contiguous).
    seg_start
        ``(E + 1,)`` each element's first segment; ``seg_start[-1] == S``.
    polygon
        ``(E,)`` whether the element is an area (point-in-polygon applies).
    extent
        ``(E,)`` metres, a point's half-width where it stands for an area (a hamlet's
        ``place`` node, :mod:`gotpr.position.extents`); None: every point is a point.
    """

    lat0: float
    lon0: float
    keys: list[tuple[str, int]]
    kind: np.ndarray
    seg_a: np.ndarray
    seg_b: np.ndarray
    seg_elem: np.ndarray
    seg_start: np.ndarray
    polygon: np.ndarray
    extent: np.ndarray | None = None
    _sorted_keys: tuple | None = field(default=None, repr=False)
    #: Per segment, what every lattice pass reads (:class:`SegmentTable`), built once.
    table: SegmentTable = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.table = SegmentTable.of(self.seg_a, self.seg_b)

    @classmethod
    def from_arrow(cls, table, lat0: float, lon0: float) -> CityGeometry:
        """From the table's ``osm_type, osm_id, kind, coords, parts`` (a pyarrow Table)."""
        coords = table.column("coords").combine_chunks()
        parts = table.column("parts").combine_chunks()
        lonlat = coords.values.to_numpy(zero_copy_only=False).reshape(-1, 2)
        sizes = parts.values.to_numpy(zero_copy_only=False).astype(np.int64)
        per_elem = np.diff(parts.offsets.to_numpy())
        n = len(table)
        kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(lat0))
        ky = np.radians(1.0) * EARTH_RADIUS_M
        xy = np.column_stack([((lonlat[:, 0] - lon0 + 180.0) % 360.0 - 180.0) * kx,
                              (lonlat[:, 1] - lat0) * ky]).astype(np.float32)
        piece = np.repeat(np.arange(len(sizes)), sizes)  # piece of each coordinate
        owner = np.repeat(np.arange(n), per_elem)[piece]  # element of each coordinate
        # consecutive coordinates of one piece form a segment; a lone point pairs with itself
        same = np.r_[piece[1:] == piece[:-1], False]
        single = np.repeat(sizes == 1, sizes)
        a_idx = np.flatnonzero(same | single)
        b_idx = np.where(same[a_idx], a_idx + 1, a_idx)
        seg_elem = owner[a_idx]  # coordinates are in element order: already sorted
        seg_start = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(seg_elem, minlength=n), out=seg_start[1:])
        kind = np.asarray(table.column("kind").to_pylist(), dtype=object)
        keys = list(zip(table.column("osm_type").to_pylist(), table.column("osm_id").to_pylist(),
                        strict=True))
        return cls(lat0=lat0, lon0=lon0, keys=keys, kind=kind, seg_a=xy[a_idx], seg_b=xy[b_idx],
                   seg_elem=seg_elem.astype(np.int64), seg_start=seg_start,
                   polygon=kind == "polygon")

    @classmethod
    def load(cls, city: str, lat0: float, lon0: float,
             root: Path | None = None) -> CityGeometry | None:
        """The city's geometry, or None for a city built before the table existed."""
        if not warehouse.has_table(TABLE, city, root):
            return None
        import pyarrow.parquet as pq

        path = warehouse.partition_file(TABLE, city, root)
        return cls.from_arrow(pq.read_table(path, columns=[
            "osm_type", "osm_id", "kind", "coords", "parts"]), lat0, lon0)

    def __len__(self) -> int:
        return len(self.keys)

    def to_plane(self, lat, lon) -> np.ndarray:
        """``(n, 2)`` metres east/north of the origin."""
        lat, lon = np.asarray(lat, float), np.asarray(lon, float)
        kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(self.lat0))
        ky = np.radians(1.0) * EARTH_RADIUS_M
        return np.column_stack([((lon - self.lon0 + 180.0) % 360.0 - 180.0) * kx,
                                (lat - self.lat0) * ky])

    def to_latlon(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(self.lat0))
        ky = np.radians(1.0) * EARTH_RADIUS_M
        xy = np.asarray(xy, float)
        return self.lat0 + xy[:, 1] / ky, self.lon0 + xy[:, 0] / kx

    def segments_of(self, elems: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The segments of ``elems`` in their order, each element's in a run, and each
        segment's owner (its position in ``elems``)."""
        elems = np.asarray(elems, np.int64)
        starts = self.seg_start[elems]
        counts = self.seg_start[elems + 1] - starts
        owner = np.repeat(np.arange(len(elems)), counts)
        # each element's segments are the range starts .. starts + counts
        seg = np.arange(len(owner)) + np.repeat(starts - (np.cumsum(counts) - counts), counts)
        return seg, owner

    def element_index(self, osm_type, osm_id) -> np.ndarray:
        """Element of each ``(osm_type, osm_id)``; -1 where the table lacks it."""
        if self._sorted_keys is None:
            own = _int_keys([k[0] for k in self.keys], [k[1] for k in self.keys])
            order = np.argsort(own, kind="stable")
            self._sorted_keys = (own[order], order)
        own, order = self._sorted_keys
        want = _int_keys(osm_type, osm_id)
        at = np.minimum(np.searchsorted(own, want), max(len(own) - 1, 0))
        found = (own[at] == want) if len(own) else np.zeros(len(want), bool)
        return np.where(found, order[at] if len(own) else -1, -1).astype(np.int64)


@dataclass(frozen=True)
class SegmentTable:
    """Each segment's terms of the point-to-segment distance and of the bounding-box and
    ray tests, as contiguous float32 columns: computed once per city, so that a query
    gathers them instead of recomputing them from the ends (the values are the same
    float32 operations the query would do, element by element).
    """

    ax: np.ndarray
    ay: np.ndarray
    #: The far end's north (its east is never read: ``ax + abx``).
    by: np.ndarray
    abx: np.ndarray
    aby: np.ndarray
    #: ``1 / |b - a|^2``, 0 for a point (a segment of length 0).
    inv: np.ndarray
    lo_x: np.ndarray
    lo_y: np.ndarray
    hi_x: np.ndarray
    hi_y: np.ndarray

    @classmethod
    def of(cls, a: np.ndarray, b: np.ndarray) -> SegmentTable:
        a = np.asarray(a, np.float32).reshape(-1, 2)
        b = np.asarray(b, np.float32).reshape(-1, 2)
        ab = b - a
        length2 = (ab * ab).sum(axis=1)
        inv = np.where(length2 > 0, 1.0 / np.maximum(length2, 1e-12), 0.0).astype(np.float32)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        col = np.ascontiguousarray
        return cls(ax=col(a[:, 0]), ay=col(a[:, 1]), by=col(b[:, 1]),
                   abx=col(ab[:, 0]), aby=col(ab[:, 1]), inv=inv, lo_x=col(lo[:, 0]),
                   lo_y=col(lo[:, 1]), hi_x=col(hi[:, 0]), hi_y=col(hi[:, 1]))


#: OSM element types, numbered for a one-integer key (ids stay below 2**40).
_TYPE_CODE = {"node": 0, "way": 1, "relation": 2}


def _int_keys(osm_type, osm_id) -> np.ndarray:
    t = np.asarray(osm_type, dtype=object)
    codes = np.full(len(t), 3, np.int64)
    for name, code in _TYPE_CODE.items():
        codes[t == name] = code
    return (codes << 40) | np.asarray(osm_id, np.int64)


def node_elements(nodes: pd.DataFrame, rows: np.ndarray, shape: tuple[int, int],
                  geo: CityGeometry) -> np.ndarray:
    """``shape`` (cells, node slots) array of each scene node's element in ``geo``; -1
    for pads and for nodes the table lacks.

    ``nodes`` is the scene-node table in :class:`~gotpr.scene.citygraphs.CityGraphs`
    order and ``rows`` the cell row of each of its nodes.
    """
    out = np.full(shape, -1, np.int64)
    out[rows, nodes["node_id"].to_numpy()] = geo.element_index(
        nodes["osm_type"].to_numpy(), nodes["osm_id"].to_numpy())
    return out

"""Each map node's geometry, stored per city and loaded with it for query-time relations.

The table ``scene_node_geoms`` holds one row per OSM element that is a node of some
cell (``scene_nodes`` repeats an element in every cell that sees it): its kind
(point, line or polygon) and its geometry as WKB in lon/lat (EPSG:4326), as
``osm_features`` stores it. Lon/lat rather than metres: the table stays readable by
any GIS tool and by the map drawing without knowing an origin, and the one
conversion the query side needs (to a local plane about the city) is an
equirectangular scaling done with numpy at load, so the query path imports no pyproj.

At load (:meth:`CityGeometry.load`) every geometry becomes segments on that plane
(a point is a zero-length segment, a polygon its rings) with, per element, its
segment range, so distances, nearest points and point-in-polygon tests run
vectorized over a lattice of observer positions (:mod:`gotpr.position.lattice`).
"""

from __future__ import annotations

from dataclasses import dataclass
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
    kinds = [_KIND.get(g.geom_type, "mixed") for g in geoms]
    return pd.DataFrame({
        "city": city,
        "osm_type": rows["osm_type"].astype(str),
        "osm_id": rows["osm_id"].astype(np.int64),
        "kind": kinds,
        "geometry": shapely.to_wkb(geoms),
    })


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
    #: ``(E,)`` the geometries on the plane (areas are tested for points inside them).
    shapes: np.ndarray | None = None

    @classmethod
    def from_table(cls, table: pd.DataFrame, lat0: float, lon0: float) -> CityGeometry:
        import shapely

        geoms = shapely.from_wkb(table["geometry"].to_numpy())
        kx = np.radians(1.0) * EARTH_RADIUS_M * np.cos(np.radians(lat0))
        ky = np.radians(1.0) * EARTH_RADIUS_M
        geoms = shapely.transform(
            geoms, lambda xy: np.column_stack([((xy[:, 0] - lon0 + 180.0) % 360.0 - 180.0) * kx,
                                               (xy[:, 1] - lat0) * ky]))
        polygon = table["kind"].to_numpy() == "polygon"
        # Segments: lines as they are, areas by their rings, points as zero-length pieces.
        parts = np.where(polygon, shapely.boundary(geoms), geoms)
        coords, idx = shapely.get_coordinates(shapely.get_parts(parts), return_index=True)
        part_geom = _part_owner(parts)
        owner = part_geom[idx]
        # consecutive coordinates of one part form a segment; a lone point pairs with itself
        same = np.r_[idx[1:] == idx[:-1], False]
        single = ~same & np.r_[True, idx[1:] != idx[:-1]]
        a_idx = np.flatnonzero(same | single)
        b_idx = np.where(same[a_idx], a_idx + 1, a_idx)
        seg_elem = owner[a_idx]
        order = np.argsort(seg_elem, kind="stable")
        seg_elem = seg_elem[order]
        seg_a = coords[a_idx[order]].astype(np.float32)
        seg_b = coords[b_idx[order]].astype(np.float32)
        n = len(table)
        seg_start = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(seg_elem, minlength=n), out=seg_start[1:])
        keys = list(zip(table["osm_type"].astype(str), table["osm_id"].astype(np.int64).tolist(),
                        strict=True))
        return cls(lat0=lat0, lon0=lon0, keys=keys, kind=table["kind"].to_numpy(object),
                   seg_a=seg_a, seg_b=seg_b, seg_elem=seg_elem.astype(np.int64),
                   seg_start=seg_start, polygon=polygon, shapes=geoms)

    @classmethod
    def load(cls, city: str, lat0: float, lon0: float,
             root: Path | None = None) -> CityGeometry | None:
        """The city's geometry, or None for a city built before the table existed."""
        if not warehouse.has_table(TABLE, city, root):
            return None
        return cls.from_table(warehouse.read_table(TABLE, city, root), lat0, lon0)

    def __len__(self) -> int:
        return len(self.keys)

    def inside(self, elems: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(point, k)`` index pairs where ``points[point]`` lies inside the area
        ``elems[k]`` (only areas are tested; each is prepared on first use)."""
        import shapely

        k = np.flatnonzero(self.polygon[elems])
        if not len(k):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        shapes = self.shapes[elems[k]]
        shapely.prepare(shapes)
        hit = shapely.contains_xy(shapes[:, None], points[None, :, 0], points[None, :, 1])
        kk, p = np.nonzero(hit)
        return p, k[kk]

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

    def element_index(self, osm_type, osm_id) -> np.ndarray:
        """Element of each ``(osm_type, osm_id)``; -1 where the table lacks it."""
        lookup = {k: i for i, k in enumerate(self.keys)}
        return np.array([lookup.get((str(t), int(i)), -1)
                         for t, i in zip(osm_type, osm_id, strict=True)], np.int64)


def _part_owner(geoms: np.ndarray) -> np.ndarray:
    """Index of the geometry each part of ``shapely.get_parts(geoms)`` came from."""
    import shapely

    return np.repeat(np.arange(len(geoms)), shapely.get_num_geometries(geoms))


def node_elements(nodes: pd.DataFrame, rows: np.ndarray, shape: tuple[int, int],
                  geo: CityGeometry) -> np.ndarray:
    """``shape`` (cells, node slots) array of each scene node's element in ``geo``; -1
    for pads and for nodes the table lacks.

    ``nodes`` is the scene-node table in :class:`~gotpr.scene.citygraphs.CityGraphs`
    order and ``rows`` the cell row of each of its nodes.
    """
    keys = pd.DataFrame({"osm_type": [k[0] for k in geo.keys],
                         "osm_id": np.array([k[1] for k in geo.keys], np.int64),
                         "elem": np.arange(len(geo), dtype=np.int64)})
    left = pd.DataFrame({"osm_type": nodes["osm_type"].astype(str).to_numpy(),
                         "osm_id": nodes["osm_id"].to_numpy().astype(np.int64)})
    elem = left.merge(keys, on=["osm_type", "osm_id"], how="left")["elem"]
    out = np.full(shape, -1, np.int64)
    out[rows, nodes["node_id"].to_numpy()] = elem.fillna(-1).to_numpy(np.int64)
    return out

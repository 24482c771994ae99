"""Scene graphs from OSM features: labels, nearest-point positions, relation edges.

Positions are computed in two steps so that they are exact at any latitude:
the nearest point of each geometry to a reference point is found on one
azimuthal-equidistant plane centred on the area (distortion below 1e-6 over a
city), mapped back to lon/lat, and then expressed in metres east/north of the
reference point on its own tangent plane (equirectangular about the point,
exact to millimetres within a cell's 50 m).
"""

from __future__ import annotations

import json

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely

from gotpr import settings
from gotpr.scene.geometry import EARTH_RADIUS_M, local_transformer
from gotpr.scene.terms import POWER_WORDS

#: Tag keys by how telling their value is for a label: the first present key wins.
#: Specific uses (amenity, shop, ...) beat generic fabric (building, landuse, highway).
_LABEL_KEY_PRIORITY: tuple[str, ...] = settings.TAG_KEYS

_NODE_COLUMNS = [
    "osm_type", "osm_id", "label", "name", "tag_key", "tag_value",
    "east_m", "north_m", "dist_m", "bearing",
]


def label_for(tags: dict) -> tuple[str, str, str, str | None]:
    """Label, tag key, tag value and name of an element.

    The label is the ``name`` when present, else the value of the first key in
    :data:`_LABEL_KEY_PRIORITY`, with ``yes`` replaced by the key itself
    (``building=yes`` -> ``building``) and underscores turned into spaces; a power
    element's is the word people use for it ("pylon", "power line").
    """
    key, value = "name", ""
    for candidate in _LABEL_KEY_PRIORITY:
        if candidate in tags and tags[candidate] not in ("no", ""):
            key, value = candidate, str(tags[candidate])
            break
    name = tags.get("name") or None
    if name:
        return str(name).strip(), key, value, str(name).strip()
    word = key if value in ("yes", "") else value.split(";")[0]
    if key == "power" and word in POWER_WORDS:  # "pylon", not "tower"; "power line", not "line"
        return POWER_WORDS[word][0], key, value, None
    return word.replace("_", " ").strip(), key, value, None


class FeatureSet:
    """The OSM features of one area, prepared for fast radius queries.

    Parameters
    ----------
    features
        GeoDataFrame in EPSG:4326 with ``osm_type, osm_id, name, tags, geometry``
        (the ``osm_features`` table).
    """

    def __init__(self, features: gpd.GeoDataFrame):
        features = features[~features.geometry.is_empty & features.geometry.notna()]
        self.features = features.reset_index(drop=True)
        minx, miny, maxx, maxy = self.features.total_bounds if len(features) else (0, 0, 0, 0)
        self.lat0, self.lon0 = (miny + maxy) / 2, (minx + maxx) / 2
        self._to_plane = local_transformer(self.lat0, self.lon0)
        self.geoms = shapely.transform(
            np.asarray(self.features.geometry.values),
            lambda xy: np.column_stack(self._to_plane.transform(xy[:, 0], xy[:, 1])),
        )
        self.tree = shapely.STRtree(self.geoms)
        labels = [label_for(json.loads(t)) for t in self.features["tags"]]
        self.label = np.array([lab[0] for lab in labels], dtype=object)
        self.tag_key = np.array([lab[1] for lab in labels], dtype=object)
        self.tag_value = np.array([lab[2] for lab in labels], dtype=object)
        self.name = np.array([lab[3] for lab in labels], dtype=object)

    def __len__(self) -> int:
        return len(self.features)

    def to_plane(self, lats, lons) -> np.ndarray:
        x, y = self._to_plane.transform(np.asarray(lons, float), np.asarray(lats, float))
        return np.column_stack([x, y])

    def nodes_around(self, lats, lons, radius_m: float) -> pd.DataFrame:
        """Features within ``radius_m`` of each point, positioned relative to it.

        Returns
        -------
        DataFrame
            One row per (point, feature) with ``point`` (index into the inputs)
            and :data:`_NODE_COLUMNS`, ordered by point then distance.
        """
        lats = np.atleast_1d(np.asarray(lats, float))
        lons = np.atleast_1d(np.asarray(lons, float))
        pts_xy = self.to_plane(lats, lons)
        points = shapely.points(pts_xy)
        if len(self) == 0 or len(points) == 0:
            return pd.DataFrame(columns=["point", *_NODE_COLUMNS])
        p_idx, f_idx = self.tree.query(points, predicate="dwithin", distance=radius_m)
        # Nearest point of each geometry to its query point, found on the area plane.
        lines = shapely.shortest_line(self.geoms[f_idx], points[p_idx])
        near_xy = shapely.get_coordinates(shapely.get_point(lines, 0))
        near_lon, near_lat = self._to_plane.transform(
            near_xy[:, 0], near_xy[:, 1], direction="INVERSE"
        )
        lat_p, lon_p = lats[p_idx], lons[p_idx]
        # Equirectangular about each query point: exact within a cell, any latitude.
        dlon = (np.asarray(near_lon) - lon_p + 180.0) % 360.0 - 180.0
        east = np.radians(dlon) * EARTH_RADIUS_M * np.cos(np.radians(lat_p))
        north = np.radians(np.asarray(near_lat) - lat_p) * EARTH_RADIUS_M
        # Decimetres: OSM positions are no better, and Parquet stores repeats compactly.
        east, north = np.round(east, 1), np.round(north, 1)
        dist = np.round(np.hypot(east, north), 1)
        keep = np.hypot(east, north) <= radius_m
        p_idx, f_idx = p_idx[keep], f_idx[keep]
        east, north, dist = east[keep], north[keep], dist[keep]
        out = pd.DataFrame(
            {
                "point": p_idx.astype(np.int64),
                "osm_type": self.features["osm_type"].to_numpy()[f_idx],
                "osm_id": self.features["osm_id"].to_numpy()[f_idx].astype(np.int64),
                "label": self.label[f_idx],
                "name": self.name[f_idx],
                "tag_key": self.tag_key[f_idx],
                "tag_value": self.tag_value[f_idx],
                "east_m": east.astype(np.float32),
                "north_m": north.astype(np.float32),
                "dist_m": dist.astype(np.float32),
                "bearing": np.round(np.degrees(np.arctan2(east, north)) % 360.0).astype(
                    np.float32
                ),
            }
        )
        return out.sort_values(["point", "dist_m", "osm_id"], kind="stable").reset_index(drop=True)

    def view(self, lat: float, lon: float, radius_m: float) -> pd.DataFrame:
        """The scene seen from one point: its nodes with ``node_id`` 0..n-1 by distance."""
        nodes = self.nodes_around([lat], [lon], radius_m).drop(columns="point")
        nodes.insert(0, "node_id", np.arange(len(nodes), dtype=np.int32))
        return nodes


def relation_edges(
    nodes: pd.DataFrame, edge_m: float, k_neighbors: int = 0, group: str = "cell_id"
) -> pd.DataFrame:
    """Edges between nodes of the same group closer than ``edge_m``.

    One edge per unordered pair ``src < dst``; relation reads "src is <relation>
    of dst" from the dominant axis of ``p_src - p_dst`` (ties go to north/south,
    as :func:`gotpr.scene.geometry.direction`). The reverse edge is implied.

    With ``k_neighbors > 0`` a pair is kept only when one node is among the
    other's ``k_neighbors`` nearest: in a 50 m cell nearly every pair is within
    50 m, so the full graph is almost complete (~1,500 edges for 56 nodes in
    central Helsinki) while the relation of any two nodes stays derivable from
    their stored positions.
    """
    cols = [group, "src", "dst", "relation", "dist_m"]
    if nodes.empty:
        return pd.DataFrame(columns=cols)
    parts = []
    for key, g in nodes.groupby(group, sort=True):
        ids = g["node_id"].to_numpy()
        xy = g[["east_m", "north_m"]].to_numpy(dtype=np.float64)
        n = len(ids)
        full = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        keep_m = full < edge_m
        if 0 < k_neighbors < n - 1:
            # rank of j among i's neighbours (self has rank 0)
            order = np.argsort(full, axis=1, kind="stable")
            rank = np.empty_like(order)
            rank[np.arange(n)[:, None], order] = np.arange(n)[None, :]
            near = rank <= k_neighbors
            keep_m &= near | near.T
        i, j = np.nonzero(np.triu(keep_m, k=1))
        d = xy[i] - xy[j]
        dist = full[i, j]
        vertical = np.abs(d[:, 1]) >= np.abs(d[:, 0])
        rel = np.where(
            vertical,
            np.where(d[:, 1] >= 0, "north", "south"),
            np.where(d[:, 0] > 0, "east", "west"),
        )
        parts.append(
            pd.DataFrame(
                {
                    group: key,
                    "src": ids[i].astype(np.int32),
                    "dst": ids[j].astype(np.int32),
                    "relation": rel,
                    "dist_m": np.round(dist, 1).astype(np.float32),
                }
            )
        )
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)

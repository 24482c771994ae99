"""Cells: reference points on a grid, their features, and a geographic split."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from gotpr import cancel, settings
from gotpr.errors import CityConfigError, EmptyAreaError
from gotpr.scene.build import FeatureSet, relation_edges
from gotpr.scene.geometry import EARTH_RADIUS_M

#: Side of a split block in metres. Cells are assigned train/val/test by block,
#: so the overlapping 50 m discs of neighbouring cells mostly share a split.
_BLOCK_M = 300.0
_SPLIT_SHARES = (("train", 0.7), ("val", 0.15), ("test", 0.15))

#: Lower bound of the memory one grid point costs while its scene is built: the point's
#: coordinates (several float64 copies), its GEOS point and its share of the tree query.
_BYTES_PER_POINT = 200

#: Grid points per batch of the feature query: small enough that a SIGTERM (which Python
#: handles only between bytecodes) ends a build within seconds, large enough to be fast.
_QUERY_BATCH = 20_000


@dataclass(frozen=True)
class Grid:
    lats: np.ndarray
    lons: np.ndarray
    spacing_m: float


@dataclass(frozen=True)
class _GridShape:
    """Rows, columns and spacing of a grid, computed without allocating it."""

    rows: int
    cols: int
    spacing_m: float
    height_m: float
    width_m: float

    @property
    def points(self) -> int:
        return self.rows * self.cols

    @property
    def bytes(self) -> int:
        return self.points * _BYTES_PER_POINT


def _grid_shape(bbox, *, spacing_m: float | None = None, n_cells: int | None = None) -> _GridShape:
    """The shape :func:`grid_points` would give ``bbox``; plain arithmetic, no arrays."""
    south, west, north, east = bbox
    lat_mid = math.radians((south + north) / 2)
    height_m = math.radians(north - south) * EARTH_RADIUS_M
    width_m = math.radians(east - west) * EARTH_RADIUS_M * max(math.cos(lat_mid), 1e-9)
    if n_cells is not None:
        spacing_m = math.sqrt(width_m * height_m / n_cells)
        rows = max(1, round(height_m / spacing_m))
        cols = max(1, round(n_cells / rows))
    else:
        rows = max(1, int(height_m // spacing_m) + 1)
        cols = max(1, int(width_m // spacing_m) + 1)
    return _GridShape(rows, cols, float(spacing_m), height_m, width_m)


def _size(n_bytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n_bytes < 1024 or unit == "TiB":
            return f"{n_bytes:,.1f} {unit}"
        n_bytes /= 1024
    raise AssertionError("unreachable")


def check_grid(bbox, *, spacing_m: float | None = None, n_cells: int | None = None,
               city: str = "", limit: int | None = None) -> _GridShape:
    """The grid's shape, or a :class:`CityConfigError` when it has too many points.

    Parameters
    ----------
    limit
        Most points allowed; default :func:`gotpr.settings.max_cells`
        (``$GOTPR_MAX_CELLS``).

    Raises
    ------
    CityConfigError
        Naming the points asked for, the memory they would take, the limit and
        the setting that raises it.
    """
    shape = _grid_shape(bbox, spacing_m=spacing_m, n_cells=n_cells)
    limit = settings.max_cells() if limit is None else limit
    if shape.points > limit:
        asked = f"spacing_m = {spacing_m:g}" if n_cells is None else f"n_cells = {n_cells:,}"
        who = f"city {city!r}: " if city else ""
        raise CityConfigError(
            f"{who}{asked} gives {shape.points:,} grid points ({shape.rows:,} x {shape.cols:,} "
            f"at {shape.spacing_m:.3g} m over {shape.height_m / 1000:.3g} x "
            f"{shape.width_m / 1000:.3g} km), needing at least {_size(shape.bytes)} of memory; "
            f"the limit is {limit:,} points: use a larger spacing_m or fewer n_cells, or "
            f"raise the limit with GOTPR_MAX_CELLS")
    return shape


def grid_points(bbox, *, spacing_m: float | None = None, n_cells: int | None = None,
                city: str = "") -> Grid:
    """Grid points over ``bbox = (south, west, north, east)``.

    With ``spacing_m`` the points are that many metres apart (measured at the
    box's mid latitude). With ``n_cells`` (the paper's city runs) rows and
    columns follow the box's aspect so that ``rows * cols`` is the closest
    to ``n_cells``; points sit at cell centres.

    Raises
    ------
    CityConfigError
        Before allocating, when the grid would exceed :func:`check_grid`'s limit.
    """
    south, west, north, east = bbox
    shape = check_grid(bbox, spacing_m=spacing_m, n_cells=n_cells, city=city)
    rows, cols, spacing_m = shape.rows, shape.cols, shape.spacing_m
    lat_mid = math.radians((south + north) / 2)
    lat_step = (north - south) / rows
    lon_step = (east - west) / cols
    if n_cells is not None:
        lats = south + lat_step * (np.arange(rows) + 0.5)
        lons = west + lon_step * (np.arange(cols) + 0.5)
    else:
        # Centre the spacing-based grid in the box.
        d_lat = math.degrees(spacing_m / EARTH_RADIUS_M)
        d_lon = d_lat / max(math.cos(lat_mid), 1e-9)
        lats = south + (north - south - d_lat * (rows - 1)) / 2 + d_lat * np.arange(rows)
        lons = west + (east - west - d_lon * (cols - 1)) / 2 + d_lon * np.arange(cols)
    lat_grid, lon_grid = np.meshgrid(lats, lons, indexing="ij")
    return Grid(lat_grid.ravel(), lon_grid.ravel(), float(spacing_m))


def block_split(lats, lons, *, block_m: float = _BLOCK_M, seed: int = 0) -> np.ndarray:
    """Train/val/test by geographic block: a stable hash of the block's indices."""
    lats = np.asarray(lats, float)
    lons = np.asarray(lons, float)
    d_lat = math.degrees(block_m / EARTH_RADIUS_M)
    lat_mid = math.radians(float(np.mean(lats))) if len(lats) else 0.0
    d_lon = d_lat / max(math.cos(lat_mid), 1e-9)
    bi = np.floor(lats / d_lat).astype(np.int64)
    bj = np.floor(lons / d_lon).astype(np.int64)
    out = np.empty(len(lats), dtype=object)
    cut = np.cumsum([share for _, share in _SPLIT_SHARES])
    for k, (a, b) in enumerate(zip(bi, bj, strict=True)):
        if k % 50_000 == 0:
            cancel.check()
        digest = hashlib.blake2b(f"{seed}:{a}:{b}".encode(), digest_size=8).digest()
        u = int.from_bytes(digest, "little") / 2**64
        out[k] = _SPLIT_SHARES[int(np.searchsorted(cut, u, side="right"))][0]
    return out


def _nodes_in_batches(fs: FeatureSet, grid: Grid, radius_m: float) -> pd.DataFrame:
    """``fs.nodes_around`` over the grid, a batch of points at a time (same rows, same order)."""
    parts = []
    for start in range(0, len(grid.lats), _QUERY_BATCH):
        cancel.check()
        stop = start + _QUERY_BATCH
        part = fs.nodes_around(grid.lats[start:stop], grid.lons[start:stop], radius_m)
        part["point"] = part["point"].to_numpy(np.int64) + start
        # An empty batch is an untyped frame: concatenated, it would make every column object.
        if len(part) or not parts:
            parts.append(part)
    if len(parts) > 1 and not len(parts[0]):
        parts = parts[1:]
    return pd.concat(parts, ignore_index=True) if len(parts) > 1 else parts[0]


def build_scene_tables(city, features, bbox, *, seed: int = 0):
    """Cells, scene nodes and scene edges of one city.

    Parameters
    ----------
    city
        A :class:`gotpr.cities.City` (grid, radius, min_nodes, edge_m).
    features
        The city's ``osm_features`` GeoDataFrame.
    bbox
        ``(south, west, north, east)`` for the grid.

    Raises
    ------
    EmptyAreaError
        When no grid point keeps ``min_nodes`` features.
    """
    grid = grid_points(bbox, spacing_m=city.spacing_m, n_cells=city.n_cells, city=city.name)
    fs = FeatureSet(features)
    nodes = _nodes_in_batches(fs, grid, city.radius_m)
    counts = nodes.groupby("point").size()
    kept = counts[counts >= city.min_nodes].index.to_numpy()
    if len(kept) == 0:
        raise EmptyAreaError(
            f"city {city.name!r}: none of {len(grid.lats)} grid points has >= {city.min_nodes} "
            f"features within {city.radius_m:g} m ({len(fs)} features in the area)"
        )
    cell_of_point = pd.Series(np.arange(len(kept), dtype=np.int32), index=kept)
    nodes = nodes[nodes["point"].isin(kept)].copy()
    nodes.insert(0, "cell_id", cell_of_point.loc[nodes["point"]].to_numpy())
    nodes.insert(1, "node_id", nodes.groupby("cell_id").cumcount().astype(np.int32))
    nodes = nodes.drop(columns="point")
    cells = pd.DataFrame(
        {
            "cell_id": np.arange(len(kept), dtype=np.int32),
            "lat": grid.lats[kept],
            "lon": grid.lons[kept],
            "n_nodes": counts.loc[kept].to_numpy().astype(np.int32),
            "split": block_split(grid.lats[kept], grid.lons[kept], seed=seed),
        }
    )
    edges = relation_edges(nodes, city.edge_m, city.k_neighbors)
    for frame in (cells, nodes, edges):
        frame.insert(0, "city", city.name)
    edges["cell_id"] = edges["cell_id"].astype(np.int32)
    return cells, nodes.reset_index(drop=True), edges, fs

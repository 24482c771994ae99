"""Local tangent-plane geometry.

Positions inside a cell are metres east and north of the cell's reference
point on an azimuthal equidistant plane centred on that point. Unlike a fixed
UTM zone (the authors hard-coded EPSG 26917, Toronto only) it is accurate at
any latitude and on either side of the equator or the antimeridian.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pyproj is imported where it is used: the query path never needs it
    from pyproj import Transformer

EARTH_RADIUS_M = 6_371_008.8

#: Relation words shared by map and text graphs.
DIRECTIONS: tuple[str, ...] = ("north", "south", "east", "west")
NEAR = "near"
RELATIONS: tuple[str, ...] = (*DIRECTIONS, NEAR)
OPPOSITE = {"north": "south", "south": "north", "east": "west", "west": "east", "near": "near"}

#: Relation kinds finer than the shared vocabulary, which the parser keeps beside a
#: graph's edges (:class:`gotpr.scene.graph.FineRelation`) for whoever evaluates them
#: from real geometry (the position refinement): "across the street from", "on the
#: corner of", "between". The map side has no such edges; every consumer of the edges
#: (matcher, embedder, GED, parse quality, asking) sees each as the relation here, and
#: this table is the one place where the finer kinds are read as ``near``.
FINE_RELATIONS: dict[str, str] = {"across": NEAR, "corner": NEAR, "between": NEAR}


def coarse_relation(kind: str) -> str:
    """The shared relation a fine kind is for the edges (:data:`FINE_RELATIONS`);
    a shared relation is itself."""
    return FINE_RELATIONS.get(kind, kind)

#: "Next to" the observer (relation ``near``), in metres, on each side of the matching.
#: Text side: the description generator may call an object this close to the speaker
#: "next to" them (``gotpr.text.describe``).
NEXT_TO_TEXT_M = 10.0
#: Map side: a cell's observer gets a ``near`` edge to every object this close to the
#: cell point (``gotpr.scene.citygraphs``), 2 m more than the text side's reach.
#: The two are kept apart on purpose: one value would change either every generated
#: description (and so the tests' and benchmarks' query sets) or every cell's graph and
#: its embedding (and so the recall tables), which a refactor must not.
NEXT_TO_MAP_M = 12.0


def local_transformer(lat: float, lon: float) -> Transformer:
    """Transformer from WGS84 lon/lat to metres east/north of ``(lat, lon)``."""
    from pyproj import CRS, Transformer

    crs = CRS.from_proj4(
        f"+proj=aeqd +lat_0={lat} +lon_0={lon} +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"
    )
    return Transformer.from_crs("EPSG:4326", crs, always_xy=True)


def haversine_m(lat1, lon1, lat2, lon2):
    """Great-circle distance in metres; works on scalars and numpy arrays."""
    lat1, lon1, lat2, lon2 = (np.radians(np.asarray(v, float)) for v in (lat1, lon1, lat2, lon2))
    a = np.sin((lat2 - lat1) / 2) ** 2
    a = a + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2
    return 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def offset_latlon(lat: float, lon: float, east_m: float, north_m: float) -> tuple[float, float]:
    """Point ``east_m``/``north_m`` metres from ``(lat, lon)`` (small offsets)."""
    dlat = math.degrees(north_m / EARTH_RADIUS_M)
    dlon = math.degrees(east_m / (EARTH_RADIUS_M * max(math.cos(math.radians(lat)), 1e-9)))
    return lat + dlat, lon + dlon


def direction(d_east: float, d_north: float) -> str:
    """Cardinal direction of a displacement by its dominant axis.

    Tie rule: when ``|d_east| == |d_north|`` the north/south axis wins, so
    an exact diagonal reads as north or south (and a zero vector as north).
    """
    if abs(d_north) >= abs(d_east):
        return "north" if d_north >= 0 else "south"
    return "east" if d_east > 0 else "west"

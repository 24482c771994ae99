"""A city's ``osm_features`` read once: the ids, names, tags and geometry of its elements.

The query side looks at this one table in two ways: the features a question can name
(:class:`gotpr.ask.surroundings.NameableFeatures`) and the features the offline map
draws (:class:`gotpr.report.mapfeatures.DrawableFeatures`). Both are built from one
:class:`OsmFeatures`, so a process that asks and draws reads the table and its
geometry once and holds one copy of the geometry:
:meth:`gotpr.locate.locator.Locator.map_features` holds it for its city, read from
the generation the city was opened in. Read with pyarrow and shapely alone: no
geopandas on the query path.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from gotpr.store import warehouse

#: The columns read (of :data:`gotpr.store.schema.TABLES` ``["osm_features"]``).
COLUMNS = ("osm_type", "osm_id", "name", "tags", "geometry")


@dataclass(eq=False)
class OsmFeatures:
    """Every element of a city's ``osm_features``, in table order.

    Attributes
    ----------
    city
        The city's name.
    osm_type, osm_id
        The element's OSM type (``node``, ``way``, ``relation``) and id.
    name
        Its name, or None.
    tags
        Its tags as read: JSON text (or a mapping); :meth:`tag_dicts` parses them.
    geoms
        Its shapely geometry in lon/lat (EPSG:4326); None where the table holds none or
        an unreadable one.
    """

    city: str
    osm_type: np.ndarray
    osm_id: np.ndarray
    name: np.ndarray
    tags: list
    geoms: np.ndarray

    @classmethod
    def from_columns(cls, city: str, *, osm_type: Sequence[str], osm_id: Sequence[int],
                     name: Sequence[str | None], tags: Sequence[str | Mapping | None],
                     geometry: Sequence) -> OsmFeatures:
        """The features from ``osm_features`` columns: ``tags`` as JSON text or mappings,
        ``geometry`` as WKB or shapely geometries."""
        return cls(city, np.asarray(osm_type, dtype=object), np.asarray(osm_id, np.int64),
                   np.asarray(name, dtype=object), list(tags), _geometries(geometry))

    @classmethod
    def from_frame(cls, city: str, frame) -> OsmFeatures:
        """The features from a frame with the :data:`COLUMNS` (a GeoDataFrame too)."""
        return cls.from_columns(city, **{c: frame[c].tolist() for c in COLUMNS})

    @classmethod
    def load(cls, city: str, root: Path | None = None) -> OsmFeatures:
        """The city's ``osm_features`` from the warehouse (the generation a pin names).

        Raises
        ------
        NotBuiltError
            When the city has no ``osm_features`` table.
        """
        table = warehouse.read_columns("osm_features", city, list(COLUMNS), root)
        return cls.from_columns(city, **{n: table.column(n).to_pylist() for n in COLUMNS})

    @classmethod
    def empty(cls, city: str) -> OsmFeatures:
        """No features (a city whose table is missing)."""
        return cls.from_columns(city, osm_type=[], osm_id=[], name=[], tags=[], geometry=[])

    def __len__(self) -> int:
        return len(self.geoms)

    def tag_dicts(self) -> list[dict]:
        """Every element's tags as a dict (``{}`` for none).

        Parsed anew at each call, not kept: each view parses once, when it is built, and
        keeps only what it derives; the text held here takes far less memory than the
        dicts would for the life of a locator.
        """
        return [_tags(t) for t in self.tags]


def _tags(value: str | Mapping | None) -> dict:
    if isinstance(value, str):
        return json.loads(value) if value else {}
    return dict(value) if value else {}


def _geometries(values: Sequence) -> np.ndarray:
    """Shapely geometries of WKB bytes or geometries; None for what is neither or unreadable."""
    out = np.empty(len(values), dtype=object)
    out[:] = list(values)
    wkb = np.array([isinstance(v, bytes | bytearray) for v in out], bool)
    if wkb.any():
        out[wkb] = shapely.from_wkb(out[wkb], on_invalid="ignore")
    other = ~wkb & ~np.array([isinstance(v, shapely.Geometry) for v in out], bool)
    out[other] = None
    return out

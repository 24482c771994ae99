"""What the offline map draws of a city: each OSM element's drawing kind, and the city's
drawable elements with a spatial index to cut neighbourhoods from (:mod:`gotpr.report.svgmap`
draws them)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely

from gotpr.store.features import OsmFeatures

_MAJOR = frozenset({"motorway", "trunk", "primary", "secondary", "tertiary"})
_PATH = frozenset({"footway", "path", "cycleway", "steps", "track", "bridleway", "corridor",
                   "pedestrian"})
_GREEN = {
    "leisure": frozenset({"park", "garden", "playground", "pitch", "golf_course", "dog_park",
                          "nature_reserve", "recreation_ground", "common", "miniature_golf"}),
    "landuse": frozenset({"grass", "meadow", "forest", "recreation_ground", "village_green",
                          "cemetery", "allotments", "orchard", "vineyard", "greenfield",
                          "flowerbed", "plant_nursery"}),
    "natural": frozenset({"wood", "scrub", "grassland", "heath", "wetland"}),
    "amenity": frozenset({"grave_yard"}),
}
_WATER = {
    "natural": frozenset({"water", "bay", "strait"}),
    "landuse": frozenset({"reservoir", "basin"}),
    "leisure": frozenset({"swimming_pool"}),
    "amenity": frozenset({"fountain"}),
}
_PAVED = {
    "amenity": frozenset({"parking", "marketplace", "bicycle_parking"}),
    "railway": frozenset({"platform"}),
    "public_transport": frozenset({"platform"}),
    "place": frozenset({"square"}),
}
_RAIL = frozenset({"rail", "tram", "light_rail", "subway", "narrow_gauge", "monorail",
                   "funicular", "preserved"})

def _one_of(tags: dict, table: dict[str, frozenset[str]]) -> bool:
    return any(tags.get(key) in values for key, values in table.items())


def classify(tags: dict, geom_type: int) -> str | None:
    """The drawing kind of an OSM element, or None when the map does not draw it.

    Parameters
    ----------
    tags
        The element's tags.
    geom_type
        Its shapely geometry type id (0 point, 1 line, 3 polygon, 6 multipolygon).
    """
    area = geom_type in (3, 6)
    line = geom_type in (1, 5)
    if geom_type == 0:
        return "poi"
    if "building" in tags or "building:part" in tags:
        return "building" if area else None
    if "waterway" in tags:
        return "water" if area else "waterway" if line else None
    if tags.get("natural") == "coastline" and line:  # the sea has no polygon of its own
        return "waterway"
    if "water" in tags or _one_of(tags, _WATER):
        return "water" if area else None
    if _one_of(tags, _GREEN):
        return "green" if area else None
    if tags.get("railway") in _RAIL and line:
        # A metro under the streets would cross the map where nobody can see it.
        return None if tags.get("tunnel", "no") != "no" else "rail"
    highway = tags.get("highway")
    if highway is not None:
        if area:
            return "paved"
        if line:
            base = highway.removesuffix("_link")
            return "major" if base in _MAJOR else "path" if base in _PATH else "minor"
        return None
    if area and _one_of(tags, _PAVED):
        return "paved"
    return None


@dataclass
class DrawableFeatures:
    """A city's OSM elements with the kind the map draws each as, ready to cut
    neighbourhoods from.

    Attributes
    ----------
    city
        The city's name.
    geoms
        Shapely geometries in lon/lat (EPSG:4326), one per OSM element.
    kinds
        The drawing kind of each (:func:`classify`), None where it is not drawn.
    names
        The element's name or None.
    """

    city: str
    geoms: np.ndarray
    kinds: np.ndarray
    names: np.ndarray
    _keys: dict[tuple[str, int], int] = field(repr=False)
    _tree: _Tree = field(repr=False)

    @classmethod
    def from_features(cls, features: OsmFeatures) -> DrawableFeatures:
        """The drawing of a city's ``osm_features`` (it shares their geometries)."""
        geoms = features.geoms
        types = shapely.get_type_id(geoms)
        kinds = np.array([classify(t, int(g))
                          for t, g in zip(features.tag_dicts(), types, strict=True)],
                         dtype=object)
        kinds[shapely.is_missing(geoms) | shapely.is_empty(geoms)] = None
        keys = {(str(t), int(i)): n for n, (t, i) in enumerate(zip(
            features.osm_type, features.osm_id, strict=True))}
        drawn = np.flatnonzero(kinds != None)  # noqa: E711 (element-wise)
        tree = shapely.STRtree(geoms[drawn])
        return cls(features.city, geoms, kinds, features.name, keys, _Tree(tree, drawn))

    @classmethod
    def empty(cls, city: str) -> DrawableFeatures:
        """A map with no geometry (a city whose features are missing): answers only."""
        return cls.from_features(OsmFeatures.empty(city))

    def __len__(self) -> int:
        return len(self.geoms)

    def index_of(self, osm_type: str, osm_id: int) -> int | None:
        """The row of one OSM element, or None when the map does not hold it."""
        return self._keys.get((str(osm_type), int(osm_id)))

    def drawn_within(self, box: shapely.Geometry) -> np.ndarray:
        """Rows of the drawn elements whose envelope meets ``box`` (lon/lat)."""
        return self._tree.query(box)


def city_drawing(locator) -> DrawableFeatures:
    """What the map of a :class:`~gotpr.locate.locator.Locator`'s city draws: built from
    the features the locator holds (:meth:`~gotpr.locate.locator.Locator.map_features`,
    the generation its answers come from), or nothing but the answers for a city without
    ``osm_features``."""
    features = locator.map_features()
    if features is None:
        return DrawableFeatures.empty(locator.retriever.city.city)
    return DrawableFeatures.from_features(features)


@dataclass
class _Tree:
    tree: shapely.STRtree
    rows: np.ndarray

    def query(self, box) -> np.ndarray:
        return np.sort(self.rows[self.tree.query(box)])

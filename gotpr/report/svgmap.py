"""An offline map of an answer's neighbourhood: inline SVG drawn from the city's own OSM geometry.

No tiles, no CDN, no script: :func:`render_svg` returns one ``<svg>`` element that
a page can inline or a file can hold. It draws, from the ``osm_features`` table of
the warehouse (WKB in EPSG:4326, one row per element):

- green areas (parks, grass, woods), water (areas and waterways), paved areas,
  buildings, streets in three classes with their names along them, railways and
  small dots for the other mapped points;
- every answer's uncertainty circle (``radius_m``), its position and its rank;
- the map objects the answers matched (``Result.matches``: ``osm_type``/``osm_id``),
  highlighted, with the top answer's matches labelled and joined to it.

The frame is a local metric one (metres east and south of the top answer), so the
SVG user unit is one metre and circles keep their true radius. Everything that comes
from data (street names, labels, the description's objects) is XML-escaped here;
nothing else in this module writes text.

    >>> city_map = DrawableFeatures.from_features(OsmFeatures.load("helsinki"))  # doctest: +SKIP
    >>> svg = render_svg(city_map, answer.results)                 # doctest: +SKIP
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely

from gotpr.store.features import OsmFeatures

#: Metres per degree of latitude (spherical Earth, mean radius).
_M_PER_DEG = math.pi * 6_371_008.8 / 180

#: The radius drawn for an answer that carries none (a cell-centre answer).
DEFAULT_RADIUS_M = 25.0

# Kinds, in drawing order (later ones on top), with their style.
_AREA_STYLE = {
    "green": 'fill="#cfe8bf" stroke="#b5d6a1" stroke-width="0.5"',
    "water": 'fill="#aad3df" stroke="#8cbfd0" stroke-width="0.5"',
    "paved": 'fill="#e4e0dc" stroke="#d2cdc8" stroke-width="0.5"',
    "building": 'fill="#d9d0c9" stroke="#bfb2a8" stroke-width="0.6"',
}
# Line kinds: (casing colour, casing width, line colour, line width, extra attributes).
_LINE_STYLE = {
    "waterway": (None, 0, "#8cbfd0", 3.0, ""),
    "path": (None, 0, "#b9a998", 1.4, ' stroke-dasharray="3 2"'),
    "minor": ("#b8b2ab", 7.0, "#ffffff", 5.6, ""),
    "major": ("#c9a46a", 10.0, "#fcd9a0", 8.4, ""),
    "rail": ("#777777", 2.2, "#ffffff", 1.0, ' stroke-dasharray="6 6"'),
}
_KINDS = (*_AREA_STYLE, *_LINE_STYLE, "poi")
_STREET_KINDS = ("path", "minor", "major")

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

# Characters XML 1.0 does not allow (a description may carry them; the browser's XML
# parser would refuse the whole map).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff\ud800-\udfff]")


def esc(value: object) -> str:
    """``value`` as text safe inside XML/HTML text and quoted attributes.

    Escapes ``& < > " '`` and drops characters XML 1.0 does not allow.
    """
    return html.escape(_NOT_XML.sub("", str(value)), quote=True)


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
    """What the map of a :class:`~gotpr.retrieval.locate.Locator`'s city draws: built from
    the features the locator holds (:meth:`~gotpr.retrieval.locate.Locator.map_features`,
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


@dataclass(frozen=True)
class Frame:
    """The local metric frame of one map: metres east (x) and south (y) of an origin.

    Attributes
    ----------
    lat0, lon0
        The origin.
    x0, y0, x1, y1
        The visible extent in frame metres (``y`` grows southwards, as SVG's does).
    """

    lat0: float
    lon0: float
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def kx(self) -> float:
        return math.cos(math.radians(self.lat0)) * _M_PER_DEG

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    def xy(self, lat, lon) -> tuple[np.ndarray, np.ndarray]:
        """Frame coordinates of points given in degrees."""
        return ((np.asarray(lon) - self.lon0) * self.kx,
                (self.lat0 - np.asarray(lat)) * _M_PER_DEG)

    def project(self, geoms: np.ndarray) -> np.ndarray:
        """Geometries from lon/lat into the frame."""
        def to_frame(coords: np.ndarray) -> np.ndarray:
            x, y = self.xy(coords[:, 1], coords[:, 0])
            return np.column_stack([x, y])

        return shapely.transform(geoms, to_frame)

    def lonlat_box(self) -> shapely.Geometry:
        """The visible extent as a lon/lat box (for the spatial index)."""
        return shapely.box(self.lon0 + self.x0 / self.kx, self.lat0 - self.y1 / _M_PER_DEG,
                           self.lon0 + self.x1 / self.kx, self.lat0 - self.y0 / _M_PER_DEG)


def _radius(result) -> float:
    radius = result.radius_m
    return float(radius) if radius and math.isfinite(radius) and radius > 0 else DEFAULT_RADIUS_M


def frame_for(results: Sequence, *, margin_m: float = 60.0, min_span_m: float = 300.0,
              max_span_m: float = 1500.0) -> tuple[Frame, list[int]]:
    """The frame holding the answers' circles plus a margin.

    Answers are taken in rank order while the frame stays within ``max_span_m`` on
    each side; the ranks left out are returned so the map can say so.

    Returns
    -------
    tuple
        ``(frame, ranks_off_map)``.
    """
    if not results:
        raise ValueError("nothing to map: no answers")
    lat0, lon0 = float(results[0].lat), float(results[0].lon)
    origin = Frame(lat0, lon0, 0, 0, 0, 0)
    lo = np.array([np.inf, np.inf])
    hi = -lo
    off = []
    for r in results:
        x, y = origin.xy(float(r.lat), float(r.lon))
        pad = _radius(r) + margin_m
        new_lo = np.minimum(lo, [x - pad, y - pad])
        new_hi = np.maximum(hi, [x + pad, y + pad])
        if np.all(new_hi - new_lo <= max_span_m) or not np.isfinite(lo).all():
            lo, hi = new_lo, new_hi
        else:
            off.append(int(r.rank))
    for axis in (0, 1):  # at least min_span_m, around the middle
        grow = max(0.0, min_span_m - (hi[axis] - lo[axis])) / 2
        lo[axis] -= grow
        hi[axis] += grow
    return Frame(lat0, lon0, float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])), off


def _num(v: float) -> str:
    s = f"{v:.1f}"
    return "0" if s in ("0.0", "-0.0") else s.removesuffix(".0")


def _paths(geoms: np.ndarray) -> list[str]:
    """SVG path data of each geometry (frame coordinates, 0.1 m), vectorised.

    Polygons become closed rings (holes included), lines open subpaths; points and
    empty geometries give an empty string.
    """
    geoms = np.asarray(geoms, dtype=object)
    parts, owner = shapely.get_parts(geoms, return_index=True)
    types = shapely.get_type_id(parts)
    rings, ring_of = shapely.get_rings(parts[types == 3], return_index=True)
    lines = parts[types == 1]
    pieces = np.concatenate([rings, lines])
    piece_owner = np.concatenate([owner[types == 3][ring_of], owner[types == 1]])
    closed = np.arange(len(pieces)) < len(rings)
    coords, index = shapely.get_coordinates(pieces, return_index=True)
    # One C-level conversion of every number; each piece then joins its slice.
    numbers = list(map(str, np.round(coords, 1).ravel().tolist()))
    starts = np.searchsorted(index, np.arange(len(pieces) + 1))
    out = [[] for _ in range(len(geoms))]
    for k in np.argsort(piece_owner, kind="stable"):
        a, b = int(starts[k]), int(starts[k + 1]) - (1 if closed[k] else 0)
        if b - a < 2:
            continue
        out[piece_owner[k]].append(f"M{numbers[2 * a]} {numbers[2 * a + 1]}L"
                                   + " ".join(numbers[2 * a + 2:2 * b])
                                   + ("Z" if closed[k] else ""))
    return ["".join(d) for d in out]


def _path_d(geom) -> str:
    """SVG path data of one (multi)line or (multi)polygon in frame coordinates."""
    return _paths(np.array([geom], dtype=object))[0]


class _Placed:
    """Text already placed, as points along each label's baseline; a new label whose
    points come within a line height of them is skipped."""

    def __init__(self, font: float):
        self.font = font
        self.points = np.empty((0, 2))

    @staticmethod
    def along(x: float, y: float, angle_deg: float, length: float, font: float) -> np.ndarray:
        """Points every half line height along a label centred at ``(x, y)``."""
        n = max(1, math.ceil(length / (font / 2)))
        t = np.linspace(-length / 2, length / 2, n + 1)
        a = math.radians(angle_deg)
        return np.column_stack([x + t * math.cos(a), y + t * math.sin(a)])

    def free(self, points: np.ndarray) -> bool:
        if not len(self.points):
            return True
        d = np.hypot(*(points[:, None, :] - self.points[None, :, :]).transpose(2, 0, 1))
        return bool(d.min() > self.font * 1.1)

    def add(self, points: np.ndarray) -> None:
        self.points = np.vstack([self.points, points])


def _text(x: float, y: float, content: str, *, size: float, angle: float = 0.0,
          attrs: str = "") -> str:
    rot = f' transform="rotate({angle:.0f} {_num(x)} {_num(y)})"' if abs(angle) >= 1 else ""
    return (f'<text x="{_num(x)}" y="{_num(y)}" font-size="{_num(size)}"{rot}{attrs}>'
            f"{esc(content)}</text>")


def _street_labels(names: list[str], geoms: np.ndarray, font: float, placed: _Placed
                   ) -> list[str]:
    """Street names along their streets: each name on its longest visible stretches."""
    parts_by_name: dict[str, list] = {}
    for name, geom in zip(names, geoms, strict=True):
        merged = shapely.line_merge(geom) if shapely.get_type_id(geom) == 5 else geom
        parts_by_name.setdefault(name, []).extend(
            p for p in shapely.get_parts(merged) if shapely.get_type_id(p) == 1)
    out = []
    # Longer streets first: they are the ones people navigate by.
    ranked = sorted(((n, p) for n, p in parts_by_name.items() if p),
                    key=lambda kv: -max(p.length for p in kv[1]))
    for name, parts in ranked:
        need = 0.58 * font * len(name)
        done: list[tuple[float, float]] = []
        for part in sorted(parts, key=lambda p: -p.length):
            if len(done) == 2 or part.length < need * 1.15:
                break
            # The middle first, then further out along the street.
            for frac in (0.5, 0.35, 0.65, 0.2, 0.8, 0.1, 0.9):
                at = part.length * frac
                if at - need / 2 < 0 or at + need / 2 > part.length:
                    continue
                a = shapely.line_interpolate_point(part, at - need / 2)
                b = shapely.line_interpolate_point(part, at + need / 2)
                c = shapely.line_interpolate_point(part, at)
                angle = math.degrees(math.atan2(b.y - a.y, b.x - a.x))
                if angle > 90:
                    angle -= 180
                elif angle <= -90:
                    angle += 180
                points = placed.along(c.x, c.y, angle, need, font)
                # A name once per stretch: a dual carriageway or a second part nearby
                # does not repeat it.
                if placed.free(points) and all(math.hypot(c.x - x, c.y - y) > 2.5 * need
                                               for x, y in done):
                    placed.add(points)
                    done.append((c.x, c.y))
                    out.append(_text(c.x, c.y, name, size=font, angle=angle,
                                     attrs=' class="street-name"'))
                    break
    return out


def _scale_bar(frame: Frame, font: float) -> str:
    target = frame.width / 5
    nice = max(v for v in (5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000) if v <= target
               ) if target >= 5 else 5
    x = frame.x0 + font
    y = frame.y1 - font
    return (f'<g class="scale"><path d="M{_num(x)} {_num(y - font / 2)}V{_num(y)}'
            f'H{_num(x + nice)}V{_num(y - font / 2)}" fill="none" stroke="#333" '
            f'stroke-width="{_num(font / 6)}"/>'
            + _text(x + nice / 2, y - font / 3, f"{nice} m", size=font * 0.9,
                    attrs=' text-anchor="middle"') + "</g>")


def _north_arrow(frame: Frame, font: float) -> str:
    x = frame.x1 - font * 1.5
    y = frame.y0 + font * 1.2
    return (f'<g class="north"><path d="M{_num(x)} {_num(y)}l{_num(font / 2)} '
            f'{_num(font * 1.4)}h{_num(-font)}Z" fill="#333"/>'
            + _text(x, y + font * 2.5, "N", size=font, attrs=' text-anchor="middle"') + "</g>")


def _matches(result) -> list:
    return list(result.matches or [])


def _match_title(rank: int, match) -> str:
    query = match.query_label
    label = match.label
    dist = match.dist_m
    text = f"#{rank}: {query} \u2192 {label}" if query and query != label else f"#{rank}: {label}"
    if dist is not None and math.isfinite(dist):
        text += f" ({dist:.0f} m)"
    return text


def _match_shape(geom, title: str, font: float) -> str:
    """One matched object, clipped to the frame, with its hover title."""
    tid = shapely.get_type_id(geom)
    if tid in (0, 4):
        body = "".join(f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(font / 2)}"/>'
                       for x, y in shapely.get_coordinates(geom))
        return f"<g><title>{esc(title)}</title>{body}</g>"
    line = ' fill="none" stroke-width="5"' if tid in (1, 5) else ""
    return f'<path d="{_path_d(geom)}"{line}><title>{esc(title)}</title></path>'


def render_svg(city_map: DrawableFeatures, results: Sequence, *, width_px: int = 760,
               margin_m: float = 60.0, min_span_m: float = 300.0, max_span_m: float = 1500.0,
               title: str | None = None) -> str:
    """The neighbourhood of the answers as one self-contained ``<svg>`` element.

    Parameters
    ----------
    city_map
        The city's geometry (:class:`DrawableFeatures`).
    results
        The answers in rank order (:class:`gotpr.retrieval.locate.Result`): ``rank``,
        ``lat``, ``lon``, ``radius_m`` (:data:`DEFAULT_RADIUS_M` where it is not a positive
        number) and ``matches`` (:class:`gotpr.position.explain.Match`: ``osm_type``,
        ``osm_id``, ``label``, ``query_label``, ``dist_m``).
    width_px
        The drawn width; the height follows the frame's aspect.
    margin_m, min_span_m, max_span_m
        The frame: every answer's circle plus ``margin_m``, at least ``min_span_m``
        across; answers that would widen it past ``max_span_m`` are left off and named.
    title
        The SVG's accessible title (escaped here).

    Returns
    -------
    str
        The SVG markup; all text from data is escaped.

    Raises
    ------
    ValueError
        When there are no results.
    """
    frame, off_map = frame_for(results, margin_m=margin_m, min_span_m=min_span_m,
                               max_span_m=max_span_m)
    span = max(frame.width, frame.height)
    font = max(span / 48, 3.0)
    rows = city_map.drawn_within(frame.lonlat_box())
    geoms = frame.project(city_map.geoms[rows])
    geoms = shapely.clip_by_rect(geoms, frame.x0, frame.y0, frame.x1, frame.y1)
    # Plain Douglas-Peucker: a drawing needs no valid topology, and what collapses
    # below the tolerance is too small to see anyway.
    geoms = shapely.simplify(geoms, span / 2000, preserve_topology=False)
    keep = ~shapely.is_empty(geoms)
    rows, geoms = rows[keep], geoms[keep]
    kinds, names = city_map.kinds[rows], city_map.names[rows]
    shown = [r for r in results if r.rank not in set(off_map)]

    placed = _Placed(font)
    for r in shown:  # rank labels and markers first: they matter most
        x, y = frame.xy(float(r.lat), float(r.lon))
        placed.add(placed.along(x + font * 0.7, y - font * 0.9, 0.0, font, font))
        placed.add(placed.along(x, y, 0.0, font, font))
    # Then the corners' furniture (north arrow, scale bar, credit, the off-map note).
    corners = [(frame.x1 - font * 1.5, frame.y0 + font * 2, font * 2),
               (frame.x0 + font * 4, frame.y1 - font, font * 8),
               (frame.x1 - font * 6, frame.y1 - font / 2, font * 12)]
    if off_map:
        corners.append((frame.x0 + font * 6, frame.y0 + font, font * 12))
    for x, y, length in corners:
        placed.add(placed.along(x, y, 0.0, length, font))

    height_px = round(width_px * frame.height / frame.width)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" class="gotpr-map" '
           f'viewBox="{_num(frame.x0)} {_num(frame.y0)} {_num(frame.width)} '
           f'{_num(frame.height)}" width="{width_px}" height="{height_px}" role="img" '
           f'font-family="system-ui, sans-serif">',
           f"<title>{esc(title or f'map of {city_map.city}')}</title>",
           f'<rect x="{_num(frame.x0)}" y="{_num(frame.y0)}" width="{_num(frame.width)}" '
           f'height="{_num(frame.height)}" fill="#f2efe9"/>']
    out += _base_layers(kinds, names, geoms)
    match_layers, match_labels = _match_layers(city_map, frame, shown, placed, font)
    out += match_layers
    out.append(_answer_layer(frame, shown, font))
    # Text last, with a white halo, so it stays readable over everything.
    out.append(f'<g class="labels" fill="#333" stroke="#fff" stroke-width="{_num(font / 4)}" '
               'stroke-linejoin="round" paint-order="stroke" dominant-baseline="central">')
    for r in shown:
        x, y = frame.xy(float(r.lat), float(r.lon))
        out.append(_text(x + font * 0.7, y - font * 0.9, str(int(r.rank)), size=font * 1.3,
                         attrs=' font-weight="bold" class="rank"'))
    out += match_labels
    street = np.isin(kinds, _STREET_KINDS) & np.array([bool(n) for n in names], dtype=bool)
    out += _street_labels([str(n) for n in names[street]], geoms[street], font, placed)
    if off_map:
        out.append(_text(frame.x0 + font, frame.y0 + font,
                         "off this map: " + ", ".join(f"#{k}" for k in off_map),
                         size=font * 0.9))
    out.append("</g>")
    out.append(_scale_bar(frame, font))
    out.append(_north_arrow(frame, font))
    out.append(_text(frame.x1 - font / 2, frame.y1 - font / 2,
                     "\u00a9 OpenStreetMap contributors", size=font * 0.7,
                     attrs=' text-anchor="end" fill="#555"'))
    out.append("</svg>")
    return "".join(out)


def _base_layers(kinds: np.ndarray, names: np.ndarray, geoms: np.ndarray) -> list[str]:
    """The city: areas, then lines (casing under fill), then the mapped points."""
    out = []
    # Areas: one path per kind (rings oriented so holes stay holes), named ones apart
    # with a hover title.
    for kind, style in _AREA_STYLE.items():
        sel = kinds == kind
        if not sel.any():
            continue
        paths = _paths(shapely.orient_polygons(geoms[sel]))
        out.append(f'<g class="{kind}" {style}>')
        plain = "".join(d for d, n in zip(paths, names[sel], strict=True) if not n)
        if plain:
            out.append(f'<path d="{plain}"/>')
        for d, n in zip(paths, names[sel], strict=True):
            if n and d:
                out.append(f'<path d="{d}"><title>{esc(n)}</title></path>')
        out.append("</g>")
    for kind, (casing, casing_w, colour, line_w, extra) in _LINE_STYLE.items():
        sel = kinds == kind
        if not sel.any():
            continue
        d = "".join(_paths(geoms[sel]))
        common = 'fill="none" stroke-linecap="round" stroke-linejoin="round"'
        if casing:
            out.append(f'<path class="{kind}-casing" d="{d}" {common} stroke="{casing}" '
                       f'stroke-width="{casing_w}"/>')
        out.append(f'<path class="{kind}" d="{d}" {common} stroke="{colour}" '
                   f'stroke-width="{line_w}"{extra}/>')
    sel = kinds == "poi"
    if sel.any():
        xy = list(map(str, np.round(shapely.get_coordinates(geoms[sel]), 1).ravel().tolist()))
        d = "".join(f"M{x} {y}h0" for x, y in zip(xy[::2], xy[1::2], strict=True))
        out.append(f'<path class="poi" d="{d}" stroke="#9a8f86" stroke-width="2.4" '
                   f'stroke-linecap="round"/>')
    return out


def _match_layers(city_map: DrawableFeatures, frame: Frame, shown: list, placed: _Placed,
                  font: float) -> tuple[list[str], list[str]]:
    """The matched objects: the top answer's highlighted, labelled and joined to it by a
    dashed line; the other answers' outlined. Returns ``(layers, labels)``."""
    top_x, top_y = frame.xy(float(shown[0].lat), float(shown[0].lon))
    drawn: set[int] = set()
    top, other, links, labels = [], [], [], []
    for r in shown:
        is_top = r is shown[0]
        for m in _matches(r):
            row = city_map.index_of(m.osm_type, m.osm_id)
            if row is None:
                continue
            clipped = shapely.clip_by_rect(frame.project(city_map.geoms[row]),
                                           frame.x0, frame.y0, frame.x1, frame.y1)
            if shapely.is_empty(clipped):
                continue
            if row not in drawn:
                drawn.add(row)
                (top if is_top else other).append(
                    _match_shape(clipped, _match_title(r.rank, m), font))
            if not is_top:
                continue
            near = shapely.shortest_line(shapely.Point(top_x, top_y), clipped)
            (_, _), (nx, ny) = shapely.get_coordinates(near)
            links.append(f'<path d="M{_num(top_x)} {_num(top_y)}L{_num(nx)} {_num(ny)}"/>')
            name = str(m.label)
            half = 0.29 * font * len(name)
            # Above the object's nearest part, else below, right or left of it.
            for dx, dy in ((0, -font), (0, font * 1.2), (half + font, 0), (-half - font, 0)):
                label = placed.along(nx + dx, ny + dy, 0.0, 2 * half, font)
                if placed.free(label):
                    placed.add(label)
                    labels.append(_text(nx + dx, ny + dy, name, size=font,
                                        attrs=' text-anchor="middle" class="match-name"'))
                    break
    layers = [
        '<g class="other-matches" fill="#ff7f0e" fill-opacity="0.12" stroke="#e08a3c" '
        'stroke-width="1" stroke-dasharray="3 2" stroke-linejoin="round">'
        + "".join(other) + "</g>",
        '<g class="matches" fill="#ff7f0e" fill-opacity="0.45" stroke="#d95f02" '
        'stroke-width="2" stroke-linejoin="round">' + "".join(top) + "</g>"]
    if links:
        layers.append('<g class="links" stroke="#d95f02" stroke-width="1.2" '
                      f'stroke-dasharray="4 3" fill="none">{"".join(links)}</g>')
    return layers, labels


def _answer_layer(frame: Frame, shown: list, font: float) -> str:
    """Each answer's uncertainty circle and marker, the top answer (red) on top."""
    out = ['<g class="answers">']
    for r in reversed(shown):
        x, y = frame.xy(float(r.lat), float(r.lon))
        colour = "#d62728" if r is shown[0] else "#1f77b4"
        info = f"#{r.rank}: {float(r.lat):.6f}, {float(r.lon):.6f} \u00b1 {_radius(r):.0f} m"
        out.append(f'<g class="answer" data-rank="{int(r.rank)}"><title>{esc(info)}</title>'
                   f'<circle class="uncertainty" cx="{_num(x)}" cy="{_num(y)}" '
                   f'r="{_num(_radius(r))}" fill="{colour}" fill-opacity="0.12" '
                   f'stroke="{colour}" stroke-width="1.5"/>'
                   f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(font * 0.45)}" '
                   f'fill="{colour}" stroke="#fff" stroke-width="{_num(font / 8)}"/></g>')
    out.append("</g>")
    return "".join(out)

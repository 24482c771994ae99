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
from data (street names, labels, the description's objects) is XML-escaped as it is
written.

One module per concern, this one drawing: what is drawn of a city and as which kind
(:mod:`gotpr.report.mapfeatures`), the frame (:mod:`gotpr.report.mapframe`) and the SVG
writing primitives (the private ``_svg``); their public names are importable from here.

    >>> city_map = DrawableFeatures.from_features(OsmFeatures.load("helsinki"))  # doctest: +SKIP
    >>> svg = render_svg(city_map, answer.results)                 # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely

from gotpr.report import _svg as svg
from gotpr.report._svg import esc
from gotpr.report.mapfeatures import DrawableFeatures, city_drawing, classify
from gotpr.report.mapframe import DEFAULT_RADIUS_M, Frame, drawn_radius, frame_for

__all__ = ["DEFAULT_RADIUS_M", "DrawableFeatures", "Frame", "city_drawing", "classify", "esc",
           "frame_for", "render_svg"]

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
_STREET_KINDS = ("path", "minor", "major")

def _street_labels(names: list[str], geoms: np.ndarray, font: float, placed: svg.Placed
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
                    out.append(svg.text(c.x, c.y, name, size=font, angle=angle,
                                     attrs=' class="street-name"'))
                    break
    return out


def _scale_bar(frame: Frame, font: float) -> str:
    target = frame.width / 5
    nice = max(v for v in (5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000) if v <= target
               ) if target >= 5 else 5
    x = frame.x0 + font
    y = frame.y1 - font
    return (f'<g class="scale"><path d="M{svg.num(x)} {svg.num(y - font / 2)}V{svg.num(y)}'
            f'H{svg.num(x + nice)}V{svg.num(y - font / 2)}" fill="none" stroke="#333" '
            f'stroke-width="{svg.num(font / 6)}"/>'
            + svg.text(x + nice / 2, y - font / 3, f"{nice} m", size=font * 0.9,
                    attrs=' text-anchor="middle"') + "</g>")


def _north_arrow(frame: Frame, font: float) -> str:
    x = frame.x1 - font * 1.5
    y = frame.y0 + font * 1.2
    return (f'<g class="north"><path d="M{svg.num(x)} {svg.num(y)}l{svg.num(font / 2)} '
            f'{svg.num(font * 1.4)}h{svg.num(-font)}Z" fill="#333"/>'
            + svg.text(x, y + font * 2.5, "N", size=font, attrs=' text-anchor="middle"') + "</g>")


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
        body = "".join(f'<circle cx="{svg.num(x)}" cy="{svg.num(y)}" r="{svg.num(font / 2)}"/>'
                       for x, y in shapely.get_coordinates(geom))
        return f"<g><title>{svg.esc(title)}</title>{body}</g>"
    line = ' fill="none" stroke-width="5"' if tid in (1, 5) else ""
    return f'<path d="{svg.path_d(geom)}"{line}><title>{svg.esc(title)}</title></path>'


def render_svg(city_map: DrawableFeatures, results: Sequence, *, width_px: int = 760,
               margin_m: float = 60.0, min_span_m: float = 300.0, max_span_m: float = 1500.0,
               title: str | None = None) -> str:
    """The neighbourhood of the answers as one self-contained ``<svg>`` element.

    Parameters
    ----------
    city_map
        The city's geometry (:class:`DrawableFeatures`).
    results
        The answers in rank order (:class:`gotpr.locate.locator.Result`): ``rank``,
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

    placed = svg.Placed(font)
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
           f'viewBox="{svg.num(frame.x0)} {svg.num(frame.y0)} {svg.num(frame.width)} '
           f'{svg.num(frame.height)}" width="{width_px}" height="{height_px}" role="img" '
           f'font-family="system-ui, sans-serif">',
           f"<title>{svg.esc(title or f'map of {city_map.city}')}</title>",
           f'<rect x="{svg.num(frame.x0)}" y="{svg.num(frame.y0)}" width="{svg.num(frame.width)}" '
           f'height="{svg.num(frame.height)}" fill="#f2efe9"/>']
    out += _base_layers(kinds, names, geoms)
    match_layers, match_labels = _match_layers(city_map, frame, shown, placed, font)
    out += match_layers
    out.append(_answer_layer(frame, shown, font))
    # Text last, with a white halo, so it stays readable over everything.
    out.append(f'<g class="labels" fill="#333" stroke="#fff" stroke-width="{svg.num(font / 4)}" '
               'stroke-linejoin="round" paint-order="stroke" dominant-baseline="central">')
    for r in shown:
        x, y = frame.xy(float(r.lat), float(r.lon))
        out.append(svg.text(x + font * 0.7, y - font * 0.9, str(int(r.rank)), size=font * 1.3,
                         attrs=' font-weight="bold" class="rank"'))
    out += match_labels
    street = np.isin(kinds, _STREET_KINDS) & np.array([bool(n) for n in names], dtype=bool)
    out += _street_labels([str(n) for n in names[street]], geoms[street], font, placed)
    if off_map:
        out.append(svg.text(frame.x0 + font, frame.y0 + font,
                         "off this map: " + ", ".join(f"#{k}" for k in off_map),
                         size=font * 0.9))
    out.append("</g>")
    out.append(_scale_bar(frame, font))
    out.append(_north_arrow(frame, font))
    out.append(svg.text(frame.x1 - font / 2, frame.y1 - font / 2,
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
        paths = svg.paths(shapely.orient_polygons(geoms[sel]))
        out.append(f'<g class="{kind}" {style}>')
        plain = "".join(d for d, n in zip(paths, names[sel], strict=True) if not n)
        if plain:
            out.append(f'<path d="{plain}"/>')
        for d, n in zip(paths, names[sel], strict=True):
            if n and d:
                out.append(f'<path d="{d}"><title>{svg.esc(n)}</title></path>')
        out.append("</g>")
    for kind, (casing, casing_w, colour, line_w, extra) in _LINE_STYLE.items():
        sel = kinds == kind
        if not sel.any():
            continue
        d = "".join(svg.paths(geoms[sel]))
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


def _match_layers(city_map: DrawableFeatures, frame: Frame, shown: list, placed: svg.Placed,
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
            links.append(f'<path d="M{svg.num(top_x)} {svg.num(top_y)}'
                         f'L{svg.num(nx)} {svg.num(ny)}"/>')
            name = str(m.label)
            half = 0.29 * font * len(name)
            # Above the object's nearest part, else below, right or left of it.
            for dx, dy in ((0, -font), (0, font * 1.2), (half + font, 0), (-half - font, 0)):
                label = placed.along(nx + dx, ny + dy, 0.0, 2 * half, font)
                if placed.free(label):
                    placed.add(label)
                    labels.append(svg.text(nx + dx, ny + dy, name, size=font,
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
        info = f"#{r.rank}: {float(r.lat):.6f}, {float(r.lon):.6f} \u00b1 {drawn_radius(r):.0f} m"
        out.append(f'<g class="answer" data-rank="{int(r.rank)}"><title>{svg.esc(info)}</title>'
                   f'<circle class="uncertainty" cx="{svg.num(x)}" cy="{svg.num(y)}" '
                   f'r="{svg.num(drawn_radius(r))}" fill="{colour}" fill-opacity="0.12" '
                   f'stroke="{colour}" stroke-width="1.5"/>'
                   f'<circle cx="{svg.num(x)}" cy="{svg.num(y)}" r="{svg.num(font * 0.45)}" '
                   f'fill="{colour}" stroke="#fff" stroke-width="{svg.num(font / 8)}"/></g>')
    out.append("</g>")
    return "".join(out)

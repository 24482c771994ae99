"""A self-contained HTML page of an answer: the offline map and the ranked answers.

What ``gotpr locate --map FILE`` writes (:func:`write_map`) and ``GET /map`` serves
(:func:`map_html`). The page has no script, no external resource (tiles, fonts, CDN)
and escapes every piece of text it takes from the answer, so a description cannot
inject markup or script into it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from gotpr.errors import GotprError
from gotpr.report.svgmap import DrawableFeatures, esc, render_svg
from gotpr.store.atomic import atomic_file

_STYLE = """
body{font-family:system-ui,sans-serif;margin:1.5em;max-width:64em;color:#222}
blockquote{margin:.5em 0 1em;padding:.4em .8em;border-left:3px solid #ccc;background:#f7f7f7}
svg.gotpr-map{max-width:100%;height:auto;border:1px solid #ccc}
table{border-collapse:collapse;margin-top:1em}td,th{padding:.2em .6em;text-align:left;
vertical-align:top;border-bottom:1px solid #eee}td.n{text-align:right}
.legend span{display:inline-block;margin-right:1em}
.legend i{display:inline-block;width:1em;height:.8em;margin-right:.3em;vertical-align:-.05em}
.notes{color:#a33}
"""

_LEGEND = (
    '<p class="legend">'
    '<span><i style="background:#d62728;opacity:.5;border-radius:50%"></i>top answer</span>'
    '<span><i style="background:#1f77b4;opacity:.5;border-radius:50%"></i>other answers '
    "(circle: uncertainty radius)</span>"
    '<span><i style="background:#ff7f0e;opacity:.6"></i>matched objects</span>'
    '<span><i style="background:#d9d0c9"></i>buildings</span>'
    '<span><i style="background:#fcd9a0"></i>main streets</span>'
    '<span><i style="background:#aad3df"></i>water</span>'
    '<span><i style="background:#cfe8bf"></i>parks, green</span></p>')


def _fmt(value, spec: str, missing: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return missing
    return format(value, spec)


def _why(result) -> str:
    """The answer's matches, one line each: object, distance and bearing, relations."""
    lines = []
    for m in result.matches or []:
        query = m.query_label
        label = m.label
        text = f"{query} \u2192 {label}" if query and query != label else str(label)
        dist = _fmt(m.dist_m, ".0f")
        bearing = _fmt(m.bearing_deg, ".0f")
        if dist:
            text += f", {dist} m" + (f" at {bearing}\u00b0" if bearing else "")
        held = m.held or []
        failed = m.failed or []
        if held:
            text += "; holds: " + ", ".join(map(str, held))
        if failed:
            text += "; fails: " + ", ".join(map(str, failed))
        if getattr(m, "left_out", False):
            text += " (left out of the fit)"
        lines.append(esc(text))
    return "<br>".join(lines)


def results_table(results: Sequence) -> str:
    """The answers as an HTML table (escaped)."""
    rows = []
    for r in results:
        radius = r.radius_m
        cells = [str(int(r.rank)), f"{float(r.lat):.6f}", f"{float(r.lon):.6f}",
                 _fmt(radius, ".0f", "\u2013"), f"{float(r.score):.3f}",
                 _fmt(r.confidence, ".2f", "\u2013"),
                 str(int(r.cell_id))]
        rows.append("<tr>" + "".join(f'<td class="n">{esc(c)}</td>' for c in cells)
                    + f"<td>{_why(r)}</td></tr>")
    head = "".join(f"<th>{h}</th>" for h in ("rank", "lat", "lon", "\u00b1\u00a0m", "score",
                                               "confidence", "cell", "why here"))
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def answer_page(answer, city_map: DrawableFeatures, *, text: str | None = None) -> str:
    """The HTML page of ``answer`` (a :class:`gotpr.locate.locator.Answer`).

    Parameters
    ----------
    answer
        The answer: ``city``, ``method``, ``results``, ``query_graph``, ``notes``.
    city_map
        The city's geometry to draw the neighbourhood from.
    text
        The description, shown above the map when given.

    Returns
    -------
    str
        A complete HTML document, with no script and no external resource.

    Raises
    ------
    ValueError
        When the answer has no results.
    """
    objects = ", ".join(answer.query_graph.object_labels()) or "(none recognised)"
    svg = render_svg(city_map, answer.results,
                     title=f"the answers' neighbourhood in {answer.city}")
    parts = ["<!doctype html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>gotpr: {esc(answer.city)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>Where is this? <small>({esc(answer.city)}, {esc(answer.method)})</small></h1>"]
    if text:
        parts.append(f"<blockquote>{esc(text)}</blockquote>")
    parts.append(f"<p>Objects read from the description: {esc(objects)}</p>")
    if answer.notes:
        parts.append('<ul class="notes">' + "".join(f"<li>{esc(n)}</li>" for n in answer.notes)
                     + "</ul>")
    parts += [svg, _LEGEND, results_table(answer.results), "</body></html>"]
    return "\n".join(parts)


def map_html(answer, *, city_map: DrawableFeatures, text: str | None = None) -> str:
    """The offline map page of ``answer`` (a :class:`gotpr.locate.locator.Answer`).

    Parameters
    ----------
    city_map
        The city's geometry, from the generation the answer came from: a locator's
        :func:`~gotpr.report.svgmap.city_drawing` (the answers alone for a city without
        ``osm_features``), or :meth:`DrawableFeatures.empty` for the answers alone.
    text
        The description, shown on the page.

    Raises
    ------
    GotprError
        When the answer has no results.
    """
    if not answer.results:
        raise GotprError("nothing to map: the answer has no results")
    return answer_page(answer, city_map, text=text)


def write_map(answer, path: Path, *, city_map: DrawableFeatures,
              text: str | None = None) -> Path:
    """Write the offline map page of ``answer`` (:func:`map_html`) to ``path``."""
    html = map_html(answer, text=text, city_map=city_map)
    path = Path(path)
    # unique: two maps to one path at once must not collide; a missing folder is an error
    with atomic_file(path, parents=False) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return path

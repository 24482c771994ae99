"""``gotpr serve``: built cities loaded once, answering descriptions over HTTP.

An ASGI app (Starlette), run by uvicorn::

    gotpr serve --city helsinki --city kitti --port 8000

Endpoints
---------
``GET /locate?city=C&q=TEXT&k=5&method=hybrid[&answers=ID:yes,ID:no][&map=svg]``
    The JSON of ``gotpr locate --json`` (:meth:`gotpr.locate.locator.Answer.to_json`),
    re-ranked by the answers to earlier questions, with the next ``questions``; with
    ``&map=svg`` it also carries ``map_svg``, the answers' neighbourhood as one ``<svg>``
    element (:func:`gotpr.report.svgmap.render_svg`, every text escaped).
``GET /``
    A small HTML page: a text box, the ranked answers as a list and their neighbourhood
    drawn from the city's own geometry (self-contained: no tiles, no CDN).
``GET /map?city=C&q=TEXT&k=5&method=hybrid``
    The offline map page of ``gotpr locate --map`` (:func:`gotpr.report.mappage.map_html`):
    inline SVG, no script.
``GET /cities``
    The loaded cities with their cell centres (what the page draws).
``GET /health``
    ``{"status": "ok", "cities": [...]}`` once every city is loaded.

A bad request (missing or unknown city, empty or over-long text, ``k`` out of
range or not an integer, unknown method) is answered with a 4xx status and
``{"error": "one-line message"}``; so is every other fault (403 for a heavy method
the server does not offer, 405 for another HTTP method than GET, 503 for a request
over its time budget, 500 for an unexpected error).

Requests run in the thread pool; each city's :class:`~gotpr.locate.locator.Locator`
answers one request at a time (a lock per city), so concurrent clients queue
instead of sharing the parser and the model's buffers. Each request has a time
budget (``--request-budget``, :mod:`gotpr.serve_limits`): at its end, or when its
client hangs up, the request stops waiting for the lock and its GED or joint-model
loop stops between steps. ``ged`` and ``rerank_all`` cost seconds a request and are
served only with ``--allow-heavy``. A client must send its request head within a
few seconds, and shutdown waits a few seconds for running requests. Each city's map
(:class:`~gotpr.report.svgmap.DrawableFeatures`) is built at its first map request and
kept, from the ``osm_features`` its locator holds: read once for the questions and the
map, from the generation the locator was opened in, so a city republished while the
server runs is drawn as it answers.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse
from starlette.routing import Route

from gotpr import cancel, settings
from gotpr.ask.session import AskError, check_answers, parse_answers
from gotpr.cities import did_you_mean
from gotpr.errors import GotprError
from gotpr.locate.locator import Answer, Locator, check_request
from gotpr.report.mappage import map_html
from gotpr.report.svgmap import DrawableFeatures, city_drawing, render_svg
from gotpr.retrieval.methods.registry import METHODS
from gotpr.serve_limits import (
    DEFAULT_BUDGET_S,
    HEAVY_METHODS,
    SHUTDOWN_TIMEOUT_S,
    HeadTimeoutProtocol,
    OverBudget,
    run_budgeted,
)
from gotpr.threads import single_thread_inference

#: Largest ``k`` a request may ask for.
MAX_TOP_K = 100

#: Bytes uvicorn's h11 parser accepts in a request line and headers: room for a
#: percent-encoded text well over ``MAX_TEXT_CHARS``, so that an over-long text
#: reaches the app and gets a JSON error instead of the server's plain-text 400.
_MAX_REQUEST_HEAD = 1024 * 1024


#: The map page has no script and loads nothing: a browser is told so, as a second
#: line behind the escaping.
_MAP_CSP = "default-src 'none'; style-src 'unsafe-inline'"


class RequestError(GotprError):
    """A bad request; ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = status


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _error(message: str, status: int) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def _parse_request(params: Mapping[str, str], cities: Mapping[str, Locator]
                  ) -> tuple[str, str, int, str]:
    """Check the query parameters of ``/locate``; cheap, before any parsing.

    Parameters
    ----------
    params
        The query parameters: ``city``, ``q``, optional ``k`` (default 5) and
        ``method`` (default ``hybrid``).
    cities
        The loaded locators by city name.

    Returns
    -------
    tuple
        ``(city, text, k, method)``: the city's name among ``cities``.

    Raises
    ------
    RequestError
        400 for a missing parameter, an empty text, a bad ``k`` or method; 404 for
        a city that is not loaded; 413 for a text over ``MAX_TEXT_CHARS``.
    """
    city = params.get("city", "").strip()
    if not city:
        raise RequestError(f"missing parameter 'city'; loaded: {', '.join(sorted(cities))}")
    if city not in cities:
        raise RequestError(f"city {city!r} is not loaded{did_you_mean(city, cities)}; "
                           f"loaded: {', '.join(sorted(cities))}",
                           404)
    text = params.get("q")
    if text is None:
        raise RequestError("missing parameter 'q' (the description)")
    if not text.strip():
        raise RequestError("empty description")
    if len(text) > settings.MAX_TEXT_CHARS:
        raise RequestError(f"description is {len(text)} characters, over the limit of "
                           f"{settings.MAX_TEXT_CHARS}", 413)
    raw_k = params.get("k", "5")
    # Digits only: int() would also take '5_0' (50), ' 5' and '+5'.
    digits = raw_k[1:] if raw_k.startswith("-") else raw_k
    if not (digits.isascii() and digits.isdigit()):
        raise RequestError(f"k must be an integer, got {raw_k[:40]!r}")
    k = int(raw_k)
    if not 1 <= k <= MAX_TOP_K:
        raise RequestError(f"k must be between 1 and {MAX_TOP_K}, got {k}")
    method = params.get("method", "hybrid")
    check_request(method, k)  # an unknown method: a GotprError, answered with 400
    return city, text, k, method


@dataclass(eq=False)
class _Served:
    """One loaded city of the app: its locator, the lock its requests take turns on,
    and its map's drawing.

    The drawing is built by the first map request (under the lock) from the features
    the locator holds (:func:`~gotpr.report.svgmap.city_drawing`: the generation the
    locator was opened in, read once for the questions and the map) and kept here,
    beside the locator: the locator's layer lies below the map drawing's.
    """

    locator: Locator
    lock: threading.Lock = field(default_factory=threading.Lock)
    _drawing: DrawableFeatures | None = None

    def drawing(self) -> DrawableFeatures:
        if self._drawing is None:
            self._drawing = city_drawing(self.locator)
        return self._drawing


#: Longest ``answers=`` parameter accepted (a few dozen answers).
MAX_ANSWERS_CHARS = 2000


def _parse_answers(params: Mapping[str, str], city: str) -> list:
    """The ``answers`` parameter (``ID:yes,ID:no,ID:dontknow``) checked for ``city``.

    Raises
    ------
    RequestError
        400 for a malformed answer, a malformed id or an id of another city (an id that
        is not among the description's questions is refused by the locator, also 400).
    """
    raw = params.get("answers", "")
    if len(raw) > MAX_ANSWERS_CHARS:
        raise RequestError(f"answers is {len(raw)} characters, over the limit of "
                           f"{MAX_ANSWERS_CHARS}")
    try:
        return check_answers(city, parse_answers(raw))
    except AskError as exc:
        raise RequestError(str(exc)) from None


def create_app(cities: Mapping[str, Locator], *, allow_heavy: bool = False,
               budget_s: float = DEFAULT_BUDGET_S) -> Starlette:
    """The ASGI app answering for the already loaded ``cities``.

    Parameters
    ----------
    cities
        Locators by city name, loaded once by the caller (:func:`load_cities`).
    allow_heavy
        Serve ``ged`` and ``rerank_all`` (seconds a request); refused with 403 otherwise.
    budget_s
        Seconds a request may take (waiting for its city included); 503 after.

    Returns
    -------
    starlette.applications.Starlette
        The app; run it with uvicorn (:func:`serve`).
    """
    cities = dict(cities)
    served = {name: _Served(locator) for name, locator in cities.items()}

    def map_svg(result: Answer, city: DrawableFeatures, text: str) -> str:
        return render_svg(city, result.results,
                          title=f"the answers' neighbourhood in {result.city}")

    def map_page_of(result: Answer, city: DrawableFeatures, text: str) -> str:
        return map_html(result, text=text, city_map=city)

    def parse(request: Request):
        name, text, k, method = _parse_request(request.query_params, cities)
        if method in HEAVY_METHODS and not allow_heavy:
            raise RequestError(f"method {method!r} is not served here (seconds a request); "
                               f"start gotpr serve with --allow-heavy to offer it", 403)
        answers = _parse_answers(request.query_params,
                                 served[name].locator.retriever.city.city)
        return name, text, k, method, answers

    def answer_in_budget(parsed, token: cancel.Token, draw=None) -> tuple[Answer, str | None]:
        """The answer, and ``draw(answer, city_map, text)`` when given, under the lock."""
        name, text, k, method, answers = parsed
        city = served[name]
        token.acquire(city.lock)  # gives up when the budget ends or the client goes away
        try:
            token.check()
            result = city.locator.locate(text, top_k=k, method=method, answers=answers)
            if draw is None:
                return result, None
            if not result.results:
                raise RequestError("nothing to map: the answer has no results")
            token.check()
            return result, draw(result, city.drawing(), text)
        finally:
            city.lock.release()

    async def answer(request: Request, draw=None) -> tuple[Answer, str | None]:
        parsed = parse(request)  # cheap: a bad request is answered before any work
        return await run_budgeted(
            request, lambda token: answer_in_budget(parsed, token, draw), budget_s)

    async def respond(request: Request, render, draw=None) -> JSONResponse | HTMLResponse:
        try:
            return render(*await answer(request, draw))
        except RequestError as exc:
            return _error(_one_line(exc), exc.status)
        except OverBudget as exc:
            return _error(_one_line(exc), 503)
        except cancel.Cancelled as exc:  # the client is gone; the status is for the log
            return _error(f"cancelled: {exc.reason}", 499)
        except GotprError as exc:  # what the parser refuses (e.g. markup only)
            return _error(_one_line(exc), 400)

    # The work runs in the thread pool (run_budgeted), so a slow query does not block
    # the event loop that accepts the next connection and answers /health.
    async def locate(request: Request) -> JSONResponse:
        mode = request.query_params.get("map", "")
        if mode not in ("", "svg"):
            return _error("map must be 'svg' or left out", 400)

        def render(result: Answer, svg: str | None) -> JSONResponse:
            doc = result.to_json()
            if svg is not None:
                doc["map_svg"] = svg
            return JSONResponse(doc)

        return await respond(request, render, map_svg if mode == "svg" else None)

    async def map_page(request: Request):
        return await respond(
            request, lambda _, page: HTMLResponse(page, headers={"Content-Security-Policy":
                                                                 _MAP_CSP}), map_page_of)

    def city_list(request: Request) -> JSONResponse:
        out = {}
        for name, loc in cities.items():
            graphs = loc.retriever.city
            out[name] = {"n_cells": len(graphs),
                         "cells": [[round(float(a), 6), round(float(o), 6)]
                                   for a, o in zip(graphs.lat, graphs.lon, strict=True)]}
        return JSONResponse(out)

    async def health(request: Request) -> JSONResponse:  # on the event loop: never queued
        return JSONResponse({"status": "ok", "cities": sorted(cities)})

    def index(request: Request) -> HTMLResponse:
        return HTMLResponse(_page_html(sorted(cities)))

    async def not_found(request: Request, exc) -> JSONResponse:
        return _error(f"no such endpoint: {request.url.path}", 404)

    async def not_allowed(request: Request, exc) -> JSONResponse:
        return _error(f"method {request.method} is not allowed on {request.url.path}; "
                      f"use GET", 405)

    async def internal(request: Request, exc: Exception) -> JSONResponse:
        return _error(f"internal error: {type(exc).__name__}: {_one_line(exc)}", 500)

    routes = [Route("/", index), Route("/locate", locate), Route("/map", map_page),
              Route("/cities", city_list), Route("/health", health)]
    return Starlette(routes=routes, exception_handlers={404: not_found, 405: not_allowed,
                                                        Exception: internal})


def load_cities(names: list[str], *, cities_file: str | None = None) -> dict[str, Locator]:
    """Open each named city once; the spaCy pipeline and the model are shared."""
    if not names:
        raise GotprError("no city to serve; name one or more with --city")
    # Requests run side by side in the thread pool, each scoring a few small graphs.
    single_thread_inference()
    locators = {name: Locator.open(name, cities_file=cities_file)
                for name in dict.fromkeys(names)}
    # A service meets unseen words sooner or later: load the sentence model now
    # rather than in the first request that needs it. A one-off locate stays lazy.
    from gotpr.labels.minilm import load_minilm

    load_minilm()
    return locators


def check_port(host: str, port: int) -> None:
    """A port uvicorn can listen on, or a :class:`GotprError` naming why not."""
    import socket

    if not 1 <= port <= 65535:
        raise GotprError(f"--port must be between 1 and 65535, got {port}")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise GotprError(f"--host {host!r} does not resolve: {exc.strerror}") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            raise GotprError(f"cannot listen on {host}:{port}: {exc.strerror}") from None


def serve(cities: Mapping[str, Locator], *, host: str = "127.0.0.1", port: int = 8000,
          log_level: str = "warning", allow_heavy: bool = False,
          budget_s: float = DEFAULT_BUDGET_S) -> None:
    """Run the app under uvicorn until SIGINT or SIGTERM (one process, one event loop)."""
    import uvicorn

    uvicorn.run(create_app(cities, allow_heavy=allow_heavy, budget_s=budget_s), host=host,
                port=port, log_level=log_level, http=HeadTimeoutProtocol,
                h11_max_incomplete_event_size=_MAX_REQUEST_HEAD, access_log=False,
                timeout_graceful_shutdown=SHUTDOWN_TIMEOUT_S)


_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>gotpr: where is this?</title>
<style>
body{font-family:system-ui,sans-serif;margin:1.5em;max-width:72em}
textarea{width:100%;height:5em;font-size:1em}
#err{color:#b00}
table{border-collapse:collapse}td,th{padding:.15em .6em;text-align:right}
svg{border:1px solid #ccc;background:#fafafa;max-width:100%;height:auto}
</style></head><body>
<h1>Where is this?</h1>
<form id="f">
<label>City <select id="city">__OPTIONS__</select></label>
<label>k <input id="k" type="number" min="1" max="__MAXK__" value="5" style="width:4em"></label>
<label>method <select id="method">__METHODS__</select></label><br>
<textarea id="q" placeholder="a tram stop to my north, a church east of it"></textarea><br>
<button>Locate</button> <a id="maplink" href="#" hidden>map page (offline, printable)</a>
</form>
<p id="err"></p><p id="notes"></p>
<div style="display:flex;gap:2em;flex-wrap:wrap;align-items:flex-start">
<table id="res"><thead><tr><th>rank</th><th>lat</th><th>lon</th><th>&plusmn; m</th>
<th>score</th><th>confidence</th><th>cell</th></tr></thead><tbody></tbody></table>
<svg id="map" width="420" height="420" viewBox="0 0 420 420"></svg>
</div>
<p id="objs"></p>
<div id="questions"></div><p id="answered"></p>
<script>
// Data reaches the page only through textContent and setAttribute; the answers' map is
// an SVG document the server escaped, parsed as XML and imported (never innerHTML).
const $=id=>document.getElementById(id), NS="http://www.w3.org/2000/svg";
let cells={};
fetch("cities").then(r=>r.json()).then(j=>{cells=j;overview();});
function place(el){el.id="map";$("map").replaceWith(el);}
function overview(){  // the city's cell centres, before the first answer
  const svg=document.createElementNS(NS,"svg");
  for(const [k,v] of [["width",420],["height",420],["viewBox","0 0 420 420"]])
    svg.setAttribute(k,v);
  place(svg);
  const pts=(cells[$("city").value]||{cells:[]}).cells; if(!pts.length) return;
  const la=pts.map(p=>p[0]), lo=pts.map(p=>p[1]);
  const s=Math.min(...la), n=Math.max(...la), w=Math.min(...lo), e=Math.max(...lo);
  const kx=Math.cos((s+n)/2*Math.PI/180), span=Math.max((e-w)*kx,n-s)||1e-4;
  for(const p of pts){const el=document.createElementNS(NS,"circle");
    el.setAttribute("cx",20+380*((p[1]-w)*kx)/span);el.setAttribute("cy",400-380*(p[0]-s)/span);
    el.setAttribute("r",2);el.setAttribute("fill","#bbb");svg.appendChild(el);}
}
function neighbourhood(text){
  const doc=new DOMParser().parseFromString(text,"image/svg+xml");
  const root=doc.documentElement;
  if(root.namespaceURI!==NS||root.localName!=="svg"){$("err").textContent="the map "+
    "could not be read";overview();return;}
  place(document.importNode(root,true));
}
const fmt=(v,d)=>(typeof v==="number"&&isFinite(v))?v.toFixed(d):"\u2013";
$("city").onchange=overview;
let answers=[];
function showQuestions(qs){
  const box=$("questions"); box.replaceChildren();
  for(const q of qs||[]){const row=document.createElement("div"),t=document.createElement("span");
    t.textContent=q.text+" ";row.appendChild(t);
    for(const [label,v] of [["yes","yes"],["no","no"],["don't know","dontknow"]]){
      const b=document.createElement("button");b.type="button";b.textContent=label;
      b.onclick=()=>{answers.push({id:q.id,text:q.text,v:v});run();};row.appendChild(b);}
    box.appendChild(row);}
  $("answered").textContent=answers.length?"your answers: "+answers.map(a=>a.text+" "+
    (a.v=="dontknow"?"don't know":a.v)).join(" | "):"";
}
$("f").onsubmit=ev=>{ev.preventDefault();answers=[];run();};
function run(){
  const p=new URLSearchParams({city:$("city").value,q:$("q").value,k:$("k").value,
    method:$("method").value});
  if(answers.length) p.set("answers",answers.map(a=>a.id+":"+a.v).join(","));
  $("err").textContent="";$("notes").textContent="";$("objs").textContent="";
  $("res").tBodies[0].replaceChildren();
  fetch("locate?"+p+"&map=svg").then(r=>r.json()).then(j=>{
    if(j.error){$("err").textContent=j.error;overview();return;}
    for(const r of j.results){const tr=document.createElement("tr");
      for(const v of [r.rank,fmt(r.lat,6),fmt(r.lon,6),fmt(r.radius_m,0),fmt(r.score,3),
                      fmt(r.confidence,2),r.cell_id]){
        const td=document.createElement("td");td.textContent=v;tr.appendChild(td);}
      $("res").tBodies[0].appendChild(tr);}
    $("objs").textContent="query objects: "+(j.query_graph.nodes.filter(n=>!n.observer)
      .map(n=>n.label).join(", ")||"(none)")+" | total "+j.timings_ms.total+" ms";
    $("notes").textContent=j.notes.join(" ");
    $("maplink").href="map?"+p;$("maplink").hidden=false;neighbourhood(j.map_svg);
    showQuestions(j.questions);
  }).catch(e=>{$("err").textContent=String(e);});
}
</script></body></html>
"""


def _page_html(cities: list[str]) -> str:
    """The query page for the loaded ``cities`` (self-contained: inline script and SVG)."""
    def options(values, selected):
        return "".join(f'<option{" selected" if v == selected else ""}>{v}</option>'
                       for v in values)

    from html import escape

    return (_PAGE.replace("__OPTIONS__", options([escape(c) for c in cities], None))
            .replace("__METHODS__", options(METHODS, "hybrid"))
            .replace("__MAXK__", json.dumps(MAX_TOP_K)))

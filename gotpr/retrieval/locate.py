"""Where is this description? The query side of the pipeline, for the CLI and for code.

    >>> from gotpr.retrieval.locate import Locator
    >>> loc = Locator.open("helsinki")                       # doctest: +SKIP
    >>> answer = loc.locate("a tram stop north of me, a cafe to the east", top_k=3)
    >>> answer.results[0].lat, answer.results[0].lon          # doctest: +SKIP
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from gotpr.cities import get_city
from gotpr.errors import GotprError, NotBuiltError
from gotpr.position.explain import Match
from gotpr.position.refine import PositionModel, RefineParams, RememberLast
from gotpr.retrieval.methods.registry import method_named
from gotpr.retrieval.retriever import Retriever
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse
from gotpr.store.atomic import atomic_file
from gotpr.text.parse import load_nlp, parse_description

#: Below this best match score the answer carries a "weak match" note.
_WEAK_MATCH = 0.25
#: Parsed once at load.
_WARM_UP = "I am at a corner; a cafe is to my north and a bus stop is east of the cafe."


#: Without geometry (or without objects) an answer is a cell centre: every point of a
#: 50 m cell lies within 35 m of it.
_CELL_RADIUS_M = 35.0

__all__ = ["Answer", "Locator", "Match", "Result", "check_request", "map_html", "write_map"]


@dataclass
class Result:
    """One distinct answer.

    ``lat``/``lon`` are the refined position (the cell centre for a city built without
    ``scene_node_geoms``); ``cell_id``, ``cell_lat``, ``cell_lon`` the cell it came from;
    ``radius_m`` holds 68 % of the answer's probability mass; ``prob`` its share of the
    mass over the distinct answers; ``confidence`` (rank 1 only, when a calibrator is
    installed) the calibrated probability that it is within 25 m; ``matches`` why here.
    """

    rank: int
    cell_id: int
    lat: float
    lon: float
    score: float
    cell_lat: float = 0.0
    cell_lon: float = 0.0
    radius_m: float = _CELL_RADIUS_M
    prob: float = 0.0
    confidence: float | None = None
    matches: list[Match] = field(default_factory=list)


@dataclass
class Answer:
    city: str
    method: str
    query_graph: SceneGraph
    results: list[Result]
    timings_ms: dict[str, float]
    notes: list[str] = field(default_factory=list)
    #: Uncalibrated evidence behind the top answer's confidence (see
    #: :func:`gotpr.position.refine.PositionModel.refine`); empty without refinement.
    features: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "city": self.city,
            "method": self.method,
            "query_graph": self.query_graph.to_json(),
            "results": [asdict(r) for r in self.results],
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
            "notes": self.notes,
            "features": {k: round(float(v), 6) for k, v in self.features.items()},
        }


def check_request(method: str, top_k: int) -> None:
    """Refuse an unknown method or a top-k below 1 (cheap: before anything loads)."""
    method_named(method)
    if top_k < 1:
        raise GotprError(f"top-k must be at least 1, got {top_k}")


class Locator:
    """A built city, loaded once, answering descriptions.

    Read-only: nothing on the query path writes the warehouse; labels the
    build never saw are embedded in memory for the life of the locator.
    """

    def __init__(self, retriever: Retriever, nlp=None, position: PositionModel | None = None,
                 calibrator=None, refine: RefineParams | None = None):
        self.retriever = retriever
        self.nlp = nlp or load_nlp()
        self.position = position
        self.calibrator = calibrator
        self.refine_params = refine or RefineParams()

    @classmethod
    def open(cls, city: str, *, root: Path | None = None, cities_file: str | None = None,
             checkpoint: str | None = None) -> Locator:
        """Load ``city``; an unknown or unbuilt city is a clear error naming what to do."""
        get_city(city, cities_file)
        for table in ("cells", "scene_nodes", "scene_edges"):
            if not warehouse.has_table(table, city, root):
                raise NotBuiltError(
                    f"city {city!r} is not built yet (no {table!r} table); run "
                    f"`gotpr build {city}` or materialize its assets in `dagster dev`")
        retriever = Retriever.open(city, root, checkpoint=checkpoint).prepare()
        # the match and the refinement ask for the same label rows, one after the other
        retriever.sim = RememberLast(retriever.sim)
        locator = cls(retriever, position=PositionModel.load(retriever.city, root),
                      calibrator=load_calibrator())
        # spaCy's first call sets up its buffers (~2 ms): paid here, not by the first query
        locator.nlp(_WARM_UP)
        return locator

    def locate(self, text: str, *, top_k: int = 5, method: str = "hybrid",
               top_n: int = 10, refine: bool = True) -> Answer:
        """Distinct places for ``text``, best first; timings per stage, parse included.

        With the city's node geometry (and ``refine``) each answer is a position found
        around the method's best cells (:mod:`gotpr.position.refine`), else the centre
        of a ranked cell.
        """
        check_request(method, top_k)
        started = time.perf_counter()
        parsed = parse_description(text, nlp=self.nlp)
        parse_ms = (time.perf_counter() - started) * 1000
        notes = []
        city = self.retriever.city
        if top_k > len(city):
            notes.append(f"top-k {top_k} is more than the city's {len(city)} cells; "
                         f"showing all {len(city)}")
            top_k = len(city)
        if parsed.graph.n_nodes == 0:
            notes.append(f"no object recognised ({parsed.reason}); ranking is uninformative")
        ranking = self.retriever.rank(parsed.graph, method, top_n=top_n, text=text)
        features: dict[str, float] = {}
        refine_started = time.perf_counter()
        if self.position is not None and parsed.graph.n_nodes and refine:
            refined = self.position.refine(
                parsed.graph, ranking.rows, ranking.scores, self.retriever.sim, top_k=top_k,
                match=self.retriever.params, params=self.refine_params)
            results = [Result(rank=i + 1, cell_id=int(city.cell_ids[p.row]), lat=p.lat,
                              lon=p.lon, score=p.score, cell_lat=float(city.lat[p.row]),
                              cell_lon=float(city.lon[p.row]), radius_m=p.radius_m,
                              prob=p.prob, matches=p.matches)
                       for i, p in enumerate(refined.places)]
            results += _cell_results(city, ranking, top_k, results)
            features = refined.features
            if len(refined.places) > 1 and refined.places[1].prob >= 0.5 * refined.places[0].prob:
                notes.append(f"the description fits several places: the second answer, "
                             f"{_metres_apart(results[0], results[1]):.0f} m away, holds "
                             f"{refined.places[1].prob:.0%} of the probability against "
                             f"{refined.places[0].prob:.0%}")
        else:
            results = _cell_results(city, ranking, top_k, [])
            if self.position is None:
                notes.append("this city was built without node geometry (scene_node_geoms): "
                             "answers are cell centres; rebuild it (gotpr build "
                             f"{city.city}) for refined positions")
        timings_refine = (time.perf_counter() - refine_started) * 1000
        if results and features:
            if self.calibrator is not None:
                results[0].confidence = float(self.calibrator.predict(features))
            else:
                notes.append("no confidence calibration installed; confidence is None")
        if parsed.graph.n_nodes and ranking.best_match is not None:
            best = ranking.best_match
            if best < _WEAK_MATCH:
                notes.append(f"weak match: no cell holds objects like "
                             f"{', '.join(parsed.graph.object_labels()[:4])} (best match "
                             f"score {best:.2f})")
        timings = {"parse": parse_ms, **ranking.timings_ms, "refine": timings_refine,
                   "total": (time.perf_counter() - started) * 1000}
        answer = Answer(city.city, method, parsed.graph, results, timings, notes, features)
        return answer


def load_calibrator():
    """The confidence calibrator (``gotpr.position.calibration``), or None where that
    module or its fitted file is not installed."""
    try:
        from gotpr.position.calibration import Calibrator
    except ImportError:
        return None
    try:
        return Calibrator.load()
    except (OSError, GotprError, ValueError):
        return None


def _metres_apart(a: Result, b: Result) -> float:
    from gotpr.scene.geometry import haversine_m

    return float(haversine_m(a.lat, a.lon, b.lat, b.lon))


def _cell_results(city, ranking, top_k: int, taken: list[Result]) -> list[Result]:
    """Ranked cell centres after ``taken``, none within 30 m of an answer already given,
    up to ``top_k`` answers in all."""
    from gotpr.scene.geometry import haversine_m

    out: list[Result] = []
    lats = [r.lat for r in taken]
    lons = [r.lon for r in taken]
    for r, s in zip(ranking.rows, ranking.scores, strict=True):
        if len(taken) + len(out) >= top_k:
            break
        lat, lon = float(city.lat[r]), float(city.lon[r])
        if lats and np.min(haversine_m(lat, lon, np.array(lats), np.array(lons))) < 30.0:
            continue
        out.append(Result(rank=len(taken) + len(out) + 1, cell_id=int(city.cell_ids[r]),
                          lat=lat, lon=lon, score=float(s), cell_lat=lat, cell_lon=lon))
        lats.append(lat)
        lons.append(lon)
    return out


def map_html(answer: Answer) -> str:
    """The folium map of :func:`write_map` as an HTML string.

    The page loads Leaflet and the OpenStreetMap tiles from the internet (CDN);
    offline it shows no map.
    """
    import folium

    if not answer.results:
        raise GotprError("nothing to map: the answer has no results")
    lat = float(np.mean([r.lat for r in answer.results]))
    lon = float(np.mean([r.lon for r in answer.results]))
    fmap = folium.Map(location=[lat, lon], zoom_start=17, tiles=None)
    folium.TileLayer("OpenStreetMap").add_to(fmap)
    objects = ", ".join(answer.query_graph.object_labels()) or "(none)"
    for r in answer.results:
        folium.Circle([r.lat, r.lon], radius=50, weight=1, fill=True, fill_opacity=0.08,
                      color="#d62728" if r.rank == 1 else "#1f77b4").add_to(fmap)
        folium.Marker([r.lat, r.lon], tooltip=f"#{r.rank} cell {r.cell_id} score {r.score:.3f}",
                      popup=f"query objects: {objects}").add_to(fmap)
    return fmap.get_root().render()


def write_map(answer: Answer, path: Path, locator: Locator | None = None) -> Path:
    """An HTML map (folium) of the top-k cells, their 50 m discs and the query's objects."""
    html = map_html(answer)
    path = Path(path)
    # unique: two maps to one path at once must not collide; a missing folder is an error
    with atomic_file(path, parents=False) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return path

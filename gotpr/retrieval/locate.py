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
from gotpr.retrieval.context import QueryContext
from gotpr.retrieval.methods.registry import method_named
from gotpr.retrieval.retriever import Retriever
from gotpr.retrieval.vocabulary import name_vocabulary
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse
from gotpr.store.atomic import atomic_file
from gotpr.text.parse import load_nlp, parse_description

#: Below this best match score the answer carries a "weak match" note.
_WEAK_MATCH = 0.25
#: Parsed once at load.
_WARM_UP = "I am at a corner; a cafe is to my north and a bus stop is east of the cafe."


@dataclass
class Result:
    rank: int
    cell_id: int
    lat: float
    lon: float
    score: float


@dataclass
class Answer:
    city: str
    method: str
    query_graph: SceneGraph
    results: list[Result]
    timings_ms: dict[str, float]
    notes: list[str] = field(default_factory=list)
    #: The ranking's :class:`~gotpr.retrieval.context.QueryContext` (match scores,
    #: vector search, ...), for callers that refine the answer; not in the JSON.
    context: QueryContext | None = field(default=None, repr=False, compare=False)

    def to_json(self) -> dict:
        return {
            "city": self.city,
            "method": self.method,
            "query_graph": self.query_graph.to_json(),
            "results": [asdict(r) for r in self.results],
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
            "notes": self.notes,
        }


def check_request(method: str, top_k: int) -> None:
    """Refuse an unknown method or a top-k below 1 (cheap: before anything loads)."""
    method_named(method)
    if top_k < 1:
        raise GotprError(f"top-k must be at least 1, got {top_k}")


class Locator:
    """A built city, loaded once, answering descriptions.

    Read-only: nothing on the query path writes the warehouse; labels the
    build never saw are embedded in memory for the life of the locator. Thread
    pools are the caller's: ``gotpr locate`` and ``gotpr serve`` call
    :func:`gotpr.threads.single_thread_inference` first.
    """

    def __init__(self, retriever: Retriever, nlp=None):
        self.retriever = retriever
        self.nlp = nlp or load_nlp()
        # The city's names, so that names typed without capitals or misspelt are read
        # as the map writes them (gotpr.text.parse.normalise).
        self.names = name_vocabulary(retriever.city)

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
        locator = cls(Retriever.open(city, root, checkpoint=checkpoint).prepare())
        # spaCy's first call sets up its buffers: paid here, not by the first query
        locator.nlp(_WARM_UP)
        return locator

    def locate(self, text: str, *, top_k: int = 5, method: str = "hybrid",
               top_n: int = 10) -> Answer:
        """Ranked cells for ``text``; timings per stage, parse included."""
        check_request(method, top_k)
        started = time.perf_counter()
        parsed = parse_description(text, nlp=self.nlp, names=self.names)
        parse_ms = (time.perf_counter() - started) * 1000
        notes = []
        city = self.retriever.city
        if top_k > len(city):
            notes.append(f"top-k {top_k} is more than the city's {len(city)} cells; "
                         f"showing all {len(city)}")
            top_k = len(city)
        if parsed.graph.n_nodes == 0:
            notes.append(f"no object recognised ({parsed.reason}); ranking is uninformative")
        ranking = self.retriever.rank(parsed.graph, method, top_n=top_n, text=text,
                                      read_text=parsed.text)
        rows = ranking.rows[:top_k]
        results = [Result(rank=i + 1, cell_id=int(city.cell_ids[r]), lat=float(city.lat[r]),
                          lon=float(city.lon[r]), score=float(s))
                   for i, (r, s) in enumerate(zip(rows, ranking.scores[:top_k], strict=True))]
        if parsed.graph.n_nodes and ranking.best_match is not None:
            best = ranking.best_match
            if best < _WEAK_MATCH:
                notes.append(f"weak match: no cell holds objects like "
                             f"{', '.join(parsed.graph.object_labels()[:4])} (best match "
                             f"score {best:.2f})")
        timings = {"parse": parse_ms, **ranking.timings_ms,
                   "total": (time.perf_counter() - started) * 1000}
        return Answer(city.city, method, parsed.graph, results, timings, notes,
                      context=ranking.context)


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

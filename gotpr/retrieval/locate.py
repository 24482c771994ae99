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

from gotpr.ask import session as ask
from gotpr.cities import get_city
from gotpr.errors import GotprError, NotBuiltError
from gotpr.retrieval.methods import Retriever, method_named
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse
from gotpr.store.atomic import atomic_file
from gotpr.text.parse import load_nlp, parse_description

#: Below this best match score the answer carries a "weak match" note.
_WEAK_MATCH = 0.25
#: Candidate places the questions choose between (at least top-k).
_ASK_CANDIDATES = 8
#: Scores to probabilities over the candidates when the ranking gives none (softmax).
_SCORE_TEMPERATURE = 1.0
#: Parsed once at load.
_WARM_UP = "I am at a corner; a cafe is to my north and a bus stop is east of the cafe."


@dataclass
class Result:
    rank: int
    cell_id: int
    lat: float
    lon: float
    score: float
    prob: float | None = None


@dataclass
class Answer:
    city: str
    method: str
    query_graph: SceneGraph
    results: list[Result]
    timings_ms: dict[str, float]
    notes: list[str] = field(default_factory=list)
    #: Questions that would tell the candidates apart (issue 18), best first.
    questions: list[ask.Question] = field(default_factory=list)
    #: The answers this ranking used, as ``(question id, True | False | None)``.
    answers: list[tuple[str, bool | None]] = field(default_factory=list)

    def to_json(self) -> dict:
        return {
            "city": self.city,
            "method": self.method,
            "query_graph": self.query_graph.to_json(),
            "results": [asdict(r) for r in self.results],
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
            "notes": self.notes,
            "questions": [q.to_json() for q in self.questions],
            "answers": [{"id": i, "answer": {True: "yes", False: "no", None: "dontknow"}[v]}
                        for i, v in self.answers],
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

    def __init__(self, retriever: Retriever, nlp=None, root: Path | None = None):
        self.retriever = retriever
        self.nlp = nlp or load_nlp()
        self.root = root
        self._questioner = None

    def questioner(self):
        """The city's questions (:class:`gotpr.ask.questions.Questioner`, loaded on first
        use), or None for a warehouse without the ``osm_features`` table."""
        if self._questioner is None:
            from gotpr.ask.questions import Questioner
            from gotpr.ask.surroundings import CityMap

            name = self.retriever.city.city
            if not warehouse.has_table("osm_features", name, self.root):
                return None
            self._questioner = Questioner(CityMap.load(name, self.root))
        return self._questioner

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
        locator = cls(Retriever.open(city, root, checkpoint=checkpoint).prepare(), root=root)
        # spaCy's first call sets up its buffers (~2 ms): paid here, not by the first query
        locator.nlp(_WARM_UP)
        return locator

    def locate(self, text: str, *, top_k: int = 5, method: str = "hybrid",
               top_n: int = 10, answers=None, ask_questions: bool = True,
               max_questions: int = 3) -> Answer:
        """Ranked cells for ``text``; timings per stage, parse included.

        ``answers`` (``[(question id, True | False | None), ...]`` or ``"ID=yes"``
        strings) re-rank the candidates as soft evidence; with ``ask_questions`` the
        answer carries up to ``max_questions`` questions that would tell its candidates
        apart (none when the top answer is confident).

        Raises
        ------
        AskError
            A malformed answer, an id of another city or one that is not among this
            description's questions.
        """
        check_request(method, top_k)
        answers = ask.check_answers(self.retriever.city.city, answers or [])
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
        n_cand = max(top_k, _ASK_CANDIDATES) if (answers or ask_questions) else top_k
        rows = ranking.rows[:n_cand]
        results = [Result(rank=i + 1, cell_id=int(city.cell_ids[r]), lat=float(city.lat[r]),
                          lon=float(city.lon[r]), score=float(s))
                   for i, (r, s) in enumerate(zip(rows, ranking.scores[:n_cand], strict=True))]
        questions: list[ask.Question] = []
        if results and (answers or ask_questions):
            t0 = time.perf_counter()
            results, questions = self._ask(results, answers, max_questions, ask_questions)
            ranking.timings_ms["ask"] = (time.perf_counter() - t0) * 1000
        results = results[:top_k]
        if parsed.graph.n_nodes and ranking.best_match is not None:
            best = ranking.best_match
            if best < _WEAK_MATCH:
                notes.append(f"weak match: no cell holds objects like "
                             f"{', '.join(parsed.graph.object_labels()[:4])} (best match "
                             f"score {best:.2f})")
        timings = {"parse": parse_ms, **ranking.timings_ms,
                   "total": (time.perf_counter() - started) * 1000}
        return Answer(city.city, method, parsed.graph, results, timings, notes,
                      questions=questions, answers=answers)

    def _ask(self, results: list[Result], answers, max_questions: int, ask_questions: bool):
        """Results re-ranked by ``answers`` and the next questions (:mod:`gotpr.ask`)."""
        questioner = self.questioner()
        if questioner is None:
            if answers:
                raise ask.AskError(f"city {self.retriever.city.city!r} has no map features "
                                   f"table to answer questions with; rebuild it")
            return results, []
        scores = np.array([r.score for r in results])
        given = [getattr(r, "prob", None) for r in results]
        if all(p is not None for p in given):
            prior = np.asarray(given, float)
        else:
            prior = np.exp((scores - scores.max()) / _SCORE_TEMPERATURE)
        prior = prior / prior.sum()
        cands = [ask.Candidate(cell_id=r.cell_id, lat=r.lat, lon=r.lon, prob=float(p),
                               radius_m=getattr(r, "radius_m", None))
                 for r, p in zip(results, prior, strict=True)]
        confidence = getattr(results[0], "confidence", None)
        rnd = ask.ask_round(self.retriever.city.city, questioner, cands, answers,
                            confidence=confidence,
                            max_questions=max_questions if ask_questions else 0)
        out = []
        for rank, i in enumerate(rnd.order, 1):
            r = results[int(i)]
            r.rank, r.prob = rank, float(rnd.prob[int(i)])
            out.append(r)
        return out, rnd.questions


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

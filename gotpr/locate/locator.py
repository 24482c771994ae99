"""Where is this description? The query side of the pipeline, for the CLI and for code.

    >>> from gotpr.locate.locator import Locator
    >>> loc = Locator.open("helsinki")                       # doctest: +SKIP
    >>> answer = loc.locate("a tram stop north of me, a cafe to the east", top_k=3)
    >>> answer.results[0].lat, answer.results[0].lon          # doctest: +SKIP

What an answer holds is :mod:`gotpr.locate.answers` (importable from here).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from gotpr.ask import said
from gotpr.ask import session as ask
from gotpr.ask.choose import ASK_BELOW, near_tie
from gotpr.cities import get_city
from gotpr.errors import GotprError, NotBuiltError
from gotpr.locate.answers import Answer, Result
from gotpr.position.explain import Match
from gotpr.position.refine import PositionModel, RefineParams, RememberLast
from gotpr.retrieval.methods.registry import method_named
from gotpr.retrieval.retriever import Retriever
from gotpr.retrieval.vocabulary import name_vocabulary
from gotpr.store import warehouse
from gotpr.store.features import OsmFeatures
from gotpr.text.parse import load_nlp, parse_description

#: Below this best match score the answer carries a "weak match" note.
_WEAK_MATCH = 0.25
#: Candidate places the questions choose between (at least top-k).
_ASK_CANDIDATES = 8
#: Scores to probabilities over unrefined cell candidates (softmax; fitted on tune).
_SCORE_TEMPERATURE = 1.0
#: Parsed once at load.
_WARM_UP = "I am at a corner; a cafe is to my north and a bus stop is east of the cafe."

__all__ = ["Answer", "Locator", "Match", "Result", "check_request"]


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

    def __init__(self, retriever: Retriever, nlp=None, position: PositionModel | None = None,
                 calibrator=None, refine: RefineParams | None = None,
                 root: Path | None = None):
        self.retriever = retriever
        self.nlp = nlp or load_nlp()
        self.position = position
        self.calibrator = calibrator
        self.refine_params = refine or RefineParams()
        # The city's names, so that names typed without capitals or misspelt are read
        # as the map writes them (gotpr.text.parse.normalise).
        self.names = name_vocabulary(retriever.city)
        #: The warehouse the city was opened from (its map features feed the questions).
        self.root = root
        #: The generation the city was opened in (None: a warehouse without generations);
        #: what loads later, such as the map features, reads the same one.
        self.generation = None
        self._hold = None  # the generation's hold (gotpr.store.generations.hold)
        self._features = None
        self._questioner = None

    def map_features(self) -> OsmFeatures | None:
        """The city's ``osm_features`` (read on first use, from the generation the city was
        opened in), or None for a warehouse without that table.

        Read once for everything built from it: the questions (:meth:`questioner`) and
        the offline map (:func:`gotpr.report.svgmap.city_drawing`).
        """
        if self._features is None:
            name = self.retriever.city.city
            with warehouse.pinned(name, self.root, folder=self.generation):
                if not warehouse.has_table("osm_features", name, self.root):
                    return None
                self._features = OsmFeatures.load(name, self.root)
        return self._features

    def close(self) -> None:
        """Let go of the generation the city was opened in, which pruning may then remove:
        a locator closed before its first question or map may answer neither."""
        if self._hold is not None:
            self._hold.release()
            self._hold = None

    def questioner(self):
        """The city's questions (:class:`gotpr.ask.questions.Questioner`, built on first
        use from :meth:`map_features`), or None for a warehouse without ``osm_features``."""
        if self._questioner is None:
            from gotpr.ask.questions import Questioner
            from gotpr.ask.surroundings import NameableFeatures

            features = self.map_features()
            if features is None:
                return None
            self._questioner = Questioner(NameableFeatures(features))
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
        # One generation for the graphs, the index and the geometry, kept until reopened,
        # and held: what reads it later (the map features) finds it, however many
        # generations are published and pruned meanwhile.
        with warehouse.pinned(city, root) as generation:
            held = warehouse.hold(generation)
            retriever = Retriever.open(city, root, checkpoint=checkpoint).prepare()
            position = PositionModel.load(retriever.city, root)
        # the match and the refinement ask for the same label rows, one after the other
        retriever.sim = RememberLast(retriever.sim)
        locator = cls(retriever, position=position, calibrator=load_calibrator(), root=root)
        locator.generation = generation
        locator._hold = held
        # spaCy's first call sets up its buffers: paid here, not by the first query
        locator.nlp(_WARM_UP)
        return locator

    def locate(self, text: str, *, top_k: int = 5, method: str = "hybrid",
               top_n: int = 10, refine: bool = True, answers=None,
               ask_questions: bool = True, max_questions: int = 3) -> Answer:
        """Distinct places for ``text``, best first; timings per stage, parse included.

        With the city's node geometry (and ``refine``) each answer is a position found
        around the method's best cells (:mod:`gotpr.position.refine`), else the centre
        of a ranked cell.

        ``answers`` (``[(question id, True | False | None), ...]`` or ``"ID=yes"``
        strings) re-rank the candidate places as soft evidence (:mod:`gotpr.ask`); with
        ``ask_questions`` the answer carries up to ``max_questions`` yes/no questions that
        would tell its candidates apart, none when the top answer is confident or the
        text holds no object (the candidates are then any cells).

        Raises
        ------
        AskError
            A malformed answer, an id of another city or one that is not among this
            description's questions.
        """
        check_request(method, top_k)
        answers = ask.check_answers(self.retriever.city.city, answers or [])
        shown_k = top_k
        started = time.perf_counter()
        parsed = parse_description(text, nlp=self.nlp, names=self.names)
        parse_ms = (time.perf_counter() - started) * 1000
        # Nothing recognised: the candidates are any cells, no question tells them apart.
        ask_questions = ask_questions and parsed.graph.n_nodes > 0
        asking = bool(answers) or ask_questions
        notes = []
        city = self.retriever.city
        if top_k > len(city):
            notes.append(f"top-k {top_k} is more than the city's {len(city)} cells; "
                         f"showing all {len(city)}")
            top_k = shown_k = len(city)
        if asking:
            top_k = min(max(top_k, _ASK_CANDIDATES), len(city))
        if parsed.graph.n_nodes == 0:
            notes.append(f"no object recognised ({parsed.reason}); ranking is uninformative")
        ranking = self.retriever.rank(parsed.graph, method, top_n=top_n, text=text,
                                      read_text=parsed.text)
        features: dict[str, float] = {}
        spread = explain = masses = None
        refine_started = time.perf_counter()
        if self.position is not None and parsed.graph.object_labels() and refine:
            # the label credits the ranking's structured match computed (or computed now)
            credits = self.retriever.object_credits(ranking.context, self.retriever.params)
            refined = self.position.refine(
                parsed.graph, ranking.rows, ranking.scores, self.retriever.sim, top_k=top_k,
                match=self.retriever.params, params=self.refine_params, credits=credits)
            results = [Result(rank=i + 1, cell_id=int(city.cell_ids[p.row]), lat=p.lat,
                              lon=p.lon, score=p.score, cell_lat=float(city.lat[p.row]),
                              cell_lon=float(city.lon[p.row]), radius_m=p.radius_m,
                              prob=p.prob, matches=p.matches)
                       for i, p in enumerate(refined.places)]
            # asking back starts from each place's own mass, not the pooled share shown
            masses = [p.mass for p in refined.places]
            results += _cell_results(city, ranking, top_k, results)
            features = refined.features
            spread, explain = refined.spread, refined.explain
            if refined.left_out is not None:
                notes.append(f"one statement does not agree with the rest and was left out "
                             f"of the fit: the {refined.left_out}")
            if len(refined.places) > 1:
                several = _several_places(results)
                if several:
                    notes.append(several)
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
        questions: list[ask.Question] = []
        ask_ms = 0.0
        if results and asking:
            t0 = time.perf_counter()
            results, questions = self._ask(results, answers, max_questions, ask_questions,
                                           stated=parsed.graph.object_labels(),
                                           at=said.speaker_at(parsed.graph),
                                           spread=spread, explain=explain, masses=masses)
            ask_ms = (time.perf_counter() - t0) * 1000
            if any(v is not None for _, v in answers):
                # the answers re-ranked the places and changed their shares: a note on
                # the shares before them would name the wrong second place or figures
                notes = [n for n in notes if not n.startswith(_SEVERAL)]
                several = _several_places(results)
                if several:
                    notes.append(several)
                notes.append("re-ranked by your answers: prob is the share after them; the "
                             "calibrated confidence is for the description alone")
        results = results[:shown_k]
        timings = {"parse": parse_ms, **ranking.timings_ms, "refine": timings_refine,
                   "ask": ask_ms, "total": (time.perf_counter() - started) * 1000}
        return Answer(city.city, method, parsed.graph, results, timings, notes, features,
                      context=ranking.context, questions=questions, answers=answers)

    def _ask(self, results: list[Result], answers, max_questions: int, ask_questions: bool,
             *, stated=(), at=(), spread=None, explain=None, masses=None):
        """Results re-ranked (and the refined ones moved) by ``answers``, and the next
        questions (:mod:`gotpr.ask`); ``spread`` is the refinement's lattice, ``explain``
        its why-here at new positions (:attr:`gotpr.position.refine.Refined.explain`),
        ``masses`` the refined places' own masses (their ``prob`` may be pooled)."""
        confidence = results[0].confidence
        if not answers and (not ask_questions or (
                confidence is not None and confidence >= ASK_BELOW
                and not near_tie(masses))):
            # nothing to re-rank and nothing to ask: the city's map need not load
            return results, []
        questioner = self.questioner()
        if questioner is None:
            if answers:
                raise ask.AskError(f"city {self.retriever.city.city!r} has no map features "
                                   f"table to answer questions with; rebuild it")
            return results, []
        prior = np.array([r.prob for r in results], float)
        if masses is not None:
            prior[:len(masses)] = masses
        if not (prior > 0).any():  # cell centres without refinement carry no prob
            scores = np.array([r.score for r in results], float)
            prior = np.exp((scores - scores.max()) / _SCORE_TEMPERATURE)
        prior = prior / prior.sum()
        # a refined place (prob > 0) knows its radius; a bare cell centre does not
        n_refined = len(spread.place_logit) if spread is not None else 0
        cands = [ask.Candidate(cell_id=r.cell_id, lat=r.lat, lon=r.lon, prob=float(p),
                               radius_m=r.radius_m if r.prob > 0 else None)
                 for r, p in zip(results, prior, strict=True)]
        rnd = ask.ask_round(self.retriever.city.city, questioner, cands, answers,
                            confidence=results[0].confidence, stated=stated, at=at,
                            max_questions=max_questions if ask_questions else 0,
                            spread=spread)
        moved = any(v is not None for _, v in answers)
        if not moved:  # nothing answered: the ranking stands as it is
            return results, rnd.questions
        out, went = [], []
        for rank, i in enumerate(rnd.order, 1):
            r = results[int(i)]
            r.rank, r.prob = rank, float(rnd.prob[int(i)])
            r.confidence = None
            if rnd.moved is not None and int(i) < n_refined:
                lat, lon = float(rnd.moved.lat[int(i)]), float(rnd.moved.lon[int(i)])
                if (lat, lon) != (r.lat, r.lon):
                    r.lat, r.lon = lat, lon
                    went.append(r)
                r.radius_m = round(float(rnd.moved.radius_m[int(i)]), 1)
            out.append(r)
        if went and explain is not None:
            # a moved place's cell, score and why here are those of where it now stands
            city = self.retriever.city
            for r, (row, score, matches) in zip(
                    went, explain([r.lat for r in went], [r.lon for r in went]), strict=True):
                r.cell_id = int(city.cell_ids[row])
                r.cell_lat, r.cell_lon = float(city.lat[row]), float(city.lon[row])
                r.score, r.matches = float(score), matches
        return out, rnd.questions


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


_SEVERAL = "the description fits several places"


def _several_places(results: list[Result]) -> str | None:
    """The note that the second place holds half the first's probability or more."""
    if len(results) < 2 or results[1].prob <= 0 or results[1].prob < 0.5 * results[0].prob:
        return None
    return (f"{_SEVERAL}: the second answer, {_metres_apart(results[0], results[1]):.0f} m "
            f"away, holds {results[1].prob:.0%} of the probability against "
            f"{results[0].prob:.0%}")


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

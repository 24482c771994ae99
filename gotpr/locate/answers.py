"""What an answer to a description is: its distinct places (:class:`Result`), each a
point with a radius, a probability and why here, and the whole :class:`Answer` with its
parse, timings, notes, features and questions (:class:`gotpr.locate.locator.Locator`
computes them)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from gotpr.ask import session as ask
from gotpr.position.explain import Match
from gotpr.retrieval.context import QueryContext
from gotpr.scene.graph import SceneGraph

#: Without geometry (or without objects) an answer is a cell centre: every point of a
#: 50 m cell lies within 35 m of it.
CELL_RADIUS_M = 35.0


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
    radius_m: float = CELL_RADIUS_M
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
    #: The ranking's :class:`~gotpr.retrieval.context.QueryContext` (match scores,
    #: vector search, ...), for callers that refine the answer; not in the JSON.
    context: QueryContext | None = field(default=None, repr=False, compare=False)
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
            "features": {k: round(float(v), 6) for k, v in self.features.items()},
            "questions": [q.to_json() for q in self.questions],
            "answers": [{"id": i, "answer": {True: "yes", False: "no", None: "dontknow"}[v]}
                        for i, v in self.answers],
        }

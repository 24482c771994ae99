"""One round of asking back: re-rank the candidates by the answers given, pick the next
questions.

Stateless: the candidates come from the description alone, so the same text gives the
same question pool and ids; a client sends back the answers it has, and each call
re-scores from scratch (:func:`ask_round`).
"""

from __future__ import annotations

import difflib
import functools
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from gotpr.ask import choose, questions, relocate, said
from gotpr.ask.words import fold
from gotpr.errors import GotprError
from gotpr.spread import Spread

#: Position uncertainty (metres) of a candidate that is a bare cell centre on a 50 m grid.
CELL_SOFTNESS_M = 12.0
#: A refined candidate's softness is its 68 % radius times this, never below the floor.
RADIUS_TO_SOFTNESS = 0.7
MIN_SOFTNESS_M = 4.0

_VALUES = {"yes": True, "y": True, "true": True, "no": False, "n": False, "false": False,
           "dontknow": None, "don't know": None, "dunno": None, "unknown": None, "skip": None}
_ANSWER = re.compile(r"^\s*([^=:\s]+)\s*[=:]\s*(.+?)\s*$")


class AskError(GotprError):
    """A question id or answer that cannot be used (unknown, malformed, another city)."""


@dataclass
class Candidate:
    cell_id: int
    lat: float
    lon: float
    prob: float
    radius_m: float | None = None

    @property
    def softness(self) -> float:
        return softness(self.radius_m)


def softness(radius_m: float | None) -> float:
    """A candidate's position uncertainty (metres) for its soft answers."""
    if radius_m is None:
        return CELL_SOFTNESS_M
    return max(MIN_SOFTNESS_M, RADIUS_TO_SOFTNESS * float(radius_m))


@dataclass
class Question:
    """A yes/no question; ``splits`` the candidates that would answer yes: their rank
    among this answer's candidates (after the answers so far), cell id and position."""

    id: str
    text: str
    key: str
    splits: list[dict]
    yes_prob: float
    gain_bits: float

    def to_json(self) -> dict:
        return {"id": self.id, "text": self.text, "splits": self.splits,
                "yes_prob": round(self.yes_prob, 3), "gain_bits": round(self.gain_bits, 3)}


@dataclass
class Round:
    """Candidates' probabilities after the answers, best first, and the next questions."""

    order: np.ndarray
    prob: np.ndarray
    questions: list[Question]
    answered: list[tuple[str, bool | None]] = field(default_factory=list)
    #: Where the answers moved the candidates (:mod:`gotpr.ask.relocate`): positions and
    #: radii, one per candidate; None when nothing moved them. A candidate merged into a
    #: likelier one is left out of ``order``.
    moved: relocate.Moved | None = None


#: The candidates' shares are raised to this power (and renormalised) before the answers
#: weigh in: below 1 it flattens shares that are sharper than the evidence.
PRIOR_POWER = 1.0
#: Whether the answers re-weigh the lattice behind the refined places (and move them),
#: or only the places' own points.
RELOCATE = True
#: With :data:`RELOCATE`, whether the places the answers changed are formed again from
#: the re-weighed lattice (:func:`gotpr.ask.relocate.reform`: new peaks, points
#: re-owned; a place the answers left as it was stands) rather than the refinement's
#: places re-scored and moved (:func:`gotpr.ask.relocate.relocate`, kept as the
#: documented alternative). Re-forming every place was off (docs/results.md, ask5,
#: askpair: it lost places the answers said nothing new about); with the standing rule
#: it is at or above the re-scored places after every answer on the tune halves
#: (docs/results.md, reform2).
REFORM = True
#: Whether the calibrated confidence of the top answer replaces its share of the prior
#: (the refined shares are sharper than the evidence warrants). Off: on the tune half it
#: traded name-free successes for named ones.
TEMPER_BY_CONFIDENCE = False


#: Whether a refined candidate's chance of a yes is the share of its lattice mass (after
#: the answers) where the map says yes, rather than the soft answer at its own point.
EIG_OVER_LATTICE = True


#: The lattice points a candidate's yes share is taken over: those holding at least this
#: share of the likeliest point's probability, at most :data:`LATTICE_POINTS` of them
#: (the softmax is sharp: the rest carry next to nothing, and every point costs a look
#: at the map around it).
LATTICE_MIN_SHARE = 0.01
LATTICE_POINTS = 32


@dataclass(frozen=True)
class Sites:
    """Where the refined candidates (the first ones, one per place of the lattice) stand
    now, and which of them are still places (``alive``: not merged into a likelier one)."""

    lat: np.ndarray
    lon: np.ndarray
    alive: np.ndarray


def _lattice_p_yes(questioner: questions.Questioner, keys: Sequence[str], p_yes: np.ndarray,
                   lattice: relocate.Reweighed, sites: Sites) -> np.ndarray:
    """``p_yes`` with each refined candidate's column the yes share of the lattice points
    nearest to it, weighed by their probability after the answers."""
    from scipy.special import ndtr

    spread = lattice.spread
    soft = lattice.softness
    plane = questioner.map.to_plane
    live = np.flatnonzero(sites.alive)
    if not len(live):
        return p_yes
    logit = spread.logit - float(spread.logit.max())
    if lattice.keys:
        logit = logit + lattice.ll
    w = np.exp(logit - logit.max())
    pts = np.flatnonzero(w >= LATTICE_MIN_SHARE)
    pts = pts[np.argsort(-w[pts], kind="stable")[:LATTICE_POINTS]]
    w = w[pts]
    xy_c = plane(sites.lat[live], sites.lon[live])
    xy_p = plane(spread.lat[pts], spread.lon[pts])
    owner = live[np.argmin(((xy_p[:, None, :] - xy_c[None, :, :]) ** 2).sum(axis=2), axis=1)]
    # every pool key's margin at the points (one look around each), -inf where unseen
    key_ids = np.array([questioner.key_of[k] for k in keys], np.int64)
    p_i, k_i, x_i = questioner.margins(spread.lat[pts], spread.lon[pts],
                                       reach_m=questions.reach_for(soft), only=key_ids)
    row_of = np.full(len(questioner.keys), -1, np.int64)
    row_of[key_ids] = np.arange(len(keys))
    hit = row_of[k_i] >= 0
    margin = np.full((len(keys), len(pts)), -np.inf)
    margin[row_of[k_i[hit]], p_i[hit]] = x_i[hit]
    yes = ndtr(margin / questions.soften(soft, keys))        # (K, points)
    mass = np.bincount(owner, weights=w, minlength=len(sites.lat))
    out = p_yes.copy()
    for c in live:
        if mass[c] > 0:
            mine = owner == c
            out[:, c] = (yes[:, mine] * w[mine]).sum(axis=1) / mass[c]
    return out


def temper(prior: np.ndarray, confidence: float) -> np.ndarray:
    """``prior`` with the top candidate's share set to ``confidence`` (kept in
    [0.02, 0.98]) and the others' shares scaled to the rest, in their proportions."""
    c = float(np.clip(confidence, 0.02, 0.98))
    out = np.asarray(prior, float).copy()
    rest = out[1:].sum()
    out[0] = c
    out[1:] = (1.0 - c) * (out[1:] / rest if rest > 0 else 1.0 / (len(out) - 1))
    return out


#: A named place of a question counts as one the description names when its name and
#: one of the description's objects are this alike (:class:`difflib.SequenceMatcher`),
#: or the object's words hold the name.
SAME_NAME = 0.8
#: Whether the direction of a named landmark the description names ("St. Veit church
#: to my north": "Is the church St. Veit to your north?") counts as said: the text
#: placed its speaker by it, and where the landmark stands near a sector's edge the
#: truthful answer contradicts the description.
NAMED_DIRECTIONS = True


def repeats(key: str, stated: Sequence[str], at: Sequence[str] = (),
            common: frozenset[str] = frozenset()) -> bool:
    """Whether the question ``key`` asks about a kind of place near by (``near|pharmacy``)
    or a named place near by (``named|pharmacy|Apotheke
    Mitterau``) that one of the description's objects ``stated`` already names, or about
    the side of a street (``side|Bay Street|north``) that one of ``at``, the objects the
    description puts its speaker on or at the corner of (:func:`gotpr.ask.said.speaker_at`),
    names.

    The description placed its speaker by those: "is there a pharmacy called Apotheke
    Mitterau within about 30 m?" after "the Apotheke Mitterau pharmacy is just south of
    me" asks again what it said, and a caller whose "just south" is 35 m on the map
    answers no to what they described. A kind is named by any of its words
    (:func:`gotpr.ask.said.kind_words`: "gas station" for a petrol station). Names are
    compared loosely (case, a letter or two: "Parking del Fener" is the map's "Parquing
    del Fener"); a street's name also when one holds the other's words ("Queen's Park
    Crescent" for the map's "Queen's Park Crescent East"). A kind seen a short way off in
    a direction (``toward|car park|south``) is asked even when the text named the kind:
    it checks the direction the text gave, which tells candidates apart. The direction
    of a named landmark the text names (``dir|church:Pfarrkirche St. Veit|north`` after
    "St. Veit church to my south") is not: the text placed the speaker by it. Besides
    the loose comparison, a name counts as named when a capitalised word of an object
    is a word of it or begins one (:func:`gotpr.ask.said.shares_name`: "Badearena
    swimming place" for "Badearena Krems"), unless the word is one of ``common``, the
    city's name words that name no one place.
    """
    return _Said(stated, at, common).repeats(key)


class _Said:
    """What a description said, prepared once for :func:`repeats` over a whole pool's
    keys: its labels' folded forms and name words, and each name's answer remembered
    (a landmark's four sectors, a named place's kinds ask about one name)."""

    def __init__(self, stated: Sequence[str], at: Sequence[str],
                 common: frozenset[str]):
        self.stated, self.common = tuple(stated), common
        labels, _ = _stated(self.stated)
        self.folded = [fold(label) for label in labels]
        self.named_at = [a for a in at if any(ch.isupper() for ch in a)]  # not "a street"
        self._words: frozenset[str] | None = None
        self._names: dict[str, bool] = {}
        self._sides: dict[str, bool] = {}

    def repeats(self, key: str) -> bool:
        kind, _, rest = key.partition("|")
        if kind == "side":
            street = rest.partition("|")[0]
            if street not in self._sides:
                self._sides[street] = bool(self.named_at) and _same_name(
                    street, self.named_at, contained=True)
            return self._sides[street]
        if kind == "dir" and ":" in rest:  # a named landmark's direction
            return NAMED_DIRECTIONS and self._named(rest.rpartition("|")[0].partition(":")[2])
        if kind == "near":  # the kind, or an object of that kind ("the little stream")
            return said.names_kind(rest, self.folded, folded=True)
        if kind == "named":
            return self._named(rest.partition("|")[2])
        return False

    def _named(self, name: str) -> bool:
        if name not in self._names:
            if self._words is None:
                self._words = said.label_name_words(self.stated, self.common)
            self._names[name] = (_same_name(name, self.stated)
                                 or said.shares_name(name, self.stated, self.common,
                                                     words=self._words))
        return self._names[name]


def _common_words(questioner: questions.Questioner) -> frozenset[str]:
    """The city's name words that name no one place (:func:`gotpr.ask.said.common_name_words`),
    worked out once per questioner."""
    found = getattr(questioner, "_common_name_words", None)
    if found is None:
        found = said.common_name_words(questioner.map.name)
        questioner._common_name_words = found
    return found


def _same_name(name: str, stated: Sequence[str], *, contained: bool = False) -> bool:
    """Whether ``name`` is one of ``stated``'s labels, loosely: the label holds it (or,
    with ``contained``, it holds the label's words), or they are :data:`SAME_NAME`
    alike."""
    labels, matchers = _stated(tuple(stated))
    name = name.strip().lower()
    for label, m in zip(labels, matchers, strict=True):
        if contained and label and re.search(rf"(?<!\w){re.escape(label)}(?!\w)", name):
            return True
        if name in label:
            return True
        m.set_seq1(name)
        if (m.real_quick_ratio() >= SAME_NAME and m.quick_ratio() >= SAME_NAME
                and m.ratio() >= SAME_NAME):
            return True
    return False


@functools.lru_cache(maxsize=64)
def _stated(stated: tuple[str, ...]) -> tuple[tuple[str, ...], tuple]:
    """The objects' labels in lower case, and a matcher over each (its index is built
    once, for every name compared with it)."""
    labels = tuple(label.strip().lower() for label in stated)
    return labels, tuple(difflib.SequenceMatcher(None, "", label, autojunk=False)
                         for label in labels)


def parse_value(value: str) -> bool | None:
    v = value.strip().lower().replace("_", "").replace("-", "")
    if v not in _VALUES:
        raise AskError(f"answer {value!r} is not yes, no or dontknow")
    return _VALUES[v]


def parse_answer(text: str) -> tuple[str, bool | None]:
    """``"ID=yes"`` (or ``ID:no``, ``ID=dontknow``) as ``(id, True | False | None)``."""
    m = _ANSWER.match(text or "")
    if not m:
        raise AskError(f"malformed answer {text!r}: write ID=yes, ID=no or ID=dontknow")
    return m.group(1), parse_value(m.group(2))


def parse_answers(param: str) -> list[tuple[str, bool | None]]:
    """A comma-separated list of answers (``q3..:yes,q7..:no``); empty gives none."""
    return [parse_answer(part) for part in (param or "").split(",") if part.strip()]


def check_answers(city: str, answers: Sequence) -> list[tuple[str, bool | None]]:
    """Each answer as ``(id, value)`` with a well-formed id of ``city`` (before any work)."""
    out = []
    tag = questions.city_tag(city)
    for item in answers:
        if isinstance(item, str):
            item = parse_answer(item)
        try:
            qid, value = item
        except (TypeError, ValueError):
            raise AskError(f"malformed answer {item!r}: expected (question id, "
                           f"True | False | None)") from None
        if isinstance(value, str):
            value = parse_value(value)
        if value not in (True, False, None):
            raise AskError(f"answer to {qid!r} must be yes, no or don't know, got {value!r}")
        id_part = questions.id_city_part(str(qid))
        if id_part is None:
            raise AskError(f"malformed question id {qid!r} (ids look like q1a2b3c4d5)")
        if id_part != tag:
            raise AskError(f"question {qid!r} was asked in another city, not {city!r}")
        out.append((str(qid), value))
    return out


def ask_round(city: str, questioner: questions.Questioner, candidates: Sequence[Candidate],
              answers: Sequence[tuple[str, bool | None]] = (), *,
              confidence: float | None = None, max_questions: int = 3,
              ask_below: float | None = None, error_rate: float | None = None,
              stated: Sequence[str] = (), at: Sequence[str] = (),
              spread: Spread | None = None) -> Round:
    """Re-score ``candidates`` with ``answers`` and choose the next questions.

    Parameters
    ----------
    stated
        The description's objects ("pharmacy", "Apotheke Mitterau pharmacy"): a question
        about a kind of place or a named place it already names only repeats it
        (:func:`repeats`), so such questions are not asked.
    at
        The objects it puts its speaker on or at the corner of
        (:func:`gotpr.ask.said.speaker_at`): which side of such a street one stands on
        is not asked.
    spread
        The lattice behind the refined candidates, which come first (one per
        ``spread.place_logit``; bare cell centres may follow): the answers re-weigh its
        points and may move those candidates (:mod:`gotpr.ask.relocate`).
    confidence
        The first candidate's calibrated confidence (before any answer), if known: it
        becomes that candidate's prior share (:func:`temper`), and questions are asked
        while it (after answers: the top posterior probability) is below ``ask_below``.

    Raises
    ------
    AskError
        An answer to a question that is not one of this description's (unknown id).
    """
    ask_below = choose.ASK_BELOW if ask_below is None else ask_below
    error_rate = choose.ERROR_RATE if error_rate is None else error_rate
    answers = check_answers(city, answers)
    prior = np.array([max(float(c.prob), 1e-9) for c in candidates]) ** PRIOR_POWER
    prior = prior / prior.sum() if len(prior) else prior
    if confidence is not None and len(prior) > 1 and TEMPER_BY_CONFIDENCE:
        prior = temper(prior, float(confidence))
    pool = questioner.pool([c.lat for c in candidates], [c.lon for c in candidates],
                          [c.softness for c in candidates])
    ids = [questions.question_id(city, k) for k in pool.keys]
    row_of = {qid: i for i, qid in enumerate(ids)}
    rows, values = [], []
    for qid, value in answers:
        if qid not in row_of:
            raise AskError(f"question {qid!r} is not one of this description's questions in "
                           f"{city!r} (ask again without answers to get them)")
        rows.append(row_of[qid])
        values.append(value)
    post = (choose.posterior(prior, pool.p_yes[rows], values, error_rate)
            if rows else prior)
    answered = [v for v in values if v is not None]
    moved = None
    p_yes = pool.p_yes
    n_refined = min(len(spread.place_logit), len(candidates)) if spread is not None else 0
    lattice = None
    if n_refined:
        # the lattice re-weighed by the answers, once for the masses and the questions
        keys = [pool.keys[r] for r, v in zip(rows, values, strict=True) if v is not None]
        lattice = relocate.Reweighed.of(
            questioner, replace(spread, place_logit=np.asarray(spread.place_logit)[:n_refined]),
            keys, answered, error_rate=error_rate)
    if answered and RELOCATE and n_refined:
        idx = np.arange(n_refined)
        sub = (relocate.reform if REFORM else relocate.relocate)(
            questioner, [candidates[i].lat for i in idx], [candidates[i].lon for i in idx],
            lattice)
        share = post[idx].sum()
        post = post.copy()
        post[idx] = sub.mass * share
        post = post / post.sum()
        moved = relocate.Moved(
            lat=np.array([c.lat for c in candidates], float),
            lon=np.array([c.lon for c in candidates], float),
            mass=post, radius_m=np.array([np.nan if c.radius_m is None else c.radius_m
                                          for c in candidates], float),
            alive=np.ones(len(candidates), bool))
        moved.lat[idx], moved.lon[idx] = sub.lat, sub.lon
        moved.radius_m[idx], moved.alive[idx] = sub.radius_m, sub.alive
        # the next questions as the moved candidates would answer them (the others
        # answer as before)
        went = np.flatnonzero((moved.lat != [c.lat for c in candidates])
                              | (moved.lon != [c.lon for c in candidates]))
        if len(went):
            again = questioner.pool(moved.lat[went], moved.lon[went],
                                    [softness(moved.radius_m[i]) for i in went])
            row_again = {k: i for i, k in enumerate(again.keys)}
            p_yes = pool.p_yes.copy()
            p_yes[:, went] = 0.0
            for i, k in enumerate(pool.keys):
                if k in row_again:
                    p_yes[i, went] = again.p_yes[row_again[k]]
        post = np.where(moved.alive, post, 0.0)
    top = float(post.max()) if len(post) else 1.0
    conf = top if answered or confidence is None else float(confidence)
    # ranks as the answer shows them: re-ranked by the answers, else as given
    order = np.argsort(-post, kind="stable") if answered else np.arange(len(post))
    if moved is not None:
        order = order[moved.alive[order]]
    rank_of = np.zeros(len(post), np.int64)
    rank_of[order] = np.arange(1, len(order) + 1)
    chosen: list[Question] = []
    now_lat = moved.lat if moved is not None else [c.lat for c in candidates]
    now_lon = moved.lon if moved is not None else [c.lon for c in candidates]
    below = max(ask_below, choose.ASK_AFTER_BELOW) if answered else ask_below
    # before any answer, a near tie of the places' masses asks however sure the
    # confidence (after answers the top posterior share decides alone)
    tied = (not answered and confidence is not None
             and choose.near_tie([c.prob for c in candidates]))
    if len(post) > 1 and (conf < below or tied) and max_questions > 0:
        common = _common_words(questioner)
        told = _Said(stated, at, common)
        said_keys = {key for key in pool.keys if told.repeats(key)}
        # the kind of a named place the text names ("the Badearena swimming place":
        # no "is there a sports centre within about 30 m?")
        said_keys |= {"near|" + key.split("|")[1] for key in said_keys
                      if key.startswith("named|")}
        skip = [*rows, *(i for i, key in enumerate(pool.keys) if key in said_keys)]
        if EIG_OVER_LATTICE and n_refined and len(pool.keys):
            sites = Sites(lat=np.asarray(now_lat, float)[:n_refined],
                          lon=np.asarray(now_lon, float)[:n_refined],
                          alive=(np.ones(n_refined, bool) if moved is None
                                 else moved.alive[:n_refined]))
            p_yes = _lattice_p_yes(questioner, pool.keys, p_yes, lattice, sites)
        wording = {text: i for i, text in enumerate(dict.fromkeys(pool.texts))}
        picked, gains = choose.choose(post, p_yes, max_questions=max_questions,
                                      error_rate=error_rate, exclude=skip,
                                      alike=[wording[text] for text in pool.texts])
        for q, g in zip(picked, gains, strict=True):
            p = p_yes[q]
            chosen.append(Question(
                id=ids[q], text=pool.texts[q], key=pool.keys[q],
                splits=sorted(({"rank": int(rank_of[i]), "cell_id": int(c.cell_id),
                                "lat": round(float(now_lat[i]), 6),
                                "lon": round(float(now_lon[i]), 6)}
                               for i, (c, pc) in enumerate(zip(candidates, p, strict=True))
                               if pc > 0.5 and rank_of[i] > 0), key=lambda d: d["rank"]),
                yes_prob=float((post * choose.likelihood_yes(p, error_rate)).sum()),
                gain_bits=g))
    return Round(order=order, prob=post, questions=chosen, answered=list(answers), moved=moved)

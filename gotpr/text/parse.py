"""Parse free-form English place descriptions into text scene graphs.

A description such as "I'm outside a pharmacy; there's a car park to my
north and a church east of it." becomes a :class:`~gotpr.scene.graph.SceneGraph`
whose nodes are the objects mentioned (plus an observer node for first-person
phrasing) and whose edges are the spatial relations between them, in the
shared convention "src is <relation> of dst".

How it works
------------
spaCy supplies tokens, part-of-speech tags, sentence boundaries and noun
chunks. Object phrases come from the noun chunks. Relations do *not* come
from the dependency tree: the small English model attaches direction words
in many inconsistent ways ("north" as ``attr``, ``advmod``, ``acomp``,
``nsubj``...), so relation phrases are matched on the token sequence and
their two arguments are picked by position within the clause:

* the *ground* (the reference object) is the phrase right after the
  relation phrase ("north of **the school**"), or a possessive inside it
  ("to **my** north", "to **its** north");
* the *figure* (the object being located) is the nearest object before the
  relation phrase in the same clause ("**the parking** is north of ..."),
  else the first object after the ground ("North of the school is **a
  parking**"), else the figure of the previous relation in the clause
  ("the cafe is north of the bank and south of the school").

Objects joined by "and"/commas share a role ("A supermarket and a bank are
south of the tram stop"). "it", "its", "that", "which", "them" refer to the
most recent object mentioned before them that is not the other side of the
same relation.

Documented decisions
--------------------
* Labels: determiners, possessive pronouns, numbers, ordinals and a short
  list of purely descriptive adjectives ("big", "old", "nice") are dropped;
  compounds and other modifiers are kept ("roadside parking lot", "public
  toilets"). Proper nouns keep their surface case ("St. Mary's church",
  "Karl-Wilhelm-Straße"); every other word is lower-cased. Matching
  downstream is case-insensitive, so case is cosmetic.
* Repeated mentions of the same label (case-insensitive) are one node, so
  "the first house" and "the second house" collapse to one "house" node;
  the self-edge that would create is dropped. Only "another X" starts a new
  node with a label already seen; later mentions of X refer to the newest.
* The small model's common tagging slips are repaired where the grammar
  leaves no doubt: "the trash can lies" / "the bus stop lies" (a modal or
  bare verb before a finite verb is a noun), "a baker's lies" ("lies" is
  the verb), "the residential is" (a determiner and an adjective with no
  noun), hyphenated names split over chunks ("Karl-Wilhelm-Straße"), and
  names with "&", "of" or "'s" inside ("Marks & Spencer", "Church of
  St. Mary", "place of worship").
* Intercardinal directions ("northeast", "north-east", "north east", "NE")
  give two edges, one per axis: the map stores one dominant axis per pair of
  nodes, which may be either, and :mod:`gotpr.retrieval.match` reads the pair back as
  one diagonal direction.
* "left", "right", "behind", "in front of", "opposite", "next to", "near",
  "outside", "at", "on", "in" and similar give the undirected ``near``:
  without a known heading, left/right carry no compass direction.
* A relation without an explicit ground ("there is a cafe to the north")
  is read from the observer when the text has first-person phrasing, and
  dropped otherwise. "here" after a relation word ("north of here") is the
  observer. Second person ("you") is not the observer.
* The observer node (label :data:`gotpr.scene.graph.OBSERVER_LABEL`) exists when
  the text contains I, me, my, mine, myself, we, us, our, ours or
  ourselves, or "here" as a ground.
* Bad input: :func:`parse_description` raises :class:`TextInputError` for a
  non-string, an empty/whitespace text, or one longer than
  :data:`gotpr.settings.MAX_TEXT_CHARS`. :func:`parse_many` never raises for
  these: it returns an empty graph whose ``reason`` names the problem, so
  one bad row does not stop a batch. HTML/XML markup is stripped before
  parsing. Text with no recognisable object or that does not look like
  English gives an empty graph with a reason (an observer alone is not a
  graph worth matching, so it is dropped too).
"""

from __future__ import annotations

import html
import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

from gotpr import settings
from gotpr.errors import TextInputError
from gotpr.scene.geometry import NEAR
from gotpr.scene.graph import OBSERVER_LABEL, SceneGraph, graphs_to_tables

__all__ = ["ParseResult", "graphs_to_tables", "load_nlp", "parse_description", "parse_many"]

# ---------------------------------------------------------------------------
# Word lists. These describe English spatial language, not OSM vocabulary,
# so they generalise to text written by people.
# ---------------------------------------------------------------------------

#: Direction words and the relation they give; intercardinals take the
#: first axis (see module docstring).
_DIRECTION_WORDS: dict[str, str] = {}
for _axis in ("north", "south", "east", "west"):
    for _form in ("", "ern", "ward", "wards", "erly"):
        _DIRECTION_WORDS[_axis + _form] = _axis
for _ns in ("north", "south"):
    for _ew in ("east", "west"):
        for _form in ("", "ern", "ward", "wards", "erly"):
            _DIRECTION_WORDS[_ns + _ew + _form] = _ns + _ew
del _axis, _form, _ns, _ew

#: Intercardinal relations are kept as both of their axes ("northeast" gives a north
#: and an east edge), so that the map side, which stores one dominant axis per pair,
#: matches either; the matcher reads the pair back as one diagonal.
_DIAGONAL_AXES = {ns + ew: (ns, ew) for ns in ("north", "south") for ew in ("east", "west")}

#: Upper-case compass abbreviations, accepted only before "of"/"from".
_DIRECTION_ABBREV = {"N": "north", "S": "south", "E": "east", "W": "west",
                     "NE": "northeast", "NW": "northwest", "SE": "southeast",
                     "SW": "southwest"}

#: Nouns that may follow a direction word inside the relation phrase
#: ("on the north side of", "at the northern end of").
_SIDE_WORDS = {"side", "end", "part", "edge", "half", "corner", "direction", "bit"}

#: Prepositions that may open a direction phrase ("to the north of").
_DIRECTION_PREPS = {"to", "towards", "toward", "on", "in", "at", "just", "further", "farther"}

_OBSERVER_POSS = {"my", "our"}
_REF_POSS = {"its", "their"}

#: Undirected proximity phrases. ``POSS`` stands for a possessive
#: determiner that is itself the ground ("to my left"). Phrases marked
#: bare take no ground after them ("across the street", "nearby").
_NEAR_PHRASES: tuple[tuple[str, ...], ...] = tuple(
    tuple(p.split())
    for p in (
        "next to", "right next to", "close to", "near to", "adjacent to", "next door to",
        "in front of", "across from", "across the street from", "across the road from",
        "on the other side of", "on the opposite side of", "opposite to", "opposite of",
        "opposite", "beside", "by", "near", "outside of", "outside", "behind", "at",
        "at the corner of", "on the corner of", "around the corner from",
        "round the corner from", "alongside", "along", "between", "in between", "among",
        "amongst", "surrounded by", "facing", "in", "inside of", "inside", "within", "on",
        "around", "beyond", "past", "not far from", "a short walk from", "adjoining",
        "bordering", "to the left of", "to the right of", "on the left of",
        "on the right of", "on the left side of", "on the right side of", "left of",
        "right of", "to POSS left", "to POSS right", "on POSS left", "on POSS right",
        "on POSS left side", "on POSS right side", "in front of POSS",
        # bare phrases
        "on the left", "on the right", "to the left", "to the right", "nearby",
        "near by", "close by", "next door", "across the street", "across the road",
        "around the corner",
    )
)
_BARE_NEAR = {
    ("on", "the", "left"), ("on", "the", "right"), ("to", "the", "left"),
    ("to", "the", "right"), ("nearby",), ("near", "by"), ("close", "by"),
    ("next", "door"), ("across", "the", "street"), ("across", "the", "road"),
    ("around", "the", "corner"),
}
# Indexed by first word (never POSS), longest first, so "at the corner of"
# wins over "at".
_NEAR_BY_FIRST: dict[str, list[tuple[str, ...]]] = {}
for _phrase in sorted(_NEAR_PHRASES, key=len, reverse=True):
    _NEAR_BY_FIRST.setdefault(_phrase[0], []).append(_phrase)
del _phrase

#: Verbs after which "at" is about looking, not location ("looking at").
_LOOK_VERBS = {"look", "looking", "looked", "stare", "staring", "glance", "glancing", "point",
               "pointing", "see", "seeing"}

_FIRST_PERSON = {"i", "me", "my", "mine", "myself", "we", "us", "our", "ours", "ourselves"}
_OBSERVER_PRONOUNS = {"i", "me", "myself", "we", "us", "ourselves"}
#: Object pronouns that mean the speaker whatever the tagger says: in fragments
#: ("Music shop just southeast of me, ...") the small model tags "me" as a noun.
_OBJECT_ME = {"me", "myself"}
#: Nouns that, owned by the observer, mean the observer ("north of my position").
_OBSERVER_NOUNS = {"position", "location", "spot", "place", "standpoint", "side"}
_REF_WORDS = {"it", "its", "itself", "that", "this", "which", "them", "they", "these", "those"}

#: Chunk heads that are never map objects.
_GENERIC_NOUNS = {
    "side", "left", "right", "front", "back", "middle", "way", "distance", "direction",
    "bit", "lot", "lots", "couple", "number", "kind", "sort", "type", "thing", "things",
    "something", "anything", "everything", "nothing", "someone", "anyone", "one", "ones",
    "place", "spot", "location", "position", "area", "view", "end", "top", "bottom",
    "corner", "moment", "time", "minute", "minutes", "second", "seconds", "hour", "hours",
    "day", "night", "morning", "evening", "afternoon", "today", "metre", "metres", "meter",
    "meters", "m", "km", "yard", "yards", "feet", "foot", "block",
    "blocks", "walk", "opinion", "experience", "north", "south", "east", "west", "here",
    "there", "people", "person", "guy", "man", "woman", "friend", "robot", "help",
    "please", "thanks", "address", "name", "description", "scene", "picture", "photo",
    "neighbourhood", "neighborhood", "surroundings", "vicinity", "sight",
}

#: Adjectives that describe rather than identify; a map label never has them.
_DESCRIPTIVE_ADJ = {
    "big", "bigger", "biggest", "small", "smaller", "smallest", "large", "larger", "little",
    "huge", "tiny", "old", "older", "new", "newer", "nice", "beautiful", "pretty", "lovely",
    "tall", "short", "busy", "quiet", "local", "nearby", "famous", "great", "cute", "ugly",
    "modern", "same", "other", "another", "next", "last", "few", "several", "many", "some",
    "favourite", "favorite", "usual", "only", "certain", "various", "such",
    "different", "whole", "entire", "closest", "nearest", "near", "far", "obvious",
}

_ORDINALS = {
    "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth",
    "tenth", "eleventh", "twelfth",
}
_ORDINAL_RE = re.compile(r"^\d+(st|nd|rd|th)$", re.IGNORECASE)

#: Tokens joining members of a list ("a school, a park and a cafe").
_CONNECTORS = {"and", ",", "or", "&", "plus", "as", "well", "also", "both", "either"}
#: Before a relation, "with" joins too: "a garage with a petrol pump northeast of me"
#: puts both there.
_BACKWARD_JOINERS = _CONNECTORS | {"with"}
#: Quantity words between list members ("a dentist and a couple of embassies").
_LIST_FILLERS = {"a", "an", "the", "couple", "of", "few", "some", "two", "three", "several",
                 "pair", "lots", "lot", "its", "their", "then"}

#: Common function words of languages the English model would mangle; used
#: only to flag text that is not English.
_FOREIGN_FUNCTION_WORDS = {
    "der", "die", "das", "und", "ist", "nicht", "ein", "eine", "neben", "nördlich",
    "südlich", "östlich", "westlich", "le", "la", "les", "et", "est", "une", "du", "des",
    "à", "el", "los", "las", "y", "es", "una", "del", "il", "di", "che", "è", "och", "är",
    "het", "een", "niet", "van", "naar", "bij", "je", "suis", "ich", "bin", "estoy",
    "sono", "nel", "della",
}

_TAG_RE = re.compile(r"<[^>]*>")
_SCRIPT_RE = re.compile(r"<(script|style)\b[^>]*>.*?</\1\s*>", re.IGNORECASE | re.DOTALL)
_SPACE_RE = re.compile(r"\s+")


# ---------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------


@dataclass
class ParseResult:
    """A parsed description.

    Attributes
    ----------
    graph
        The text scene graph; empty (no nodes) when nothing usable was found.
    reason
        Why the graph is empty ("no recognisable object", "empty
        description", ...), or None when it holds at least one object.
    """

    graph: SceneGraph
    reason: str | None = None


@lru_cache(maxsize=1)
def load_nlp():
    """Load the spaCy pipeline once per process.

    The named-entity recogniser and the lemmatiser are excluded (not even
    loaded): the parser relies on tags, the dependency parse (sentences, noun
    chunks) and token text only; dropping them saves about a third of the
    pipeline time, and not loading them a few hundred ms of a one-off command.

    Returns
    -------
    spacy.language.Language
    """
    spacy = _import_spacy()
    return spacy.load(settings.SPACY_MODEL, exclude=["ner", "lemmatizer"])


def _import_spacy():
    """spaCy, imported (here, so that importing this module stays cheap) without torch.

    thinc, spaCy's network library, imports torch when it is installed, only to offer
    PyTorch interop that the small English pipeline never uses: 1.2 to 1.6 s of a
    one-off ``gotpr locate`` that otherwise needs no torch. A None entry in
    ``sys.modules`` makes that import fail at once (thinc then records that it has no
    torch); the entry is removed right after, so torch imports normally for whoever
    needs it later. When torch is loaded already, nothing is saved and nothing is done.
    """
    import sys

    if "torch" in sys.modules or "spacy" in sys.modules:
        import spacy

        return spacy
    sys.modules["torch"] = None
    try:
        import spacy
    finally:
        if "torch" in sys.modules and sys.modules["torch"] is None:
            del sys.modules["torch"]
    return spacy


def parse_description(text: str, nlp=None) -> ParseResult:
    """Parse one description into a text scene graph.

    Parameters
    ----------
    text
        Free-form English text, at most :data:`gotpr.settings.MAX_TEXT_CHARS`
        characters. HTML/XML tags are stripped first.
    nlp
        A loaded spaCy pipeline; defaults to :func:`load_nlp`.

    Returns
    -------
    ParseResult

    Raises
    ------
    TextInputError
        If ``text`` is not a string, is empty or whitespace only, or is
        longer than ``MAX_TEXT_CHARS``.
    """
    _check_text(text)
    cleaned = _clean_text(text)
    if not cleaned:
        return _empty("no text left after removing markup")
    nlp = nlp or load_nlp()
    return _result_from_doc(nlp(cleaned))


def parse_many(texts: Iterable[str], nlp=None, batch_size: int = 64) -> list[ParseResult]:
    """Parse many descriptions with spaCy's batched ``nlp.pipe``.

    Unlike :func:`parse_description` this never raises for a bad text: an
    empty, oversized or non-string entry gives an empty graph whose
    ``reason`` says why, so one bad row does not abort a batch job.

    Parameters
    ----------
    texts
        The descriptions, in order.
    nlp
        A loaded spaCy pipeline; defaults to :func:`load_nlp`.
    batch_size
        Texts per ``nlp.pipe`` batch.

    Returns
    -------
    list of ParseResult
        One per input text, in input order.
    """
    texts = list(texts)
    results: list[ParseResult | None] = [None] * len(texts)
    todo_idx: list[int] = []
    todo_text: list[str] = []
    for i, text in enumerate(texts):
        try:
            _check_text(text)
        except TextInputError as exc:
            results[i] = _empty(str(exc))
            continue
        cleaned = _clean_text(text)
        if not cleaned:
            results[i] = _empty("no text left after removing markup")
            continue
        todo_idx.append(i)
        todo_text.append(cleaned)
    if todo_text:
        nlp = nlp or load_nlp()
        for i, doc in zip(todo_idx, nlp.pipe(todo_text, batch_size=batch_size), strict=True):
            results[i] = _result_from_doc(doc)
    return results  # type: ignore[return-value]


def _clean_text(text: str) -> str:
    """Strip markup and entities and collapse whitespace.

    ``<script>``/``<style>`` blocks are removed with their content; other
    tags are replaced by a space so that "<p>a</p><p>b</p>" keeps its
    words apart.
    """
    text = _SCRIPT_RE.sub(" ", text)
    text = _TAG_RE.sub(" ", text)
    text = html.unescape(text)
    # Control characters confuse the tokenizer and never carry meaning here.
    text = "".join(ch if unicodedata.category(ch)[0] != "C" else " " for ch in text)
    return _SPACE_RE.sub(" ", text).strip()


# ---------------------------------------------------------------------------
# Input checks
# ---------------------------------------------------------------------------


def _check_text(text) -> None:
    if not isinstance(text, str):
        raise TextInputError(f"description must be a string, got {type(text).__name__}")
    if not text.strip():
        raise TextInputError("empty description")
    if len(text) > settings.MAX_TEXT_CHARS:
        raise TextInputError(
            f"description is {len(text)} characters, over the limit of "
            f"{settings.MAX_TEXT_CHARS} (settings.MAX_TEXT_CHARS)"
        )


def _empty(reason: str) -> ParseResult:
    return ParseResult(graph=SceneGraph(labels=[]), reason=reason)


def _looks_foreign(doc) -> bool:
    """Heuristic: is this text in another language than English?"""
    letters = [ch for ch in doc.text if ch.isalpha()]
    if letters:
        non_latin = sum(1 for ch in letters if not _is_latin(ch))
        if non_latin / len(letters) > 0.5:
            return True
    words = [t.lower_ for t in doc if t.is_alpha]
    if len(words) < 4:
        return False
    english = sum(1 for t in doc if t.is_alpha and t.is_stop)
    foreign = sum(1 for w in words if w in _FOREIGN_FUNCTION_WORDS)
    # A name list ("Westpac, Tim Hortons, Karl-Wilhelm-Straße") has few
    # English stop words too, so foreign function words must outnumber them.
    return foreign >= 2 and foreign > english


@lru_cache(maxsize=4096)
def _is_latin(ch: str) -> bool:
    try:
        return "LATIN" in unicodedata.name(ch)
    except ValueError:
        return False


# ---------------------------------------------------------------------------
# Core: doc -> graph
# ---------------------------------------------------------------------------


@dataclass
class _Unit:
    """An argument candidate: an object phrase, the observer or a pronoun."""

    kind: str  # "obj" | "obs" | "ref"
    start: int
    end: int  # exclusive token index
    root: int
    label: str = ""
    fresh: bool = False  # "another bank": a new object with a known label
    node: int | None = None


@dataclass
class _Rel:
    """A relation phrase found in the token sequence."""

    relation: str
    start: int
    end: int  # exclusive
    ground: str  # "next" (ground follows), "obs", "ref", "none"
    ground_token: int = -1  # the possessive token when ground == "ref"


@dataclass
class _Builder:
    """Accumulates nodes and edges for one text."""

    labels: list[str] = field(default_factory=list)
    index: dict[str, int] = field(default_factory=dict)
    edges: list[tuple[int, int, str]] = field(default_factory=list)
    seen: set = field(default_factory=set)
    observer: int | None = None
    dist: dict[int, float] = field(default_factory=dict)

    def node(self, label: str, fresh: bool = False) -> int:
        """Node of a label; ``fresh`` makes a new one even if the label exists.

        Later mentions of the label refer to the newest node with it.
        """
        key = label.casefold()
        if fresh or key not in self.index:
            self.index[key] = len(self.labels)
            self.labels.append(label)
        return self.index[key]

    def obs(self) -> int:
        if self.observer is None:
            self.observer = len(self.labels)
            self.labels.append(OBSERVER_LABEL)
        return self.observer

    def edge(self, src: int, dst: int, rel: str) -> None:
        if src == dst:
            return
        if rel in _DIAGONAL_AXES:
            for axis in _DIAGONAL_AXES[rel]:
                self.edge(src, dst, axis)
            return
        key = (min(src, dst), max(src, dst), rel) if rel == NEAR else (src, dst, rel)
        if key not in self.seen:
            self.seen.add(key)
            self.edges.append((src, dst, rel))


def _result_from_doc(doc) -> ParseResult:
    if _looks_foreign(doc):
        return _empty("text does not look like English")
    low = [t.lower_ for t in doc]
    rels = _find_relations(doc, low)
    consumed = [False] * len(doc)
    for rel in rels:
        for i in range(rel.start, rel.end):
            consumed[i] = True
    spans = _distance_spans(doc, low)
    for start, end, _ in spans:
        for i in range(start, end):
            consumed[i] = True
    units = _find_units(doc, low, consumed)

    b = _Builder()
    # Nodes in order of first mention; the observer where first-person
    # phrasing first appears.
    obs_pos = next((t.i for t in doc if t.lower_ in _FIRST_PERSON and t.pos_ == "PRON"), None)
    for u in units:
        if obs_pos is not None and obs_pos < u.start:
            b.obs()
        if u.kind == "obj":
            u.node = b.node(u.label, fresh=u.fresh)
        elif u.kind == "obs":
            u.node = b.obs()
    if obs_pos is not None:
        b.obs()

    _link(doc, low, rels, units, b, [sp for sp in spans if sp[2] is not None])

    if not [lab for i, lab in enumerate(b.labels) if i != b.observer]:
        return _empty("no recognisable object")
    graph = SceneGraph(labels=b.labels, edges=b.edges, observer=b.observer,
                       distances=dict(b.dist))
    return ParseResult(graph=graph, reason=None)


# ---------------------------------------------------------------------------
# Relation phrases
# ---------------------------------------------------------------------------


def _find_relations(doc, low: list[str]) -> list[_Rel]:
    """Scan left to right for direction and proximity phrases."""
    rels: list[_Rel] = []
    i = 0
    n = len(doc)
    while i < n:
        cand = [r for r in (_match_direction(doc, low, i), _match_near(doc, low, i)) if r]
        if cand:
            best = max(cand, key=lambda r: r.end)
            rels.append(best)
            i = best.end
        else:
            i += 1
    return rels


def _match_direction(doc, low: list[str], i: int) -> _Rel | None:
    n = len(doc)
    j = i
    prep = False
    ground, ground_tok = "none", -1
    while j < n and low[j] in _DIRECTION_PREPS and j - i < 2:
        prep = True
        j += 1
    if j < n and low[j] == "the":
        j += 1
    elif j < n and low[j] in _OBSERVER_POSS:
        ground, j = "obs", j + 1
    elif j < n and low[j] in _REF_POSS:
        ground, ground_tok, j = "ref", j, j + 1
    if j >= n:
        return None
    word = doc[j]
    rel = _DIRECTION_WORDS.get(low[j])
    abbrev = False
    if rel is None and word.text in _DIRECTION_ABBREV:
        rel, abbrev = _DIRECTION_ABBREV[word.text], True
    if rel is None:
        return None
    # A capitalised direction word followed by another capitalised word is
    # part of a name ("North Sydney", "East Street"), not a relation.
    if (
        word.text[:1].isupper()
        and j + 1 < n
        and doc[j + 1].text[:1].isupper()
        and doc[j + 1].is_alpha
        and low[j + 1] not in ("of", "from")
    ):
        return None
    if j > 0 and doc[j - 1].tag_ == "POS" and ground == "none":
        # "the school's north": the possessor before "'s" is the ground.
        ground, ground_tok = "possnoun", j - 2
    k = j + 1
    # "north-east", "north east": one diagonal.
    if k + 1 < n and low[k] == "-" and low[k + 1] in _DIRECTION_WORDS:
        rel = _diagonal(rel, _DIRECTION_WORDS[low[k + 1]])
        k += 2
    elif k < n and low[k] in _DIRECTION_WORDS and _DIRECTION_WORDS[low[k]] != rel:
        rel = _diagonal(rel, _DIRECTION_WORDS[low[k]])
        k += 1
    if k < n and low[k] in _SIDE_WORDS:
        k += 1
    if k < n and low[k] in ("of", "from"):
        if ground in ("none", "possnoun"):
            # An explicit "of" wins: in "a baker's west of me" the "'s" is
            # part of the name, not a possessive of the direction.
            ground, ground_tok = "next", -1
        k += 1
    elif abbrev:
        return None
    elif k < n and doc[k].pos_ in ("NOUN", "PROPN") and low[k] not in _GENERIC_NOUNS:
        if ground == "none" and not prep:
            # "the north entrance", "an east-facing shop": a modifier.
            return None
    if not prep and ground == "none" and j > i:
        return None  # "the north" alone
    start = i if (prep or j > i) else j
    return _Rel(relation=rel, start=start, end=k, ground=ground, ground_token=ground_tok)


def _diagonal(first: str, second: str) -> str:
    """"north" + "east" -> "northeast"; a second word on the same axis is ignored."""
    ns = {"north", "south"}
    if first in ns and second not in ns and second in ("east", "west"):
        return first + second
    if second in ns and first in ("east", "west"):
        return second + first
    return first


#: Capitalised prepositions that open German street and place names ("Am Steinacker",
#: "An den Rotmainauen", "In der Egerta", "Zur Post"): part of the name, not a relation.
_NAME_PREPS = {"Am", "Im", "An", "In", "Auf", "Zum", "Zur", "Unter", "Hinter", "Vor", "Beim",
               "Bei", "Ober", "Obere", "Untere", "Auf'm"}
#: Also English words: they open a name only before a German article ("In der Egerta").
_ENGLISH_TOO = {"In", "An", "Bei", "Vor", "Ober"}
_NAME_ARTICLES = {"der", "den", "dem", "die", "das", "alten", "alte", "oberen", "unteren",
                  "langen", "hohen", "neuen", "grossen", "großen", "kleinen"}


def _name_prefix_end(doc, i: int) -> int:
    """End of a name-opening preposition at ``i`` ("An den" in "An den Rotmainauen"),
    or ``i`` when there is none."""
    if doc[i].text not in _NAME_PREPS:
        return i
    j = i + 1
    while j < len(doc) and doc[j].lower_ in _NAME_ARTICLES and j - i <= 2:
        j += 1
    if j == i + 1 and doc[i].text in _ENGLISH_TOO:
        return i  # "In Vaduz", "An old church": English, unless an article follows
    if j < len(doc) and doc[j].text[:1].isupper() and doc[j].is_alpha and doc[j].text != "I":
        return j
    return i


def _match_near(doc, low: list[str], i: int) -> _Rel | None:
    n = len(doc)
    if _name_prefix_end(doc, i) > i:
        return None
    for phrase in _NEAR_BY_FIRST.get(low[i], ()):
        m = len(phrase)
        if i + m > n:
            continue
        ground, ground_tok = "next", -1
        ok = True
        for off, word in enumerate(phrase):
            tok = low[i + off]
            if word == "POSS":
                if tok in _OBSERVER_POSS:
                    ground = "obs"
                elif tok in _REF_POSS:
                    ground, ground_tok = "ref", i + off
                else:
                    ok = False
                    break
            elif tok != word:
                ok = False
                break
        if not ok:
            continue
        if phrase in _BARE_NEAR:
            ground = "none"
        first = doc[i]
        if phrase == ("by",) and i > 0 and doc[i - 1].tag_ == "VBN":
            continue  # passive agent: "run by the council"
        if phrase == ("at",) and i > 0 and low[i - 1] in _LOOK_VERBS:
            continue
        if m == 1 and first.pos_ not in ("ADP", "ADV", "SCONJ", "ADJ", "VERB"):
            continue  # e.g. "in" inside a name tagged PROPN
        return _Rel(relation=NEAR, start=i, end=i + m, ground=ground, ground_token=ground_tok)
    return None


_UNITS = {"m", "m.", "metres", "meters", "metre", "meter", "km", "kilometres", "kilometers",
          "yards", "yard", "ft", "feet", "foot", "steps", "paces", "blocks", "block",
          "minutes", "minute", "min", "mins", "doors"}
_HEDGES = {"about", "around", "roughly", "approximately", "approx", "approx.", "maybe",
           "perhaps", "like", "some", "only", "just", "nearly", "almost", "over", "under",
           "less", "more", "than", "within", "barely", "or", "so", "a", "few", "couple",
           "of", "good", "the", "another", "further", "farther", "other"}
_DEGREE = ("a little bit", "a little", "a bit", "a tad", "a touch", "bit", "slightly",
           "each way", "either way", "or so", "that way", "over that way",
           "further along", "further up", "further down", "further on", "up ahead")
_DEGREE_SEQ = sorted((tuple(p.split()) for p in _DEGREE), key=len, reverse=True)


_UNIT_M = {"m": 1.0, "m.": 1.0, "metres": 1.0, "meters": 1.0, "metre": 1.0, "meter": 1.0,
           "km": 1000.0, "kilometres": 1000.0, "kilometers": 1000.0, "yards": 0.9,
           "yard": 0.9, "ft": 0.3, "feet": 0.3, "foot": 0.3, "steps": 0.75, "paces": 0.75,
           "blocks": 100.0, "block": 100.0, "minutes": 80.0, "minute": 80.0, "min": 80.0,
           "mins": 80.0, "doors": 8.0}
_NUMBER_WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7,
                 "eight": 8, "nine": 9, "ten": 10, "fifteen": 15, "twenty": 20, "thirty": 30,
                 "forty": 40, "fifty": 50, "sixty": 60, "hundred": 100, "few": 4,
                 "couple": 3}


def _number(tokens: list[str]) -> float | None:
    for w in reversed(tokens):
        w = w.rstrip(".")
        try:
            return float(w)
        except ValueError:
            if w in _NUMBER_WORDS:
                return float(_NUMBER_WORDS[w])
    return None


def _hedged_start(doc, low: list[str], i: int, numbers: bool = False) -> int:
    """First token of the hedges ("about", "maybe a few") and, with ``numbers``, the
    numbers right before token ``i``."""
    j = i - 1
    while j >= 0 and (low[j] in _HEDGES or numbers and (doc[j].like_num or low[j] == "-")):
        j -= 1
    return j + 1


def _distance_spans(doc, low: list[str]) -> list[tuple[int, int, float | None]]:
    """Distances and degrees ("about 30 m", "a few metres", "a bit") as token spans
    ``(start, end, metres)``; ``metres`` is None for a degree word. They are never
    part of an object's label and no object of their own; a distance next to a
    relation to the speaker says how far the object is."""
    out: list[tuple[int, int, float | None]] = []
    n = len(doc)
    for i in range(n):
        m = re.fullmatch(r"(\d+(?:\.\d+)?)(m|km|ft|yds?)\.?", low[i])
        if low[i] in _UNITS and i > 0 and (doc[i - 1].like_num or low[i - 1] in
                                           ("few", "couple", "of", "several")):
            if low[i] == "steps" and not doc[i - 1].like_num and low[i - 1] != "few":
                continue  # "a couple of steps" may be stairs
            start = _hedged_start(doc, low, i, numbers=True)
            value = _number(low[start:i])
            out.append((start, i + 1, value * _UNIT_M[low[i]] if value is not None else None))
        elif m:  # "25m", "40yds": one token
            unit = {"m": 1.0, "km": 1000.0, "ft": 0.3}.get(m.group(2), 0.9)
            out.append((_hedged_start(doc, low, i), i + 1, float(m.group(1)) * unit))
    taken = {k for a, b, _ in out for k in range(a, b)}
    for i in range(n):
        if i in taken:
            continue
        for seq in _DEGREE_SEQ:
            if tuple(low[i:i + len(seq)]) == seq:
                out.append((i, i + len(seq), None))
                break
    return sorted(out)


# ---------------------------------------------------------------------------
# Argument units
# ---------------------------------------------------------------------------


def _find_units(doc, low: list[str], consumed: list[bool]) -> list[_Unit]:
    """Object phrases, observer phrases and pronouns, in text order."""
    runs: list[list[int]] = []
    in_chunk = [False] * len(doc)
    for chunk in doc.noun_chunks:
        idx = [t.i for t in chunk if not consumed[t.i]]
        for t in chunk:
            in_chunk[t.i] = True
        if not idx:
            continue
        # Keep one contiguous run: the one holding the head if it survived.
        parts = _runs(idx)
        run = next((r for r in parts if chunk.root.i in r), parts[0])
        if consumed[chunk.root.i] and len(run) > 1 and doc[run[-1]].tag_ == "POS":
            run = run[:-1]  # "the school's north": the possessor is the unit
        runs.append(run)
    # Nouns the chunker missed (tagger slips, fragments).
    loose = [
        t.i
        for t in doc
        if not in_chunk[t.i] and not consumed[t.i] and _nominal(doc, t, consumed)
    ]
    runs.extend(_runs(loose))
    for k, run in enumerate(runs):
        runs[k] = _trim_run(doc, run, consumed)
    runs = [r for r in runs if r]
    runs = _merge_names(doc, _merge_overlaps([_glue(doc, r, consumed) for r in runs]), consumed)
    runs = [r for r in (_trim_run(doc, r, consumed) for r in runs) if r]

    units: list[_Unit] = []
    covered = [False] * len(doc)
    for run in runs:
        unit = _unit_from_span(doc, run)
        if unit is not None:
            units.append(unit)
            for i in run:
                covered[i] = True
    # Pronouns that are not inside a chunk that became a unit.
    for t in doc:
        if covered[t.i] or consumed[t.i]:
            continue
        if low[t.i] in _OBSERVER_PRONOUNS and (t.pos_ == "PRON" or low[t.i] in _OBJECT_ME):
            units.append(_Unit("obs", t.i, t.i + 1, t.i))
        elif low[t.i] in _REF_WORDS and (t.pos_ == "PRON" or t.tag_ == "WDT"):
            units.append(_Unit("ref", t.i, t.i + 1, t.i))
    units.sort(key=lambda u: u.start)
    return units


def _nominal(doc, t, consumed: list[bool] | None = None) -> bool:
    """Whether a token outside every noun chunk still names an object."""
    if t.pos_ in ("NOUN", "PROPN"):
        return True
    nxt = doc[t.i + 1] if t.i + 1 < len(doc) else None
    # Fragments: "Playground about 30 m to the northwest", ", parking about 30 m north":
    # a clause-opening word followed by a distance or a relation is the object.
    if t.pos_ in ("VERB", "ADJ") and consumed is not None and (
            t.i == 0 or doc[t.i - 1].text in (",", ".", ";", ":", "and")) and (
            nxt is not None and consumed[nxt.i]) and t.lower_ not in _CLAUSE_VERBS:
        return True
    # Map labels that are adjectives or participles in English: "the
    # residential is south of ...", "the convenience", "the parking".
    if t.pos_ in ("ADJ", "VERB") and t.i > 0 and doc[t.i - 1].lower_ in ("the", "a", "an"):
        return nxt is None or nxt.pos_ not in ("NOUN", "PROPN", "ADJ", "NUM")
    # Heads of street-furniture compounds that the small model reads as verbs in
    # lower-case text: "the tram stop is north of", "the car park is east of me".
    if t.lower_ in _COMPOUND_HEADS and t.i > 0 and doc[t.i - 1].pos_ == "NOUN":
        return True
    # A noun mis-tagged as a verb still fills a noun's slot: "a bike rack".
    if t.pos_ == "VERB" and t.dep_ in _NOMINAL_DEPS and t.i > 0 and doc[t.i - 1].pos_ == "NOUN":
        return True
    # "the trash can lies", "the bus stop lies": a modal or a plain verb is
    # never followed by a finite verb, so this word ends a compound noun.
    if t.tag_ in ("MD", "VB", "VBP") and t.i > 0 and doc[t.i - 1].pos_ == "NOUN":
        if nxt is not None and nxt.tag_ in ("VBZ", "VBD"):
            return True
        # "I can see the bus stop to the east" read as "see [the bus] [stop]":
        # a singular noun with a bare verb under "see"/"have" is a compound.
        return t.tag_ == "VB" and t.dep_ == "ccomp" and doc[t.i - 1].tag_ == "NN"
    return False


_COMPOUND_HEADS = {"stop", "park", "crossing", "stand", "rack", "station", "lot"}
#: Verbs that open a clause about the speaker, never an object: "standing next to".
_CLAUSE_VERBS = {"standing", "sitting", "waiting", "walking", "stand", "sit", "wait", "look",
                 "looking", "head", "heading", "turn", "go", "come", "meet", "find", "see",
                 "just", "right", "straight", "located", "situated", "parked"}
_NOMINAL_DEPS = {"nsubj", "nsubjpass", "dobj", "pobj", "attr", "conj", "appos"}
#: Verbs the small model reads as plural nouns ("a baker's lies west of",
#: "the place of worship lies east of").
_POSTURE_VERBS = {"lies", "stands", "sits", "runs", "goes", "leads", "branches", "starts",
                  "ends", "turns", "bends", "continues", "crosses", "passes", "heads",
                  "comes", "meets", "joins", "curves", "winds", "opens", "rises", "climbs",
                  "run", "go", "lead", "start", "begin", "begins", "stand", "lie", "end"}
_SENTENCE_PUNCT = {".", "!", "?", ";", ":"}


def _trim_run(doc, run: list[int], consumed: list[bool]) -> list[int]:
    """Cut a candidate run at sentence punctuation and a trailing "lies"."""
    for pos, i in enumerate(run):
        # A chunk never crosses a sentence; when one does, the sentence
        # splitter missed a boundary ("... of the bin. 7-Eleven is ...").
        if doc[i].text in _SENTENCE_PUNCT and pos > 0:
            run = run[:pos]
            break
    if run and doc[run[0]].text in _SENTENCE_PUNCT:
        run = run[1:]
    if len(run) > 1 and doc[run[-1]].lower_ in _POSTURE_VERBS:
        nxt = run[-1] + 1
        if nxt >= len(doc) or consumed[nxt] or doc[nxt].pos_ in ("ADV", "ADP"):
            run = run[:-1]
    return run


def _glue(doc, run: list[int], consumed: list[bool]) -> list[int]:
    """Extend a run over hyphens written without spaces and a closing "'s".

    The chunker sometimes splits "Karl-Wilhelm-Straße" into three chunks,
    and leaves out the "'s" of a standalone "McDonald's" or "baker's".
    """
    start, end = run[0], run[-1] + 1
    n = len(doc)
    for back in (1, 2, 3):
        if start - back >= 0 and not consumed[start - back] and \
                start <= _name_prefix_end(doc, start - back) < end:
            start -= back  # "Am Steinacker", "An den Rotmainauen"
            break
    while start >= 2 and doc[start - 1].text == "-" and not doc[start - 1].whitespace_ and (
        not doc[start - 2].whitespace_
        and not consumed[start - 2]
        and doc[start - 2].text[:1].isalnum()
    ):
        start -= 2
    while end + 1 < n and doc[end].text == "-" and not doc[end - 1].whitespace_ and (
        not doc[end].whitespace_ and not consumed[end + 1] and doc[end + 1].text[:1].isalnum()
    ):
        end += 2
    if (
        end + 1 < n
        and doc[end - 1].lower_ in ("place", "somewhere", "spot")
        and doc[end].lower_ == "to"
        and doc[end + 1].tag_ == "VB"
    ):
        end += 2  # "a place to eat", "somewhere to park"
    if end < n and doc[end].tag_ == "POS" and not doc[end - 1].whitespace_ and not consumed[end]:
        after = doc[end + 1] if end + 1 < n else None
        # Keep the "'s" only when it closes the phrase: "a baker's is ...";
        # before a noun it marks a possessor ("the school's car park").
        if after is None or (
            _explicit_of(doc, end + 1, consumed)
            if consumed[end + 1]
            else after.pos_ not in ("NOUN", "PROPN", "ADJ", "NUM")
        ):
            end += 1
    return list(range(start, end))


def _explicit_of(doc, i: int, consumed: list[bool]) -> bool:
    """Whether the relation phrase starting at ``i`` names its ground with "of".

    In "a baker's north of me" the "'s" belongs to the name; in "the
    school's north" it makes the school the ground.
    """
    while i < len(doc) and consumed[i]:
        if doc[i].lower_ in ("of", "from"):
            return True
        i += 1
    return False


def _merge_overlaps(runs: list[list[int]]) -> list[list[int]]:
    out: list[list[int]] = []
    for run in sorted(runs, key=lambda r: r[0]):
        # Overlapping runs, or touching ones (a noun chunk and the loose
        # "can" of "trash can"), are one phrase.
        if out and run[0] <= out[-1][-1] + 1:
            out[-1] = list(range(out[-1][0], max(out[-1][-1], run[-1]) + 1))
        else:
            out.append(run)
    return out


def _merge_names(doc, runs: list[list[int]], consumed: list[bool]) -> list[list[int]]:
    """Join chunks that the chunker split inside one name.

    "Marks & Spencer", "Church of St. Mary", "University of Toronto": two
    chunks joined by "&", or by a free "of" between capitalised words, are
    one name; so is "place of worship". A relation's "of" ("north of") is
    consumed and never joins.
    """
    out: list[list[int]] = []
    for run in runs:
        if out:
            prev = out[-1]
            gap = list(range(prev[-1] + 1, run[0]))
            if len(gap) == 1 and not consumed[gap[0]] and _joins_name(doc, prev, gap[0], run):
                out[-1] = [*prev, gap[0], *run]
                continue
        out.append(run)
    return out


def _joins_name(doc, left: list[int], mid: int, right: list[int]) -> bool:
    word = doc[mid].lower_
    last = doc[left[-1]]
    if word == "of" and last.lower_ == "place":
        return True
    words = [doc[i] for i in right if doc[i].pos_ != "DET"]
    if not words or not all(t.text[:1].isupper() for t in words):
        return False
    if word == "&":
        return True
    if doc[mid].tag_ == "POS":
        return last.pos_ == "PROPN"  # "St. Mary" + "'s" + "Church"
    return word == "of" and last.text[:1].isupper() and not last.is_sent_start


def _runs(idx: list[int]) -> list[list[int]]:
    runs: list[list[int]] = []
    for i in idx:
        if runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    return runs


def _unit_from_span(doc, run: list[int]) -> _Unit | None:
    toks = [doc[i] for i in run]
    start, end = run[0], run[-1] + 1
    root = max(toks, key=lambda t: (t.head.i not in run or t.head.i == t.i, t.i))
    lows = [t.lower_ for t in toks]
    # Observer pronouns and references carried by a chunk.
    if len(toks) == 1 and lows[0] in _OBSERVER_PRONOUNS and (
            toks[0].pos_ == "PRON" or lows[0] in _OBJECT_ME):
        return _Unit("obs", start, end, start)
    if len(toks) == 1 and lows[0] in _REF_WORDS and toks[0].pos_ in ("PRON", "DET"):
        return _Unit("ref", start, end, start)
    if root.lower_ in _OBSERVER_NOUNS and any(w in _OBSERVER_POSS for w in lows):
        return _Unit("obs", start, end, root.i)
    label = _label(toks)
    if not label or label.casefold() in _GENERIC_NOUNS:
        return None
    fresh = any(w == "another" for w in lows)
    return _Unit("obj", start, end, root.i, label, fresh=fresh)


def _label(toks) -> str:
    """Object label from chunk tokens (see module docstring for the rules)."""
    keep = []
    name_until = _name_prefix_end(toks[0].doc, toks[0].i) if toks else -1
    for pos, t in enumerate(toks):
        w = t.lower_
        if t.i < name_until:
            keep.append(t)  # "Am", "An den": they open the name
            continue
        nxt = toks[pos + 1] if pos + 1 < len(toks) else None
        glued_hyphen = nxt is not None and nxt.text == "-" and not t.whitespace_
        last = pos == len(toks) - 1
        if t.pos_ == "AUX" and last and t.lower_ == "can" and keep:
            pass  # "trash can" (see _nominal)
        elif t.tag_ == "TO" and keep and not last:
            pass  # "place to eat"
        elif t.pos_ in ("DET", "PRON", "ADV", "INTJ", "AUX", "SCONJ", "PART") and t.tag_ not in (
            "NNP",
            "NNPS",
            "POS",
        ):
            continue  # "also a park" -> "park"
        if t.pos_ in ("CCONJ", "ADP") and (not keep or last):
            # Inside a run only when names were joined: "Marks & Spencer",
            # "Church of St. Mary", "place of worship".
            continue
        if t.tag_ == "PRP$" or w in _FIRST_PERSON or w in _REF_POSS:
            continue
        prv = toks[pos - 1] if pos > 0 else None
        glued_hyphen = glued_hyphen or (
            prv is not None and prv.text == "-" and not prv.whitespace_
        )
        if (t.like_num or t.pos_ == "NUM") and not glued_hyphen:
            continue  # "house 2" -> "house", but "7-Eleven" stays whole
        if w in _ORDINALS or _ORDINAL_RE.match(w):
            continue
        if t.pos_ == "ADJ" and w in _DESCRIPTIVE_ADJ:
            continue
        if w in _DESCRIPTIVE_ADJ and t.pos_ != "PROPN" and t.dep_ != "compound":
            continue
        if t.is_punct and t.text not in ("-", "'", "&"):
            continue  # a lone "." is sentence punctuation; "St." is one token
        if t.tag_ == "POS" and not keep:
            continue
        keep.append(t)
    # Trim punctuation that ended up at the edges ("- Bakery", "Street -").
    while keep and (keep[0].is_punct or keep[0].tag_ == "POS"):
        keep.pop(0)
    while keep and keep[-1].is_punct and keep[-1].text != ".":
        keep.pop()
    if keep and keep[-1].text == "." and not _is_abbrev(keep):
        keep.pop()
    if not keep:
        return ""
    parts = []
    for pos, t in enumerate(keep):
        parts.append(t.text if _keeps_case(t) or t.i < name_until else t.lower_)
        nxt = keep[pos + 1] if pos + 1 < len(keep) else None
        if nxt is not None and (t.whitespace_ or nxt.i != t.i + 1):
            parts.append(" ")
    label = "".join(parts).strip().strip("'\"")
    return _SPACE_RE.sub(" ", label)


def _is_abbrev(keep) -> bool:
    # "St." inside "St. Mary's church" keeps its period; a final one does not.
    return len(keep) >= 2 and keep[-2].text[:1].isupper() and len(keep[-2].text) <= 3


def _keeps_case(t) -> bool:
    # Names keep their case. A capitalised word that is not a proper noun
    # keeps it too unless it opens a sentence, where capitals say nothing.
    if t.pos_ == "PROPN":
        return True
    return t.text[:1].isupper() and not t.is_sent_start


# ---------------------------------------------------------------------------
# Linking relations to their arguments
# ---------------------------------------------------------------------------


def _clauses(doc, low: list[str]) -> list[tuple[int, int]]:
    """Clause spans: sentences further split at semicolons and at sentence
    punctuation the sentence splitter missed."""
    spans = []
    for sent in doc.sents:
        s = sent.start
        for t in sent:
            if low[t.i] in _SENTENCE_PUNCT:
                if t.i > s:
                    spans.append((s, t.i))
                s = t.i + 1
        if sent.end > s:
            spans.append((s, sent.end))
    return spans


def _link(doc, low: list[str], rels: list[_Rel], units: list[_Unit], b: _Builder,
          distances: Sequence[tuple[int, int, float]] = ()) -> None:
    """Turn each relation phrase into edges between its figure and ground.

    The figure is the nearest object before the phrase in its clause. Without one:
    the ground of the phrase just before, when nothing but a distance lies between
    ("next to a pavilion about 15 m east of me"); for a direction, the first object
    after the ground when the phrase opens the scene ("North of the school is a
    car park"), unless that object is the next list item with its own phrase
    ("behind me to the south, a bank to the east"); else the previous figure of the
    clause. A locative with no figure at all ("On Main Street by the church", "Just
    south of the bridge") places the speaker: descriptions for a robot are said
    from where the speaker stands, with or without "I".
    """
    obj_units = [u for u in units if u.kind == "obj"]
    for c_start, c_end in _clauses(doc, low):
        c_rels = [r for r in rels if c_start <= r.start < c_end]
        c_units = [u for u in units if c_start <= u.start < c_end]
        cursor = c_start
        prev_fig: list[_Unit] = []
        prev_ground: list[_Unit] = []
        prev_end = -1
        for k, rel in enumerate(c_rels):
            nxt_rel = c_rels[k + 1].start if k + 1 < len(c_rels) else c_end
            ground_units, ground_end = _ground(rel, c_units, units, doc, low, nxt_rel)
            taken = {id(u) for u in ground_units}
            before = [
                u
                for u in c_units
                if cursor <= u.start and u.end <= rel.start and id(u) not in taken
            ]
            adjacent = prev_end >= 0 and _only_filler(doc, low, prev_end, rel.start)
            if before:
                # "a church with a car park to its north": "its" is the church.
                figure = _group_backward(before, low, with_joins=rel.ground != "ref")
                fig_end = rel.end
            elif adjacent and prev_ground and all(u.kind == "obj" for u in prev_ground) \
                    and rel.relation != NEAR:
                figure, fig_end = prev_ground, rel.end
            elif adjacent and prev_fig and rel.relation == NEAR:
                figure, fig_end = prev_fig, rel.end  # "south of me on Pfarrplatz"
            else:
                after = [
                    u
                    for u in c_units
                    if ground_end <= u.start < nxt_rel and id(u) not in taken
                ]
                if after and (rel.relation != NEAR or _existential(low, ground_end, after[0])) \
                        and not _own_phrase(after[0], nxt_rel, doc, low, ground_end):
                    figure = _group_forward(after, doc, low)
                    fig_end = figure[-1].end
                else:
                    figure, fig_end = [], ground_end
                if not figure:
                    figure = prev_fig
                    if not figure and rel.ground in ("next", "ref", "possnoun") and ground_units:
                        figure = [_Unit("obs", rel.start, rel.start, rel.start)]
            cursor = max(ground_end, fig_end, rel.end)
            prev_end = ground_end
            prev_ground = ground_units
            if not figure:
                continue
            prev_fig = figure
            fig_nodes = [_resolve(u, obj_units, b, exclude=ground_units) for u in figure]
            if rel.ground == "none" or (rel.ground == "next" and not ground_units):
                # No explicit ground: the speaker's position.
                gnd_nodes = [b.obs()]
            else:
                gnd_nodes = [_resolve(u, obj_units, b, exclude=figure) for u in ground_units]
            for f in fig_nodes:
                for g in gnd_nodes:
                    if f is not None and g is not None:
                        b.edge(f, g, rel.relation)
            metres = _distance_of(rel, ground_end, distances, doc, low)
            if metres is not None:
                if gnd_nodes == [b.observer]:
                    b.dist.update({f: metres for f in fig_nodes if f is not None})
                elif fig_nodes == [b.observer]:
                    b.dist.update({g: metres for g in gnd_nodes if g is not None})


def _distance_of(rel: _Rel, ground_end: int, distances, doc, low: list[str]) -> float | None:
    """The distance said with a relation: "about 30 m north", "just east, about 25 m"."""
    for start, end, metres in distances:
        if end <= rel.start and _only_filler(doc, low, end, rel.start):
            return metres
        if start >= ground_end and all(w == "," for w in low[ground_end:start]):
            return metres
    # No number: the degree words right before or inside the phrase ("just north",
    # "right next to", "a bit further east") say roughly how far.
    words = set(low[rel.start:rel.end])
    i = rel.start - 1
    while i >= 0 and (low[i] in _HEDGES or low[i] in _DEGREE_HINTS):
        words.add(low[i])
        i -= 1
    for hint, metres in _DEGREE_HINTS.items():
        if hint in words:
            return metres
    return None


#: Rough distances of degree words, checked in this order.
_DEGREE_HINTS = {"further": 45.0, "farther": 45.0, "bit": 25.0, "little": 25.0,
                 "slightly": 25.0, "right": 10.0, "just": 12.0, "directly": 10.0,
                 "immediately": 10.0}


def _only_filler(doc, low: list[str], start: int, end: int) -> bool:
    """Whether only distance or degree words (or nothing) lie between two tokens."""
    between = low[start:end]
    return all(w in _HEDGES or w in _UNITS or doc[start + k].like_num or w == "-"
               or w in ("right", "directly", "straight", "then", "down", "up", "along",
                        "away", "off", "over")
               for k, w in enumerate(between))


def _existential(low: list[str], start: int, u: _Unit) -> bool:
    """"Opposite the church there is a bakery": a verb of being before the object."""
    return any(w in ("there", "is", "are", "'s", "stands", "lies", "sits", "you")
               for w in low[start:u.start])


def _own_phrase(u: _Unit, nxt_rel: int, doc, low: list[str], ground_end: int) -> bool:
    """Whether ``u`` is a new list item whose own relation phrase follows it."""
    return (_only_filler(doc, low, u.end, nxt_rel) and nxt_rel > u.end - 1
            and any(w in _CONNECTORS for w in low[ground_end:u.start]))


def _ground(rel: _Rel, c_units, all_units, doc, low, limit: int) -> tuple[list[_Unit], int]:
    """Ground units of a relation and the token index where they end."""
    if rel.ground == "obs":
        return [_Unit("obs", rel.start, rel.end, rel.start)], rel.end
    if rel.ground == "ref":
        t = rel.ground_token
        return [_Unit("ref", t, t + 1, t)], rel.end
    if rel.ground == "possnoun":
        owner = [u for u in all_units if u.start <= rel.ground_token < u.end]
        return owner[:1], rel.end
    if rel.ground != "next":
        return [], rel.end
    # "here" right after the phrase is the observer ("north of here").
    if rel.end < len(doc) and low[rel.end] == "here":
        return [_Unit("obs", rel.end, rel.end + 1, rel.end)], rel.end + 1
    follow = [u for u in c_units if rel.end <= u.start < min(limit, rel.end + 4)]
    if not follow:
        return [], rel.end
    first = follow[0]
    group = [first]
    if first.kind == "obj":
        # "past it, and a side street to the east": a pronoun ground takes no list.
        rest = [u for u in c_units if u.start >= first.end and u.start < limit]
        group += _conj_followers(first, rest, doc, low)
    return group, group[-1].end


def _only_connectors(low: list[str], start: int, end: int, joiners=None) -> bool:
    between = low[start:end]
    joiners = _CONNECTORS if joiners is None else joiners
    return (bool(between) and any(w in joiners for w in between)
            and all(w in joiners or w in _LIST_FILLERS for w in between))


def _group_backward(before: list[_Unit], low: list[str], with_joins: bool = True
                    ) -> list[_Unit]:
    """The nearest unit before a relation plus list members joined to it."""
    group = [before[-1]]
    joiners = _BACKWARD_JOINERS if with_joins else _CONNECTORS
    for u in reversed(before[:-1]):
        if u.kind == "obj" and _only_connectors(low, u.end, group[0].start, joiners):
            group.insert(0, u)
        else:
            break
    return group


def _group_forward(after: list[_Unit], doc, low: list[str]) -> list[_Unit]:
    first = after[0]
    return [first, *_conj_followers(first, after[1:], doc, low)]


def _conj_followers(first: _Unit, rest: list[_Unit], doc, low: list[str]) -> list[_Unit]:
    """List members after ``first``: joined by connectors *and* parsed as conj.

    The parse check keeps "north of the school and a bank is south of it"
    from reading the bank as a second ground.
    """
    out: list[_Unit] = []
    last = first
    for u in rest:
        joined = _only_connectors(low, last.end, u.start)
        if u.kind == "obj" and joined and doc[u.root].dep_ == "conj":
            out.append(u)
            last = u
        else:
            break
    return out


def _resolve(u: _Unit, obj_units: list[_Unit], b: _Builder, exclude: list[_Unit]) -> int | None:
    """Node id of a unit; pronouns go to the most recent earlier object."""
    if u.kind == "obs":
        return b.obs()
    if u.kind == "obj":
        return u.node
    excluded = {x.node for x in exclude if x.kind == "obj"}
    for cand in reversed(obj_units):
        if cand.end <= u.start and cand.node not in excluded:
            return cand.node
    return None

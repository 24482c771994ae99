"""The parser's entry points and the doc -> graph pipeline (see :mod:`gotpr.text.parse`)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

from gotpr import settings
from gotpr.errors import TextInputError
from gotpr.scene.graph import SceneGraph
from gotpr.text.parse._along import on_my_street
from gotpr.text.parse._away import place_away
from gotpr.text.parse._refs import refs_are_proper
from gotpr.text.parse._there import place_there
from gotpr.text.parse._whole import kept_whole, merged_are_proper
from gotpr.text.parse._with import join_with
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.clean import check_text, clean_text, looks_foreign
from gotpr.text.parse.distances import distance_spans
from gotpr.text.parse.link import link_relations
from gotpr.text.parse.normalise import NameVocabulary, Normalised, normalise
from gotpr.text.parse.relations import find_relations
from gotpr.text.parse.units import find_units
from gotpr.text.parse.words import FIRST_PERSON, ORDINAL_RE, ORDINALS


@dataclass
class ParseResult:
    """A parsed description.

    Attributes
    ----------
    graph
        The text scene graph; empty (no nodes) when nothing usable was found.
    text
        What the parser read: the description after cleaning and
        :func:`~gotpr.text.parse.normalise.normalise_text` (None when nothing was read).
    reason
        Why the graph is empty ("no recognisable object", "empty
        description", ...), or None when it holds at least one object.
    """

    graph: SceneGraph
    reason: str | None = None
    text: str | None = None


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
    PyTorch interop that the small English pipeline never uses: most of the start-up of a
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


def parse_description(text: str, nlp=None, *, names: NameVocabulary | None = None
                      ) -> ParseResult:
    """Parse one description into a text scene graph.

    Parameters
    ----------
    text
        Free-form English text, at most :data:`gotpr.settings.MAX_TEXT_CHARS`
        characters. HTML/XML tags are stripped first.
    nlp
        A loaded spaCy pipeline; defaults to :func:`load_nlp`.
    names
        The city's names (:class:`NameVocabulary`): words of the text that are one of
        them are read as names whatever their case (see :mod:`.normalise`).

    Returns
    -------
    ParseResult

    Raises
    ------
    TextInputError
        If ``text`` is not a string, is empty or whitespace only, or is
        longer than ``MAX_TEXT_CHARS``.
    """
    check_text(text)
    cleaned = clean_text(text)
    if not cleaned:
        return _empty("no text left after removing markup")
    nlp = nlp or load_nlp()
    norm = normalise(cleaned, names)
    return _result_from_doc(nlp(kept_whole(nlp, norm)), norm)


def parse_many(texts: Iterable[str], nlp=None, batch_size: int = 64, *,
               names: NameVocabulary | None = None) -> list[ParseResult]:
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
    names
        The city's names, as for :func:`parse_description`.

    Returns
    -------
    list of ParseResult
        One per input text, in input order.
    """
    texts = list(texts)
    results: list[ParseResult | None] = [None] * len(texts)
    todo_idx: list[int] = []
    todo_text: list[Normalised] = []
    for i, text in enumerate(texts):
        try:
            check_text(text)
        except TextInputError as exc:
            results[i] = _empty(str(exc))
            continue
        cleaned = clean_text(text)
        if not cleaned:
            results[i] = _empty("no text left after removing markup")
            continue
        todo_idx.append(i)
        todo_text.append(normalise(cleaned, names))
    if todo_text:
        nlp = nlp or load_nlp()
        docs = nlp.pipe([kept_whole(nlp, n) for n in todo_text], batch_size=batch_size)
        for i, norm, doc in zip(todo_idx, todo_text, docs, strict=True):
            results[i] = _result_from_doc(doc, norm)
    return results  # type: ignore[return-value]


def _empty(reason: str) -> ParseResult:
    return ParseResult(graph=SceneGraph(labels=[]), reason=reason)


def _result_from_doc(doc, norm: Normalised | None = None) -> ParseResult:
    if norm is not None and norm.names:
        _names_are_proper(doc, norm.names)
    if norm is not None and norm.kinds:
        _kinds_are_nouns(doc, norm.kinds)
    refs_are_proper(doc)
    merged_are_proper(doc)
    _nouns_are_no_verbs(doc)
    _openers_are_prepositions(doc)
    result = _graph_of_doc(doc)
    result.text = doc.text
    return result


def _names_are_proper(doc, spans: list[tuple[int, int]]) -> None:
    """Tag the words of the city's names found by :func:`normalise` as proper nouns.

    Whatever the typist's casing made of them ("parquing" as a verb), they are names;
    the noun chunks and the label rules read these tags.
    """
    k = 0
    for tok in doc:
        while k < len(spans) and spans[k][1] <= tok.idx:
            k += 1
        if k == len(spans):
            break
        if spans[k][0] <= tok.idx < spans[k][1] and not tok.is_punct and len(tok.text) > 1:
            tok.tag_ = "NNP"
            tok.pos_ = "PROPN"


#: Place words that open a sentence before a name ("Outside Union Station on Front St").
_OPENERS = {"outside", "opposite", "behind", "beside", "facing", "across", "past"}


def _openers_are_prepositions(doc) -> None:
    """A place word opening a sentence before a name is a preposition, not the name's
    first word ("Outside Intersport, it is just north of me", "Opposite Town Hall"):
    the capital is the sentence's."""
    for tok in doc:
        if tok.is_sent_start and tok.lower_ in _OPENERS and tok.pos_ == "PROPN" \
                and tok.i + 1 < len(doc) and doc[tok.i + 1].text[:1].isupper():
            tok.tag_, tok.pos_ = "IN", "ADP"


def _nouns_are_no_verbs(doc) -> None:
    """A noun the parser took for an auxiliary ("Standing at the tram stop on ...":
    "stop" tagged a noun but parsed as the verb's) is a noun after a noun; the phrases
    then keep it (:func:`~gotpr.text.parse._phrases.glue`)."""
    for tok in doc:
        if tok.i and tok.tag_ in ("NN", "NNS") and tok.pos_ == "AUX" \
                and tok.dep_ in ("aux", "auxpass") and doc[tok.i - 1].pos_ in ("NOUN", "PROPN"):
            tok.pos_ = "NOUN"


def _kinds_are_nouns(doc, spans: list[tuple[int, int]]) -> None:
    """Tag the kind words :func:`normalise` marked (plural ones opening a phrase, words
    that are no English word) as nouns where spaCy read them as verbs ("houses all
    around", "tram tracks northwest", "a boat slipway")."""
    starts = {a for a, _ in spans}
    for tok in doc:
        if tok.idx in starts and tok.pos_ in ("VERB", "AUX"):
            plural = tok.lower_.endswith("s") and not tok.lower_.endswith(("ss", "us"))
            tok.tag_ = "NNS" if plural else "NN"
            tok.pos_ = "NOUN"


#: Compounds whose head alone names another kind: "the park" after "a car park" is
#: a park, "the bank" after "the river bank" a bank.
_OTHER_KIND_HEADS = {("car", "park"), ("river", "bank"), ("bike", "lane"), ("cycle", "lane"),
                     ("bus", "lane"), ("water", "park"), ("food", "court")}


#: Words that make "the X" another X than the one said before.
_ANOTHER_ONE = {"other", "next", "opposite", "far", "nearer", "farther", "further"}


#: Words a street's name may end in, whatever its language ("Kaiserstraße", "Mitterweg").
_WAY_ENDS = ("street", "road", "avenue", "lane", "drive", "boulevard", "crescent", "way",
             "straße", "strasse", "weg", "gasse", "allee", "ring", "damm", "ufer", "steig",
             "katu", "tie", "kuja", "carrer", "avinguda", "calle", "rue")
#: Words before a name that say it is a way the speaker is on ("on Am Baern").
_ON_WAY = {"on", "along", "off", "down", "up", "onto"}


def _way_node(doc, u, b: Builder, ways: list[int]) -> None:
    """Record ``u``'s node as a street named before when it is one: its name ends in a
    street word, or the speaker or a thing is said to be on it ("I'm on Am Baern")."""
    if u.node is None or u.node == b.observer or b.labels[u.node].islower():
        return
    k = u.start - 1
    if k >= 0 and doc[k].lower_ == "the":
        k -= 1
    last = b.labels[u.node].casefold().rsplit(" ", 1)[-1]
    if last.endswith(_WAY_ENDS) or (k >= 0 and doc[k].lower_ in _ON_WAY):
        ways.append(u.node)


def _said_before(doc, u, b: Builder, ways: list[int] = ()) -> int | None:
    """The node an object said with "the" refers back to when its label is the last
    words of an earlier object's ("a bus stop ... the stop", "St. Mary's Church ... the
    church"): the newest such, or None (a label said before is the same node anyway).
    "the street" and "the road" with no such object are the street named last (``ways``:
    "I'm on Am Baern, the street is quiet")."""
    if doc[u.start].lower_ not in ("the", "this", "that") or not u.label.islower():
        return None
    if any(t.lower_ in ORDINALS or t.lower_ in _ANOTHER_ONE or ORDINAL_RE.match(t.lower_)
           for t in doc[u.start:u.end]):
        return None  # "the second car park", "the other stop": another one
    key = u.label.casefold()
    if key in b.index:
        return None
    words = key.split(" ")
    for node in sorted(b.index.values(), reverse=True):
        if node == b.observer:
            continue
        earlier = b.labels[node].casefold().split(" ")
        if len(earlier) > len(words) and earlier[-len(words):] == words \
                and tuple(earlier[-len(words) - 1:][:2]) not in _OTHER_KIND_HEADS:
            return node
    if key in ("street", "road") and ways:
        return ways[-1]
    return None


def _graph_of_doc(doc) -> ParseResult:
    if looks_foreign(doc):
        return _empty("text does not look like English")
    low = [t.lower_ for t in doc]
    rels = find_relations(doc, low)
    consumed = [False] * len(doc)
    for rel in rels:
        for i in range(rel.start, rel.end):
            consumed[i] = True
    spans = distance_spans(doc, low)
    for start, end, _ in spans:
        for i in range(start, end):
            consumed[i] = True
    units = find_units(doc, low, consumed)

    b = Builder()
    ways: list[int] = []  # the streets named so far, for "the street"
    # Nodes in order of first mention; the observer where first-person
    # phrasing first appears.
    obs_pos = next((t.i for t in doc if t.lower_ in FIRST_PERSON and t.pos_ == "PRON"), None)
    for u in units:
        if obs_pos is not None and obs_pos < u.start:
            b.obs()
        if u.kind == "obj":
            earlier = None if u.fresh else _said_before(doc, u, b, ways)
            u.node = earlier if earlier is not None else b.node(u.label, fresh=u.fresh)
            _way_node(doc, u, b, ways)
        elif u.kind == "obs":
            u.node = b.obs()
    if obs_pos is not None:
        b.obs()

    measured = [sp for sp in spans if sp[2] is not None]
    link_relations(doc, low, rels, units, b, measured)
    place_away(doc, low, units, b, measured)
    on_my_street(doc, low, units, b)
    join_with(low, units, b)
    place_there(low, units, b)
    b.drop_sided_near()

    if not [lab for i, lab in enumerate(b.labels) if i != b.observer]:
        return _empty("no recognisable object")
    graph = SceneGraph(labels=b.labels, edges=b.edges, observer=b.observer,
                       distances=dict(b.dist), fine=list(b.fine))
    return ParseResult(graph=graph, reason=None)

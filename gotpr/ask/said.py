"""What a description already said, for the questions not to ask it again: the other
words of a question's kind, and the streets it puts the speaker on.

A question about a kind the text named under another word ("gas station" for the
map's petrol station) or about the side of the street the speaker stands on asks what
the caller told already; a caller whose words or whose street the map draws a little
differently then answers against their own description.
"""

from __future__ import annotations

import functools
import re
from collections import defaultdict
from collections.abc import Sequence

from gotpr.ask.words import KIND_NOUNS, fold
from gotpr.scene.terms import element_terms


@functools.lru_cache(maxsize=1)
def _aliases() -> dict[str, frozenset[str]]:
    """Per question noun, the words :mod:`gotpr.scene.terms` gives its tags (the words
    the matcher knows the kind by), lower case.

    A word that other tags are called by too ("chemist" for a pharmacy and a drugstore,
    "street" for a main road and any street) names neither kind, and a one-word class
    term that is a word of another question's noun ("station" of a train station, also
    in "police station") names no kind on its own: both are left out.
    """
    words_of_nouns = defaultdict(set)
    for noun in set(KIND_NOUNS.values()):
        for w in noun.lower().split():
            words_of_nouns[w].add(noun)
    tags = [*((kv, noun) for kv, noun in KIND_NOUNS.items()),
            *((("highway", v), None) for v in _OTHER_WAYS)]
    nouns_of: dict[str, set] = defaultdict(set)
    terms: dict[str, list[tuple[str, str]]] = defaultdict(list)
    for (key, value), noun in tags:
        for term, kind in element_terms({key: value}):
            t = term.lower().strip()
            if t:
                nouns_of[t].add(noun)
                if noun is not None:
                    terms[noun].append((t, kind))
    out: dict[str, set[str]] = {noun: {noun.lower()} for noun in set(KIND_NOUNS.values())}
    for noun, ts in terms.items():
        for t, kind in ts:
            if nouns_of[t] != {noun}:
                continue
            if kind == "class" and " " not in t and words_of_nouns.get(t, set()) - {noun}:
                continue
            out[noun].add(t)
    return {noun: frozenset(ts) for noun, ts in out.items()}


#: Ways that are no question's kind, whose words (a "street") name no kind of one.
_OTHER_WAYS = ("residential", "tertiary", "unclassified", "living_street", "service",
               "pedestrian", "footway", "path", "cycleway", "track", "steps")


def kind_words(noun: str) -> frozenset[str]:
    """The words a description may call a question's kind ``noun`` by (itself first of
    all): "petrol station" is also a "gas station"."""
    return _aliases().get(noun, frozenset({noun.lower()}))


def names_kind(noun: str, labels: Sequence[str], *, folded: bool = False) -> bool:
    """Whether one of ``labels`` holds a word for ``noun`` (whole words, in any case and
    with or without accents); ``folded``: the labels are :func:`fold`'s already."""
    pattern = _kind_pattern(noun)
    return any(pattern.search(label if folded else fold(label)) for label in labels)


@functools.lru_cache(maxsize=1024)
def _kind_pattern(noun: str) -> re.Pattern:
    return _pattern(frozenset(fold(w) for w in kind_words(noun)))


@functools.lru_cache(maxsize=1024)
def _pattern(words: frozenset[str]) -> re.Pattern:
    alts = "|".join(re.escape(w) for w in sorted(words, key=len, reverse=True))
    return re.compile(rf"\b(?:{alts})\b")


def speaker_at(graph) -> list[str]:
    """Labels of the objects a parsed description puts its speaker on or at the corner
    of: those ``near`` the observer (the parse's word for "on", "at", "by"), those
    ``near`` an object the speaker is at (one near the observer, or one the text does
    not place from the observer at all: "bus stop on Queen Street"), and the grounds of
    a corner the speaker or such an object stands at.

    ``graph`` is a :class:`gotpr.scene.graph.SceneGraph` (labels, edges, observer, fine).
    """
    obs = graph.observer
    n = len(graph.labels)
    placed = set()   # objects with any relation to the observer
    here = set()     # where the speaker is: the observer and what is near it
    if obs is not None:
        here.add(obs)
    for s, d, rel in graph.edges:
        if obs in (s, d):
            other = d if s == obs else s
            placed.add(other)
            if rel == "near":
                here.add(other)
    here.update(i for i in range(n) if i != obs and i not in placed)
    at = {i for i in here if i != obs}
    for s, d, rel in graph.edges:
        if rel == "near" and obs not in (s, d):
            if s in here:
                at.add(d)
            if d in here:
                at.add(s)
    for f in getattr(graph, "fine", ()) or ():
        if f.kind == "corner" and f.figure in here:
            at.update(g for g in f.grounds if g != obs)
    return [graph.labels[i] for i in sorted(at)]


#: Words that say no name on their own ("St." of "St. Veit", "Sankt").
_NOT_NAMES = frozenset({"saint", "sankt", "santa", "sant", "san", "the", "old", "new",
                        "little", "big", "small", "great", "upper", "lower", "north",
                        "south", "east", "west"})
#: A word of a name and one of a label are the same name word when they are equal or
#: one begins the other, the shorter being at least this long ("Josef" of
#: "Josefskirchlein").
NAME_WORD_MIN = 4


@functools.lru_cache(maxsize=65536)
def _name_words(text: str) -> tuple[str, ...]:
    return tuple(w for w in re.findall(r"\w+", fold(text))
                 if len(w) >= NAME_WORD_MIN and w not in _NOT_NAMES and not w.isdigit())


def shares_name(name: str, labels: Sequence[str], common: frozenset[str] = frozenset(),
                *, words: frozenset[str] | None = None) -> bool:
    """Whether one of ``labels`` (the description's objects) names the map's ``name`` by
    a word of it written with a capital letter: "Badearena swimming place" for the map's
    "Badearena Krems", "St. Veit church" for "Pfarrkirche St. Veit", "St. Josef chapel"
    for "Sankt Josefskirchlein".

    A label's word counts only when it is capitalised (a name, not "little"), is not a
    kind word (:func:`kind_words` of any question's kind) and is at least
    :data:`NAME_WORD_MIN` letters; it matches a word of ``name`` that equals it or
    that one of the two begins. Words of ``common`` (:func:`common_name_words`: the
    city's own name, "Krems" of "Landesklinikum Krems") tell no place. ``words``: the
    labels' words that count, :func:`label_name_words` of ``labels`` and ``common``
    (worked out once for many names).
    """
    mine = [w for w in _name_words(name) if w not in common]
    if not mine:
        return False
    if words is None:
        words = label_name_words(labels, common)
    return any(m == w or m.startswith(w) or w.startswith(m) for w in words for m in mine)


def label_name_words(labels: Sequence[str], common: frozenset[str] = frozenset()
                     ) -> frozenset[str]:
    """The words of ``labels`` that may name a place for :func:`shares_name`: written
    with a capital letter, folded, at least :data:`NAME_WORD_MIN` letters, and none of
    the words that say no name, no kind's word and none of ``common``."""
    kinds = _all_kind_words()
    out = set()
    for label in labels:
        for raw in re.findall(r"\w+", label or ""):
            if not raw[:1].isupper():
                continue
            w = fold(raw)
            if len(w) < NAME_WORD_MIN or w in _NOT_NAMES or w in kinds or w in common:
                continue
            out.add(w)
    return frozenset(out)


@functools.lru_cache(maxsize=1)
def _all_kind_words() -> frozenset[str]:
    """Every single word any question's kind goes by ("church", "river", "park")."""
    out = set()
    for noun in set(KIND_NOUNS.values()):
        for term in kind_words(noun):
            out.update(fold(w) for w in term.split())
    return frozenset(out)


#: A word in this many of a city's distinct names or more names no one place.
COMMON_NAME_NAMES = 5


def common_name_words(names) -> frozenset[str]:
    """The name words (:func:`shares_name`) found in :data:`COMMON_NAME_NAMES` or more of
    the distinct ``names`` (a city's map features' names)."""
    counts: dict[str, int] = defaultdict(int)
    for name in {n for n in names if n}:
        for w in set(_name_words(name)):
            counts[w] += 1
    return frozenset(w for w, c in counts.items() if c >= COMMON_NAME_NAMES)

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


def names_kind(noun: str, labels: Sequence[str]) -> bool:
    """Whether one of ``labels`` holds a word for ``noun`` (whole words, in any case and
    with or without accents)."""
    pattern = _pattern(frozenset(fold(w) for w in kind_words(noun)))
    return any(pattern.search(fold(label)) for label in labels)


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

"""A city's names as the parser's vocabulary (issue 21: names typed without capitals)."""

from __future__ import annotations

import functools
import re

from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph
from gotpr.text.parse import NameVocabulary


@functools.lru_cache(maxsize=1)
def english_words() -> frozenset[str]:
    """Whole English words of the packaged sentence model's WordPiece vocabulary.

    About 21,000 common words (and a few famous names): what a typist means by a word
    that is in it is that word, never a misspelt name of the city.
    """
    from gotpr.labels.sentence_model import model_path

    with open(model_path() / "vocab.txt", encoding="utf-8") as f:
        return frozenset(w for w in (line.strip() for line in f) if w.isalpha() and len(w) > 2)


def _names(city: CityGraphs) -> list[str]:
    if "name" not in city.nodes.columns:
        return []
    names = city.nodes["name"].dropna().astype(str).str.strip()
    return sorted({n for n in names if n})


def _named_and_common(city: CityGraphs) -> tuple[set[str], list[str]]:
    """The city's names case-folded, and its other descriptors (the kind words)."""
    named = {n.casefold() for n in _names(city)}
    return named, [t for t in city.terms if t.casefold() not in named]


def name_columns(city: CityGraphs) -> list[int]:
    """Indices of ``city.terms`` that are some object's name."""
    named, _ = _named_and_common(city)
    return [i for i, t in enumerate(city.terms) if t.casefold() in named]


def name_vocabulary(city: CityGraphs) -> NameVocabulary:
    """The names of ``city``'s map objects, with its other descriptors as common words.

    A descriptor that is also some object's name ("Post", "Parking") stays a name; the
    kind words ("bus stop", "church", "street") are the common words no name is read in.
    """
    _, common = _named_and_common(city)
    return NameVocabulary(_names(city), common, english_words())


def _words(text: str) -> list[str]:
    return re.findall(r"\w+", text.casefold())


class NameSpotter:
    """``spotter(graph) -> bool``: whether a parsed description names a map object.

    A text object names one when its label is one of the city's names (case-folded) or
    holds a distinctive word of one ("Röttelbach stream", "Pagro stationery store"): a
    word of four letters or more that is neither English nor a word of the city's other
    descriptors, so that kind words ("park", "church", "main road") never count.

    Parameters
    ----------
    city
        The city whose names are looked for.
    """

    def __init__(self, city: CityGraphs):
        names, descriptors = _named_and_common(city)
        common = {w for t in descriptors for w in _words(t)}
        english = english_words()
        self.names = frozenset(names)
        self.words = frozenset(w for n in names for w in _words(n)
                               if len(w) >= 4 and w not in english and w not in common)

    def names_a_thing(self, label: str) -> bool:
        """Whether ``label`` is one of the city's names or holds a distinctive word of one."""
        return label.casefold() in self.names or any(w in self.words for w in _words(label))

    def __call__(self, graph: SceneGraph) -> bool:
        return any(self.names_a_thing(label) for label in graph.object_labels())

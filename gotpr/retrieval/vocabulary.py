"""A city's names as the parser's vocabulary (issue 21: names typed without capitals)."""

from __future__ import annotations

import functools

from gotpr.scene.citygraphs import CityGraphs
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


def name_columns(city: CityGraphs) -> list[int]:
    """Indices of ``city.terms`` that are some object's name."""
    named = {n.casefold() for n in _names(city)}
    return [i for i, t in enumerate(city.terms) if t.casefold() in named]


def name_vocabulary(city: CityGraphs) -> NameVocabulary:
    """The names of ``city``'s map objects, with its other descriptors as common words.

    A descriptor that is also some object's name ("Post", "Parking") stays a name; the
    kind words ("bus stop", "church", "street") are the common words no name is read in.
    """
    names = _names(city)
    named = {n.casefold() for n in names}
    common = [t for t in city.terms if t.casefold() not in named]
    return NameVocabulary(names, common, english_words())

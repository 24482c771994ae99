"""Noun phrases: how an object is written, by its map label or in everyday words.

Private to :mod:`gotpr.text.describe.generator`: a :class:`Phrase` (surface words and
grammatical kind, with its articles and agreement), the map's own label
(:func:`map_phrase`) or a name or everyday type word from the lexicon
(:func:`everyday_phrase`), and the article (:func:`article`) and sentence case
(:func:`cap`) of a word.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gotpr.text.describe import lexicon
from gotpr.text.describe._scene import SceneObject

#: Chance that a named feature is called by its name rather than its type word.
_NAME_P = 0.5


@dataclass(frozen=True)
class Phrase:
    """How an object is written: surface words and grammatical kind (name/sg/pl/mass)."""

    surface: str
    kind: str

    def indefinite(self) -> str:
        if self.kind == "name":
            return self.surface
        if self.kind in ("pl", "mass"):
            return f"some {self.surface}"
        return f"{article(self.surface)} {self.surface}"

    def definite(self) -> str:
        return self.surface if self.kind == "name" else f"the {self.surface}"

    @property
    def plural(self) -> bool:
        return self.kind == "pl"

    def be(self) -> str:
        return "are" if self.plural else "is"

    def lie(self) -> str:
        return "lie" if self.plural else "lies"

    def there(self) -> str:
        return "There are" if self.plural else "There's"

    def pronoun(self) -> str:
        return "them" if self.plural else "it"


def article(word: str) -> str:
    """The indefinite article by sound ("an ATM", "a university"), for map words."""
    if word.isupper():  # initialisms read letter by letter: "an ATM", "a GP practice"
        return "an" if word[:1] in "AEFHILMNORSX" else "a"
    low = word.lower()
    if low.startswith(("uni", "use", "usu", "eu", "one", "once")):
        return "a"  # "a university", "a one-way street"
    if low.startswith(("hour", "honest", "heir")):
        return "an"
    return "an" if low[:1] in "aeiou" else "a"


def cap(text: str) -> str:
    """Sentence case; also folds the doubled stop of an abbreviation at the end ("Str..")."""
    if text.endswith(".."):
        text = text[:-1]
    return text[:1].upper() + text[1:]


def map_phrase(obj: SceneObject) -> Phrase:
    """The map's own label as a phrase (paper and jittered tiers)."""
    if obj.name:
        return Phrase(obj.label, "name")
    return Phrase(obj.label, lexicon.grammatical_number(obj.label))


def everyday_phrase(obj: SceneObject, rng: np.random.Generator, taken: set[str]) -> Phrase:
    """An everyday phrase for an object: its name (~_NAME_P) or a type word."""
    if obj.name and (not obj.typed or rng.random() < _NAME_P):
        surface = obj.name
        if lexicon.is_way_name(obj.tag_key):
            variants = lexicon.street_name_variants(obj.name)
            if len(variants) > 1 and rng.random() < 0.5:
                surface = variants[int(rng.integers(1, len(variants)))]
        return Phrase(surface, "name")
    words = lexicon.everyday_words(obj.tag_key, obj.tag_value, None if obj.name else obj.label)
    # Prefer a word not yet used for another object: "the house north of the house" confuses.
    fresh = [w for w in words if w not in taken] or list(words)
    word = fresh[int(rng.integers(len(fresh)))]
    return Phrase(word, lexicon.grammatical_number(word))

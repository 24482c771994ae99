"""A city's names and how typed words are matched to them (spelling folded, near misses).

Private to :mod:`gotpr.text.parse.normalise`, which re-exports :class:`NameVocabulary`.
"""

from __future__ import annotations

from collections.abc import Iterable

from gotpr.text.parse._spelling import (
    COMPASS,
    FUNCTION_WORDS,
    KIND_FUNCTION_WORDS,
    SHORTHAND,
    name_words,
    undouble,
)
from gotpr.text.parse.words import DIRECTION_WORDS, GENERIC_NOUNS, HEDGES, UNITS

#: Short forms of the words names are made of, tried when looking a name up
#: ("kulmbacher str" is "Kulmbacher Straße", "av del fener" "Avinguda del Fener").
_NAME_ABBREV = {
    "str": ("strasse",), "st": ("street", "saint", "sankt", "strasse"),
    "av": ("avinguda", "avenue", "avenida"), "ave": ("avenue", "avinguda", "avenida"),
    "c": ("carrer", "calle"), "rd": ("road",), "pl": ("platz", "place", "placa", "plaza"),
    "sq": ("square",), "dr": ("dr", "doktor", "doctor", "drive"), "mt": ("mount",),
    "hl": ("heilige",), "cres": ("crescent",), "cr": ("crescent",), "blvd": ("boulevard",),
    "ln": ("lane",), "hwy": ("highway",), "pde": ("parade",), "tce": ("terrace",),
    "ct": ("court",), "pkwy": ("parkway",), "n": ("north",), "e": ("east",),
    "s": ("south",), "w": ("west",),
}


#: Street type words (folded) after the first word of a street's name.
_STREET_TYPES = frozenset({"street", "road", "avenue", "lane", "crescent", "boulevard",
                           "drive", "place", "parade", "terrace", "court", "highway",
                           "parkway", "square", "way"})
#: Compass words that may close a street's name.
_COMPASS_ENDS = frozenset({"north", "south", "east", "west"})


class NameVocabulary:
    """A city's names, for finding them in text typed without capitals or with typos.

    Parameters
    ----------
    names
        The names as the map writes them ("Bulevardi", "Am Schutzdamm",
        "Karl-Wilhelm-Straße").
    common
        The city's other descriptors (kind words: "bus stop", "church"): their words,
        like English function words and the parser's spatial words, are never read as
        a name on their own.
    english
        Words of English ("private", "start"): never read as a name on their own and
        never taken for a misspelt one, though a whole name may hold them ("Roter Main").
    """

    #: Longest name looked for, in words.
    MAX_WORDS = 6

    def __init__(self, names: Iterable[str], common: Iterable[str] = (),
                 english: Iterable[str] = ()):
        self.english = frozenset(english)
        common_words = set(FUNCTION_WORDS) | set(GENERIC_NOUNS) | set(DIRECTION_WORDS)
        common_words |= set(SHORTHAND) | set(SHORTHAND.values()) | set(COMPASS)
        for term in common:
            for _, w in name_words(str(term)):
                common_words.update((w, w + "s", w + "es"))
        self.common = frozenset(common_words)
        kinds = set()
        for term in common:
            kinds.update(w for _, w in name_words(str(term)) if len(w) >= 5 and w.isalpha())
        self._kind_list = sorted(kinds)
        #: Every word of the city's kinds of three letters or more ("pub", "church").
        self.kind_words = frozenset(w for term in common for _, w in name_words(str(term))
                                    if len(w) >= 3 and w.isalpha())
        #: The kind words of 4 letters or more, and the same with doubled letters single.
        self._kind_short = sorted({w for term in common for _, w in name_words(str(term))
                                   if len(w) >= 4 and w.isalpha()})
        self._kind_single = [undouble(w) for w in self._kind_short]
        nouns = set()
        for term in common:
            nouns.update(w for _, w in name_words(str(term)) if len(w) >= 3 and w.isalpha())
        nouns -= set(FUNCTION_WORDS) - KIND_FUNCTION_WORDS
        nouns -= set(DIRECTION_WORDS) | UNITS | HEDGES | set(GENERIC_NOUNS)
        #: Plural kind words of the city ("houses", "tracks", "lines"): a phrase opened by
        #: one is about those objects, whatever the tagger makes of the word.
        self.plural_kinds = frozenset(
            {w for w in nouns if w.endswith("s") and not w.endswith(("ss", "us"))}
            | {w + ("es" if w.endswith(("s", "x", "ch", "sh")) else "s") for w in nouns})
        #: Kind words of the city that are no English word ("slipway", "bollard",
        #: "footway"): they can only be nouns, but spaCy's small model guesses at words
        #: it has not seen and reads "a boat slipway" as a noun and a verb.
        self.odd_kinds = frozenset(w for w in nouns if w not in self.english)
        #: The city's kinds of two or three words typed as one ("carpark", "busstop",
        #: "tramstop"), by that one word: the kind as the city writes it.
        self.glued = {}
        for term in common:
            words = [w for _, w in name_words(str(term))]
            joined = "".join(words)
            if 2 <= len(words) <= 3 and joined.isalpha() and joined not in self.common \
                    and joined not in self.english:
                self.glued.setdefault(joined, str(term))
                single = undouble(joined)  # "bustop": the letter the words share typed once
                if single != joined and single not in self.common \
                        and single not in self.english:
                    self.glued.setdefault(single, str(term))
        self._known = self.english | self.common
        self._kind_fixed: dict[str, str | None] = {}
        self.full: dict[str, str] = {}  # folded name -> surface
        #: Street names whose first word is a common or English word, by that word: the
        #: name's first two words as the map writes them ("front" -> "Front Street" of
        #: "Front Street West", "mill" -> "Mill Road"). "on front" says that street.
        self.street_first: dict[str, str] = {}
        surfaces: dict[str, dict[str, int]] = {}
        for name in names:
            name = str(name).strip()
            words = name_words(name)
            folded = [w for _, w in words]
            if words and len(words) <= self.MAX_WORDS and all(
                    w in self.common or len(w) < 3 for w in folded):
                self._common_street(name, words)
                continue
            if not words or len(words) > self.MAX_WORDS:
                continue
            if len(words) in (2, 3) and folded[1] in _STREET_TYPES and (
                    len(words) == 2 or folded[2] in _COMPASS_ENDS) \
                    and folded[0] in self.english:
                self.street_first.setdefault(folded[0], f"{words[0][0]} {words[1][0]}")
            self.full.setdefault(" ".join(folded), name)
            for surface, w in words:
                if len(w) >= 3 and w not in self.common and w not in self.english \
                        and not w.isdigit():
                    counts = surfaces.setdefault(w, {})
                    counts[surface] = counts.get(surface, 0) + 1
        #: Folded name word -> the map's commonest spelling of it.
        self.words = {w: max(c, key=c.get) for w, c in surfaces.items()}
        self._word_list = sorted(self.words)
        self._common_list = sorted(w for w in self.common if len(w) >= 4)
        self.max_words = max((len(k.split()) for k in self.full), default=0)
        self._corrected: dict[str, str | None] = {}

    def _common_street(self, name: str, words: list[tuple[str, str]]) -> None:
        """A street named by common words and its type ("Church Street", "Front Street
        West"): found only as typed with its type word ("church st", "front st w"; "front
        st" is Front Street), or as its first word right after "on" (:attr:`street_first`).
        Other names of common words only ("Bus Station", "Park") are never looked up: the
        words say a kind of place wherever they stand."""
        folded = [w for _, w in words]
        if len(words) not in (2, 3) or folded[1] not in _STREET_TYPES or (
                len(words) == 3 and folded[2] not in _COMPASS_ENDS) or len(folded[0]) < 3:
            return
        self.full.setdefault(" ".join(folded), name)
        self.full.setdefault(" ".join(folded[:2]), " ".join(s for s, _ in words[:2]))
        self.street_first.setdefault(folded[0], f"{words[0][0]} {words[1][0]}")

    def __len__(self) -> int:
        return len(self.full)

    def correct(self, words: list[str]) -> dict[str, str]:
        """The name words that near-miss spellings among ``words`` stand for.

        Words of 5 letters or more that are no common word: at most one letter added
        or dropped up to 9 letters (a ratio of 88), a little more from 10; and the name
        word must be closer than every common word ("resturant" stays a restaurant
        even where a name holds "Restaurants").
        """
        todo = [w for w in dict.fromkeys(words) if w not in self._corrected]
        todo_fuzzy = [w for w in todo if len(w) >= 5 and w.isalpha() and w not in self.common
                      and w not in self.words and w not in self.english]
        # "gutenburgstr": compared as the "-strasse" it abbreviates
        probe = [w + "asse" if w.endswith("str") else w for w in todo_fuzzy]
        for w in todo:
            self._corrected[w] = None
        if todo_fuzzy and self._word_list:
            import numpy as np
            from rapidfuzz import fuzz, process

            names = process.cdist(probe, self._word_list, scorer=fuzz.ratio,
                                  score_cutoff=80.0, dtype=np.uint8)
            common = process.cdist(probe, self._common_list, scorer=fuzz.ratio,
                                   score_cutoff=80.0, dtype=np.uint8) \
                if self._common_list else np.zeros((len(todo_fuzzy), 1), np.uint8)
            best, score = names.argmax(axis=1), names.max(axis=1)
            rival = common.max(axis=1)
            for k, w in enumerate(todo_fuzzy):
                need = 88 if len(w) < 10 else 82
                if score[k] >= need and score[k] > rival[k]:
                    self._corrected[w] = self._word_list[int(best[k])]
        return {w: self._corrected[w] for w in words if self._corrected.get(w)}

    def correct_kinds(self, words: list[str]) -> dict[str, str]:
        """The city's kind words that misspellings among ``words`` stand for.

        A word of 5 letters or more that is no English word, no name word and no kind
        word, one edit (a letter wrong, missing, added, or two swapped) from exactly
        one of the city's kind words ("brigde" -> "bridge", "trakcs" -> "tracks").
        """
        todo = [w for w in dict.fromkeys(words) if w not in self._kind_fixed]
        probe = [w for w in todo if len(w) >= 5 and w.isalpha() and w not in self.common
                 and w not in self.words and w not in self.english
                 and not self._inflected(w)]
        for w in todo:
            self._kind_fixed[w] = None
        if probe and self._kind_list:
            import numpy as np
            from rapidfuzz import process
            from rapidfuzz.distance import DamerauLevenshtein

            dist = process.cdist(probe, self._kind_list, scorer=DamerauLevenshtein.distance,
                                 score_cutoff=1, dtype=np.int32)
            # a key held down ("resturantt", "parrking"): one edit once doubled letters
            # are single on both sides
            single = process.cdist([undouble(w) for w in probe], self._kind_single,
                                   scorer=DamerauLevenshtein.distance, score_cutoff=1,
                                   dtype=np.int32)
            for k, w in enumerate(probe):
                hits, pool = np.flatnonzero(dist[k] <= 1), self._kind_list
                if not len(hits) and undouble(w) != w:
                    # the same word once doubled letters are single ("caffe"), or one
                    # edit more in a long word ("resturantt")
                    hits, pool = np.flatnonzero(single[k] == 0), self._kind_short
                    if not len(hits) and len(w) >= 8:
                        hits = np.flatnonzero(single[k] <= 1)
                if len(hits) == 1:
                    self._kind_fixed[w] = pool[int(hits[0])]
        return {w: self._kind_fixed[w] for w in words if self._kind_fixed.get(w)}

    def _inflected(self, word: str) -> bool:
        """Whether ``word`` is an English or kind word with an ending ("fenced")."""
        known = self._known
        for suffix in ("ing", "ed", "es", "er", "ly", "s", "d", "y"):
            stem = word[:-len(suffix)]
            if word.endswith(suffix) and (stem in known or stem + "e" in known):
                return True
        return False

    def lookup(self, folded: list[str]) -> str | None:
        """The name ``folded`` (words, folded) spells, trying the short forms of name
        words ("str", "av", "c/"), or None."""
        key = " ".join(folded)
        if key in self.full:
            return self.full[key]
        options = []
        for w in folded:
            alt = [w, *_NAME_ABBREV.get(w, ())]
            if len(folded) > 1 and len(w) > 3 and w.endswith("s") and not w.endswith("ss"):
                alt.append(w[:-1])  # "st marys church": a possessive typed without "'"
            if w.endswith("str") and len(w) > 5:
                alt.append(w + "asse")  # "gutenbergstr"
            options.append(alt)
        if all(len(o) == 1 for o in options):
            return None
        import itertools

        for combo in itertools.islice(itertools.product(*options), 1, 64):
            hit = self.full.get(" ".join(combo))
            if hit is not None:
                return hit
        return None

"""Kind words of a city that share a word but are different kinds ("car park", "park").

The label similarity scores labels by their spelling and by the sentence model; the
spelling is there for names, and between two kind words it is fooled by a shared word:
"car park" against "park" passes the lexical gate on its token subset, yet no car park is
a park. What tells a specialisation ("italian restaurant", a restaurant) from another kind
that only shares a word is the map itself: the specialisation and its general kind
describe one object somewhere in the city (the restaurant tagged with its cuisine carries
both), two kinds that merely share a word never do. A tag key's own word ("building" for
``building=yes``) says the kind is not known, so it stays open to every specialisation
("apartment building").
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from gotpr import settings
from gotpr.labels.normalize import normalize_label
from gotpr.scene.citygraphs import CityGraphs


def kinds_apart(city: CityGraphs) -> dict[str, np.ndarray]:
    """Per kind word of ``city`` (normalised), the other kind words that only share a word.

    Two kind words are apart when their words overlap without being the same words
    ("car park" and "park", "bus station" and "gas station") and no object of the city is
    described by both. Names are left out: a name that shares a word with a kind
    ("Parkhotel") is matched by its spelling as before, and so is a tag key's own word
    (an unknown kind: :data:`gotpr.settings.TAG_KEYS`).

    Parameters
    ----------
    city : CityGraphs
        The city whose descriptors (``terms``, ``term_is_name``) and per-object descriptor
        sets (:meth:`CityGraphs.term_combos`) are read.

    Returns
    -------
    dict
        Normalised kind word -> the sorted ``city.terms`` columns that a text label of that
        spelling matches by meaning only
        (:meth:`gotpr.labels.similarity.Similarity.separate_kinds`). Either way round:
        "park" is apart from "car park" as "car park" is from "park".
    """
    norm = [normalize_label(t) for t in city.terms]
    is_name = (np.zeros(len(norm), bool) if city.term_is_name is None
               else np.asarray(city.term_is_name, bool))
    unknown = {normalize_label(k) for k in settings.TAG_KEYS}
    kind = [i for i, n in enumerate(norm) if n and not is_name[i] and n not in unknown]
    # spellings, not columns: "Church" and "church" or "cafe" and "café" are one word here
    words = {n: frozenset(n.split()) for n in {norm[i] for i in kind}}
    cols_of: dict[str, list[int]] = defaultdict(list)
    for i in kind:
        cols_of[norm[i]].append(i)
    with_word: dict[str, set[str]] = defaultdict(set)
    for n, ws in words.items():
        for w in ws:
            with_word[w].add(n)
    together = _described_together(city, norm, set(words))
    apart: dict[str, np.ndarray] = {}
    for n, ws in words.items():
        others = set().union(*(with_word[w] for w in ws)) - {n}
        far = [m for m in others if words[m] != ws and (n, m) not in together]
        if far:
            apart[n] = np.asarray(sorted(c for m in far for c in cols_of[m]), np.int64)
    return apart


def _described_together(city: CityGraphs, norm: list[str], kinds: set[str]
                        ) -> set[tuple[str, str]]:
    """Ordered pairs of kind spellings that describe one object of ``city``."""
    combos, _ = city.term_combos()
    pairs: set[tuple[str, str]] = set()
    for row in combos.tolist():
        seen = sorted({norm[t] for t in row if t >= 0} & kinds)
        pairs.update((a, b) for a in seen for b in seen if a != b)
    return pairs

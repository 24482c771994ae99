"""Lexical similarity of normalised labels, and how it joins the semantic cosine.

Semantic cosine alone is weak on proper names written in another spelling
("Karl-Wilhelm-Straße" against "Karl Wilhelm Strasse" is 0.63), so
:func:`combine_similarity` adds a lexical signal on normalised strings
(:func:`gotpr.labels.normalize.normalize_label`) that counts only for strong string
matches: ``sim = max(cos, lexical)`` where the lexical score is kept only at or above
:data:`LEXICAL_GATE`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rapidfuzz import fuzz, process

from gotpr.labels.normalize import normalize_label

#: Lexical scores below this are ignored by :func:`combine_similarity`.
LEXICAL_GATE = 0.85

#: Shortest normalised label (characters, spaces excluded) allowed a partial
#: (substring) match, and a token-subset match.
_MIN_PARTIAL_CHARS = 5
_MIN_SUBSET_CHARS = 3


def lexical_similarity(labels_a: Sequence[str], labels_b: Sequence[str]) -> np.ndarray:
    """String similarity of normalised labels, ``(n, m)`` float32 in [0, 1].

    The best of: whole-string ratio (spelling variants), token-sort ratio
    (word order), and token-subset and substring ratios (partial names),
    the last two scaled by ``0.75 + 0.25 * coverage`` where coverage is the
    shorter label's share of the longer one's characters, so "Sparkasse"
    against "Sparkasse Karlsruhe" stays high but a single word inside a long
    name does not reach :data:`LEXICAL_GATE`. The subset and substring
    ratios are computed only where they reach the gate themselves (faster;
    below it they could not count anyway). Equal normalised labels score 1;
    scores below the gate are returned as 0 (they never count).
    """
    return lexical_similarity_normalized(
        [normalize_label(s) for s in labels_a], [normalize_label(s) for s in labels_b]
    )


def lexical_similarity_normalized(na: Sequence[str], nb: Sequence[str], *,
                                  partial: bool = True) -> np.ndarray:
    """:func:`lexical_similarity` of labels already passed through :func:`normalize_label`.

    Lets a caller that compares many queries against one fixed label set
    (a city's map labels) normalise that set once. Without ``partial`` the substring
    ratio is left out: two street cores sharing a word ("obere land", "untere land")
    align on it.
    """
    if not na or not nb:
        return np.zeros((len(na), len(nb)), dtype=np.float32)

    def cd(scorer, cutoff: float | None = None) -> np.ndarray:
        out = process.cdist(na, nb, scorer=scorer, dtype=np.float32, score_cutoff=cutoff)
        return out / 100.0

    la = np.array([len(s.replace(" ", "")) for s in na], dtype=np.float32)[:, None]
    lb = np.array([len(s.replace(" ", "")) for s in nb], dtype=np.float32)[None, :]
    short = np.minimum(la, lb)
    coverage = short / np.maximum(np.maximum(la, lb), 1.0)
    penalty = 0.75 + 0.25 * coverage
    # Only scores at or above the gate ever count (combine_similarity), so every scorer
    # may stop early below it.
    gate = 100 * LEXICAL_GATE
    lex = np.maximum(cd(fuzz.ratio, gate), cd(fuzz.token_sort_ratio, gate))
    # Scaled by penalty <= 1, these can pass the gate only from above it.
    subset = cd(fuzz.token_set_ratio, 100 * LEXICAL_GATE) * penalty
    lex = np.maximum(lex, np.where(short >= _MIN_SUBSET_CHARS, subset, 0.0))
    if partial:
        part = cd(fuzz.partial_ratio, 100 * LEXICAL_GATE) * penalty
        lex = np.maximum(lex, np.where(short >= _MIN_PARTIAL_CHARS, part, 0.0))
    equal = np.array(na, dtype=object)[:, None] == np.array(nb, dtype=object)[None, :]
    lex = np.where(equal, 1.0, lex)
    empty = (la == 0) | (lb == 0)
    return np.where(empty, 0.0, lex).astype(np.float32)


def combine_similarity(semantic: np.ndarray, lexical: np.ndarray) -> np.ndarray:
    """``max(semantic, lexical)`` where lexical counts only at or above the gate."""
    gated = np.where(lexical >= LEXICAL_GATE, lexical, 0.0)
    return np.clip(np.maximum(semantic, gated), -1.0, 1.0).astype(np.float32)

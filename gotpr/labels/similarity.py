"""Label similarity against one city's labels, with the caches a query session keeps.

``sim(text_labels, map_labels)`` is the ``(n, m)`` matrix every structured method reads:
the semantic cosine of the label vectors joined with the gated lexical score
(:func:`gotpr.labels.lexical.combine_similarity`). Against the city's own labels (the
list the retriever passes on every query) the map side is embedded and normalised once
and each text label's lexical row is kept, since every query compares against the same
map labels.
"""

from __future__ import annotations

import numpy as np

from gotpr.labels.lexical import combine_similarity, lexical_similarity_normalized
from gotpr.labels.lexicon import TermLexicon
from gotpr.labels.normalize import normalize_label
from gotpr.labels.vectors import LabelVectors


class Similarity:
    """Label similarity with a per-city vector cache (only unseen labels are embedded).

    The city's own labels are embedded and normalised once, since every query
    is compared against the same distinct map labels.
    """

    #: Lexical rows kept per session (each ``len(map_labels)`` floats).
    LEX_CACHE = 2048

    def __init__(self, vectors: LabelVectors, map_labels=None):
        self.vectors = vectors
        self._lex_rows: dict[str, np.ndarray] = {}
        self.lexicon: TermLexicon | None = None
        self._map_ref = map_labels  # callers pass the same list object on every query
        self._map_labels = list(map_labels) if map_labels is not None else None
        if self._map_labels is not None:
            self._map_matrix = vectors.vectors(self._map_labels)
            self._map_norm = [normalize_label(s) for s in self._map_labels]

    def use_lexicon(self, lexicon: TermLexicon | None) -> bool:
        """Take the city's own terms' lexical rows from ``lexicon`` (computed at build time,
        stored with the cell index) if it was written for these map labels."""
        fits = (lexicon is not None and self._map_labels is not None
                and lexicon.terms == self._map_norm)
        self.lexicon = lexicon if fits else None
        return fits

    def __call__(self, text_labels, map_labels) -> np.ndarray:
        text_norm = [normalize_label(s) for s in text_labels]
        own = self._map_labels is not None and (
            map_labels is self._map_ref or list(map_labels) == self._map_labels)
        if not own:
            semantic = self.vectors.semantic_similarity(text_labels, map_labels)
            right_norm = [normalize_label(s) for s in map_labels]
            return combine_similarity(
                semantic, lexical_similarity_normalized(text_norm, right_norm))
        # (map @ text.T).T: the same dot products (equal to the bit on the Sydney patch's
        # queries) in ~0.15 instead of ~0.25 ms, BLAS running faster with the long side
        # as rows than with a transposed view on the right.
        semantic = np.ascontiguousarray(
            (self._map_matrix @ self.vectors.vectors(text_labels).T).T)
        right_norm = self._map_norm
        # Against the city's own terms: people reuse words ("bus stop", "street"), so
        # each normalised text label's lexical row is computed once per session.
        missing = [t for t in dict.fromkeys(text_norm) if t not in self._lex_rows]
        if missing:
            if len(self._lex_rows) + len(missing) > self.LEX_CACHE:
                self._lex_rows.clear()
            if self.lexicon is not None:
                known = {t: self.lexicon.row(t) for t in missing}
                self._lex_rows.update((t, row) for t, row in known.items() if row is not None)
                missing = [t for t in missing if known[t] is None]
            if missing:
                fresh = lexical_similarity_normalized(missing, right_norm)
                self._lex_rows.update(zip(missing, fresh, strict=True))
        lexical = np.stack([self._lex_rows[t] for t in text_norm]) if text_norm else \
            np.zeros((0, len(right_norm)), np.float32)
        return combine_similarity(semantic, lexical)

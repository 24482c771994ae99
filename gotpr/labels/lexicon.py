"""The city's own terms' lexical rows, computed at build time and stored with the index."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gotpr.labels.lexical import lexical_similarity_normalized

#: File name, inside a cell index folder, of the city's term-by-term lexical rows.
TERM_LEXICAL_FILE = "term_lexical.npz"
_TERM_LEXICAL_FORMAT = "gotpr-term-lexical/1"


class TermLexicon:
    """Lexical rows (:func:`lexical_similarity_normalized`) of a city's own terms, sparse.

    People reuse the map's words ("cafe", "bus stop", "church"), and one such row costs
    about 1 ms (rapidfuzz's token-set and partial ratios over every term), paid by the
    first query that names the word. Computed at build time (:meth:`to_bytes`, stored
    with the cell index), a text label whose normalised form is a term gets its row
    from here, exactly as computed. Rows are gated, so mostly zero: kept sparse.
    ``terms`` are the normalised labels the rows' columns stand for.
    """

    def __init__(self, terms: Sequence[str], rows: Sequence[str], indptr: np.ndarray,
                 indices: np.ndarray, data: np.ndarray):
        self.terms = list(terms)
        self._slot = {t: i for i, t in enumerate(rows)}
        self._indptr, self._indices, self._data = indptr, indices, data

    #: Rows stored at most: each costs ~1 us per term to build, so a big city's build
    #: stays linear in its terms; the commonest words are the ones people reuse.
    MAX_ROWS = 2000

    @classmethod
    def build(cls, norm_terms: Sequence[str], frequency: Sequence[float] | None = None,
              chunk: int = 256) -> TermLexicon:
        """The rows of the distinct terms against ``norm_terms`` (normalised labels).

        With more than :attr:`MAX_ROWS` distinct terms, only the most frequent by
        ``frequency`` (one value per term, e.g. its cell count) get a row.
        """
        norm_terms = list(norm_terms)
        rows = list(dict.fromkeys(norm_terms))
        if len(rows) > cls.MAX_ROWS:
            best: dict[str, float] = {}
            for t, f in zip(norm_terms, frequency if frequency is not None
                            else [0.0] * len(norm_terms), strict=True):
                best[t] = max(best.get(t, f), f)
            rows = sorted(rows, key=lambda t: -best[t])[:cls.MAX_ROWS]  # stable: first seen
        indptr, indices, data = [np.zeros(1, np.int64)], [], []
        end = 0
        for start in range(0, len(rows), chunk):
            block = lexical_similarity_normalized(rows[start:start + chunk], norm_terms)
            r, c = np.nonzero(block)
            counts = np.bincount(r, minlength=block.shape[0])
            indptr.append(end + np.cumsum(counts))
            end += int(counts.sum())
            indices.append(c.astype(np.int32))
            data.append(block[r, c])
        return cls(norm_terms, rows, np.concatenate(indptr),
                   np.concatenate(indices) if indices else np.zeros(0, np.int32),
                   np.concatenate(data) if data else np.zeros(0, np.float32))

    def row(self, norm_label: str) -> np.ndarray | None:
        """The dense ``(len(terms),)`` row of a normalised label, or None if not a term."""
        slot = self._slot.get(norm_label)
        if slot is None:
            return None
        lo, hi = self._indptr[slot], self._indptr[slot + 1]
        out = np.zeros(len(self.terms), np.float32)
        out[self._indices[lo:hi]] = self._data[lo:hi]
        return out

    def to_bytes(self) -> bytes:
        """``.npz`` contents (for the cell index's attachments)."""
        rows = sorted(self._slot, key=self._slot.get)
        buf = io.BytesIO()
        np.savez_compressed(buf, format=np.array(_TERM_LEXICAL_FORMAT),
                 terms=np.array(self.terms, str),
                 rows=np.array(rows, str), indptr=self._indptr, indices=self._indices,
                 data=self._data)
        return buf.getvalue()

    @classmethod
    def load(cls, path: Path) -> TermLexicon | None:
        """Read :meth:`to_bytes` output; None when missing or unreadable (rows are then
        computed on first use). Whether it fits a city's terms is the caller's check
        (:meth:`gotpr.labels.similarity.Similarity.use_lexicon`)."""
        try:
            with np.load(path, allow_pickle=False) as f:
                if str(f["format"]) != _TERM_LEXICAL_FORMAT:
                    return None
                return cls(f["terms"].tolist(), f["rows"].tolist(), f["indptr"], f["indices"],
                           f["data"])
        except (OSError, ValueError, KeyError):
            return None

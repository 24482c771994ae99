"""BM25 keyword baseline over each cell's names and tag values.

Okapi BM25 on a sparse document-term matrix: every (cell, term) weight is
computed once at build time, so a query is a sum of a few sparse columns,
fast enough for 100k cells. IDF is the non-negative Lucene form
``ln(1 + (N - df + 0.5) / (df + 0.5))``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from gotpr.errors import GotprError
from gotpr.retrieval.labels import normalize_label

#: Function words of English descriptions that never name a place.
_STOPWORDS = frozenset(
    """a an the and or of to in on at by for with from is are am be there here
    i im me my we our you your it its this that these those some any one
    what which who where can see stand standing located near next""".split()
)

_SPLIT = re.compile(r"[^0-9a-z]+")


def tokenize(text: str) -> list[str]:
    """Keyword tokens of ``text``: normalised as labels are, stopwords dropped.

    Uses :func:`gotpr.retrieval.labels.normalize_label` (lowercase ASCII, accents
    stripped, ``-straße`` read as street, hyphens and underscores split), so a
    query "Karl Wilhelm Strasse" and a map name "Karl-Wilhelm-Straße" share
    their tokens. Idempotent on its own output.
    """
    text = text.replace("_", " ")
    return [t for t in _SPLIT.split(normalize_label(text)) if t and t not in _STOPWORDS]


def _doc_tokens(doc: str | Iterable[str]) -> list[str]:
    if isinstance(doc, str):
        return tokenize(doc)
    return [tok for part in doc for tok in tokenize(str(part))]


@dataclass
class BM25Index:
    """Okapi BM25 index of cells.

    Attributes
    ----------
    cell_ids
        Cell id of each document row.
    vocab
        Term to column index.
    weights
        ``(n_terms, n_docs)`` CSR matrix of per-term BM25 contributions.
    """

    cell_ids: np.ndarray
    vocab: dict[str, int]
    weights: sp.csr_matrix
    k1: float = 1.2
    b: float = 0.75

    @classmethod
    def build(
        cls,
        cell_ids: Sequence,
        docs: Sequence[str | Sequence[str]],
        k1: float = 1.2,
        b: float = 0.75,
    ) -> BM25Index:
        """Index ``docs`` (one per cell: its names and tag values).

        Parameters
        ----------
        cell_ids
            One id per document.
        docs
            Each a list of strings (names, tag values such as ``fast_food``)
            or one string; every string is passed through :func:`tokenize`.
        k1, b
            BM25 term-frequency saturation and length normalisation.
        """
        if len(cell_ids) != len(docs):
            raise GotprError(f"BM25Index.build: {len(cell_ids)} cell ids but {len(docs)} docs")
        vocab: dict[str, int] = {}
        rows: list[int] = []
        cols: list[int] = []
        for d, doc in enumerate(docs):
            for tok in _doc_tokens(doc):
                rows.append(vocab.setdefault(tok, len(vocab)))
                cols.append(d)
        n_docs, n_terms = len(docs), len(vocab)
        tf = sp.coo_matrix(
            (np.ones(len(rows), dtype=np.float32), (rows, cols)), shape=(n_terms, n_docs)
        ).tocsr()
        tf.sum_duplicates()
        doc_len = np.asarray(tf.sum(axis=0)).ravel()
        avg_len = float(doc_len.mean()) if n_docs and doc_len.mean() > 0 else 1.0
        df = np.diff(tf.indptr).astype(np.float64)
        idf = np.log1p((n_docs - df + 0.5) / (df + 0.5))
        tf = tf.tocoo()
        norm = k1 * (1.0 - b + b * doc_len[tf.col] / avg_len)
        data = idf[tf.row] * tf.data * (k1 + 1.0) / (tf.data + norm)
        weights = sp.csr_matrix(
            (data.astype(np.float32), (tf.row, tf.col)), shape=(n_terms, n_docs)
        )
        return cls(np.asarray(cell_ids), vocab, weights, k1, b)

    def __len__(self) -> int:
        return len(self.cell_ids)

    def scores(self, query_tokens: str | Sequence[str]) -> np.ndarray:
        """BM25 score of every document for the query, ``(n_docs,)`` float32."""
        tokens = _doc_tokens(query_tokens)
        rows = [self.vocab[t] for t in tokens if t in self.vocab]
        out = np.zeros(len(self.cell_ids), dtype=np.float32)
        if not rows:
            return out
        terms, counts = np.unique(rows, return_counts=True)
        out += np.asarray(
            self.weights[terms].T @ counts.astype(np.float32), dtype=np.float32
        ).ravel()
        return out

    def search(
        self, query_tokens: str | Sequence[str], k: int = 10
    ) -> tuple[np.ndarray, np.ndarray]:
        """Top ``k`` cells for a query.

        Parameters
        ----------
        query_tokens
            Query tokens (re-tokenized, so raw words are fine) or a string.
        k
            How many cells to return (fewer when the index is smaller).

        Returns
        -------
        cell_ids, scores
            Best first; ties (zero scores included) in index order.
        """
        scores = self.scores(query_tokens)
        k = min(max(int(k), 0), len(scores))
        if k == 0:
            return self.cell_ids[:0], scores[:0]
        if k < len(scores):
            kth = np.partition(scores, len(scores) - k)[len(scores) - k]
            above = np.flatnonzero(scores > kth)
            tied = np.flatnonzero(scores == kth)[: k - len(above)]
            top = np.concatenate([above, tied])
        else:
            top = np.arange(len(scores))
        top = top[np.lexsort((top, -scores[top]))]
        return self.cell_ids[top], scores[top]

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
from gotpr.labels.normalize import normalize_label

#: Function words of English descriptions that never name a place.
_STOPWORDS = frozenset(
    """a an the and or of to in on at by for with from is are am be there here
    i im me my we our you your it its this that these those some any one
    what which who where can see stand standing located near next""".split()
)

_SPLIT = re.compile(r"[^0-9a-z]+")


def tokenize(text: str) -> list[str]:
    """Keyword tokens of ``text``: normalised as labels are, stopwords dropped.

    Uses :func:`gotpr.labels.normalize.normalize_label` (lowercase ASCII, accents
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
        return cls._from_tf(cell_ids, vocab, tf, k1, b)

    @classmethod
    def build_from_parts(
        cls,
        cell_ids: Sequence,
        occ_doc: np.ndarray,
        occ_part: np.ndarray,
        part_tokens: Sequence[Sequence[str]],
        k1: float = 1.2,
        b: float = 0.75,
    ) -> BM25Index:
        """:meth:`build` for documents made of shared parts, each tokenized once.

        Document ``d`` is the concatenation of ``part_tokens[occ_part[i]]`` over the
        occurrences ``i`` with ``occ_doc[i] == d``, in order of ``i`` (``occ_doc`` sorted):
        a cell is a sequence of node descriptors, and a city's 12,000 nodes share a
        thousand of them. The result equals :meth:`build` on those documents (the same
        vocabulary ids, in order of first appearance, and the same weights), in sparse
        products instead of a Python loop over every token. ``part_tokens`` must be
        :func:`tokenize` output.
        """
        occ_doc = np.asarray(occ_doc, np.int64)
        occ_part = np.asarray(occ_part, np.int64)
        n_docs, n_parts = len(cell_ids), len(part_tokens)
        if len(occ_doc) and (np.any(np.diff(occ_doc) < 0) or occ_doc[-1] >= n_docs):
            raise GotprError("BM25Index.build_from_parts: occurrences out of document order")
        # Each token's first appearance in the concatenated stream: the earliest occurrence
        # of any part holding it, then its place inside that part.
        first_occ = np.full(n_parts, np.iinfo(np.int64).max, np.int64)
        np.minimum.at(first_occ, occ_part, np.arange(len(occ_part), dtype=np.int64))
        first: dict[str, tuple[int, int]] = {}
        for p, toks in enumerate(part_tokens):
            if first_occ[p] == np.iinfo(np.int64).max:
                continue  # a part no document holds
            for j, tok in enumerate(toks):
                key = (int(first_occ[p]), j)
                if tok not in first or key < first[tok]:
                    first[tok] = key
        vocab = {tok: i for i, tok in enumerate(sorted(first, key=first.__getitem__))}
        pr = [p for p, toks in enumerate(part_tokens) for tok in toks if tok in vocab]
        pc = [vocab[tok] for toks in part_tokens for tok in toks if tok in vocab]
        tokens_of = sp.csr_matrix((np.ones(len(pr), np.float32), (pr, pc)),
                                  shape=(n_parts, len(vocab)))
        parts_of = sp.csr_matrix((np.ones(len(occ_part), np.float32), (occ_part, occ_doc)),
                                 shape=(n_parts, n_docs))
        tf = (tokens_of.T @ parts_of).tocsr()
        tf.sum_duplicates()
        tf.eliminate_zeros()
        tf.sort_indices()
        return cls._from_tf(cell_ids, vocab, tf, k1, b)

    @classmethod
    def _from_tf(cls, cell_ids, vocab: dict[str, int], tf: sp.csr_matrix, k1: float,
                 b: float) -> BM25Index:
        """The index of a ``(n_terms, n_docs)`` term-frequency matrix (canonical CSR)."""
        n_terms, n_docs = tf.shape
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

"""The BM25 documents of a city's cells, and the indexes built over them.

Two documents per cell: its nodes' names and tag values (what the ``bm25`` baseline
reads), and every descriptor of its nodes (the lexical signal inside ``hybrid``). The
indexes are built from shared parts (each distinct text tokenized once); the plain
document lists are kept because tests hold the fast builds equal to them.
"""

from __future__ import annotations

import numpy as np

from gotpr.retrieval.bm25 import BM25Index, tokenize
from gotpr.scene.citygraphs import CityGraphs


def term_documents(city: CityGraphs, term_tokens: list[list[str]]) -> list[list[str]]:
    """Per cell, the tokens of every descriptor of its nodes (names, kinds, details).

    The lexical signal inside ``hybrid``: richer than :func:`cell_documents`, so "an
    italian restaurant" and "a catholic church" find their words in the map.
    ``term_tokens`` are the tokens of each of ``city.terms``.
    """
    docs: list[list[str]] = []
    for row in range(len(city)):
        idx = city.term_idx[row]
        docs.append([tok for t in idx[idx >= 0].tolist() for tok in term_tokens[t]])
    return docs


def cell_documents(city: CityGraphs) -> list[list[str]]:
    """Per cell, the tokens of its names and tag values (the BM25 documents)."""
    docs: list[list[str]] = [[] for _ in range(len(city))]
    rows = city.row_of(city.nodes["cell_id"].to_numpy())
    for r, text in zip(rows, node_words(city).tolist(), strict=True):
        docs[r].extend(tokenize(text))
    return docs


def node_words(city: CityGraphs):
    """Each node's name, tag value and label, as one text (what ``bm25`` reads)."""
    return (city.nodes["name"].fillna("") + " " + city.nodes["tag_value"].fillna("")
            .str.replace("_", " ") + " " + city.nodes["label"].fillna(""))


def term_index(city: CityGraphs, term_tokens: list[list[str]]) -> BM25Index:
    """``BM25Index.build`` over :func:`term_documents`, each term tokenized once.

    A cell's document is its nodes' descriptors in layout order (``term_idx`` row-major).
    """
    rows, _, _ = np.nonzero(city.term_idx >= 0)
    terms = city.term_idx[city.term_idx >= 0]
    return BM25Index.build_from_parts(np.arange(len(city)), rows, terms, term_tokens)


def cell_index(city: CityGraphs) -> BM25Index:
    """``BM25Index.build`` over :func:`cell_documents`, each distinct node text tokenized
    once (nodes sorted by cell come in document order)."""
    rows = city.row_of(city.nodes["cell_id"].to_numpy())
    texts, part = np.unique(node_words(city).to_numpy(object), return_inverse=True)
    return BM25Index.build_from_parts(np.arange(len(city)), rows, part.ravel(),
                                      [tokenize(t) for t in texts.tolist()])

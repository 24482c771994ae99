"""Candidate index: one L2-normalised vector per cell, searched by cosine similarity.

Two backends share one interface (``build`` / ``search`` / ``save`` / ``load``):

- :class:`gotpr.retrieval.faiss_index.CellIndex` keeps a FAISS index in memory
  and saves it as three files, ``index.faiss`` (the FAISS index), ``ids.npy``
  (row position -> cell id) and ``index.json`` (backend, kind, d, n, params).
- :class:`gotpr.retrieval.milvus_index.MilvusCellIndex` stores the vectors in
  Milvus (the optional ``[milvus]`` extra), embedded as Milvus Lite or on a
  Milvus server.

This module is the factory above both: :func:`open_index` reads ``index.json``
and opens whichever backend wrote it (importing that backend only then). What
both share (the input checks, ``index.json``, the kinds) is the private
``_indexmeta`` module below them; its public names are re-exported here.

Vectors are L2-normalised on the way in (cell vectors at build time, query
vectors at search time), so the inner product FAISS returns is the cosine
similarity, the same number Milvus returns for its ``COSINE`` metric.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from gotpr.errors import GotprError
from gotpr.retrieval._indexmeta import (
    KINDS,
    META_FILE,
    base_meta,
    check_ids,
    check_k,
    check_queries,
    normalise,
    read_meta,
    write_meta,
)

if TYPE_CHECKING:
    from gotpr.retrieval.faiss_index import CellIndex
    from gotpr.retrieval.milvus_index import MilvusCellIndex

__all__ = ["KINDS", "META_FILE", "base_meta", "check_ids", "check_k", "check_queries",
           "normalise", "open_index", "read_meta", "write_meta"]

#: ``backend`` of ``index.json`` -> (module, class) that reads it.
_BACKENDS = {
    "faiss": ("gotpr.retrieval.faiss_index", "CellIndex"),
    "milvus": ("gotpr.retrieval.milvus_index", "MilvusCellIndex"),
}


def open_index(directory: str | os.PathLike) -> CellIndex | MilvusCellIndex:
    """Open a saved index with the backend named in its ``index.json``.

    Raises
    ------
    NotBuiltError
        If nothing has been saved at ``directory``.
    GotprError
        If ``index.json`` names an unknown backend or a file is corrupt.
    """
    import importlib

    meta = read_meta(directory)
    backend = _BACKENDS.get(meta["backend"])
    if backend is None:
        raise GotprError(
            f"{Path(directory) / META_FILE} names unknown backend {meta['backend']!r}; "
            f"expected one of {', '.join(_BACKENDS)}"
        )
    module, name = backend
    return getattr(importlib.import_module(module), name).load(directory)

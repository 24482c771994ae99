"""The FAISS backend of the candidate index: :class:`CellIndex`, and its build-time tuning.

:class:`CellIndex` keeps a FAISS index in memory and saves it as three files,
``index.faiss`` (the FAISS index), ``ids.npy`` (row position -> cell id) and
``index.json`` (backend, kind, d, n, params; see :mod:`gotpr.retrieval.index`; what
it shares with the Milvus backend is the private ``_indexmeta``).

Index kinds (``kind=`` of :meth:`CellIndex.build`)
--------------------------------------------------
``"flat"``
    ``IndexFlatIP``: exact brute force. ``"auto"`` picks it up to
    :data:`FLAT_MAX` (100,000) vectors: up to there an exact scan on one thread is
    fast enough for an interactive query (docs/index-benchmark.md).
``"ivf"``
    ``IndexIVFFlat`` (inner product) with ``nlist = 4 * sqrt(n)`` lists, capped at
    ``n / 39`` so k-means has the 39 points per centroid FAISS asks for, trained
    on at most ``39 * nlist`` sampled vectors with 10 k-means iterations.
    ``"auto"`` picks it above :data:`FLAT_MAX`: it builds faster than HNSW and
    needs little memory beyond the raw vectors.
``"hnsw"``
    ``IndexHNSWFlat`` (inner product), ``M = 32``, ``efConstruction = 64``.

The search-time knob of the approximate kinds (``nprobe`` for IVF, ``efSearch``
for HNSW) is tuned at build time: the smallest value on a doubling ladder whose
recall@10 against exact search reaches ``target_recall`` (default 0.98) on a
sample of tuning queries (256 sampled cell vectors, or ``tune_queries`` when the
caller has real query vectors). The chosen value, the recall it measured and the
ladder are written to ``index.json`` under ``params``. The measured recall of
each kind on random, clustered and tiled vectors, and why ``"auto"`` uses IVF
above :data:`FLAT_MAX`, are in ``docs/index-benchmark.md``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import faiss
import numpy as np

from gotpr.errors import GotprError, NotBuiltError
from gotpr.retrieval._indexmeta import (
    HNSW_EF_CONSTRUCTION,
    HNSW_M,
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
from gotpr.store.atomic import atomic_dir

#: ``kind="auto"`` uses exact flat search up to this many vectors.
FLAT_MAX = 100_000

#: Recall@10 the build-time tuning of nprobe / efSearch aims for.
_TARGET_RECALL = 0.98

#: Number of cell vectors sampled as tuning queries when none are given.
_TUNE_QUERIES = 256

#: Batches smaller than this search on one OpenMP thread: on a busy host the fan-out
#: and barrier of a parallel region cost far more than the scan itself.
_SINGLE_THREAD_BELOW = 16

_INDEX_FILE = "index.faiss"
_IDS_FILE = "ids.npy"


def recall_at_k(found: np.ndarray, truth: np.ndarray) -> float:
    """Mean share of each row of ``truth`` that appears in the same row of ``found``."""
    hits = sum(len(set(f.tolist()) & set(t.tolist())) for f, t in zip(found, truth, strict=True))
    return hits / truth.size


def exact_neighbours(queries: np.ndarray, vectors: np.ndarray, k: int) -> np.ndarray:
    """Row positions of the exact top-``k`` inner-product neighbours (blocked, no n*m matrix)."""
    _, pos = faiss.knn(queries, vectors, k, metric=faiss.METRIC_INNER_PRODUCT)
    return pos


def _ladder(start: int, stop: int) -> list[int]:
    values, v = [], start
    while v < stop:
        values.append(v)
        v *= 2
    values.append(stop)
    return values


class CellIndex:
    """FAISS index over cell vectors with a cell-id mapping.

    Use :meth:`build` or :meth:`load`; the constructor is for those two.

    Attributes
    ----------
    kind : str
        ``"flat"``, ``"ivf"`` or ``"hnsw"``.
    d, n : int
        Vector dimension and number of cells.
    params : dict
        Build and search parameters (written to ``index.json``).
    """

    backend = "faiss"

    def __init__(self, index: faiss.Index, ids: np.ndarray, kind: str, params: dict[str, Any]):
        self._index = index
        self._ids = ids
        self.kind = kind
        self.params = params
        self.d = int(index.d)
        self.n = int(index.ntotal)
        self._search_params = self._make_search_params()

    # ----------------------------------------------------------------- build

    @classmethod
    def build(
        cls,
        vectors: np.ndarray,
        cell_ids: np.ndarray,
        kind: str = "auto",
        *,
        target_recall: float = _TARGET_RECALL,
        tune_queries: np.ndarray | None = None,
        seed: int = 0,
    ) -> CellIndex:
        """Build an index over ``vectors`` (one row per cell).

        Parameters
        ----------
        vectors : numpy.ndarray
            ``(n, d)`` cell vectors; normalised to unit length here.
        cell_ids : numpy.ndarray
            ``(n,)`` unique integer ids returned by :meth:`search`.
        kind : {"auto", "flat", "ivf", "hnsw"}
            Index type; ``"auto"`` is flat up to :data:`FLAT_MAX` vectors, IVF above.
        target_recall : float
            Recall@10 against exact search that tuning of nprobe / efSearch aims for.
        tune_queries : numpy.ndarray, optional
            ``(m, d)`` realistic query vectors for the tuning; default: sampled cells.
        seed : int
            Seed for the k-means sample and the tuning sample.

        Returns
        -------
        CellIndex
        """
        if kind not in KINDS:
            raise GotprError(f"unknown index kind {kind!r}; choose one of {', '.join(KINDS)}")
        x = normalise(vectors, "cell vectors")
        n, d = x.shape
        ids = check_ids(cell_ids, n)
        if kind == "auto":
            kind = "flat" if n <= FLAT_MAX else "ivf"
        rng = np.random.default_rng(seed)
        params: dict[str, Any] = {"metric": "inner_product", "normalised": True}
        if kind == "flat":
            index = faiss.IndexFlatIP(d)
        elif kind == "ivf":
            index = cls._build_ivf(x, rng, params)
        else:
            index = faiss.IndexHNSWFlat(d, HNSW_M, faiss.METRIC_INNER_PRODUCT)
            index.hnsw.efConstruction = HNSW_EF_CONSTRUCTION
            params.update(M=HNSW_M, efConstruction=HNSW_EF_CONSTRUCTION)
        index.add(x)
        out = cls(index, ids, kind, params)
        if kind != "flat":
            out._tune(x, tune_queries, target_recall, rng)
        return out

    @staticmethod
    def _build_ivf(x: np.ndarray, rng: np.random.Generator, params: dict[str, Any]):
        n, d = x.shape
        nlist = max(1, min(round(4 * math.sqrt(n)), n // 39))
        quantizer = faiss.IndexFlatIP(d)
        index = faiss.IndexIVFFlat(quantizer, d, nlist, faiss.METRIC_INNER_PRODUCT)
        index.cp.niter = 10
        index.cp.seed = int(rng.integers(2**31))
        n_train = min(n, 39 * nlist)
        sample = x if n_train == n else x[np.sort(rng.choice(n, n_train, replace=False))]
        index.train(sample)  # the faiss wrapper keeps a reference to the quantizer
        params.update(nlist=nlist, n_train=n_train, kmeans_iter=10)
        return index

    def _tune(self, x, tune_queries, target_recall, rng) -> None:
        if tune_queries is None:
            m = min(_TUNE_QUERIES, self.n)
            queries = x[np.sort(rng.choice(self.n, m, replace=False))]
            source = "sampled cells"
        else:
            queries = check_queries(tune_queries, self.d)
            source = "caller queries"
        k = min(10, self.n)
        truth = exact_neighbours(queries, x, k)
        if self.kind == "ivf":
            name, ladder = "nprobe", _ladder(1, self.params["nlist"])
        else:
            name, ladder = "efSearch", _ladder(16, max(16, min(4096, self.n)))
        tried = {}
        for value in ladder:
            self.params[name] = value
            self._search_params = self._make_search_params()
            _, pos = self._raw_search(queries, k)
            tried[value] = round(recall_at_k(pos, truth), 4)
            if tried[value] >= target_recall:
                break
        self.params.update(
            tuned_recall_at_10=tried[self.params[name]],
            target_recall=target_recall,
            tune_queries=f"{len(queries)} {source}",
            tune_ladder={str(key): val for key, val in tried.items()},
        )

    # ----------------------------------------------------------------- search

    def _make_search_params(self):
        if self.kind == "ivf":
            return faiss.SearchParametersIVF(nprobe=int(self.params.get("nprobe", 1)))
        if self.kind == "hnsw":
            return faiss.SearchParametersHNSW(efSearch=int(self.params.get("efSearch", 16)))
        return None

    def _raw_search(self, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        if len(q) < _SINGLE_THREAD_BELOW:
            threads = faiss.omp_get_max_threads()
            faiss.omp_set_num_threads(1)
            try:
                scores, pos = self._index.search(q, k, params=self._search_params)
            finally:
                faiss.omp_set_num_threads(threads)
        else:
            scores, pos = self._index.search(q, k, params=self._search_params)
        missing = (pos < 0).any(axis=1)
        if missing.any():
            # an approximate search can come back short (too few vectors in the
            # probed lists); answer those rows exactly instead of returning -1
            rows = np.flatnonzero(missing)
            scores[rows], pos[rows] = self._exact_search(q[rows], k)
        return scores, pos

    def _exact_search(self, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        if self.kind == "ivf":
            params = faiss.SearchParametersIVF(nprobe=int(self._index.nlist))
            return self._index.search(q, k, params=params)
        if self.kind == "hnsw":
            return faiss.downcast_index(self._index.storage).search(q, k)
        return self._index.search(q, k)

    def search(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Top-``k`` cells per query by cosine similarity.

        Parameters
        ----------
        queries : numpy.ndarray
            ``(m, d)`` query vectors (a 1-D vector is one query); normalised here.
        k : int
            Number of candidates; clamped to the number of cells.

        Returns
        -------
        cell_ids : numpy.ndarray
            ``(m, min(k, n))`` int64 cell ids, best first; never -1.
        scores : numpy.ndarray
            ``(m, min(k, n))`` float32 cosine similarities.
        """
        q = check_queries(queries, self.d)
        k = check_k(k, self.n)
        scores, pos = self._raw_search(q, k)
        return self._ids[pos], scores

    # ----------------------------------------------------------------- persistence

    def meta(self) -> dict[str, Any]:
        """The ``index.json`` content of this index."""
        return {**base_meta(self), "faiss_version": faiss.__version__}

    def save(self, directory: str | os.PathLike, built_with: dict | None = None,
             attachments: dict[str, bytes] | None = None) -> Path:
        """Write ``index.faiss``, ``ids.npy`` and ``index.json`` to ``directory`` atomically.

        ``built_with`` (JSON values) goes into ``index.json`` as what made the vectors,
        e.g. the embedder checkpoint that queries must be embedded with. ``attachments``
        are further files (name -> contents) written in the same swap, such as the
        query encoder's weights, so they can never belong to another build.
        """
        directory = Path(directory).resolve()
        meta = self.meta() | ({"built_with": built_with} if built_with else {})
        reserved = {_INDEX_FILE, _IDS_FILE, META_FILE}
        for name in attachments or {}:
            if name in reserved or Path(name).name != name:
                raise ValueError(f"attachment name {name!r} is not a plain, free file name")
        with atomic_dir(directory) as tmp:
            faiss.write_index(self._index, str(tmp / _INDEX_FILE))
            np.save(tmp / _IDS_FILE, self._ids, allow_pickle=False)
            for name, data in (attachments or {}).items():
                (tmp / name).write_bytes(data)
            write_meta(tmp, meta)
        return directory

    @classmethod
    def load(cls, directory: str | os.PathLike, *, mmap: bool = False) -> CellIndex:
        """Open an index written by :meth:`save`.

        Parameters
        ----------
        directory : path
            The folder given to :meth:`save`.
        mmap : bool
            Map ``index.faiss`` read-only instead of reading it into memory.

        Raises
        ------
        NotBuiltError
            If the folder or one of its three files does not exist.
        GotprError
            If a file is unreadable or the files disagree with each other.
        """
        directory = Path(directory)
        meta = read_meta(directory)
        if meta["backend"] != cls.backend:
            raise GotprError(f"{directory} holds a {meta['backend']!r} index, not a FAISS one")
        for name in (_INDEX_FILE, _IDS_FILE):
            if not (directory / name).is_file():
                raise NotBuiltError(f"incomplete cell index at {directory}: {name} is missing")
        flags = faiss.IO_FLAG_MMAP | faiss.IO_FLAG_READ_ONLY if mmap else 0
        try:
            index = faiss.read_index(str(directory / _INDEX_FILE), flags)
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[-1] if str(exc).strip() else "unreadable"
            raise GotprError(f"corrupt cell index: {directory / _INDEX_FILE} ({first})") from exc
        try:
            ids = np.load(directory / _IDS_FILE, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise GotprError(f"corrupt cell index: {directory / _IDS_FILE} ({exc})") from exc
        if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
            raise GotprError(f"corrupt cell index: {_IDS_FILE} is not a 1-D integer array")
        if not (index.d == meta["d"] and index.ntotal == meta["n"] == ids.shape[0]):
            raise GotprError(
                f"corrupt cell index at {directory}: {_INDEX_FILE} has d={index.d} "
                f"n={index.ntotal}, {_IDS_FILE} has {ids.shape[0]} ids, "
                f"{META_FILE} says d={meta['d']} n={meta['n']}"
            )
        expected = {"flat": faiss.IndexFlat, "ivf": faiss.IndexIVF, "hnsw": faiss.IndexHNSW}
        if meta["kind"] not in expected or not isinstance(index, expected[meta["kind"]]):
            raise GotprError(
                f"corrupt cell index at {directory}: kind {meta['kind']!r} does not match "
                f"{type(index).__name__}"
            )
        return cls(index, ids.astype(np.int64), meta["kind"], dict(meta["params"]))

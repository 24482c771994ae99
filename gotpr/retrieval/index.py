"""Candidate index: one L2-normalised vector per cell, searched by cosine similarity.

Two backends share one interface (``build`` / ``search`` / ``save`` / ``load``):

- :class:`CellIndex` keeps a FAISS index in memory and saves it as three files,
  ``index.faiss`` (the FAISS index), ``ids.npy`` (row position -> cell id) and
  ``index.json`` (backend, kind, d, n, params).
- :class:`MilvusCellIndex` stores the vectors in Milvus. By default it runs
  Milvus Lite embedded in the process (``MilvusClient("<dir>/milvus.db")``);
  passing ``uri="http://host:19530"`` to :meth:`MilvusCellIndex.build` points the
  same code at a Milvus server for users who outgrow one machine.

:func:`open_index` reads ``index.json`` and opens whichever backend wrote it.

Vectors are L2-normalised on the way in (cell vectors at build time, query
vectors at search time), so the inner product FAISS returns is the cosine
similarity, the same number Milvus returns for its ``COSINE`` metric.

Index kinds (``kind=`` of :meth:`CellIndex.build`)
--------------------------------------------------
``"flat"``
    ``IndexFlatIP``: exact brute force. ``"auto"`` picks it up to
    :data:`FLAT_MAX` (100,000) vectors; at d=128 one query over 100k vectors
    took 14 ms p50 on one thread of the shared 2-core host (0.2 ms at 10k).
``"ivf"``
    ``IndexIVFFlat`` (inner product) with ``nlist = 4 * sqrt(n)`` lists, capped at
    ``n / 39`` so k-means has the 39 points per centroid FAISS asks for, trained
    on at most ``39 * nlist`` sampled vectors with 10 k-means iterations.
    ``"auto"`` picks it above :data:`FLAT_MAX`: it builds several times faster
    than HNSW on two cores and needs little memory beyond the raw vectors.
``"hnsw"``
    ``IndexHNSWFlat`` (inner product), ``M = 32``, ``efConstruction = 64``.

The search-time knob of the approximate kinds (``nprobe`` for IVF, ``efSearch``
for HNSW) is tuned at build time: the smallest value on a doubling ladder whose
recall@10 against exact search reaches ``target_recall`` (default 0.98) on a
sample of tuning queries (256 sampled cell vectors, or ``tune_queries`` when the
caller has real query vectors). The chosen value, the recall it measured and the
ladder are written to ``index.json`` under ``params``.

Measured (recall@10 vs flat on 200 held-out queries near random cells, d=128):

====================================  ================================  =====
data                                  tuned parameters                  R@10
====================================  ================================  =====
20k isotropic random (no structure)   IVF nlist 512: nprobe 512 (all)   1.000
20k isotropic random                  HNSW M 32: efSearch 256           0.987
20k around 400 centres                IVF nlist 512: nprobe 2           0.996
20k around 400 centres                HNSW M 32: efSearch 16            0.998
100k tiled (1000 cells x 100 copies)  IVF nlist 1265: nprobe 2          0.998
100k tiled                            HNSW M 32: efSearch 4096          0.945
1M tiled (1000 cells x 1000 copies)   IVF nlist 4000: nprobe 8          1.000
====================================  ================================  =====

HNSW degrades on tiled data (clusters of near-duplicates break its graph
navigation: 23 ms p50 at efSearch 4096 for 0.945), while IVF stays at
nprobe 2-8 and about 0.05-0.25 ms per query, which is why ``"auto"`` uses IVF
above :data:`FLAT_MAX`. Isotropic random vectors are IVF's worst case (tuning
then ends at nprobe = nlist, i.e. exact); real cell embeddings are clustered.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import weakref
from pathlib import Path
from typing import Any, Protocol

import faiss
import numpy as np

from gotpr.errors import GotprError, NotBuiltError
from gotpr.store.atomic import atomic_dir

#: Version of the on-disk layout written to ``index.json``.
FORMAT_VERSION = 1

#: ``kind="auto"`` uses exact flat search up to this many vectors.
FLAT_MAX = 100_000

#: HNSW graph degree and construction beam width.
HNSW_M = 32
HNSW_EF_CONSTRUCTION = 64

#: Recall@10 the build-time tuning of nprobe / efSearch aims for.
TARGET_RECALL = 0.98

#: Number of cell vectors sampled as tuning queries when none are given.
TUNE_QUERIES = 256

#: Batches smaller than this search on one OpenMP thread: on a busy 2-core host
#: the fan-out and barrier of a parallel region cost far more (p50 0.2 ms -> 16 ms
#: for one query over 10k flat vectors) than the scan itself.
SINGLE_THREAD_BELOW = 16

#: Milvus caps ``limit`` (top-k) at this value.
MILVUS_MAX_K = 16_384

INDEX_FILE = "index.faiss"
IDS_FILE = "ids.npy"
META_FILE = "index.json"
MILVUS_DB = "milvus.db"

_KINDS = ("auto", "flat", "ivf", "hnsw")


class VectorIndex(Protocol):
    """What both backends offer; retrieval code depends only on this."""

    kind: str
    d: int
    n: int

    def search(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(cell_ids, scores)``, each of shape ``(m, k)``, best first."""
        ...

    def save(self, directory: str | os.PathLike) -> Path:
        """Write the index to ``directory`` atomically and return it."""
        ...


# --------------------------------------------------------------------------- helpers


def normalise(vectors: np.ndarray, what: str = "vectors") -> np.ndarray:
    """Return a C-contiguous float32 copy of ``vectors`` with unit L2 rows.

    Parameters
    ----------
    vectors : numpy.ndarray
        Array of shape ``(n, d)`` (a 1-D array is taken as one row).
    what : str
        Name used in error messages ("cell vectors", "queries").

    Raises
    ------
    GotprError
        If the array is not 2-D, is empty, holds NaN/inf, or has a zero row.
    """
    arr = np.asarray(vectors)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise GotprError(f"{what} must be a non-empty 2-D array (n, d), got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise GotprError(f"{what} must be real numbers, got dtype {arr.dtype}")
    out = np.array(arr, dtype=np.float32, order="C", copy=True)
    if not np.isfinite(out).all():
        raise GotprError(f"{what} contain NaN or infinite values")
    norms = np.linalg.norm(out, axis=1)
    zero = np.flatnonzero(norms == 0)
    if zero.size:
        raise GotprError(f"{what} row {int(zero[0])} is all zeros and has no direction")
    out /= norms[:, None]
    return out


def _check_ids(cell_ids: np.ndarray, n: int) -> np.ndarray:
    ids = np.asarray(cell_ids)
    if ids.ndim != 1 or ids.shape[0] != n:
        raise GotprError(f"cell_ids must be 1-D, one per vector ({n}), got shape {ids.shape}")
    if not np.issubdtype(ids.dtype, np.integer):
        raise GotprError(f"cell_ids must be integers, got dtype {ids.dtype}")
    ids = ids.astype(np.int64)
    if np.unique(ids).size != n:
        raise GotprError("cell_ids must be unique")
    return ids


def _check_k(k: int, n: int) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise GotprError(f"k must be a positive integer, got {k!r}")
    return int(min(k, n))


def _check_queries(queries: np.ndarray, d: int) -> np.ndarray:
    q = normalise(queries, "queries")
    if q.shape[1] != d:
        raise GotprError(f"queries have dimension {q.shape[1]}, the index has {d}")
    return q


def recall_at_k(found: np.ndarray, truth: np.ndarray) -> float:
    """Mean share of each row of ``truth`` that appears in the same row of ``found``."""
    hits = sum(len(set(f.tolist()) & set(t.tolist())) for f, t in zip(found, truth, strict=True))
    return hits / truth.size


def exact_neighbours(queries: np.ndarray, vectors: np.ndarray, k: int) -> np.ndarray:
    """Row positions of the exact top-``k`` inner-product neighbours (blocked, no n*m matrix)."""
    _, pos = faiss.knn(queries, vectors, k, metric=faiss.METRIC_INNER_PRODUCT)
    return pos


def read_meta(directory: str | os.PathLike) -> dict[str, Any]:
    """Read and check ``index.json`` of a saved index.

    Raises
    ------
    NotBuiltError
        If the directory or its ``index.json`` does not exist.
    GotprError
        If ``index.json`` is not valid JSON or lacks a required key.
    """
    directory = Path(directory)
    path = directory / META_FILE
    if not directory.is_dir():
        raise NotBuiltError(f"no cell index at {directory}: the directory does not exist")
    if not path.is_file():
        raise NotBuiltError(f"no cell index at {directory}: {META_FILE} is missing")
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GotprError(f"corrupt cell index: {path} is not valid JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise GotprError(f"corrupt cell index: {path} does not hold a JSON object")
    missing = [key for key in ("backend", "kind", "d", "n", "params") if key not in meta]
    if missing:
        raise GotprError(f"corrupt cell index: {path} lacks {', '.join(missing)}")
    return meta


def _write_meta(directory: Path, meta: dict[str, Any]) -> None:
    text = json.dumps(meta, indent=2, sort_keys=True)
    (directory / META_FILE).write_text(text + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- FAISS backend


def _ladder(start: int, stop: int) -> list[int]:
    values, v = [], start
    while v < stop:
        values.append(v)
        v *= 2
    values.append(stop)
    return values


def _meta(index) -> dict[str, Any]:
    """The ``index.json`` fields both backends write."""
    return {"format_version": FORMAT_VERSION, "backend": index.backend, "kind": index.kind,
            "d": index.d, "n": index.n, "params": index.params}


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
        target_recall: float = TARGET_RECALL,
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
        if kind not in _KINDS:
            raise GotprError(f"unknown index kind {kind!r}; choose one of {', '.join(_KINDS)}")
        x = normalise(vectors, "cell vectors")
        n, d = x.shape
        ids = _check_ids(cell_ids, n)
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
            m = min(TUNE_QUERIES, self.n)
            queries = x[np.sort(rng.choice(self.n, m, replace=False))]
            source = "sampled cells"
        else:
            queries = _check_queries(tune_queries, self.d)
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
        if len(q) < SINGLE_THREAD_BELOW:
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
        q = _check_queries(queries, self.d)
        k = _check_k(k, self.n)
        scores, pos = self._raw_search(q, k)
        return self._ids[pos], scores

    # ----------------------------------------------------------------- persistence

    def meta(self) -> dict[str, Any]:
        """The ``index.json`` content of this index."""
        return {**_meta(self), "faiss_version": faiss.__version__}

    def save(self, directory: str | os.PathLike) -> Path:
        """Write ``index.faiss``, ``ids.npy`` and ``index.json`` to ``directory`` atomically."""

        directory = Path(directory).resolve()
        with atomic_dir(directory) as tmp:
            faiss.write_index(self._index, str(tmp / INDEX_FILE))
            np.save(tmp / IDS_FILE, self._ids, allow_pickle=False)
            _write_meta(tmp, self.meta())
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
        for name in (INDEX_FILE, IDS_FILE):
            if not (directory / name).is_file():
                raise NotBuiltError(f"incomplete cell index at {directory}: {name} is missing")
        flags = faiss.IO_FLAG_MMAP | faiss.IO_FLAG_READ_ONLY if mmap else 0
        try:
            index = faiss.read_index(str(directory / INDEX_FILE), flags)
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[-1] if str(exc).strip() else "unreadable"
            raise GotprError(f"corrupt cell index: {directory / INDEX_FILE} ({first})") from exc
        try:
            ids = np.load(directory / IDS_FILE, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise GotprError(f"corrupt cell index: {directory / IDS_FILE} ({exc})") from exc
        if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
            raise GotprError(f"corrupt cell index: {IDS_FILE} is not a 1-D integer array")
        if not (index.d == meta["d"] and index.ntotal == meta["n"] == ids.shape[0]):
            raise GotprError(
                f"corrupt cell index at {directory}: {INDEX_FILE} has d={index.d} "
                f"n={index.ntotal}, {IDS_FILE} has {ids.shape[0]} ids, "
                f"{META_FILE} says d={meta['d']} n={meta['n']}"
            )
        expected = {"flat": faiss.IndexFlat, "ivf": faiss.IndexIVF, "hnsw": faiss.IndexHNSW}
        if meta["kind"] not in expected or not isinstance(index, expected[meta["kind"]]):
            raise GotprError(
                f"corrupt cell index at {directory}: kind {meta['kind']!r} does not match "
                f"{type(index).__name__}"
            )
        return cls(index, ids.astype(np.int64), meta["kind"], dict(meta["params"]))


# --------------------------------------------------------------------------- Milvus backend


def _milvus_error(action: str, exc: Exception) -> GotprError:
    return GotprError(f"Milvus {action} failed: {exc}")


def _drop_lite_tmp(tmp: Path) -> None:
    """Stop the Milvus Lite server of an unsaved temporary database and delete it."""
    MilvusCellIndex._release_lite(tmp / MILVUS_DB)
    shutil.rmtree(tmp, ignore_errors=True)


#: kind -> (Milvus index type, build params, search params). AUTOINDEX is HNSW
#: (FAISS) in Milvus Lite and the server's own choice on a Milvus server.
_MILVUS_INDEX = {
    "auto": ("AUTOINDEX", {}, {"ef": 128}),
    "flat": ("FLAT", {}, {}),
    "ivf": ("IVF_FLAT", {"nlist": 128}, {"nprobe": 16}),
    "hnsw": ("HNSW", {"M": HNSW_M, "efConstruction": HNSW_EF_CONSTRUCTION}, {"ef": 128}),
}


class MilvusCellIndex:
    """Cell vectors in a Milvus collection (COSINE metric), same interface as :class:`CellIndex`.

    With the default ``uri=None`` the vectors live in Milvus Lite, embedded in
    this process: first in a private temporary ``milvus.db``, then, after
    :meth:`save`, in ``<directory>/milvus.db``. Pass ``uri="http://host:19530"``
    (and ``token=`` if the server needs one) to :meth:`build` to store them on a
    Milvus server instead; nothing else changes, and :meth:`save` then writes
    only ``index.json`` naming the server and collection.
    """

    backend = "milvus"
    batch_rows = 10_000

    def __init__(self, client, collection: str, d: int, n: int, kind: str, params: dict):
        self._client = client
        self.collection = collection
        self.d, self.n, self.kind, self.params = d, n, kind, params
        self._tmp: Path | None = None
        self._lite_dir: str | None = None
        self._cleanup = None

    @staticmethod
    def _connect(uri: str, token: str = ""):
        from pymilvus import MilvusClient

        try:
            return MilvusClient(uri, token=token) if token else MilvusClient(uri)
        except Exception as exc:  # pymilvus raises its own and gRPC errors
            raise _milvus_error(f"connect to {uri}", exc) from exc

    @staticmethod
    def _release_lite(db_path: Path) -> None:
        """Stop the in-process Milvus Lite server of ``db_path`` so its files and lock are free.

        Milvus Lite 3 serves each ``.db`` folder from a gRPC thread inside this
        process; ``MilvusClient.close`` only drops the connection, so the folder
        stays locked until the server is released here.
        """
        from milvus_lite.server_manager import server_manager_instance

        server_manager_instance.release_server(str(db_path))

    def _lite_db(self) -> Path:
        return (self._tmp if self._tmp is not None else Path(self._lite_dir)) / MILVUS_DB

    @property
    def is_lite(self) -> bool:
        """True when the vectors live in an embedded Milvus Lite file."""
        return self.params.get("uri") is None

    @classmethod
    def build(
        cls,
        vectors: np.ndarray,
        cell_ids: np.ndarray,
        kind: str = "auto",
        *,
        uri: str | None = None,
        token: str = "",
        collection: str = "cells",
    ) -> MilvusCellIndex:
        """Insert ``vectors`` into a new Milvus collection.

        Parameters
        ----------
        vectors, cell_ids : numpy.ndarray
            As in :meth:`CellIndex.build`.
        kind : {"auto", "flat", "ivf", "hnsw"}
            Milvus index type: AUTOINDEX, FLAT, IVF_FLAT or HNSW.
        uri : str, optional
            A Milvus server (``http://host:19530``); default: embedded Milvus Lite.
        token : str
            Credentials for the server, if it needs them (never written to disk).
        collection : str
            Collection name; an existing one of that name is replaced.
        """
        from pymilvus import DataType, MilvusClient

        if kind not in _MILVUS_INDEX:
            raise GotprError(f"unknown index kind {kind!r}; choose one of {', '.join(_KINDS)}")
        x = normalise(vectors, "cell vectors")
        n, d = x.shape
        ids = _check_ids(cell_ids, n)
        tmp = None
        if uri is None:
            tmp = Path(tempfile.mkdtemp(prefix="gotpr-milvus-"))
            client = cls._connect(str(tmp / MILVUS_DB))
        else:
            client = cls._connect(uri, token)
        index_type, index_params, search_params = _MILVUS_INDEX[kind]
        try:
            if client.has_collection(collection):
                client.drop_collection(collection)
            schema = MilvusClient.create_schema(auto_id=False, enable_dynamic_field=False)
            schema.add_field("cell_id", DataType.INT64, is_primary=True)
            schema.add_field("vector", DataType.FLOAT_VECTOR, dim=d)
            prepared = client.prepare_index_params()
            prepared.add_index(
                field_name="vector",
                index_type=index_type,
                metric_type="COSINE",
                params=index_params,
            )
            client.create_collection(
                collection, schema=schema, index_params=prepared, consistency_level="Strong"
            )
            for start in range(0, n, cls.batch_rows):
                stop = min(n, start + cls.batch_rows)
                rows = [
                    {"cell_id": int(i), "vector": v}
                    for i, v in zip(ids[start:stop].tolist(), x[start:stop].tolist(), strict=True)
                ]
                client.insert(collection, rows)
            client.flush(collection)
            client.load_collection(collection)
        except Exception as exc:
            client.close()
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            raise _milvus_error(f"build of collection {collection!r}", exc) from exc
        params = {
            "metric": "COSINE",
            "collection": collection,
            "index_type": index_type,
            "index_params": index_params,
            "search_params": search_params,
            "uri": uri,
        }
        out = cls(client, collection, d, n, kind, params)
        if tmp is not None:
            out._own_tmp(tmp)
        return out

    def _own_tmp(self, tmp: Path | None) -> None:
        if self._cleanup is not None:
            self._cleanup()
        self._tmp = tmp
        self._cleanup = weakref.finalize(self, _drop_lite_tmp, tmp) if tmp else None

    def search(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Top-``k`` cells per query; see :meth:`CellIndex.search`.

        ``k`` is clamped to the number of cells and to Milvus' top-k cap of 16,384;
        for HNSW / AUTOINDEX the beam width ``ef`` is raised to at least ``k``.
        """
        q = _check_queries(queries, self.d)
        k = min(_check_k(k, self.n), MILVUS_MAX_K)
        params = dict(self.params.get("search_params", {}))
        if "ef" in params:
            params["ef"] = max(int(params["ef"]), k)  # HNSW returns at most ef hits
        try:
            hits = self._client.search(
                self.collection,
                data=q.tolist(),
                limit=k,
                anns_field="vector",
                search_params={"metric_type": "COSINE", "params": params},
            )
        except Exception as exc:
            raise _milvus_error("search", exc) from exc
        ids = np.empty((len(q), k), dtype=np.int64)
        scores = np.empty((len(q), k), dtype=np.float32)
        for row, found in enumerate(hits):
            if len(found) < k:
                raise GotprError(f"Milvus returned {len(found)} of {k} neighbours for query {row}")
            ids[row] = [hit["cell_id"] for hit in found[:k]]
            scores[row] = [hit["distance"] for hit in found[:k]]
        return ids, scores

    def meta(self) -> dict[str, Any]:
        """The ``index.json`` content of this index."""
        return _meta(self)

    def save(self, directory: str | os.PathLike) -> Path:
        """Write ``index.json`` (and, for Milvus Lite, ``milvus.db``) to ``directory`` atomically.

        For Milvus Lite the client is closed, its database folder copied (or, if
        it was the private temporary one, moved) into place, and reopened there.
        """
        directory = Path(directory).resolve()
        if not self.is_lite:
            with atomic_dir(directory) as tmp:
                _write_meta(tmp, self.meta())
            return directory
        source = self._lite_db()
        self._client.close()
        self._release_lite(source)
        try:
            with atomic_dir(directory) as tmp:
                if self._tmp is not None:
                    shutil.move(str(source), tmp / MILVUS_DB)
                else:
                    shutil.copytree(source, tmp / MILVUS_DB, ignore=shutil.ignore_patterns("LOCK"))
                _write_meta(tmp, self.meta())
        except BaseException:
            if source.exists():
                self._client = self._open_lite(source.parent, self.collection)
            raise
        self._own_tmp(None)
        self._client = self._open_lite(directory, self.collection)
        self._lite_dir = str(directory)
        return directory

    @classmethod
    def _open_lite(cls, directory: Path, collection: str):
        client = cls._connect(str(Path(directory) / MILVUS_DB))
        try:
            if not client.has_collection(collection):
                raise GotprError(
                    f"corrupt cell index at {directory}: "
                    f"no collection {collection!r} in {MILVUS_DB}"
                )
            client.load_collection(collection)
        except GotprError:
            client.close()
            raise
        except Exception as exc:
            client.close()
            raise _milvus_error(f"load of {directory / MILVUS_DB}", exc) from exc
        return client

    @classmethod
    def load(cls, directory: str | os.PathLike, *, token: str = "") -> MilvusCellIndex:
        """Open an index written by :meth:`save`.

        Raises
        ------
        NotBuiltError
            If the folder, ``index.json`` or (for Milvus Lite) ``milvus.db`` is missing.
        GotprError
            If the files are corrupt or the collection does not match ``index.json``.
        """
        directory = Path(directory).resolve()
        meta = read_meta(directory)
        if meta["backend"] != cls.backend:
            raise GotprError(f"{directory} holds a {meta['backend']!r} index, not a Milvus one")
        params = dict(meta["params"])
        collection = params.get("collection", "cells")
        if params.get("uri") is None:
            if not (directory / MILVUS_DB).is_dir():
                raise NotBuiltError(f"incomplete cell index at {directory}: {MILVUS_DB} is missing")
            client = cls._open_lite(directory, collection)
        else:
            client = cls._connect(params["uri"], token)
            try:
                client.load_collection(collection)
            except Exception as exc:
                client.close()
                raise _milvus_error(f"load of collection {collection!r}", exc) from exc
        try:
            rows = int(client.get_collection_stats(collection).get("row_count", -1))
        except Exception as exc:
            client.close()
            raise _milvus_error("reading collection stats", exc) from exc
        if rows != meta["n"]:
            client.close()
            raise GotprError(
                f"corrupt cell index at {directory}: collection {collection!r} holds "
                f"{rows} rows, {META_FILE} says {meta['n']}"
            )
        out = cls(client, collection, int(meta["d"]), int(meta["n"]), meta["kind"], params)
        out._lite_dir = str(directory)
        return out

    def close(self) -> None:
        """Close the connection, stop the Milvus Lite server, drop an unsaved temp database."""
        self._client.close()
        if self.is_lite:
            self._release_lite(self._lite_db())
        if self._cleanup is not None:
            self._cleanup()
            self._cleanup = None


# --------------------------------------------------------------------------- factory

_BACKENDS = {"faiss": CellIndex, "milvus": MilvusCellIndex}


def open_index(directory: str | os.PathLike) -> CellIndex | MilvusCellIndex:
    """Open a saved index with the backend named in its ``index.json``.

    Raises
    ------
    NotBuiltError
        If nothing has been saved at ``directory``.
    GotprError
        If ``index.json`` names an unknown backend or a file is corrupt.
    """
    meta = read_meta(directory)
    backend = _BACKENDS.get(meta["backend"])
    if backend is None:
        raise GotprError(
            f"{Path(directory) / META_FILE} names unknown backend {meta['backend']!r}; "
            f"expected one of {', '.join(_BACKENDS)}"
        )
    return backend.load(directory)

"""The Milvus backend of the candidate index: :class:`MilvusCellIndex` (optional extra).

By default it runs Milvus Lite embedded in the process
(``MilvusClient("<dir>/milvus.db")``); passing ``uri="http://host:19530"`` to
:meth:`MilvusCellIndex.build` points the same code at a Milvus server for users
who outgrow one machine. ``pymilvus`` and ``milvus-lite`` come with the
``[milvus]`` extra (``pip install 'gotpr[milvus]'``) and are imported only when
an index is built or opened; without them that raises :class:`MissingExtraError`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import weakref
from pathlib import Path
from typing import Any

import numpy as np

from gotpr.errors import GotprError, MissingExtraError, NotBuiltError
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

#: Milvus caps ``limit`` (top-k) at this value.
_MILVUS_MAX_K = 16_384

_MILVUS_DB = "milvus.db"


def _require_extra() -> None:
    """Raise :class:`MissingExtraError` naming the extra when ``pymilvus`` is not installed."""
    try:
        import pymilvus  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError(
            "the Milvus index backend needs the optional 'milvus' extra: "
            "pip install 'gotpr[milvus]'"
        ) from exc


def _milvus_error(action: str, exc: Exception) -> GotprError:
    return GotprError(f"Milvus {action} failed: {exc}")


def _drop_lite_tmp(tmp: Path) -> None:
    """Stop the Milvus Lite server of an unsaved temporary database and delete it."""
    MilvusCellIndex._release_lite(tmp / _MILVUS_DB)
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
        _require_extra()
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
        return (self._tmp if self._tmp is not None else Path(self._lite_dir)) / _MILVUS_DB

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
        _require_extra()
        from pymilvus import DataType, MilvusClient

        if kind not in _MILVUS_INDEX:
            raise GotprError(f"unknown index kind {kind!r}; choose one of {', '.join(KINDS)}")
        x = normalise(vectors, "cell vectors")
        n, d = x.shape
        ids = check_ids(cell_ids, n)
        tmp = None
        if uri is None:
            tmp = Path(tempfile.mkdtemp(prefix="gotpr-milvus-"))
            client = cls._connect(str(tmp / _MILVUS_DB))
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
        q = check_queries(queries, self.d)
        k = min(check_k(k, self.n), _MILVUS_MAX_K)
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
        return base_meta(self)

    def save(self, directory: str | os.PathLike) -> Path:
        """Write ``index.json`` (and, for Milvus Lite, ``milvus.db``) to ``directory`` atomically.

        For Milvus Lite the client is closed, its database folder copied (or, if
        it was the private temporary one, moved) into place, and reopened there.
        """
        directory = Path(directory).resolve()
        if not self.is_lite:
            with atomic_dir(directory) as tmp:
                write_meta(tmp, self.meta())
            return directory
        source = self._lite_db()
        self._client.close()
        self._release_lite(source)
        try:
            with atomic_dir(directory) as tmp:
                if self._tmp is not None:
                    shutil.move(str(source), tmp / _MILVUS_DB)
                else:
                    shutil.copytree(source, tmp / _MILVUS_DB, ignore=shutil.ignore_patterns("LOCK"))
                write_meta(tmp, self.meta())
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
        client = cls._connect(str(Path(directory) / _MILVUS_DB))
        try:
            if not client.has_collection(collection):
                raise GotprError(
                    f"corrupt cell index at {directory}: "
                    f"no collection {collection!r} in {_MILVUS_DB}"
                )
            client.load_collection(collection)
        except GotprError:
            client.close()
            raise
        except Exception as exc:
            client.close()
            raise _milvus_error(f"load of {directory / _MILVUS_DB}", exc) from exc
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
            if not (directory / _MILVUS_DB).is_dir():
                raise NotBuiltError(
                    f"incomplete cell index at {directory}: {_MILVUS_DB} is missing")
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

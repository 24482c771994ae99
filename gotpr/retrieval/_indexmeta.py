"""What both backends of the candidate index share: the input checks, ``index.json``
(written and read), the index kinds and the HNSW build parameters.

Private to :mod:`gotpr.retrieval`: the backends (:mod:`~gotpr.retrieval.faiss_index`,
:mod:`~gotpr.retrieval.milvus_index`) import it, and :mod:`gotpr.retrieval.index`, the
factory above them, re-exports its public names.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from gotpr.errors import GotprError, NotBuiltError

#: Version of the on-disk layout written to ``index.json``.
_FORMAT_VERSION = 1

META_FILE = "index.json"

#: The ``kind=`` values both backends accept.
KINDS = ("auto", "flat", "ivf", "hnsw")

#: HNSW graph degree and construction beam width, the same for both backends.
HNSW_M = 32
HNSW_EF_CONSTRUCTION = 64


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


def check_ids(cell_ids: np.ndarray, n: int) -> np.ndarray:
    ids = np.asarray(cell_ids)
    if ids.ndim != 1 or ids.shape[0] != n:
        raise GotprError(f"cell_ids must be 1-D, one per vector ({n}), got shape {ids.shape}")
    if not np.issubdtype(ids.dtype, np.integer):
        raise GotprError(f"cell_ids must be integers, got dtype {ids.dtype}")
    ids = ids.astype(np.int64)
    if np.unique(ids).size != n:
        raise GotprError("cell_ids must be unique")
    return ids


def check_k(k: int, n: int) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise GotprError(f"k must be a positive integer, got {k!r}")
    return int(min(k, n))


def check_queries(queries: np.ndarray, d: int) -> np.ndarray:
    q = normalise(queries, "queries")
    if q.shape[1] != d:
        raise GotprError(f"queries have dimension {q.shape[1]}, the index has {d}")
    return q


def read_meta(directory: str | os.PathLike) -> dict[str, Any]:
    """Read and check ``index.json`` of a saved index.

    Raises
    ------
    NotBuiltError
        If the directory or its ``index.json`` does not exist.
    GotprError
        If ``index.json`` is not valid JSON, lacks a required key or has another
        format version.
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
    if meta.get("format_version") != _FORMAT_VERSION:
        raise GotprError(f"cell index at {directory} has format version "
                         f"{meta.get('format_version')!r}, this gotpr reads {_FORMAT_VERSION}; "
                         "rebuild it (gotpr build CITY --select retrieval)")
    return meta


def write_meta(directory: Path, meta: dict[str, Any]) -> None:
    text = json.dumps(meta, indent=2, sort_keys=True)
    (directory / META_FILE).write_text(text + "\n", encoding="utf-8")


def base_meta(index) -> dict[str, Any]:
    """The ``index.json`` fields both backends write."""
    return {"format_version": _FORMAT_VERSION, "backend": index.backend, "kind": index.kind,
            "d": index.d, "n": index.n, "params": index.params}

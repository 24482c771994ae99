"""Label vectors, with a Parquet cache.

Every distinct node label (map side and text side alike) gets one vector from the
packaged sentence model (:mod:`gotpr.labels.sentence_model`), computed in numpy by
:mod:`gotpr.labels.minilm` (the same vectors as sentence-transformers, without
importing torch, which a one-off query with an unseen label would otherwise wait for).
Labels are embedded through their normalised form (:func:`embedding_text`), so
spelling variants share one vector. Vectors are cached in a Parquet file
``(label, text, vector)`` written atomically.
"""

from __future__ import annotations

import collections
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from gotpr.errors import LabelModelError
from gotpr.labels.minilm import load_minilm
from gotpr.labels.normalize import embedding_text
from gotpr.store.atomic import atomic_file

#: Width of the sentence model's vectors.
DIM = 384


class LabelVectors:
    """Vectors of labels with an optional Parquet cache.

    Parameters
    ----------
    cache_path
        Parquet file holding ``(label, text, vector)`` rows; None keeps the
        vectors in memory only. Read on construction when it exists,
        rewritten atomically whenever new labels were embedded.
    encoder
        Callable mapping a list of texts to an ``(n, DIM)`` array; default the
        packaged sentence model (:mod:`gotpr.labels.minilm`). Tests pass a
        counting wrapper.
    batch_size
        Texts per model batch.
    read_only
        Never write the cache (the query path): unseen labels are embedded in
        memory only, so a query cannot change the warehouse. At most
        :attr:`MAX_UNSEEN` of them are kept (least recently used go first), so a
        long-running service's memory does not grow with every new word.

    Attributes
    ----------
    n_encoded
        How many texts this instance has sent to the model so far.
    """

    #: Unseen labels a read-only instance keeps in memory (each a DIM float32 vector).
    MAX_UNSEEN = 4096

    def __init__(
        self,
        cache_path: Path | None = None,
        encoder: Callable[[list[str]], np.ndarray] | None = None,
        batch_size: int = 256,
        read_only: bool = False,
    ) -> None:
        self.cache_path = Path(cache_path) if cache_path is not None else None
        self.read_only = read_only
        self._encoder = encoder
        self.batch_size = batch_size
        self.n_encoded = 0
        self._by_label: dict[str, np.ndarray] = {}
        self._by_text: dict[str, np.ndarray] = {}
        if self.cache_path is not None and self.cache_path.exists():
            try:
                self._merge(read_cache(self.cache_path))
            except LabelModelError as exc:  # a cache is rebuilt, never trusted half-read
                warnings.warn(f"{exc}; rebuilding it", stacklevel=2)
        self._stored_texts = set(self._by_text)
        self._unseen: collections.OrderedDict[str, None] = collections.OrderedDict()

    def __len__(self) -> int:
        return len(self._by_label)

    def _merge(self, rows: dict[str, tuple[str, np.ndarray]]) -> None:
        for label, (text, vec) in rows.items():
            if text != embedding_text(label):
                continue  # written under another normalisation: embed again
            self._by_label[label] = vec
            self._by_text[text] = vec

    def merge_from(self, path: Path) -> int:
        """Take the vectors of another cache file (a city's ``label_vectors``, an older
        training cache) for labels this one lacks; returns how many were added."""
        rows = read_cache(Path(path))
        before = len(self._by_label)
        self._merge({k: v for k, v in rows.items() if k not in self._by_label})
        return len(self._by_label) - before

    def _encode(self, texts: list[str]) -> np.ndarray:
        if self._encoder is None:
            out = load_minilm().encode(texts, batch_size=self.batch_size)
        else:
            out = self._encoder(texts)
        self.n_encoded += len(texts)
        out = np.asarray(out, dtype=np.float32).reshape(len(texts), -1)
        return _l2_normalise(out)

    def vectors(self, labels: Sequence[str]) -> np.ndarray:
        """Vectors of ``labels`` in order, embedding only unseen ones.

        Parameters
        ----------
        labels
            Labels, duplicates allowed.

        Returns
        -------
        numpy.ndarray
            ``(len(labels), DIM)`` float32, rows L2-normalised.
        """
        labels = [str(lab) for lab in labels]
        missing = [lab for lab in dict.fromkeys(labels) if lab not in self._by_label]
        if missing:
            new_texts = [t for t in dict.fromkeys(map(embedding_text, missing))
                         if t not in self._by_text]
            for start in range(0, len(new_texts), self.batch_size):
                chunk = new_texts[start : start + self.batch_size]
                for text, vec in zip(chunk, self._encode(chunk), strict=True):
                    self._by_text[text] = vec
            for lab in missing:
                self._by_label[lab] = self._by_text[embedding_text(lab)]
            if self.cache_path is not None and not self.read_only:
                self.save()
        if not labels:
            return np.zeros((0, DIM), dtype=np.float32)
        out = np.stack([self._by_label[lab] for lab in labels]).astype(np.float32, copy=False)
        if self.read_only:
            self._forget_old_unseen(labels, missing)
        return out

    def _forget_old_unseen(self, labels: list[str], missing: list[str]) -> None:
        """Keep the :attr:`MAX_UNSEEN` most recently used labels the cache did not hold."""
        for lab in missing:
            self._unseen[lab] = None
        for lab in labels:
            if lab in self._unseen:
                self._unseen.move_to_end(lab)
        while len(self._unseen) > self.MAX_UNSEEN:
            lab, _ = self._unseen.popitem(last=False)
            self._by_label.pop(lab, None)
            text = embedding_text(lab)
            if text not in self._stored_texts:
                self._by_text.pop(text, None)

    def save(self) -> None:
        """Write the cache file atomically, keeping rows other writers added (not read-only)."""
        if self.cache_path is None or self.read_only:
            return
        if self.cache_path.exists():
            try:
                on_disk = read_cache(self.cache_path)
            except LabelModelError:
                on_disk = {}
            self._merge({k: v for k, v in on_disk.items() if k not in self._by_label})
        _write_cache(self.cache_path, self._by_label)

    def semantic_similarity(
        self, text_labels: Sequence[str], map_labels: Sequence[str]
    ) -> np.ndarray:
        """Cosine similarity matrix of the label vectors, ``(n, m)`` float32."""
        return self.vectors(text_labels) @ self.vectors(map_labels).T


def _l2_normalise(x: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(x, axis=1, keepdims=True)
    return x / np.maximum(norms, 1e-12)


def read_cache(path: Path) -> dict[str, tuple[str, np.ndarray]]:
    """Read a label-vector cache file into ``{label: (text, vector)}``."""
    try:
        table = pq.read_table(path, columns=["label", "text", "vector"])
    except (OSError, pa.ArrowInvalid, KeyError) as exc:
        raise LabelModelError(f"label vector cache {path} is unreadable: {exc}") from exc
    labels = table.column("label").to_pylist()
    texts = table.column("text").to_pylist()
    flat = table.column("vector").combine_chunks().flatten().to_numpy()
    vecs = np.asarray(flat, dtype=np.float32).reshape(len(labels), DIM)
    return {lab: (txt, vecs[i]) for i, (lab, txt) in enumerate(zip(labels, texts, strict=True))}


def _write_cache(path: Path, by_label: dict[str, np.ndarray]) -> None:
    """Write ``{label: vector}`` to ``path`` atomically (temp file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    labels = sorted(by_label)
    vecs = (np.stack([by_label[lab] for lab in labels]) if labels
            else np.zeros((0, DIM), dtype=np.float32)).astype(np.float32)
    table = pa.table(
        {
            "label": pa.array(labels, pa.string()),
            "text": pa.array([embedding_text(lab) for lab in labels], pa.string()),
            "vector": pa.FixedSizeListArray.from_arrays(
                pa.array(vecs.reshape(-1), pa.float32()), DIM
            ),
        }
    )
    with atomic_file(path) as tmp:
        pq.write_table(table, tmp)

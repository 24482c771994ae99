"""Tests of the candidate index: real FAISS indexes and a real embedded Milvus Lite.

The Milvus tests need the optional ``[milvus]`` extra (in ``[dev]``, so CI runs them)
and are skipped when it is not installed.
"""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

from gotpr.errors import GotprError, MissingExtraError, NotBuiltError
from gotpr.retrieval.faiss_index import FLAT_MAX, CellIndex, exact_neighbours, recall_at_k
from gotpr.retrieval.index import normalise, open_index
from gotpr.retrieval.milvus_index import MilvusCellIndex


def _random(n: int, d: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, d)).astype(np.float32)


def _near(x: np.ndarray, m: int, seed: int = 1, noise: float = 0.5) -> np.ndarray:
    """Queries near ``m`` random rows of ``x``, as a description lies near its cell."""
    rng = np.random.default_rng(seed)
    rows = x[rng.choice(len(x), m, replace=False)]
    return rows + noise / np.sqrt(x.shape[1]) * rng.standard_normal(rows.shape).astype(np.float32)


@pytest.fixture(scope="module")
def small():
    x = _random(500, 32)
    ids = np.arange(500, dtype=np.int64) * 10 + 7
    return x, ids


@pytest.fixture(scope="module")
def flat(small):
    return CellIndex.build(*small)


def test_flat_returns_exact_neighbours(small, flat):
    x, ids = small
    q = _random(20, 32, seed=5)
    found, scores = flat.search(q, 10)
    xn = x / np.linalg.norm(x, axis=1, keepdims=True)
    qn = q / np.linalg.norm(q, axis=1, keepdims=True)
    cos = qn @ xn.T
    order = np.argsort(-cos, axis=1)[:, :10]
    assert flat.kind == "flat"
    assert found.dtype == np.int64 and found.shape == (20, 10)
    np.testing.assert_array_equal(found, ids[order])
    np.testing.assert_allclose(scores, np.take_along_axis(cos, order, axis=1), atol=1e-5)


def test_one_query_as_1d_vector(small, flat):
    x, ids = small
    found, scores = flat.search(x[3], 1)
    assert found.tolist() == [[ids[3]]]
    assert scores[0, 0] == pytest.approx(1.0, abs=1e-5)


def test_auto_kind_by_size():
    x = _random(50, 8)
    assert CellIndex.build(x, np.arange(50)).kind == "flat"
    assert FLAT_MAX == 100_000


def test_k_larger_than_n_is_clamped():
    x = _random(5, 8)
    index = CellIndex.build(x, np.arange(5) + 100)
    found, scores = index.search(_random(3, 8, seed=2), 50)
    assert found.shape == scores.shape == (3, 5)
    assert sorted(found[0].tolist()) == [100, 101, 102, 103, 104]


def test_short_ivf_search_never_returns_minus_one():
    x = _random(2000, 16)
    index = CellIndex.build(x, np.arange(2000), kind="ivf")
    index.params["nprobe"] = 1  # one list holds far fewer than 300 vectors
    index._search_params = index._make_search_params()
    found, _ = index.search(_random(4, 16, seed=3), 300)
    assert found.shape == (4, 300)
    assert (found >= 0).all()
    assert all(len(set(row.tolist())) == 300 for row in found)


@pytest.mark.parametrize("kind", ["flat", "ivf", "hnsw"])
def test_save_load_round_trip(tmp_path, kind):
    x = _random(2000, 16)
    ids = np.arange(2000) * 3
    index = CellIndex.build(x, ids, kind=kind)
    q = _random(10, 16, seed=4)
    before = index.search(q, 7)
    target = tmp_path / "idx"
    index.save(target)
    assert sorted(p.name for p in target.iterdir()) == ["ids.npy", "index.faiss", "index.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["idx"]  # no temp folder left behind
    meta = json.loads((target / "index.json").read_text())
    assert (meta["backend"], meta["kind"], meta["d"], meta["n"]) == ("faiss", kind, 16, 2000)
    loaded = open_index(target)
    assert isinstance(loaded, CellIndex) and loaded.params == index.params
    after = loaded.search(q, 7)
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_array_equal(before[1], after[1])


def test_save_replaces_existing_index(tmp_path, flat):
    other = CellIndex.build(_random(20, 32, seed=9), np.arange(20))
    other.save(tmp_path / "idx")
    flat.save(tmp_path / "idx")
    assert open_index(tmp_path / "idx").n == 500
    assert [p.name for p in tmp_path.iterdir()] == ["idx"]


def test_missing_files_raise_not_built(tmp_path, flat):
    with pytest.raises(NotBuiltError, match="does not exist"):
        open_index(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(NotBuiltError, match="index.json is missing"):
        open_index(tmp_path / "empty")
    flat.save(tmp_path / "idx")
    (tmp_path / "idx" / "ids.npy").unlink()
    with pytest.raises(NotBuiltError, match="ids.npy is missing"):
        CellIndex.load(tmp_path / "idx")


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: (d / "index.faiss").write_bytes(b"not a faiss index at all"), "index.faiss"),
        (
            lambda d: (d / "index.faiss").write_bytes((d / "index.faiss").read_bytes()[:1000]),
            "index.faiss",
        ),
        (lambda d: (d / "index.json").write_text("{not json"), "not valid JSON"),
        (lambda d: (d / "index.json").write_text("[1, 2]"), "JSON object"),
        (lambda d: (d / "ids.npy").write_bytes(b"\x93NUMPY garbage"), "ids.npy"),
        (lambda d: np.save(d / "ids.npy", np.arange(3)), "3 ids"),
        (
            lambda d: (d / "index.json").write_text(
                json.dumps({**json.loads((d / "index.json").read_text()), "backend": "annoy"})
            ),
            "unknown backend 'annoy'",
        ),
        (
            lambda d: (d / "index.json").write_text(
                json.dumps({**json.loads((d / "index.json").read_text()), "format_version": 99})
            ),
            "has format version 99, this gotpr reads 1; rebuild it",
        ),
    ],
)
def test_corrupt_files_raise_clear_error(tmp_path, flat, damage, message):
    flat.save(tmp_path / "idx")
    damage(tmp_path / "idx")
    with pytest.raises(GotprError, match=message):
        open_index(tmp_path / "idx")


@pytest.mark.parametrize(
    ("vectors", "ids", "kind", "message"),
    [
        (np.zeros((3, 4)), np.arange(3), "auto", "all zeros"),
        (np.full((3, 4), np.nan), np.arange(3), "auto", "NaN"),
        (np.ones((3, 4)), np.array([1, 1, 2]), "auto", "unique"),
        (np.ones((3, 4)), np.arange(2), "auto", "one per vector"),
        (np.ones((3, 4)), np.arange(3), "lsh", "unknown index kind"),
        (np.ones((0, 4)), np.arange(0), "auto", "non-empty"),
    ],
)
def test_bad_build_input(vectors, ids, kind, message):
    with pytest.raises(GotprError, match=message):
        CellIndex.build(vectors, ids, kind=kind)


def test_bad_query_input(flat):
    with pytest.raises(GotprError, match="dimension 8"):
        flat.search(_random(2, 8), 3)
    with pytest.raises(GotprError, match="positive integer"):
        flat.search(_random(2, 32), 0)


# ---------------------------------------------------------------- approximate recall


@pytest.fixture(scope="module")
def random_20k():
    return _random(20_000, 128, seed=11)


@pytest.fixture(scope="module")
def clustered_20k():
    """20k vectors around 400 random centres: the structure real cell embeddings have."""
    rng = np.random.default_rng(12)
    centres = rng.standard_normal((400, 128)).astype(np.float32)
    x = centres[rng.integers(0, 400, 20_000)]
    return x + 0.5 * rng.standard_normal(x.shape).astype(np.float32)


def _recall_vs_flat(index: CellIndex, x: np.ndarray, q: np.ndarray) -> float:
    truth = exact_neighbours(normalise(q), normalise(x), 10)
    found, _ = index.search(q, 10)
    return recall_at_k(found, truth)  # ids are row positions here


@pytest.mark.slow
def test_hnsw_recall_on_random_vectors(random_20k):
    x = random_20k
    index = CellIndex.build(x, np.arange(len(x)), kind="hnsw")
    assert index.params["M"] == 32 and index.params["efSearch"] >= 16
    assert _recall_vs_flat(index, x, _near(x, 200)) >= 0.95


def test_ivf_recall_on_clustered_vectors(clustered_20k):
    x = clustered_20k
    index = CellIndex.build(x, np.arange(len(x)), kind="ivf")
    assert index.params["nlist"] == 512  # 4 * sqrt(20000) = 566, capped at n / 39
    assert index.params["nprobe"] < index.params["nlist"]  # tuned, not exhaustive
    assert _recall_vs_flat(index, x, _near(x, 200)) >= 0.95


# ---------------------------------------------------------------- Milvus Lite


@pytest.fixture
def milvus():
    """Skip the test when the optional ``[milvus]`` extra is not installed."""
    pytest.importorskip("pymilvus", reason="needs the optional [milvus] extra")
    pytest.importorskip("milvus_lite", reason="needs the optional [milvus] extra")


def test_milvus_lite_round_trip(tmp_path, milvus):
    x = _random(300, 16, seed=21)
    ids = np.arange(300) + 5000
    q = _near(x, 20, seed=22)
    expected, expected_scores = CellIndex.build(x, ids).search(q, 3)
    index = MilvusCellIndex.build(x, ids)
    try:
        found, scores = index.search(q, 3)
        np.testing.assert_array_equal(found[:, 0], expected[:, 0])
        np.testing.assert_allclose(scores[:, 0], expected_scores[:, 0], atol=1e-4)
        assert index.search(q[:2], 1000)[0].shape == (2, 300)  # k clamped
        index.save(tmp_path / "milvus_idx")
        assert sorted(p.name for p in (tmp_path / "milvus_idx").iterdir()) == [
            "index.json",
            "milvus.db",
        ]
        np.testing.assert_array_equal(index.search(q, 3)[0], found)  # still usable
    finally:
        index.close()
    loaded = open_index(tmp_path / "milvus_idx")
    try:
        assert isinstance(loaded, MilvusCellIndex) and (loaded.n, loaded.d) == (300, 16)
        np.testing.assert_array_equal(loaded.search(q, 3)[0][:, 0], expected[:, 0])
    finally:
        loaded.close()


def test_milvus_missing_db_raises_not_built(tmp_path, milvus):
    index = MilvusCellIndex.build(_random(10, 4), np.arange(10))
    index.save(tmp_path / "m")
    index.close()
    shutil.rmtree(tmp_path / "m" / "milvus.db")
    with pytest.raises(NotBuiltError, match="milvus.db is missing"):
        open_index(tmp_path / "m")


def test_milvus_without_the_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pymilvus", None)  # `import pymilvus` now fails
    with pytest.raises(MissingExtraError, match=r"gotpr\[milvus\]"):
        MilvusCellIndex.build(_random(10, 4), np.arange(10))

"""BM25 keyword baseline."""

from __future__ import annotations

import numpy as np
import pytest

from gotpr.errors import GotprError
from gotpr.retrieval.bm25 import BM25Index, tokenize


def test_tokenize_normalises_and_drops_stopwords():
    assert tokenize("I'm outside the Karl-Wilhelm-Straße pharmacy") == [
        "outside", "karl", "wilhelm", "street", "pharmacy",
    ]
    assert tokenize("fast_food") == ["fast", "food"]
    assert tokenize("Café MÜLLER") == ["cafe", "muller"]
    assert tokenize("") == []
    toks = tokenize("There is a bakery east of St. Mary's church")
    assert tokenize(" ".join(toks)) == toks


@pytest.fixture()
def index() -> BM25Index:
    docs = [
        ["Apotheke am Markt", "pharmacy", "parking"],
        ["St. Mary's Church", "place_of_worship", "parking", "bench"],
        ["Sparkasse", "bank", "bench", "bench"],
        ["school", "parking"],
        [],
    ]
    return BM25Index.build(["c0", "c1", "c2", "c3", "c4"], docs)


def test_search_ranks_named_cell_first(index):
    ids, scores = index.search(tokenize("a pharmacy with parking to the north"), k=3)
    assert ids[0] == "c0"
    assert list(scores) == sorted(scores, reverse=True)
    ids, _ = index.search("Saint Mary church", k=1)
    assert list(ids) == ["c1"]
    ids, _ = index.search(["the", "Sparkasse", "branch"], k=1)
    assert list(ids) == ["c2"]


def test_rare_terms_weigh_more(index):
    s = index.scores(["parking", "bank"])
    assert s[2] > s[0]  # bank appears once in the corpus, parking thrice


def test_unknown_and_empty_queries(index):
    ids, scores = index.search(["zeppelin"], k=10)
    assert len(ids) == 5
    assert np.all(scores == 0)
    assert list(ids) == ["c0", "c1", "c2", "c3", "c4"]  # ties keep index order
    ids, scores = index.search([], k=0)
    assert len(ids) == 0


def test_ties_at_cut_keep_index_order():
    idx = BM25Index.build(list(range(6)), [["cafe"], ["bank"], ["cafe"], ["cafe"], [], ["cafe"]])
    ids, scores = idx.search(["cafe"], k=2)
    assert list(ids) == [0, 2]
    assert scores[0] == scores[1] > 0


def test_mismatched_inputs_rejected():
    with pytest.raises(GotprError, match="2 cell ids but 1 docs"):
        BM25Index.build(["a", "b"], [["x"]])


@pytest.mark.slow  # a large synthetic corpus
def test_scales_to_many_docs():
    rng = np.random.default_rng(0)
    vocab = [f"w{i}" for i in range(2000)]
    docs = [list(rng.choice(vocab, 12)) for _ in range(5_000)]
    idx = BM25Index.build(np.arange(5_000), docs)
    ids, _ = idx.search(docs[123][:4], k=5)
    assert ids[0] == 123 or idx.scores(docs[123][:4])[ids[0]] >= idx.scores(docs[123][:4])[123]

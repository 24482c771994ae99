"""Evaluation plans and batched evaluation on a small real city (KITTI patch).

The batched path (``Retriever.rank_batch``) fills query contexts with batched
pieces; these tests hold it to the same rankings as ranking every query alone,
and check the quick and full plans through Dagster with real resources.
"""

import dagster as dg
import numpy as np
import pytest
from conftest import pipeline_defs

from assets.resources import TextResource
from gotpr.errors import GotprError
from gotpr.evaluate.tiers import EvalPlan, sample_per_tier
from gotpr.retrieval.paths import checkpoint_path
from gotpr.retrieval.retriever import Retriever
from gotpr.scene.graph import text_graphs_from_tables
from gotpr.store import warehouse
from pipelines.cli import main as cli
from pipelines.definitions import materialize
from pipelines.jobs import EVALUATION_ASSETS, evaluation_run_config

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")


RESOURCES = {"text": TextResource(per_cell=1)}  # as tests/conftest.py's kitti_built


@pytest.fixture(scope="module")
def built(kitti_built):
    """The session's KITTI warehouse (tests/conftest.py): read, never written, here."""
    return kitti_built.root, (pipeline_defs(kitti_built.root), RESOURCES)


@pytest.fixture(scope="module")
def city(built):
    root, _ = built
    desc = warehouse.read_table("descriptions", "kitti", root)
    graphs = text_graphs_from_tables(warehouse.read_table("text_nodes", "kitti", root),
                                     warehouse.read_table("text_edges", "kitti", root))
    return Retriever.open("kitti", root), desc, graphs


def test_sample_per_tier_is_fixed_and_capped(city):
    _, desc, _ = city
    a = sample_per_tier(desc, 20)
    b = sample_per_tier(desc.sample(frac=1.0, random_state=3), 20)
    assert a["query_id"].tolist() == b["query_id"].tolist()  # row order does not matter
    assert a.groupby("tier").size().to_dict() == {t: 20 for t in desc["tier"].unique()}
    assert len(sample_per_tier(desc, None)) == len(desc)


def test_plans_quick_leaves_out_ged_full_has_every_method():
    from gotpr.retrieval.methods.registry import METHODS

    quick, full = EvalPlan.named("quick"), EvalPlan.named("full")
    assert "ged" not in quick.methods and set(quick.methods) == set(METHODS) - {"ged"}
    assert full.methods == tuple(METHODS) and full.per_tier is None
    with pytest.raises(GotprError, match="quick or full"):
        EvalPlan.named("fast")


def test_rank_batch_ranks_like_rank(city):
    """rank_batch fills the contexts with batched pieces and ranks each query through the
    per-query code of rank: the same rankings, and it changes nothing on the Retriever."""
    retriever, desc, graphs = city
    queries = sample_per_tier(desc, 8)
    qgraphs = [graphs[q] for q in queries["query_id"] if q in graphs]
    texts = [t for q, t in zip(queries["query_id"], queries["text"], strict=True) if q in graphs]
    methods = ("candidates", "rerank", "match", "hybrid", "bm25", "bm25_dir")
    plain = {m: [retriever.rank(g, m, text=t) for g, t in zip(qgraphs, texts, strict=True)]
             for m in methods}
    before = dict(vars(retriever))
    some = list(range(0, len(qgraphs), 2))
    batch = retriever.rank_batch(qgraphs, methods, texts=texts, subsets={"match": some})
    assert vars(retriever).keys() == before.keys()
    assert retriever.index is before["index"] and retriever.sim is before["sim"]
    assert sorted(batch.rankings["match"]) == some
    assert sorted(batch.rankings["hybrid"]) == list(range(len(qgraphs)))
    # The batched stages filled what the methods read ...
    full = [c for c in batch.contexts if c.graph.n_nodes]
    assert full and all(c.search is not None and c.match is not None
                        and c.label_sim is not None and c.head_scores for c in full)
    assert set(batch.users["model_heads"]) == {"rerank"}
    assert {"similarity", "match", "embed_search", "model_heads", "rank:hybrid"} \
        <= set(batch.seconds)
    # ... and each ranking carries its own context and timings.
    ranked = batch.rankings["hybrid"][0]
    assert ranked.context is batch.contexts[0] and ranked.timings_ms is not \
        batch.rankings["match"][0].timings_ms
    for m in methods:
        served = batch.rankings[m]
        for qi, ranking in served.items():
            want = plain[m][qi]
            # One index search and one similarity matrix for all queries are matrix
            # products of another shape than a single query's: equal to float32 rounding.
            assert np.allclose(ranking.scores, want.scores, atol=1e-5), m
            if m in ("bm25", "bm25_dir"):  # no batched piece: exactly equal
                assert np.array_equal(ranking.rows, want.rows), m
                assert np.array_equal(ranking.scores, want.scores), m
            if m == "match":
                assert np.array_equal(ranking.rows[:10], want.rows[:10]), m
        agree = np.mean([served[qi].rows[0] == plain[m][qi].rows[0] for qi in served])
        assert agree >= 0.9, m


def test_retriever_leaves_thread_pools_to_the_entry_point(built, city, monkeypatch):
    """Opening a retriever and ranking (the joint model loading on the way) keeps the
    caller's BLAS and torch threads; single_thread_inference, which the CLI, serve and
    the evaluation call, sets both to one, torch also when it loads later."""
    import torch
    from threadpoolctl import ThreadpoolController

    from gotpr import threads

    root, _ = built
    _, _, graphs = city
    graph = next(g for g in graphs.values() if g.n_nodes)
    monkeypatch.setattr(threads, "_torch_threads", None)
    controller = ThreadpoolController()
    torch_before = torch.get_num_threads()

    def blas():
        return {i["num_threads"] for i in controller.info() if i["user_api"] == "blas"}

    try:
        with controller.limit(limits=2, user_api="blas"):
            torch.set_num_threads(2)
            fresh = Retriever.open("kitti", root)
            fresh.rank(graph, "rerank")  # loads the joint model
            assert fresh.model is not None and blas() == {2} and torch.get_num_threads() == 2
            threads.single_thread_inference()
            assert blas() == {1} and torch.get_num_threads() == 1
            torch.set_num_threads(2)
            threads.apply_to_torch(torch)  # what the model loader calls
            assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(torch_before)


def test_pair_scorer_scores_like_score_pairs_on_kitti(city):
    """The evaluation's and the Retriever's pair scorer (self-module states once per
    graph, cells cached across calls) against the straightforward score_pairs: same
    logits to 1e-5 and the same rankings, one query at a time and all at once."""
    import torch

    from gotpr.model.scoring import PairScorer

    retriever, desc, graphs = city
    qgraphs = [graphs[q] for q in sample_per_tier(desc, 4)["query_id"]
               if q in graphs and graphs[q].n_nodes]
    model, builder = retriever.model, retriever.builder
    n = len(retriever.city)
    rows = np.arange(n)
    with torch.inference_mode():
        model.eval()
        maps = builder.collate(retriever.map_encoded(rows))
        plain = np.stack([model.score_pairs(builder.collate([builder.encode(g)] * n),
                                            maps).numpy() for g in qgraphs])
    scorer = PairScorer(model, builder, retriever.map_encoded, pairs_per_batch=64)
    texts = [builder.encode(g) for g in qgraphs]
    together = scorer.score(texts, np.repeat(np.arange(len(texts)), n),
                            np.tile(rows, len(texts))).reshape(len(texts), n)
    alone = np.stack([retriever.model_scores(g, rows) for g in qgraphs])
    heads = np.stack([retriever.model_scores(g, rows[::7][:10]) for g in qgraphs])
    for fast in (together, alone):
        assert np.abs(fast - plain).max() < 1e-5
        assert np.array_equal(np.argsort(-fast, axis=1, kind="stable"),
                              np.argsort(-plain, axis=1, kind="stable"))
    assert np.abs(heads - plain[:, rows[::7][:10]]).max() < 1e-5


@pytest.mark.slow
def test_quick_then_full_evaluation_through_dagster(kitti_copy):
    root, defs, resources = kitti_copy, pipeline_defs(kitti_copy), RESOURCES
    quick = materialize(defs, dg.AssetSelection.assets(*EVALUATION_ASSETS),
                        partition_key="kitti", resources=resources)
    assert quick.success
    recall = warehouse.read_table("recall", "kitti", root)
    timings = warehouse.read_table("timings", "kitti", root)
    assert set(recall["mode"]) == {"quick"} and "ged" not in set(recall["method"])
    assert timings.set_index("method").loc["rerank_all", "n_queries"] == 10
    assert timings["queries_per_s"].gt(0).all() and timings["n_latency"].gt(0).all()

    job = defs.resolve_job_def("full_evaluation_job")
    assert job.partitions_def is not None
    full = materialize(defs, dg.AssetSelection.assets(*EVALUATION_ASSETS),
                       partition_key="kitti", resources=resources,
                       run_config=evaluation_run_config("full"))
    assert full.success
    recall = warehouse.read_table("recall", "kitti", root)
    assert set(recall["mode"]) == {"full"} and "ged" in set(recall["method"])
    n_desc = len(warehouse.read_table("descriptions", "kitti", root))
    hybrid = recall[(recall["method"] == "hybrid") & (recall["k"] == 1)]
    assert hybrid["n_queries"].sum() == n_desc  # every query of the city


def test_cli_evaluate_unknown_city_and_unbuilt_city(built, tmp_path, monkeypatch, capsys):
    assert cli(["evaluate", "atlantis", "--no-progress"]) == 2
    assert "atlantis" in capsys.readouterr().err
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(tmp_path / "empty"))
    assert cli(["evaluate", "kitti", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gotpr: error:") and "kitti" in err

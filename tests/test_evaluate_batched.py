"""Evaluation plans and batched evaluation on a small real city (KITTI patch).

The batched path serves ``Retriever.rank`` precomputed pieces; these tests hold
it to the same rankings as ranking every query from scratch, and check the
quick and full plans through Dagster with real resources.
"""

import dagster as dg
import numpy as np
import pytest
from conftest import pipeline_defs

from gotpr.errors import GotprError
from gotpr.evaluate.tiers import BatchedPieces, EvalPlan, sample_per_tier
from gotpr.retrieval.paths import checkpoint_path
from gotpr.retrieval.retriever import Retriever
from gotpr.scene.graph import text_graphs_from_tables
from gotpr.store import warehouse
from pipelines.cli import main as cli
from pipelines.definitions import materialize
from pipelines.jobs import EVALUATION_ASSETS, evaluation_run_config
from pipelines.resources import TextResource

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")


@pytest.fixture(scope="module")
def built(tmp_path_factory, shared_osm):
    shared_osm("karlsruhe-kitti-0005.osm.bz2")
    root = tmp_path_factory.mktemp("wh")
    defs = pipeline_defs(root)
    resources = {"text": TextResource(per_cell=1)}
    selection = (dg.AssetSelection.groups("city_warehouse", "text", "retrieval")
                 - dg.AssetSelection.assets("embedder"))
    result = materialize(defs, selection, partition_key="kitti", resources=resources)
    assert result.success
    return root, (defs, resources)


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


def test_batched_pieces_rank_like_the_retriever(city):
    retriever, desc, graphs = city
    queries = sample_per_tier(desc, 8)
    qgraphs = [graphs[q] for q in queries["query_id"] if q in graphs]
    methods = ("candidates", "rerank", "match", "hybrid", "bm25")
    plain = {m: [retriever.rank(g, m).rows[:10] for g in qgraphs] for m in methods}
    pieces = BatchedPieces(retriever, qgraphs).prepare(model=True, match=True)
    with pieces:
        pieces.prepare_model_heads(["rerank", "hybrid"])
    with pieces:
        served = {m: [retriever.rank(g, m).rows[:10] for g in qgraphs] for m in methods}
    # The pieces were used, not recomputed ...
    assert pieces._match and pieces._emb and pieces._heads
    # ... and the Retriever is itself again afterwards.
    assert "match" not in retriever.__dict__ and "model_scores" not in retriever.__dict__
    assert retriever.index is pieces.orig["index"] and retriever.sim is pieces.orig["sim"]
    for m in methods:
        # Batched model passes may differ from single ones in the last float bits.
        agree = np.mean([a[0] == b[0] for a, b in zip(plain[m], served[m], strict=True)])
        assert agree >= 0.9, m
        if m in ("match", "bm25"):  # no model involved: exactly equal
            assert all(np.array_equal(a, b) for a, b in zip(plain[m], served[m], strict=True))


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


def test_quick_then_full_evaluation_through_dagster(built):
    root, (defs, resources) = built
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

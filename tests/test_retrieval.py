"""Retrieval end to end on a small real city: every method, locate, evaluation, bad input."""

import json

import numpy as np
import pytest
from conftest import pipeline_defs

from gotpr.errors import GotprError, NotBuiltError, UnknownCityError
from gotpr.locate.locator import Locator
from gotpr.retrieval.methods.registry import METHODS
from gotpr.retrieval.paths import checkpoint_path, index_dir
from gotpr.retrieval.retriever import Retriever
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse
from pipelines.cli import main as cli
from pipelines.definitions import materialize

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")


@pytest.fixture(scope="module")
def built(kitti_built):
    """The session's KITTI warehouse (tests/conftest.py): read, never written, here."""
    return kitti_built


@pytest.fixture(scope="module")
def retriever(built):
    root, _ = built
    return Retriever.open("kitti", root)


def test_every_asset_materialized_with_metadata(built):
    root, result = built
    keys = {m.asset_key.to_user_string() for m in result.get_asset_materialization_events()}
    assert {"descriptions", "text_nodes", "parse_quality", "label_vectors", "embedder",
            "cell_index", "recall", "timings", "sizes"} <= keys
    recall = warehouse.read_table("recall", "kitti", root)
    assert set(recall["method"]) == set(METHODS) - {"ged"}  # the quick plan: no GED
    assert set(recall["tier"]) == {"paper", "jittered", "paraphrased"}
    assert recall["recall_cell"].between(0, 1).all()
    # recall@k never falls as k grows
    for _, g in recall.groupby(["method", "tier"]):
        assert np.all(np.diff(g.sort_values("k")["recall_cell"].to_numpy()) >= -1e-9)
    sizes = warehouse.read_table("sizes", "kitti", root).set_index("artifact")["bytes"]
    index_files = index_dir("kitti", root)
    encoder = (index_files / "query_encoder.npz").stat().st_size
    lexicon = (index_files / "term_lexical.npz").stat().st_size
    assert (sizes["query_encoder"], sizes["term_lexicon"]) == (encoder, lexicon)
    # the index row is the per-cell data only; its attachments have their own rows
    assert sizes["cell_index"] == sum(p.stat().st_size for p in index_files.iterdir()) \
        - encoder - lexicon > 0
    assert sizes["graphs+index"] == sizes[["cells", "scene_nodes", "scene_edges",
                                           "cell_index"]].sum()


def test_jittered_tier_reports_the_top_answers_position(built):
    _, result = built
    meta = {m.asset_key.to_user_string(): m.materialization.metadata
            for m in result.get_asset_materialization_events()}["recall"]
    assert "| tier | n | within_10m | within_25m |" in meta["jittered_positions"].value
    within10, within25 = meta["jittered_within_10m"].value, meta["jittered_within_25m"].value
    assert 0 <= within10 <= within25 <= 1
    # the observer stands at most 10 m off its cell point: the cell centre is within 25 m
    # of the spot whenever the right cell is first, which the ranking does for most
    assert meta["jittered_cell_within_25m"].value >= 0.3


def test_learned_and_structured_methods_beat_chance(built):
    root, _ = built
    recall = warehouse.read_table("recall", "kitti", root)
    paper = recall[(recall["tier"] == "paper") & (recall["k"] == 5)].set_index("method")
    n_cells = int(recall["n_cells"].iloc[0])
    for method in ("match", "hybrid", "candidates", "rerank"):
        assert paper.loc[method, "recall_cell"] > 3 * 5 / n_cells, method


@pytest.mark.parametrize("method", METHODS)
def test_each_method_ranks_every_cell_once(retriever, method):
    graph = SceneGraph(labels=["parking", "school", "observer"],
                       edges=[(0, 1, "north"), (0, 2, "east")], observer=2)
    ranking = retriever.rank(graph, method, text="a parking north of the school")
    assert sorted(ranking.rows.tolist()) == list(range(len(retriever.city)))
    assert np.all(np.isfinite(ranking.scores))


def test_index_holds_one_vector_per_cell_and_finds_itself(retriever):
    vecs = retriever.cell_vectors()
    ids, _ = retriever.index.search(vecs[:5], 1)
    assert ids[:, 0].tolist() == retriever.city.cell_ids[:5].tolist()


_QUERIES = ["There is a parking north of me and a tram stop.",
            "a school to my east, a church south of the school, about 30 m",
            "I'm by a bakery; a bus stop is northwest of me and a pharmacy to the west",
            "a purple elephant juggling", "the tram stop is south of the parking"]


def test_fast_paths_equal_the_straightforward_ones(retriever):
    """The sparse match, the term layout and the BM25 indexes built from shared parts
    give the results of the plain forms, to the last bit, on a real city."""
    from gotpr.retrieval.bm25 import BM25Index, tokenize
    from gotpr.retrieval.match import match_scores
    from gotpr.retrieval.methods import documents
    from gotpr.text.parse import parse_description

    city = retriever.city
    flat = city.term_idx.reshape(-1, city.term_idx.shape[2])
    combos, inverse = np.unique(flat, axis=0, return_inverse=True)
    fast_combos, fast_of = city.term_combos()
    assert np.array_equal(combos, fast_combos)
    assert np.array_equal(inverse.reshape(fast_of.shape), fast_of)
    cells = np.arange(len(city))
    plain_terms = BM25Index.build(cells, documents.term_documents(city, retriever.term_tokens()))
    plain_cells = BM25Index.build(cells, documents.cell_documents(city))
    for plain, fast in ((plain_terms, retriever.bm25_terms()), (plain_cells, retriever.bm25())):
        assert list(plain.vocab.items()) == list(fast.vocab.items())
        assert (plain.weights != fast.weights).nnz == 0
    for text in _QUERIES:
        graph = parse_description(text).graph
        assert np.array_equal(match_scores(graph, city, retriever.sim),
                              match_scores(graph, city, retriever.sim, dense=True)), text
        for plain, fast in ((plain_terms, retriever.bm25_terms()),
                            (plain_cells, retriever.bm25())):
            assert np.array_equal(plain.scores(tokenize(text)), fast.scores(tokenize(text)))


def test_open_prepares_what_the_first_query_needs(built):
    root, _ = built
    loc = Locator.open("kitti", root=root)
    r = loc.retriever
    assert r._bm25_terms is not None and r.city._combos is not None and r.city._layouts
    assert r.sim.lexicon is not None  # the terms' lexical rows, stored with the index
    before = loc.locate(_QUERIES[0], top_k=3)
    assert loc.locate(_QUERIES[0], top_k=3).results == before.results


def test_locate_json_and_map(built, tmp_path, capsys, monkeypatch):
    root, _ = built
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    out = tmp_path / "map.html"
    assert cli(["locate", "kitti", "There is a parking north of me and a tram stop.",
                "--top-k", "3", "--json", "--map", str(out)]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["city"] == "kitti" and len(answer["results"]) == 3
    assert [r["rank"] for r in answer["results"]] == [1, 2, 3]
    assert {"cell_id", "lat", "lon", "score"} <= set(answer["results"][0])
    assert "parse" in answer["timings_ms"] and "total" in answer["timings_ms"]
    assert any(n["observer"] for n in answer["query_graph"]["nodes"])
    page = out.read_text()  # the offline map: inline SVG of the city, no script, no CDN
    assert "<svg" in page and 'class="uncertainty"' in page and page.count('class="answer"') == 3
    assert "<script" not in page and "leaflet" not in page.lower()
    assert "There is a parking north of me and a tram stop." in page


def test_locate_finds_a_described_cell(built):
    root, _ = built
    loc = Locator.open("kitti", root=root)
    desc = warehouse.read_table("descriptions", "kitti", root)
    paper = desc[desc["tier"] == "paper"].head(20)
    hits = sum(int(row.cell_id) in [r.cell_id for r in loc.locate(row.text, top_k=5).results]
               for row in paper.itertuples())
    assert hits >= 10


def test_bad_inputs(built, monkeypatch):
    root, _ = built
    loc = Locator.open("kitti", root=root)
    with pytest.raises(GotprError, match="empty description"):
        loc.locate("   ")
    answer = loc.locate("a purple elephant juggling", top_k=3)
    assert answer.notes and len(answer.results) == 3
    big = loc.locate("a parking", top_k=10_000)
    assert len(big.results) == len(loc.retriever.city)
    assert any("more than the city's" in n for n in big.notes)
    with pytest.raises(GotprError, match="unknown method"):
        loc.locate("a parking", method="magic")
    with pytest.raises(UnknownCityError):
        Locator.open("atlantis", root=root)
    with pytest.raises(NotBuiltError, match="gotpr build sydney_cbd"):
        Locator.open("sydney_cbd", root=root)


def test_cli_commands(built, capsys, monkeypatch):
    root, _ = built
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    assert cli(["cities", "--format", "csv"]) == 0
    assert "kitti" in capsys.readouterr().out
    assert cli(["describe", "kitti", "0"]) == 0
    out = capsys.readouterr().out
    assert "[paper 0-paper-0]" in out and "[paraphrased" in out
    assert cli(["parse", "The parking is north of the school.", "--json"]) == 0
    parsed = json.loads(capsys.readouterr().out)
    assert [n["label"] for n in parsed["nodes"]] == ["parking", "school"]
    assert parsed["edges"] == [{"src": 0, "dst": 1, "relation": "north"}]
    assert cli(["sql", "SELECT count(*) AS n FROM descriptions", "--format", "csv"]) == 0
    assert int(capsys.readouterr().out.split()[1]) > 0
    assert cli(["sql", "DROP VIEW cells"]) == 2
    assert "only read-only" in capsys.readouterr().err
    assert cli(["locate", "atlantis", "a cafe"]) == 2
    assert "unknown city" in capsys.readouterr().err
    assert cli(["describe", "kitti", "99999"]) == 2


def test_training_regions_are_evaluated_on_test_cells_only():
    import pandas as pd

    from assets.evaluation import query_cells
    from gotpr.cities import get_city

    cells = pd.DataFrame({"cell_id": [0, 1, 2], "split": ["train", "test", "val"]})
    assert query_cells(get_city("helsinki"), cells)["cell_id"].tolist() == [1]
    assert len(query_cells(get_city("kitti"), cells)) == 3


def test_cross_city_report(kitti_copy):
    root = kitti_copy
    result = materialize(pipeline_defs(root), ["evaluation_report"])
    assert result.success
    report = warehouse.read_table("report", "all", root)
    assert {"kitti", "paper:karlsruhe"} <= set(report["city"])
    assert {"R@1", "R@3", "R@5", "R@10"} <= set(report.columns)


def test_query_fast_paths_equal_the_plain_ones(retriever, monkeypatch):
    """The relation step's top nodes and the one-graph embedding give, on a real city,
    what ``argpartition`` over every head row and the padded layout give, to the bit."""
    import torch

    from gotpr.retrieval import match
    from gotpr.text.parse import parse_description

    graphs = [parse_description(text).graph for text in _QUERIES]
    graphs = [g for g in graphs if g.n_nodes]
    fast = [retriever.match(g) for g in graphs]
    with torch.inference_mode():
        one = [retriever.model.embed_single(retriever.builder.batch([g])) for g in graphs]
        # two copies of a graph: no padding, but through the general layout
        two = [retriever.model.embed_single(retriever.builder.batch([g, g]))[:1]
               for g in graphs]
    for a, b in zip(one, two, strict=True):
        assert torch.allclose(a, b, atol=1e-6, rtol=0), (a - b).abs().max()
    monkeypatch.setattr(match, "_top_nodes",
                        lambda F, m: np.argpartition(-F, m - 1, axis=2)[:, :, :m])
    for g, f in zip(graphs, fast, strict=True):
        assert np.array_equal(f, retriever.match(g))


def test_a_ranking_carries_its_query_context(retriever):
    """rank's context holds what the methods computed; the matched nodes of its top cells
    read the same label similarities."""
    from gotpr.text.parse import parse_description

    graph = parse_description(_QUERIES[0]).graph
    ranking = retriever.rank(graph, "hybrid", text=_QUERIES[0])
    ctx = ranking.context
    assert ctx is not None and ctx.graph is graph and ctx.search is not None
    assert np.array_equal(ctx.match, retriever.match(graph))
    assert set(ranking.timings_ms) >= {"embed", "search", "match", "fuse"}
    nodes, credit = retriever.matched_nodes(ctx, ranking.rows[:3])
    assert nodes.shape == credit.shape == (len(ctx.objects), 3)
    assert ctx.label_sim.shape == (len(ctx.objects), len(retriever.city.terms))
    hit = nodes >= 0
    assert hit.any() and (credit[hit] > 0).all() and (credit[~hit] == 0).all()


def test_a_text_naming_no_object_gets_the_name_free_vector_weight(retriever):
    """NameSpotter finds a city's name whole or by a distinctive word of it, never a kind
    word; ``hybrid`` fuses a text that names nothing with ``name_free_vector_weight`` and
    any other text with ``vector_weight``."""
    import copy
    import re

    from gotpr.retrieval.methods.hybrid import HybridParams
    from gotpr.retrieval.vocabulary import NameSpotter
    from gotpr.text.parse import parse_description

    spot = NameSpotter(retriever.city)
    names = retriever.city.nodes["name"].dropna().astype(str)
    name = next(n for n in names if any(w in spot.words for w in re.findall(r"\w+", n.casefold())))
    word = next(w for w in re.findall(r"\w+", name.casefold()) if w in spot.words)
    assert spot(SceneGraph(labels=[name.lower()])) and spot(SceneGraph(labels=[f"{word} cafe"]))
    assert not spot(SceneGraph(labels=["tram stop", "parking", "school", "main road"]))
    free = parse_description("There is a parking north of me and a tram stop.").graph
    named = parse_description(f"{name} is north of me and a tram stop is to my east.").graph
    assert not spot(free) and spot(named)

    def scores(graph, **weights):
        r = copy.copy(retriever)
        r.hybrid = HybridParams(**weights)
        return r.rank(graph, "hybrid").scores

    split = {"vector_weight": 0.3, "name_free_vector_weight": 0.05}
    np.testing.assert_array_equal(scores(free, **split), scores(free, vector_weight=0.05))
    np.testing.assert_array_equal(scores(named, **split), scores(named, vector_weight=0.3))
    assert not np.array_equal(scores(free, vector_weight=0.05), scores(free, vector_weight=0.3))


def test_label_similarity_against_own_terms_equals_the_plain_form(retriever):
    """The city's own terms (cached matrix, swapped product) score like any label list;
    the rules of the city's own terms (names by spelling, kinds that only share a word
    by meaning) only ever lower a score."""
    import copy

    from gotpr.text.parse import parse_description

    terms = list(retriever.city.terms)
    named = retriever.sim
    sim = copy.copy(named)  # the same cached matrix, without the city's own rules
    sim.names_by_name([False] * len(terms))
    sim.separate_kinds({})
    lowered = 0
    for text in _QUERIES:
        labels = parse_description(text).graph.object_labels()
        # reversed: not the city's own list, so the plain product answers
        plain = sim(labels, terms[::-1])[:, ::-1]
        assert np.allclose(sim(labels, terms), plain, atol=1e-6, rtol=0), text
        with_names = named(labels, terms)
        assert (with_names <= plain + 1e-6).all(), text
        lowered += int((with_names < plain - 1e-6).sum())
    assert lowered > 0  # the rule is on for this city's names


@pytest.mark.slow  # a fresh interpreter loading the city
def test_queries_are_embedded_without_torch(built):
    """A one-off hybrid locate embeds the query with the index's numpy encoder: neither
    torch nor the joint model loads (they cost more than the rest of the command)."""
    import subprocess
    import sys

    root, _ = built
    assert (index_dir("kitti", root) / "query_encoder.npz").is_file()
    code = ("import sys, json; from gotpr.locate.locator import Locator; "
            f"loc = Locator.open('kitti', root={str(root)!r}); "
            f"a = loc.locate({_QUERIES[0]!r}, top_k=3); "
            "print(json.dumps([r.cell_id for r in a.results])); "
            "print('torch' in sys.modules, loc.retriever._model is None)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[1] == "False True", out
    with_torch = Locator.open("kitti", root=root)
    with_torch.retriever.query_encoder = None  # the torch path, for the same answer
    assert json.loads(out[0]) == [r.cell_id for r in
                                  with_torch.locate(_QUERIES[0], top_k=3).results]


def test_numpy_query_embedding_equals_the_model(retriever):
    import torch

    from gotpr.text.parse import parse_description

    assert retriever.query_encoder is not None
    for text in _QUERIES:
        graph = parse_description(text).graph
        if not graph.n_nodes:
            continue
        with torch.inference_mode():
            want = retriever.model.embed_single(retriever.builder.batch([graph])).numpy()
        assert np.abs(retriever.embed_query(graph) - want).max() < 1e-5, text


def test_joint_model_loads_when_a_method_needs_it(built):
    root, _ = built
    r = Retriever.open("kitti", root)
    graph = SceneGraph(labels=["parking", "school"], edges=[(0, 1, "north")])
    r.rank(graph, "hybrid")
    assert r._model is None and r.has_model
    ranking = r.rank(graph, "rerank")
    assert r._model is not None and ranking.pairs_scored == 10


def test_an_index_without_the_exported_encoder_embeds_with_torch(built, tmp_path):
    import shutil

    root, _ = built
    copy = tmp_path / "wh"
    shutil.copytree(root, copy)
    (index_dir("kitti", copy) / "query_encoder.npz").unlink()
    old = Retriever.open("kitti", copy)
    new = Retriever.open("kitti", root)
    assert old.query_encoder is None and old._model is not None
    graph = SceneGraph(labels=["parking", "school"], edges=[(0, 1, "north")])
    assert np.abs(old.embed_query(graph) - new.embed_query(graph)).max() < 1e-5
    assert np.array_equal(old.rank(graph, "hybrid").rows[:5], new.rank(graph, "hybrid").rows[:5])


def test_locate_answers_distinct_positions_with_why_here(built, capsys, monkeypatch):
    from gotpr.position.explain import Match
    from gotpr.scene.geometry import haversine_m

    root, _ = built
    loc = Locator.open("kitti", root=root)
    assert loc.position is not None
    desc = warehouse.read_table("descriptions", "kitti", root)
    jittered = desc[desc["tier"] == "jittered"].head(20)
    nodes = warehouse.read_table("scene_nodes", "kitti", root)
    known = set(zip(nodes["osm_type"], nodes["osm_id"], strict=True))
    for row in jittered.itertuples():
        answer = loc.locate(row.text, top_k=5)
        res = answer.results
        assert [r.rank for r in res] == list(range(1, len(res) + 1)) and len(res) == 5
        lat, lon = np.array([r.lat for r in res]), np.array([r.lon for r in res])
        gaps = haversine_m(lat[:, None], lon[:, None], lat[None], lon[None])
        assert (gaps[np.triu_indices(len(res), 1)] >= 29.9).all()  # distinct places
        assert all(r.radius_m > 0 and 0 <= r.prob <= 1 for r in res)
        assert sum(r.prob for r in res) <= 1 + 1e-3 and res[0].prob > 0  # 4 decimals
        assert all(r.confidence is None for r in res[1:])
        assert int(res[0].cell_id) in set(loc.retriever.city.cell_ids.tolist())
        for m in res[0].matches:
            assert isinstance(m, Match) and (m.osm_type, m.osm_id) in known
            assert m.dist_m >= 0 and 0 <= m.bearing_deg < 360
        assert {"top_prob", "prob_margin", "radius_m", "n_matched", "names_matched"} <= set(
            answer.features)
        assert "refine" in answer.timings_ms
        if not any(answer.query_graph.observer in e[:2] for e in answer.query_graph.edges):
            # objects related to each other only: nothing places the speaker among them
            assert (res[0].lat, res[0].lon) == (res[0].cell_lat, res[0].cell_lon)
    data = json.loads(json.dumps(answer.to_json()))
    top = data["results"][0]
    assert {"lat", "lon", "radius_m", "prob", "confidence", "cell_id", "cell_lat", "cell_lon",
            "matches"} <= set(top)
    assert top["matches"] and {"query_label", "label", "osm_type", "osm_id", "dist_m",
                               "bearing_deg", "held", "failed",
                               "left_out"} == set(top["matches"][0])
    assert data["features"]["top_prob"] == pytest.approx(answer.features["top_prob"], abs=1e-6)
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    assert cli(["locate", "kitti", str(jittered.iloc[0].text)]) == 0
    printed = capsys.readouterr().out
    assert "radius_m" in printed and "why #1:" in printed and " -> " in printed


def test_a_city_built_before_node_geometry_answers_cell_centres(built, tmp_path):
    import shutil

    root, _ = built
    old = tmp_path / "old"
    shutil.copytree(root, old)
    warehouse.drop_partition("scene_node_geoms", "kitti", old)
    loc = Locator.open("kitti", root=old)
    assert loc.position is None
    answer = loc.locate("There is a parking north of me and a tram stop.", top_k=3)
    assert len(answer.results) == 3
    assert all((r.lat, r.lon) == (r.cell_lat, r.cell_lon) for r in answer.results)
    assert any("without node geometry" in n and "rebuild" in n for n in answer.notes)


def test_a_spot_off_the_cell_point_is_found_from_its_distances_and_directions(built):
    """Described from a spot 20 m off a cell point, with the nearest named objects' real
    distances and directions, the answer lands nearer the spot than the cell centre."""
    from gotpr.scene.geometry import haversine_m, offset_latlon

    root, _ = built
    loc = Locator.open("kitti", root=root)
    geo, city = loc.position.geo, loc.retriever.city
    names = loc.retriever.city.nodes.dropna(subset=["name"]).drop_duplicates(
        ["osm_type", "osm_id"])
    elems = loc.position.geo.element_index(names["osm_type"], names["osm_id"])
    elems = elems[elems >= 0]
    compass = ["north", "northeast", "east", "southeast", "south", "southwest", "west",
               "northwest"]
    tried = found = 0
    for row in range(0, len(city), max(1, len(city) // 40)):
        lat, lon = offset_latlon(float(city.lat[row]), float(city.lon[row]), 20.0, 0.0)
        from gotpr.position.lattice import LatticeParams, view

        seen = view(geo.to_plane([lat], [lon]), geo, elems, LatticeParams())
        order = np.argsort(seen.dist[0])[:3]
        if seen.dist[0, order[-1]] > 45 or seen.dist[0, order[0]] < 3:
            continue
        parts = []
        for k in order:
            east, north = seen.east[0, k], seen.north[0, k]
            word = compass[int((np.degrees(np.arctan2(east, north)) % 360 + 22.5) // 45) % 8]
            label = loc.position.describe(int(elems[k]))[0]
            parts.append(f"{label} is about {seen.dist[0, k]:.0f} m {word} of me")
        answer = loc.locate(". ".join(parts) + ".", top_k=3)
        top = answer.results[0]
        tried += 1
        refined = haversine_m(lat, lon, top.lat, top.lon)
        found += int(refined < 12 and refined < haversine_m(lat, lon, top.cell_lat, top.cell_lon))
    assert tried >= 5 and found >= 0.6 * tried, (found, tried)


def test_map_graphs_carry_terms_only_for_a_model_that_reads_them(retriever):
    """The query side's map graphs skip the node terms when the model's features are of
    version 1 (labels only): same labels and edges, same cell vectors."""
    from gotpr.model.modules import embed_graphs

    full, mine = retriever.city.graph(3), retriever.map_graph(3)
    assert (mine.labels, mine.edges, mine.observer) == (full.labels, full.edges, full.observer)
    assert any(full.terms)
    if retriever.builder.term_weight:
        assert mine.terms == full.terms
    else:
        assert mine.terms is None
    np.testing.assert_allclose(embed_graphs(retriever.model, retriever.builder, [mine]),
                               embed_graphs(retriever.model, retriever.builder, [full]),
                               atol=1e-6)


def test_an_index_of_term_features_is_queried_with_the_same_features(kitti_copy, tmp_path):
    """A version-2 checkpoint (node terms in the map features): the index records its term
    weight, the query side's builder makes the same features, the stored cell vectors are
    the model's, and the numpy query encoder still equals the torch self path."""
    from dataclasses import asdict

    from gotpr.model.checkpoint import load_checkpoint, save_checkpoint
    from gotpr.model.modules import GraphEmbedder, ModelConfig, embed_graphs
    from gotpr.retrieval.build_index import build_cell_index
    from gotpr.retrieval.index import read_meta
    from gotpr.text.parse import parse_description

    committed, _ = load_checkpoint(checkpoint_path())
    net = GraphEmbedder(ModelConfig(**{**asdict(committed.config), "term_weight": 0.5}))
    net.load_state_dict(committed.state_dict())
    ckpt = save_checkpoint(net, tmp_path / "v2.pt")
    build_cell_index("kitti", kitti_copy, str(ckpt))
    directory = index_dir("kitti", kitti_copy)
    assert read_meta(directory)["built_with"]["term_weight"] == 0.5
    retriever = Retriever.open("kitti", kitti_copy)
    assert retriever.builder.term_weight == 0.5 and retriever.query_encoder is not None
    graphs = retriever.city.graphs()
    assert any(any(t) for g in graphs for t in g.terms)  # map nodes do carry terms
    assert retriever.map_graph(0).terms == graphs[0].terms  # the query side reads them
    model, _ = load_checkpoint(ckpt)
    want = embed_graphs(model, retriever.builder, graphs)
    v1 = embed_graphs(committed, committed.config.builder(retriever.builder._label_vecs),
                      graphs)
    assert not np.allclose(want, v1, atol=1e-3)  # the terms change the cell vectors
    ids, scores = retriever.index.search(want[:20], 1)  # each cell finds its own vector
    assert ids[:, 0].tolist() == retriever.city.cell_ids[:20].tolist()
    np.testing.assert_allclose(scores[:, 0], 1.0, atol=1e-4)
    text = parse_description("a cafe to my north and a bus stop to the east").graph
    np.testing.assert_allclose(retriever.embed_query(text),
                               embed_graphs(model, retriever.builder, [text]), atol=1e-5)
    assert len(retriever.rank(text, "candidates").rows)

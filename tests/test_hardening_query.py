"""Issue 8: the query path (``Locator``, ``gotpr locate``) never writes the warehouse."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from gotpr.cities import get_city
from gotpr.locate.locator import Locator
from gotpr.osm.sources import city_bbox, load_features
from gotpr.report.mappage import write_map
from gotpr.report.svgmap import city_drawing
from gotpr.retrieval.build_index import build_cell_index
from gotpr.scene.cells import build_scene_tables
from gotpr.store import warehouse
from pipelines import cli

UNSEEN = "zorbleflax"  # a word no map or description of KITTI holds
CITY = "kitti_corner"


def tree_hash(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def built(tmp_path_factory, shared_osm):
    """A corner of the KITTI patch built with the library calls the assets make (fewer
    labels to embed than the whole patch: this file is about writes, not recall)."""
    base = tmp_path_factory.mktemp("query")
    cities = base / "cities.toml"
    cities.write_text(f"""
[cities.{CITY}]
source = "{shared_osm('karlsruhe-kitti-0005.osm.bz2')}"
bbox = [49.0105, 8.4215, 49.0155, 8.4275]
spacing_m = 50
""", encoding="utf-8")
    root = base / "wh"
    city = get_city(CITY, cities)
    features = load_features(city, root)
    cells, nodes, edges, _ = build_scene_tables(city, features, city_bbox(city))
    for name, frame in (("osm_features", features), ("cells", cells), ("scene_nodes", nodes),
                        ("scene_edges", edges)):
        warehouse.write_table(name, CITY, frame, root)
    build_cell_index(CITY, root)
    return root, cities


@pytest.fixture(scope="module")
def locator(built):
    root, cities = built
    return Locator.open(CITY, root=root, cities_file=str(cities))


def test_locate_with_unseen_labels_writes_nothing(built, locator):
    root, _ = built
    before = tree_hash(root)
    vectors = locator.retriever.sim.vectors
    assert vectors.read_only and UNSEEN not in vectors._by_label
    answer = locator.locate(f"I'm next to a {UNSEEN}, a church is east of me", top_k=3)
    assert len(answer.results) == 3
    assert UNSEEN in " ".join(answer.query_graph.labels)
    assert any(UNSEEN in lab for lab in vectors._by_label)  # embedded, in memory only
    assert tree_hash(root) == before


def test_map_is_written_atomically_beside_nothing(built, locator, tmp_path):
    root, _ = built
    answer = locator.locate("a tram stop north of me", top_k=2)
    before = tree_hash(root)
    drawing = city_drawing(locator)  # the locator's generation
    out = write_map(answer, tmp_path / "top.html", city_map=drawing)
    out2 = write_map(answer, tmp_path / "top.html", city_map=drawing)  # over an existing map
    assert out == out2 and "<html" in out.read_text().lower()
    assert 'class="building"' in out.read_text()  # drawn from the warehouse's features
    assert [p.name for p in tmp_path.iterdir()] == ["top.html"]
    assert tree_hash(root) == before


def test_cli_locate_reads_only_and_errors_are_one_line(built, monkeypatch, capsys, tmp_path):
    root, cities = built
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    before = tree_hash(root)
    assert cli.main(["locate", CITY, f"a {UNSEEN} beside a bank", "--json", "--top-k", "2",
                     "--cities-file", str(cities)]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert len(answer["results"]) == 2
    rc = cli.main(["locate", CITY, "a cafe", "--map", str(tmp_path / "no" / "m.html"),
                   "--cities-file", str(cities)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith("gotpr: error: No such file or directory") and "m.html" in err
    assert tree_hash(root) == before


def test_a_text_with_no_object_asks_nothing(locator):
    # the candidates are any cells then: no question can tell them apart
    answer = locator.locate("?! ... ,;", top_k=3)
    assert any("no object recognised" in note for note in answer.notes)
    assert answer.questions == []
    assert locator.locate("a bank beside a cafe", top_k=3).query_graph.n_nodes > 0


def test_answers_and_ask_counts_are_checked_before_any_work(built, monkeypatch, capsys,
                                                            tmp_path):
    root, cities = built
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    # one --answer may hold a list, as /locate's answers= does: each item is read
    assert cli.main(["locate", CITY, "a cafe", "--answer", "q6f2c3bee3=yes,bad",
                     "--cities-file", str(cities)]) == 2
    err = capsys.readouterr().err
    assert err == "gotpr: error: malformed answer 'bad': write ID=yes, ID=no or ID=dontknow\n"
    human = tmp_path / "set.jsonl"
    human.write_text(json.dumps({"id": "a", "lat": 49.012, "lon": 8.424, "text": "a cafe",
                                 "has_names": False}) + "\n", encoding="utf-8")
    for count in ("-1", "11"):
        assert cli.main(["evaluate", CITY, "--human", str(human), "--ask", count,
                         "--cities-file", str(cities)]) == 2
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1
        assert f"--ask must be between 0 and 10 questions, got {count}" in err


def test_an_index_finds_its_checkpoint_after_the_checkout_moved(built, tmp_path):
    # Found by the new-user smoke: warehouses built from a worktree since removed named
    # its absolute models path and failed to open ("no embedder checkpoint at ...").
    from gotpr.errors import NotBuiltError
    from gotpr.retrieval.index import read_meta
    from gotpr.retrieval.paths import checkpoint_path, file_sha256, index_dir

    root, cities = built
    recorded = read_meta(index_dir(CITY, root))["built_with"]
    # the committed checkpoint is recorded by its name in the models folder, with its content
    assert recorded["checkpoint"] == checkpoint_path().name
    assert recorded["checkpoint_sha256"] == file_sha256(checkpoint_path())
    copy = tmp_path / "wh"
    shutil.copytree(root, copy)
    meta_file = index_dir(CITY, copy) / "index.json"
    meta = json.loads(meta_file.read_text(encoding="utf-8"))
    gone = tmp_path / "removed-worktree" / "models" / checkpoint_path().name
    # as an index built before: the absolute path of a checkout that is gone, no content
    meta["built_with"]["checkpoint"] = str(gone)
    del meta["built_with"]["checkpoint_sha256"]
    meta_file.write_text(json.dumps(meta), encoding="utf-8")
    loc = Locator.open(CITY, root=copy, cities_file=str(cities))
    try:
        answer = loc.locate("a bakery to my north", top_k=2)
        assert len(answer.results) == 2 and answer.results[0].score > 0
    finally:
        loc.close()
    # a file of that name with other content is another model: one line naming the index
    meta["built_with"]["checkpoint_sha256"] = "sha256:" + "0" * 64
    meta_file.write_text(json.dumps(meta), encoding="utf-8")
    with pytest.raises(NotBuiltError, match="was built with the checkpoint .*removed-worktree"):
        Locator.open(CITY, root=copy, cities_file=str(cities))
